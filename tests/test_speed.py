"""``[control] speed = v``: the patrol runs at exactly ``v`` on any path, the law of p unchanged.

Independent checks: the speed of the integrated trajectories (kinematic, MuJoCo) measured
from positions and velocities, the law ``dp/dt = -2 delta Lambda p`` from Algorithm 1's
``Lambda`` (a separate compiled array), the circle's closed form, finite differences, and
the paper's constant ``u_p`` as the negative control (docs/paths.md).
"""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import pytest

from controllers.algebra.programs import CompiledArray
from controllers.fields.supervisory import F_SCALE, SPEED_TAPER
from controllers.sim.kinematic import run_kinematic
from controllers.support.errors import InputError
from patrolnav_mj.scenarios.files import dump_scenario, parse_scenario, scenario_from_document
from patrolnav_mj.scenarios.validation import describe, validated_problem

ELLIPSE = {"expressions": ["x^2/9 + y^2/4 - 1"]}
QUARTIC = {"expressions": ["x^4/16 + y^4 - 1"]}
WAYPOINTS = {"waypoints": [[3, 0], [2, 2], [0, 2.5], [-2, 1.5], [-3, -0.5], [-1, -2], [1.5, -1.5]]}
PATHS = {"ellipse": ELLIPSE, "quartic": QUARTIC, "waypoints": WAYPOINTS}


def problem_of(path: dict, control: dict, **extra: object):
    document = {"name": "speed", "path": path, "control": control, "start": {"x": 5.0, "y": 0.0}}
    document.update(extra)
    return validated_problem(scenario_from_document(document))


def speed_errors(t, velocities, start_time):
    """Mean and max of ``| |v| - 1 |`` over ``t >= start_time``."""
    window = t >= start_time
    speed = np.hypot(velocities[window, 0], velocities[window, 1])
    error = np.abs(speed - 1.0)
    return float(error.mean()), float(error.max())


@pytest.fixture(scope="module")
def kinematic_runs():
    runs = {}
    for name, path in PATHS.items():
        for form, control in (("speed", {"speed": 1.0}), ("u_p", {"u_p": 1.0})):
            runs[name, form] = run_kinematic(problem_of(path, control))
    return runs


@pytest.mark.parametrize("name", list(PATHS))
def test_kinematic_speed_is_v_after_convergence(kinematic_runs, name):
    run = kinematic_runs[name, "speed"]
    assert run.metrics.reached_path and run.metrics.status == "ok"
    trajectory = run.trajectory
    mean, worst = speed_errors(
        trajectory.t, trajectory.velocities, run.metrics.time_to_path_s + 1.0
    )
    assert worst < 0.01  # the 1 %; measured below 1e-5
    assert mean < 1e-4
    assert abs(run.metrics.patrol_speed_mean - 1.0) < 0.01
    assert abs(run.metrics.patrol_speed_expected - 1.0) < 0.01


@pytest.mark.parametrize("name", list(PATHS))
def test_negative_control_u_p_is_a_gain_not_a_speed(kinematic_runs, name):
    """The paper's constant u_p = 1: the speed is |g| on the path, off by 30 % to 160 %."""
    run = kinematic_runs[name, "u_p"]
    trajectory = run.trajectory
    mean, worst = speed_errors(
        trajectory.t, trajectory.velocities, run.metrics.time_to_path_s + 1.0
    )
    assert worst > 0.3 and mean > 0.1


