"""The barrier-certificate baseline of a fleet (docs/fleet.md, "The barrier-certificate baseline").

* the QP against two independent solvers (an enumeration of every KKT candidate, and
  SLSQP) on random constraint sets, feasible and infeasible, the cap active or not;
* a kinematic run: every certificate (each robot's half of each pair, each ``W_i``, the
  cap) recomputed here from the points and the commands, at every step; every barrier
  non-negative at every sample; the nominal command is the GVF at the fleet's patrol speed
  scaled by the spacing factor; negative controls: without the pairwise rows the pairs'
  certificates are broken and the discs entered, with ``gamma T`` far above 1 the
  barriers go negative and the QPs fall back to a stop;
* the known deadlocks of barrier certificates: two robots head-on on one circle (mirror
  images) and a robot behind one that stopped in its way come to rest, kinematically
  and (head-on) in MuJoCo (the paper's fleet passes both: tests/test_fleet_kinematic.py);
* MuJoCo: no robot-robot contact on HEAD_ON, a 5-robot random fleet and FIVE (an
  obstacle), every robot ``ok``; without the pairwise rows HEAD_ON's robots collide.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize

from controllers.fleet.certificates import (
    GAMMA,
    INFEASIBLE,
    OK,
    OVER_BUDGET,
    WORK_BUDGET,
    CertificateSettings,
    certificate_qp,
)
from controllers.fleet.controller import speed_cap
from patrolnav_mj.fleets.certificates import certificate_kinematic, certificate_rollout
from patrolnav_mj.fleets.validation import validated_fleet
from patrolnav_mj.scenarios.files import parse_scenario
from tests.fleet_scenes import FIVE, HEAD_ON, STOPPED, random_fleet

RANDOM_FIVE = random_fleet(5, "circle", seed=4, duration=30.0)
"""Five robots from random starts onto a circle: they meet on the way (the certificates
change about 15 000 of the 75 000 MuJoCo QPs)."""

OPPOSITE = """name = 'opposite'
duration_s = 30.0
[path]
expressions = ['x^2 + y^2 - 9']
[control]
speed = 0.5
[[robots]]
x = 3.0
y = 0.0
[[robots]]
x = -3.0
y = 0.0
path = { expressions = ['9 - x^2 - y^2'] }
"""
"""One circle run both ways (``-p`` turns ``g`` round): the two robots meet head-on at
``(0, 3)``, mirror images of each other about the y axis (at about 9 s: the run is long
enough for a deadlock to outlast the fleet's 10 s stuck window)."""


def fleet_of(text: str):
    return validated_fleet(parse_scenario(text), source="test")


# -- the QP ------------------------------------------------------------------------------


def enumerated_qp(r, rows, cap, tol=1e-9):
    """Every KKT candidate of ``min |u - r|^2, a.u >= b, |u| <= cap``; the nearest feasible.

    ``None``: no candidate is feasible (then the QP is infeasible: a non-empty compact
    convex set has its projection among these points).
    """
    r = np.asarray(r, float)
    candidates = [r]
    if np.hypot(*r) > 0:
        candidates.append(r * cap / np.hypot(*r))
    lines = []
    for ax, ay, b in rows:
        a = np.array([ax, ay])
        n2 = a @ a
        if n2 == 0:
            continue
        lines.append((a, b))
        candidates.append(r + (b - a @ r) / n2 * a)
        foot = a * b / n2
        d2 = cap * cap - foot @ foot
        if d2 >= 0:
            d = np.array([-a[1], a[0]]) / math.sqrt(n2)
            candidates += [foot + math.sqrt(d2) * d, foot - math.sqrt(d2) * d]
    for i in range(len(lines)):
        for k in range(i + 1, len(lines)):
            (a1, b1), (a2, b2) = lines[i], lines[k]
            matrix = np.array([a1, a2])
            if abs(np.linalg.det(matrix)) > 1e-12:
                candidates.append(np.linalg.solve(matrix, [b1, b2]))

    def feasible(u):
        if np.hypot(*u) > cap * (1 + tol):
            return False
        return all(ax * u[0] + ay * u[1] >= b - tol * (1 + abs(b)) for ax, ay, b in rows)

    good = [u for u in candidates if feasible(u)]
    if not good:
        return None
    return min(good, key=lambda u: float((u - r) @ (u - r)))


def random_qp(rng):
    cap = float(rng.uniform(0.2, 2.0))
    r = rng.normal(scale=1.5, size=2)
    rows = []
    for _ in range(int(rng.integers(0, 9))):
        a = rng.normal(size=2) * math.exp(rng.normal())
        anchor = rng.uniform(-1.3, 1.3, 2) * cap  # sometimes out of the disc: infeasible
        rows.append((float(a[0]), float(a[1]), float(a @ anchor + rng.normal(scale=0.1))))
    return (float(r[0]), float(r[1])), rows, cap


def test_the_qp_is_the_exact_optimum_against_two_independent_solvers():
    rng = np.random.default_rng(7)
    feasible = infeasible = capped = two_active = 0
    for case in range(600):
        r, rows, cap = random_qp(rng)
        solution = certificate_qp(*r, rows, cap)
        assert solution.work <= len(rows) * (len(rows) + 1) // 2
        expected = enumerated_qp(r, rows, cap)
        if expected is None:
            assert solution.status == INFEASIBLE, case
            assert (solution.ux, solution.uy) == (0.0, 0.0)  # the fallback: stop
            infeasible += 1
            continue
        assert solution.status == OK, case
        u = np.array([solution.ux, solution.uy])
        assert np.hypot(*(u - expected)) < 1e-8 * (1 + np.hypot(*r)), case
        assert np.hypot(*u) <= cap * (1 + 1e-12)
        for ax, ay, b in rows:
            assert ax * u[0] + ay * u[1] >= b - 1e-9 * (1 + abs(b))
        feasible += 1
        capped += bool(np.hypot(*u) > cap * (1 - 1e-9))
        active = sum(abs(ax * u[0] + ay * u[1] - b) < 1e-9 * (1 + abs(b)) for ax, ay, b in rows)
        two_active += active >= 2
        if case % 4 == 0:  # SLSQP, started from the disc's centre
            constraints = [
                {"type": "ineq", "fun": lambda v, row=row: row[0] * v[0] + row[1] * v[1] - row[2]}
                for row in rows
            ] + [{"type": "ineq", "fun": lambda v, cap=cap: cap * cap - v @ v}]
            reference = minimize(
                lambda v, r=r: (v[0] - r[0]) ** 2 + (v[1] - r[1]) ** 2,
                np.zeros(2),
                constraints=constraints,
                method="SLSQP",
                options={"ftol": 1e-14, "maxiter": 500},
            )
            if reference.success:
                assert np.hypot(*(u - reference.x)) < 1e-5, case
    # both kinds, and the cap and two rows at once at the optimum, were exercised
    assert feasible > 200 and infeasible > 50 and capped > 30 and two_active > 30


def test_the_qp_keeps_the_reference_when_it_is_feasible_and_stops_over_the_budget():
    rows = [(1.0, 0.0, -1.0), (0.0, 1.0, -1.0)]
    solution = certificate_qp(0.3, 0.4, rows, 1.0)
    assert (solution.ux, solution.uy, solution.status) == (0.3, 0.4, OK)
    # the row wants 2 m/s along x, the cap is 1: infeasible, the robot stops
    assert certificate_qp(0.3, 0.4, [(1.0, 0.0, 2.0)], 1.0).status == INFEASIBLE
    # every row violated in turn (tangents of a shrinking circle): work m (m + 1) / 2
    m = 12
    angles = np.linspace(0.0, 0.3, m)
    chain = [(math.cos(a), math.sin(a), 0.5 + 0.01 * i) for i, a in enumerate(angles)]
    full = certificate_qp(0.0, 0.0, chain, 2.0)
    assert full.status == OK and full.work == m * (m + 1) // 2
    short = certificate_qp(0.0, 0.0, chain, 2.0, budget=full.work - 1)
    assert (short.ux, short.uy, short.status) == (0.0, 0.0, OVER_BUDGET)
    assert WORK_BUDGET >= 90 * 91 // 2  # binds only beyond 90 rows


# -- kinematic ---------------------------------------------------------------------------


def certificate_margins(fleet, trace, gamma):
    """Per step the least slack of every certificate row, recomputed from the formulas.

    Returns ``(pairs, obstacles, cap, barrier)``: the least ``2 (P_j - P_k) . u_j +
    gamma/2 h_jk``, the least ``grad w_i . u_j + gamma (w_i - c_i)``, the least
    ``cap_j - |u_j|`` and the least ``h`` over the samples (all >= 0 when certified).
    """
    positions, commands = trace.trace.positions, trace.commands
    n = fleet.size
    buffer = fleet.scenario.control.safety_buffer
    pair_slack = obstacle_slack = math.inf
    barrier = math.inf
    for j in range(n):
        P, u = positions[:-1, j], commands[:, j]
        for k in range(n):
            if k == j:
                continue
            D = fleet.pair_radius(j, k) + buffer
            d = P - positions[:-1, k]
            h = np.sum(d * d, axis=1) - D * D
            apart = positions[:, j] - positions[:, k]
            barrier = min(barrier, float(np.min(np.sum(apart * apart, axis=1) - D * D)))
            pair_slack = min(pair_slack, float(np.min(2 * np.sum(d * u, 1) + gamma / 2 * h)))
        for ellipse in fleet.members[j].problem.obstacles:
            E, m = np.asarray(ellipse.E, float), np.asarray(ellipse.center, float)
            b = ellipse.semi_axes()[1]
            level = ellipse.rho**2 * ((1 + buffer / b) ** 2 - 1)
            d = P - m
            w = np.einsum("ki,ij,kj->k", d, E, d) - ellipse.rho**2
            grad = 2 * d @ E
            obstacle_slack = min(
                obstacle_slack, float(np.min(np.sum(grad * u, 1) + gamma * (w - level)))
            )
            late = np.einsum("ki,ij,kj->k", positions[:, j] - m, E, positions[:, j] - m)
            barrier = min(barrier, float(np.min(late - ellipse.rho**2 - level)))
    cap = min(speed_cap(fleet, j) - float(np.max(np.hypot(*commands[:, j].T))) for j in range(n))
    return pair_slack, obstacle_slack, cap, barrier


@pytest.mark.parametrize("text", [FIVE, HEAD_ON, RANDOM_FIVE], ids=["five", "head-on", "random"])
def test_every_certificate_holds_at_every_step_of_a_kinematic_run(text):
    fleet = fleet_of(text)
    result, trace = certificate_kinematic(fleet, duration=25.0)
    assert result.outcome.ok, result.outcome.message
    assert trace.stats.fallbacks == 0 and trace.stats.modified > 0
    dt = float(trace.trace.t[1] - trace.trace.t[0])
    # the commands are what moved the points (the integrator under a zero-order hold)
    moved = np.diff(trace.trace.positions, axis=0) / dt
    assert np.allclose(moved, trace.commands, atol=1e-9)
    pairs, obstacles, cap, barrier = certificate_margins(fleet, trace, trace.gamma)
    assert pairs >= -1e-9 and obstacles >= -1e-9 and cap >= -1e-12
    assert barrier >= -1e-9  # every sample at least rho + buffer from the others, buffer from W_i
    assert result.min_pair_gap_m >= fleet.scenario.control.safety_buffer - 1e-9
    # the nominal command: the GVF at the patrol speed scaled by the spacing factor
    speeds = np.hypot(*trace.nominal.transpose(2, 0, 1))
    assert np.allclose(speeds, 0.5 * trace.trace.factors[:-1], rtol=1e-9)


def test_the_spacing_term_spreads_the_fleet_out():
    result, _ = certificate_kinematic(fleet_of(FIVE), rate_hz=50.0)
    assert result.outcome.ok, result.outcome.message
    assert result.spacing_error is not None and result.spacing_error < 0.01
    assert result.time_to_formation_s is not None and result.time_to_formation_s < 20.0


def test_negative_controls_without_the_pairs_or_with_gamma_too_large():
    fleet = fleet_of(HEAD_ON)
    # without the pairwise certificates: the checker sees them broken, the discs entered
    result, trace = certificate_kinematic(fleet, settings=CertificateSettings(pairwise=False))
    assert [o.name for o in result.outcomes] == ["entered W_i", "entered W_i"]
    assert "robot r1" in result.outcomes[0].message
    broken, _, _, barrier = certificate_margins(fleet, trace, GAMMA)
    assert broken < -0.1 and barrier < 0
    # gamma T = 100 (the sampled guarantee needs <= 1): the pair crosses into the buffer
    # within one step, the QPs are then infeasible and both robots stop (the fallback)
    result, trace = certificate_kinematic(fleet, settings=CertificateSettings(gamma=1e4))
    assert certificate_margins(fleet, trace, 1e4)[3] < 0
    assert trace.stats.infeasible > 100 and trace.stats.first_fallback is not None
    assert "fell back to a stop" in result.message
    assert [o.name for o in result.outcomes] == ["stuck", "stuck"]
    # gamma T = 1 exactly: still never inside
    _, trace = certificate_kinematic(fleet, settings=CertificateSettings(gamma=100.0))
    assert certificate_margins(fleet, trace, 100.0)[3] >= -1e-9


def test_the_known_deadlocks_head_on_and_behind_a_stopped_robot():
    # head-on on one circle: the mirror-symmetric pair rests at D apart (the paper's
    # fleet passes here: its keep-right turn)
    fleet = fleet_of(OPPOSITE)
    result, trace = certificate_kinematic(fleet)
    assert [o.name for o in result.outcomes] == ["stuck", "stuck"]
    assert "the pair r0-r1" in result.outcomes[0].message
    end = trace.trace.positions[-1]
    assert math.isclose(np.hypot(*(end[0] - end[1])), trace.distances[0, 1], rel_tol=1e-3)
    assert trace.stats.fallbacks == 0  # a deadlock, not a failure of the QP
    # behind a robot that stopped in the way on the shared circle
    fleet = fleet_of(STOPPED)
    result, trace = certificate_kinematic(fleet, stopped=(1,))
    names = [o.name for o in result.outcomes]
    assert names == ["stuck", "stuck", "ok"]  # r0 rests behind r1; r2 reaches r0 at the end
    assert "the pair r0-r1" in result.outcomes[0].message
    assert result.min_pair_gap_m >= fleet.scenario.control.safety_buffer - 1e-9
    assert trace.stats.fallbacks == 0


# -- MuJoCo ------------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize(
    ("text", "duration"),
    [(HEAD_ON, None), (RANDOM_FIVE, None), (FIVE, 15.0)],
    ids=["head-on", "random-five", "five"],
)
def test_no_robot_robot_contact_in_mujoco(text, duration):
    fleet = fleet_of(text)
    run = certificate_rollout(fleet, duration=duration)
    result = run.result
    assert result.pair_contacts == ()
    assert all(m.contact_steps == 0 for m in result.robots)
    assert result.outcome.ok, result.outcome.message
    assert result.min_pair_gap_m > 0.1  # the bodies' gap bound (axle centres, footprints)
    # the controlled points kept out of each other's discs (the buffer may be dented a little)
    positions = result.positions
    for j in range(fleet.size):
        for k in range(j + 1, fleet.size):
            gap = np.hypot(*(positions[:, j] - positions[:, k]).T) - fleet.pair_radius(j, k)
            assert gap.min() > 0.02
    assert run.stats.fallbacks == 0 and run.stats.modified > 0
    assert run.log.period <= 10 * run.log.timestep


@pytest.mark.slow
def test_the_head_on_deadlock_in_mujoco():
    result = certificate_rollout(fleet_of(OPPOSITE)).result
    assert [o.name for o in result.outcomes] == ["stuck", "stuck"]
    assert result.pair_contacts == () and result.min_pair_gap_m > 0.1


def test_without_the_pairwise_certificates_the_head_on_pair_collides_in_mujoco():
    run = certificate_rollout(fleet_of(HEAD_ON), settings=CertificateSettings(pairwise=False))
    result = run.result
    assert len(result.pair_contacts) > 100
    assert result.pair_contacts[0].robots == ("r0", "r1")
    assert [o.name for o in result.outcomes] == ["collision", "collision"]
