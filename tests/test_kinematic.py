"""The kinematic closed loop (17): the paper's claims, an analytic law, accuracy, controls."""

from __future__ import annotations

import numpy as np
import pytest

from controllers.robots.kinematic_models import PointLift, UnicycleLift
from controllers.sim.filippov import SLIDING, IntegratorOptions, simulate
from controllers.sim.kinematic import run_kinematic
from tests.helpers import orbit_distance, rk4_fixed

PAPER = ["paper-fig1", "paper-fig2", "paper-fig3", "paper-fig4"]


@pytest.mark.parametrize("name", PAPER)
def test_paper_scenarios_avoid_reach_and_patrol(paper_runs, name):
    run = paper_runs[name]
    metrics = run.metrics
    trajectory = run.trajectory
    obstacles = run.problem.obstacles
    if obstacles:
        # independent of the metrics code: w_i along the dense output, finely resampled
        t = np.linspace(0, trajectory.t[-1], 200_001)
        t = np.union1d(t, np.geomspace(1e-9, 0.05, 20_000))
        positions = trajectory.state_at(t)[:, :2]
        assert min(float(o.w(positions).min()) for o in obstacles) > 0
    assert not metrics.collided and metrics.first_contact_s is None
    assert metrics.reached_path
    assert metrics.patrol_speed_mean == pytest.approx(1.0, rel=0.01)
    # counterclockwise: angular momentum about the circle's centre after reaching
    after = trajectory.t >= metrics.time_to_path_s
    x, y = trajectory.positions[after].T
    vx, vy = trajectory.velocities[after].T
    assert np.all(x * vy - y * vx > 0)


def test_fig4_lyapunov_decreases_and_barrier_does_not(paper_runs):
    run = paper_runs["paper-fig4"]
    values = run.problem.field.batch(run.trajectory.positions)
    p = values[:, 8]
    resolved = np.abs(p) > 1e-8  # below: the integration noise floor (rtol 1e-10 on |x|)
    V = p[resolved] ** 2 / 100
    assert np.all(np.diff(V) < 0)
    beta = values[:, 7]
    steps = np.diff(beta)
    assert np.any(steps > 1e-6) and np.any(steps < -1e-6)  # beta rises and falls (Fig. 5)


@pytest.mark.parametrize("name", PAPER)
def test_p_follows_the_analytic_law_whatever_the_switching(paper_runs, name):
    # Along every branch and while sliding, g is tangent, so
    #   dp/dt = grad p . (2 delta f_alg) = -2 Lambda p = -2 (p + 1) p   (circle, delta = 1)
    # whose solution is p(t) = p0 / ((1 + p0) exp(2 t) - p0).
    run = paper_runs[name]
    t = run.trajectory.t
    x, y = run.trajectory.positions.T
    p = x**2 + y**2 - 1
    p0 = 24.0
    analytic = p0 / ((1 + p0) * np.exp(2 * t) - p0)
    # tight: relative 1e-7, plus the absolute noise floor of rtol = 1e-10 on |x| ~ 1
    assert np.all(np.abs(p - analytic) <= 1e-7 * np.abs(analytic) + 1e-9)


@pytest.mark.parametrize("name", PAPER)
def test_orbit_does_not_move_when_the_tolerance_is_halved(paper_problems, paper_runs, name):
    problem = paper_problems[name]
    reference = paper_runs[name].trajectory
    tighter = simulate(
        problem.field, PointLift(), [5.0, 0.0], 20.0, IntegratorOptions(rtol=0.5e-10, atol=0.5e-12)
    )
    times = np.union1d(np.linspace(0, 20, 40_001), np.geomspace(1e-9, 0.05, 5_000))
    moved = np.max(np.linalg.norm(reference.state_at(times) - tighter.state_at(times), axis=1))
    assert moved < 1e-4
    assert tighter.count("cross") == reference.count("cross")
    assert tighter.count("slide_in") == reference.count("slide_in")


def test_no_chattering_crossings_stay_bounded_as_tolerance_tightens(paper_problems):
    problem = paper_problems["paper-fig4"]
    counts = []
    for rtol in (1e-7, 1e-9, 1e-11):
        trajectory = simulate(
            problem.field,
            PointLift(),
            [5.0, 0.0],
            20.0,
            IntegratorOptions(rtol=rtol, atol=rtol * 1e-2),
        )
        counts.append((trajectory.count("cross"), trajectory.count("slide_in")))
    assert len(set(counts)) == 1
    assert counts[0][0] < 50