@pytest.mark.parametrize("name", list(PATHS))
def test_law_of_p_along_the_closed_loop_is_unchanged(kinematic_runs, name):
    """``log|p(t)/p(0)| = -2 int_0^t delta Lambda(x(s)) ds`` along the trajectory.

    ``p`` and ``Lambda`` are evaluated by separate programs (Algorithm 1's ``Lambda``, or
    the radial map's) on the integrator's dense output; the integral by Simpson's rule.
    The same law holds with ``speed`` and with ``u_p``: the patrol term never enters it.
    """
    from scipy.integrate import cumulative_simpson

    for form in ("speed", "u_p"):
        run = kinematic_runs[name, form]
        problem = run.problem
        trajectory = run.trajectory
        # the solver's own (adaptive) steps, each cut in 8: the stiff start is resolved
        steps = trajectory.t[trajectory.t <= 3.0]
        t = np.unique(np.concatenate([np.linspace(a, b, 9) for a, b in pairwise(steps)]))
        points = trajectory.state_at(t)[:, :2]
        p = problem.geometry.p(points)
        keep = np.abs(p) > 1e-6  # the law's relative accuracy ends near the solver's tolerance
        t, points, p = t[keep], points[keep], p[keep]
        Lambda = CompiledArray(problem.synthesis.Lambda[0, 0], problem.variables)(points)
        integral = cumulative_simpson(Lambda, x=t, initial=0.0)
        assert len(t) > 100
        np.testing.assert_allclose(
            np.log(np.abs(p / p[0])), -F_SCALE * integral, atol=2e-4, err_msg=form
        )


def test_circle_with_speed_follows_the_closed_form_law():
    """On the circle, Lambda = p + 1: p(t) = p0 / ((1 + p0) e^{2t} - p0) with speed too."""
    path = {"expressions": ["x^2 + y^2 - 1"]}
    obstacles = [{"name": "W1", "w": "0.5*(x-3.5)^2 + 0.25*y^2 - 1"}]
    for control in ({"speed": 1.0}, {"speed": -0.5}, {"u_p": 1.0}):
        run = run_kinematic(problem_of(path, control, obstacles=obstacles))
        trajectory = run.trajectory
        p0 = 24.0
        t = np.linspace(0.0, 4.0, 200)
        p = run.problem.geometry.p(trajectory.state_at(t)[:, :2])
        exact = p0 / ((1 + p0) * np.exp(2 * t) - p0)
        assert np.max(np.abs(p - exact)) < 1e-6, control


def test_field_on_the_path_runs_at_v_along_g():
    """At the path's samples: ``F0`` is ``v g / |g|`` (K = 0 there), for both signs of v."""
    for v in (1.0, -0.7, 2.5):
        for path in PATHS.values():
            problem = problem_of(path, {"speed": v})
            samples = problem.path_samples[::7]
            values = problem.field.batch(samples)
            F0 = values[:, 0:2]
            tangent = problem.geometry.tangent(samples)
            np.testing.assert_allclose(F0, v * tangent, atol=1e-8 * (1 + abs(v)))
            np.testing.assert_allclose(values[:, 2:4], 0.0, atol=1e-8)


def test_patrol_term_is_bounded_and_vanishes_at_the_singular_set():
    """``|F0 - delta f_n| = v omega <= v`` everywhere; -> 0 at the ellipse's singular point."""
    problem = problem_of(ELLIPSE, {"speed": 2.0})
    variables = problem.variables
    rng = np.random.default_rng(4)
    points = rng.uniform(-8, 8, size=(4000, 2))
    values = problem.field.batch(points)
    p, gradient = values[:, 8], values[:, 12:14]
    gradient2 = np.sum(gradient**2, axis=1)
    f = CompiledArray(list(F_SCALE * problem.synthesis.f), variables)(points)
    normal = (np.sum(gradient * f, axis=1) / gradient2)[:, None] * gradient
    patrol = values[:, 0:2] - normal  # delta = 1
    magnitude = np.hypot(patrol[:, 0], patrol[:, 1])
    omega = gradient2 / (gradient2 + (p / SPEED_TAPER) ** 2)
    np.testing.assert_allclose(magnitude, 2.0 * omega, rtol=1e-9, atol=1e-12)
    assert np.all(magnitude <= 2.0 * (1 + 1e-12))
    # approaching the singular point (0, 0): the patrol term is below v d0^2 |grad p|^2 / p^2
    # and the whole field vanishes (like f, linearly)
    for radius in (1e-2, 1e-4, 1e-6):
        angles = np.linspace(0, 6, 12)
        near = radius * np.stack([np.cos(angles), np.sin(angles)], axis=1)
        out = problem.field.batch(near)
        gradient = out[:, 12:14]
        f_near = CompiledArray(list(F_SCALE * problem.synthesis.f), variables)(near)
        normal = (np.sum(gradient * f_near, axis=1) / np.sum(gradient**2, axis=1))[:, None]
        patrol = np.hypot(*(out[:, 0:2] - normal * gradient).T)
        bound = 2.0 * SPEED_TAPER**2 * np.sum(gradient**2, axis=1) / out[:, 8] ** 2
        assert np.all(np.isfinite(out[:, 0:2]))
        assert np.all(patrol <= bound * (1 + 1e-6))
        assert np.max(np.hypot(out[:, 0], out[:, 1])) < 10 * radius


