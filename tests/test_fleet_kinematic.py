"""The fleet in the kinematic model (docs/fleet.md): spacing, no entries, passing, phases.

Every robot's controlled point, sampled at the control rate: the spacing error after the
formation below 1 % of the spacing, no point ever inside another robot's disc or a
``W_i``, two robots met head-on pass, robots pass one that stopped in the way. Each check
has its negative control: without the spacing term the spacing never forms, without
avoidance the discs are entered, without the keep-right turn the head-on pair deadlocks.
The phases against analytic arc lengths. 20 robots: ``-m slow``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers.fleet.kinematic import run_fleet_kinematic
from controllers.fleet.phase import slot_errors, spacing_error, speed_factors
from patrolnav_mj.fleets.kinematic_result import kinematic_fleet_result
from patrolnav_mj.fleets.result import FleetResult
from patrolnav_mj.fleets.validation import validated_fleet
from patrolnav_mj.scenarios.files import parse_scenario
from tests.fleet_scenes import FIVE, HEAD_ON, PATHS, STOPPED, random_fleet


def fleet_of(text: str):
    return validated_fleet(parse_scenario(text), source="test")


def run(text: str, **options) -> FleetResult:
    fleet = fleet_of(text)
    return kinematic_fleet_result(fleet, run_fleet_kinematic(fleet, **options))


def pair_gaps(result: FleetResult, fleet) -> np.ndarray:
    """``min_t |P_j - P_k| - rho_jk`` per pair, recomputed from the positions."""
    radii = fleet.radii()
    n = fleet.size
    return np.array(
        [
            np.min(np.hypot(*(result.positions[:, j] - result.positions[:, k]).T)) - radii[j, k]
            for j in range(n)
            for k in range(j + 1, n)
        ]
    )


@pytest.mark.parametrize("path", sorted(PATHS))
@pytest.mark.parametrize("count", [2, pytest.param(5, marks=pytest.mark.slow)])
def test_robots_spread_out_and_keep_the_spacing(path: str, count: int) -> None:
    text = random_fleet(count, path, seed=count, duration=40.0)
    fleet = fleet_of(text)
    result = kinematic_fleet_result(fleet, run_fleet_kinematic(fleet, rate_hz=50.0))
    assert result.outcome.ok, result.outcome.message
    assert result.spacing_error is not None and result.spacing_error < 0.01
    assert result.time_to_formation_s is not None and result.time_to_formation_s < 30.0
    # independent: the gaps of the final phases, from the loop's own samples
    phases = fleet.loop.phase(result.positions[-1])
    gaps = np.diff(np.sort(np.append(phases, phases.min() + fleet.loop.length)))
    assert np.allclose(gaps, fleet.loop.length / count, rtol=0.01)
    gaps_now = pair_gaps(result, fleet)
    assert gaps_now.min() > 0 and math.isclose(gaps_now.min(), result.min_pair_gap_m)


@pytest.mark.slow
@pytest.mark.parametrize("path", sorted(PATHS))
def test_twenty_robots_spread_out_without_entering_a_disc(path: str) -> None:
    fleet = fleet_of(random_fleet(20, path, seed=20))
    result = kinematic_fleet_result(fleet, run_fleet_kinematic(fleet, rate_hz=50.0))
    assert result.outcome.ok, result.outcome.message
    assert result.spacing_error is not None and result.spacing_error < 0.01
    assert pair_gaps(result, fleet).min() > 0


def test_without_the_spacing_term_the_spacing_never_forms() -> None:
    text = random_fleet(5, "circle", seed=5, duration=40.0).replace(
        "[control]", "[fleet]\nspacing_gain = 0.0\n[control]"
    )
    result = run(text, rate_hz=50.0)
    assert result.spacing_error is not None and result.spacing_error > 0.2
    assert result.time_to_formation_s is None


def test_head_on_pair_passes_and_without_the_turn_it_deadlocks() -> None:
    fleet = fleet_of(HEAD_ON)
    result = kinematic_fleet_result(fleet, run_fleet_kinematic(fleet))
    assert result.outcome.ok, result.outcome.message
    assert 0 < result.min_pair_gap_m < 0.3  # they met (and did not touch)
    # both went on along their own circles past the origin
    for j in range(2):
        assert np.hypot(*(result.positions[-1, j] - result.positions[-500, j])) > 1.0
    control = kinematic_fleet_result(fleet, run_fleet_kinematic(fleet, passing=False))
    assert [o.name for o in control.outcomes] == ["stuck", "stuck"]
    assert "the pair r0-r1" in control.outcomes[0].message


def test_without_avoidance_the_head_on_pair_enters_the_discs() -> None:
    text = HEAD_ON.replace("speed = 0.5", "speed = 0.5\navoidance = false")
    result = run(text)
    assert [o.name for o in result.outcomes] == ["entered W_i", "entered W_i"]
    assert "robot r1" in result.outcomes[0].message
    assert result.min_pair_gap_m < 0


def test_robots_pass_one_that_stopped_in_the_way() -> None:
    fleet = fleet_of(STOPPED)
    result = kinematic_fleet_result(fleet, run_fleet_kinematic(fleet, stopped=(1,)))
    gaps = pair_gaps(result, fleet)
    assert gaps.min() > 0
    names = [o.name for o in result.outcomes]
    assert names[1] == "stuck" and names[0] == names[2] == "ok"
    for j in (0, 2):  # they went past it, round the circle
        assert np.hypot(*(result.positions[-1, j] - result.positions[-500, j])) > 0.5


def test_robots_started_at_the_buffer_part_without_entering() -> None:
    # r1 exactly rho + buffer from r0: the kept set's edge
    fleet = fleet_of(FIVE)
    rho = fleet.pair_radius(0, 1)
    text = FIVE.replace("x = -3.0\ny = 0.5", f"x = {3.4 - (rho + 0.05)!r}\ny = 0.5")
    result = run(text, duration=20.0, rate_hz=50.0)
    assert result.outcome.ok, result.outcome.message
    assert result.min_pair_gap_m > 0


def test_circle_loop_and_phases_against_the_arc_length() -> None:
    fleet = fleet_of(random_fleet(3, "circle", seed=1))
    loop = fleet.loop
    assert math.isclose(loop.length, 2 * math.pi * 3, rel_tol=1e-4)
    angles = np.linspace(0, 2 * math.pi, 13)[:-1]
    points = 3 * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    phases = loop.phase(points)
    start = math.atan2(loop.points[0, 1], loop.points[0, 0])
    expected = np.mod(3 * (angles - start), loop.length)  # counter-clockwise: along g
    wrapped = np.mod(phases - expected + loop.length / 2, loop.length) - loop.length / 2
    assert np.abs(wrapped).max() < 1e-3


def test_star_loop_length_against_a_dense_integral() -> None:
    fleet = fleet_of(random_fleet(3, "waypoints", seed=1))
    curve = fleet.loop.curve
    assert curve is not None
    theta = np.linspace(0, 2 * math.pi, 200001)
    r, dr = curve.radius(theta), curve.radius(theta, 1)
    arc = np.trapezoid(np.hypot(r, dr), theta)
    assert math.isclose(fleet.loop.length, arc, rel_tol=1e-5)


def test_slot_errors_and_spacing_error_by_hand() -> None:
    length = 12.0
    even = np.array([0.5, 3.5, 6.5, 9.5])
    assert np.allclose(slot_errors(even, length), 0.0, atol=1e-12)
    assert spacing_error(even, length) < 1e-12
    shifted = even + np.array([0.3, 0.0, 0.0, 0.0])  # one robot 0.3 m ahead
    errors = slot_errors(shifted, length)
    # offsets 0.8, 0.5, 0.5, 0.5: their (circular) mean 0.575 is the reference
    assert np.allclose(errors, [0.225, -0.075, -0.075, -0.075], atol=1e-3)
    assert math.isclose(spacing_error(shifted, length), 0.1, rel_tol=1e-9)  # 0.3 m of 3 m
    # a robot passing the loop's first point does not make the errors jump
    across = np.mod(shifted + 2.6, length)
    assert np.allclose(np.sort(slot_errors(across, length)), np.sort(errors), atol=1e-9)
    factors = speed_factors(np.array([0.1, -0.1, 10.0]), 0.5, 0.5, 0.5)
    assert np.allclose(factors, [0.9, 1.1, 0.5])