def test_fig4_slides_on_the_switching_curve_with_a_filippov_field(paper_runs):
    run = paper_runs["paper-fig4"]
    trajectory = run.trajectory
    assert trajectory.count("slide_in") >= 1 and trajectory.sliding_time > 0
    field = run.problem.field
    sliding = trajectory.modes == SLIDING
    for position, velocity in zip(
        trajectory.positions[sliding], trajectory.velocities[sliding], strict=True
    ):
        values = field.values(position)
        assert abs(values.phi) < 1e-6 * (1 + np.linalg.norm(values.grad_phi))
        # the sliding velocity is a convex combination of the two one-sided fields
        sigma = np.dot(velocity - values.F0, values.K) / np.dot(values.K, values.K)
        assert -1 - 1e-9 <= sigma <= 1 + 1e-9
        np.testing.assert_allclose(velocity, values.F0 + sigma * values.K, rtol=1e-9, atol=1e-9)


def test_negative_control_without_avoidance_enters_w1(paper_problems):
    from patrolnav_mj.scenarios.validation import validated_problem

    problem = validated_problem(paper_problems["paper-fig2"].scenario, avoidance=False)
    metrics = run_kinematic(problem).metrics
    assert metrics.collided
    assert metrics.first_contact_s is not None and metrics.first_contact_s < 0.01
    assert metrics.min_w < 0


def test_fixed_step_rk4_at_1e_3_is_wrong(paper_problems, paper_runs):
    # the trap of docs/paper.md ("Filippov and the stiff start"): the reference is right
    # (analytic p law above), RK4 is not
    field = paper_problems["paper-fig2"].field
    steps = 1000
    try:
        with np.errstate(all="ignore"):
            rk4 = rk4_fixed(field.rule_field, [5.0, 0.0], 1e-3, steps)
        error = np.linalg.norm(rk4[-1] - paper_runs["paper-fig2"].trajectory.state_at([1.0])[0])
    except (OverflowError, ZeroDivisionError, ValueError):
        error = np.inf
    assert not np.isfinite(error) or error > 0.1


def test_speed_limit_keeps_the_orbit(paper_problems, paper_runs):
    problem = paper_problems["paper-fig4"]
    limited = simulate(
        problem.field, PointLift(), [5.0, 0.0], 40.0, IntegratorOptions(speed_limit=2.0)
    )
    assert np.max(np.linalg.norm(limited.velocities, axis=1)) <= 2.0 + 1e-9
    reference = paper_runs["paper-fig4"].trajectory

    def approach(trajectory, t_end, radius):
        # the dense output, finely sampled, until the circle's neighbourhood is reached
        t = np.union1d(np.linspace(0, 2e-3, 100_000), np.linspace(0, t_end, 400_000))
        t = np.union1d(t, [e.t for e in trajectory.events])  # the corners of the orbit
        points = trajectory.state_at(t)
        return points[np.hypot(*points.T) > radius]

    # points beyond r = 1.06 against the polylines cut at r = 1.05 (no end effects)
    for ours, theirs in (
        (approach(limited, 40.0, 1.06), approach(reference, 2.0, 1.05)),
        (approach(reference, 2.0, 1.06), approach(limited, 40.0, 1.05)),
    ):
        assert orbit_distance(ours, theirs, spacing=1e-4) < 1e-4
    # and the switching events happen at the same places
    for a, b in zip(limited.events[:6], reference.events[:6], strict=True):
        assert a.kind == b.kind
        np.testing.assert_allclose(a.position, b.position, atol=1e-6)


def test_unicycle_offset_point_follows_the_virtual_orbit(paper_problems):
    problem = paper_problems["paper-fig4"]
    options = IntegratorOptions(speed_limit=2.0)
    virtual = run_kinematic(problem, options=options, duration=15.0)
    unicycle = run_kinematic(problem, options=options, duration=15.0, model="unicycle")
    times = np.linspace(0, 15.0, 3001)
    offset_point = np.array([PointLift().position(z) for z in virtual.trajectory.state_at(times)])
    lift = UnicycleLift(problem.scenario.robot.offset)
    unicycle_point = np.array([lift.position(z) for z in unicycle.trajectory.state_at(times)])
    # stated bound: 1e-6 path units (exact feedback linearization; integration error only)
    assert np.max(np.linalg.norm(unicycle_point - offset_point, axis=1)) < 1e-6
    assert not unicycle.metrics.collided and unicycle.metrics.reached_path