def test_without_speed_the_field_is_todays():
    """No ``speed``: the same program and data as the paper's form; the speed law: other data."""
    a = problem_of(ELLIPSE, {})
    b = problem_of(ELLIPSE, {"u_p": 1.0})
    assert a.field.program is b.field.program
    assert np.array_equal(a.field.data, b.field.data)
    assert a.field.speed is None
    c = problem_of(ELLIPSE, {"speed": 1.0})
    assert c.field.program is a.field.program  # the speed law is data, not another program
    assert not np.array_equal(c.field.data, a.field.data)
    point = (1.3, -0.4)
    assert c.field.evaluate(*point)[:2] != a.field.evaluate(*point)[:2]


def test_compiled_controller_equals_python_with_speed_and_waypoints():
    from controllers.robots.c_controller import native_controller
    from patrolnav_mj.mujoco.controller_setup import python_controller

    for path in (QUARTIC, WAYPOINTS):
        problem = problem_of(
            path, {"speed": 1.0}, obstacles=[{"name": "W", "w": "(x-4)^2 + (y-2)^2 - 0.25"}]
        )
        native = native_controller(python_controller(problem))
        if native is None:
            pytest.skip("no C compiler")
        rng = np.random.default_rng(2)
        for point in rng.uniform(-5, 5, size=(300, 2)):
            python_values = np.array(problem.field.evaluate(*point))
            assert np.array_equal(native.field_values(*point), python_values)


@pytest.mark.parametrize("name", list(PATHS))
def test_mujoco_speed_is_within_5_percent_of_v(name):
    from patrolnav_mj.mujoco.rollout import rollout

    result = rollout(problem_of(PATHS[name], {"speed": 1.0}))
    metrics = result.metrics
    assert metrics.status == "ok" and metrics.reached_path and not metrics.collided
    velocities = np.gradient(result.positions, result.t, axis=0)
    mean, worst = speed_errors(result.t, velocities, metrics.time_to_path_s + 2.0)
    assert worst < 0.05 and mean < 0.02  # measured: mean 0.7 %, worst 1.1 %
    assert abs(metrics.patrol_speed_mean - 1.0) < 0.05


def test_mujoco_negative_control_u_p_on_the_ellipse():
    from patrolnav_mj.mujoco.rollout import rollout

    result = rollout(problem_of(ELLIPSE, {"u_p": 1.0}))
    velocities = np.gradient(result.positions, result.t, axis=0)
    mean, _ = speed_errors(result.t, velocities, result.metrics.time_to_path_s + 2.0)
    assert mean > 0.3  # 1.32-1.53 m/s: the gain is |g|, clipped by the 1.5 m/s cap


def test_speed_in_files_round_trips_and_excludes_u_p():
    text = 'name = "s"\n[path]\nexpressions = ["x^2/9 + y^2/4 - 1"]\n[control]\nspeed = 0.8\n'
    scenario = parse_scenario(text)
    assert scenario.control.speed == 0.8
    assert parse_scenario(dump_scenario(scenario)) == scenario
    assert "u_p" not in dump_scenario(scenario)
    with pytest.raises(InputError, match=r"give u_p .* or speed"):
        parse_scenario(text.replace("speed = 0.8", "speed = 0.8\nu_p = 2.0"))
    problem = validated_problem(scenario)
    assert "speed = 0.8" in describe(problem, "s")
    for bad, message in ((0.0, "0 < |speed|"), (2e3, "0 < |speed|")):
        with pytest.raises(InputError, match=message):
            validated_problem(parse_scenario(text.replace("0.8", repr(bad))))
