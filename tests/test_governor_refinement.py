"""The braking governor's scale refinement (issue 22, item 3: liveness near obstacles).

Before 0.4.1 a target that was not certified was halved until one was: near obstacles
the speed dropped in steps of 2 (3.3, 1.65, 0.82, 0.41 m/s seen in one run), and robots
of the independent family at 68-204 Hz ended "not patrolling" at 0.35-0.5 of the speed
asked although braking allowed more. Now the first certified half is grown by
bisection towards the uncertified one. Each answer is itself certified, so the
guarantee's argument is unchanged; these tests check the answer against a brute-force
scan of the certificate, the halving alone as a negative control, and the runs.
"""

from __future__ import annotations

import importlib.util
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

import patrolnav_mj as pn
from controllers.geometry.obstacles import Ellipse
from controllers.robots import braking_governor
from controllers.robots.braking_governor import REFINE_STEPS, BrakingGovernor, geometry_row
from controllers.sim.outcome import outcome
from patrolnav_mj.mujoco.rollout import rollout

OBSTACLE = Ellipse.from_axes("o", (1.0, 0.0), (0.3, 0.2), 0.0)


def _governor() -> BrakingGovernor:
    return BrakingGovernor(
        wheel_accel=60.0,
        max_yaw_rate=7.0,
        max_lateral_accel=7.0,
        max_wheel_speed=50.0,
        period=0.01,
        servo_error=0.0,
        speed_error=0.0,
        error_distance=0.0,
        heading_drift=0.0,
        tail=0.0,
        wheel_radius=0.04,
        half_track=0.1,
        offset=0.06,
        obstacles=(geometry_row(OBSTACLE.center, OBSTACLE.semi_axes()),),
    )


def _largest_certified_scale(governor, state, wheels, target, low, high, count=4001) -> float:
    """Brute force: the largest scale in ``[low, high]`` whose command is certified."""
    x, y, theta = state
    best = 0.0
    for scale in np.linspace(low, high, count):
        command = (target[0] * scale, target[1] * scale)
        if governor.certified(x, y, theta, wheels, command):
            best = scale
    return float(best)


@pytest.mark.parametrize("gap", [0.08, 0.12, 0.2, 0.3])
def test_the_answer_is_certified_and_near_the_largest_certified_scale(gap):
    governor = _governor()
    state = (1.0 - 0.3 - gap, 0.0, 0.0)  # heading straight at the obstacle, gap m away
    wheels = (40.0, 40.0)
    target = (50.0, 50.0)  # 2 m/s at the obstacle: not certified so near
    x, y, theta = state
    assert not governor.certified(x, y, theta, wheels, target)
    left, right, braking = governor.command(x, y, theta, wheels, target, wheels)
    assert not braking and governor.certified(x, y, theta, wheels, (left, right))
    scale = left / target[0]
    assert right / target[1] == pytest.approx(scale)
    k = math.ceil(-math.log2(scale))  # the first certified half is 2^-k
    best = _largest_certified_scale(governor, state, wheels, target, 2.0**-k, 2.0 ** (1 - k))
    assert best - 2.0 ** (-k - REFINE_STEPS) <= scale <= best + 1e-12
    assert scale > 2.0**-k  # more than the halving alone gave


def test_negative_control_the_halving_alone_returns_a_power_of_two(monkeypatch):
    monkeypatch.setattr(braking_governor, "REFINE_STEPS", 0)
    governor = _governor()
    left, _, braking = governor.command(0.58, 0.0, 0.0, (40.0, 40.0), (50.0, 50.0), (40.0, 40.0))
    assert not braking and math.log2(50.0 / left) == int(math.log2(50.0 / left))


def _independent_scene(index: int) -> dict:
    path = Path(__file__).parent / "families" / "independent_robot_family.py"
    spec = importlib.util.spec_from_file_location("independent_robot_family", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return tomllib.loads(module.generate(0, index + 1)[index])


@pytest.mark.slow  # 25-40 s each on the 2-core machine; the unit tests above run by default
@pytest.mark.parametrize(
    ("index", "before"),
    [(387, 1.146), (321, 1.420)],  # realized patrol speeds (m/s) of 0.4.0, "not patrolling"
)
def test_robots_that_stalled_near_obstacles_now_patrol(index, before):
    """Independent-family scenes that ended "not patrolling" at 0.35-0.5 of the speed asked
    (204 Hz and 68 Hz control, u_p 2.8 at the wheel cap): now ok, no contact."""
    problem = pn.validate(_independent_scene(index))
    metrics = rollout(problem).metrics
    assert outcome(metrics).name == "ok"
    assert metrics.contact_steps == 0 and metrics.min_w > 0
    assert abs(metrics.patrol_speed_mean) > 1.3 * before
