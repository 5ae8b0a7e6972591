"""The physical robot keeps the guarantee: the braking governor (``docs/safety.md``, "The robot").

Checked against independent computations: the exact distance against the obstacle
module's vectorised one and finite differences; the braking certificate against a
fine-step simulation of the braking manoeuvre it certifies; the derived wheel
acceleration against MuJoCo's own servo tracking; the closed loop against MuJoCo's
contacts on generated families. Each check has a negative control.
"""

from __future__ import annotations

import contextlib
import math

import numpy as np
import pytest

import patrolnav_mj as pn
from controllers.geometry.obstacles import Ellipse
from controllers.robots.braking_governor import (
    BrakingGovernor,
    ellipse_distance,
    ellipse_lower_bound,
    geometry_row,
)
from controllers.scenario.resolved import ResolvedScenario
from controllers.support.errors import InputError
from patrolnav_mj.mujoco.rollout import rollout

HEADING_INTO_OBSTACLE = """
name = "heading-into-obstacle"
duration_s = 25.0
[path]
waypoints = [[1.49508, 0.76706], [-0.118161, 2.52406], [-1.95029, 1.06371],
  [-2.62096, -0.533903], [-1.54204, -1.26062], [-0.244323, -2.67719], [1.45349, -2.1001],
  [1.4596, -0.485925]]
center = [-0.199791, -0.437737]
[start]
x = 4.28747
y = -4.42016
theta_deg = -84.5005
[control]
speed = 1.0
[[obstacles]]
name = "O7"
center = [3.50929, -4.14207]
semi_axes = [0.851638, 0.678255]
angle_deg = 102.211
"""
"""Issue 22's reproducer: accepted by validate, collided in MuJoCo before the governor."""


def _ellipses() -> list[Ellipse]:
    return [
        Ellipse.from_axes("a", (0.3, -0.2), (0.8, 0.3), 0.7),
        Ellipse.from_axes("b", (-1.0, 2.0), (0.5, 0.5), 0.0),
        Ellipse.from_axes("c", (2.0, 1.0), (1.5, 0.12), -1.2),
    ]


def test_exact_distance_equals_the_obstacle_modules_and_its_normal_is_the_gradient():
    rng = np.random.default_rng(0)
    points = rng.uniform(-4, 4, (1500, 2))
    for ellipse in _ellipses():
        row = geometry_row(ellipse.center, ellipse.semi_axes())
        reference = ellipse.distance(points)
        ours = np.array([ellipse_distance(x, y, row)[0] for x, y in points])
        outside = reference > 0
        assert np.max(np.abs(ours[outside] - reference[outside])) < 1e-12
        assert np.all(ours[~outside] == 0.0)
        bounds = np.array([ellipse_lower_bound(x, y, row) for x, y in points])
        assert np.all(bounds[outside] <= reference[outside] + 1e-12)
        h = 1e-6
        for x, y in points[outside][:100]:
            _, nx, ny = ellipse_distance(x, y, row)
            fx = (ellipse_distance(x + h, y, row)[0] - ellipse_distance(x - h, y, row)[0]) / (2 * h)
            fy = (ellipse_distance(x, y + h, row)[0] - ellipse_distance(x, y - h, row)[0]) / (2 * h)
            assert abs(fx - nx) < 1e-6 and abs(fy - ny) < 1e-6
    # negative control: the cheap bound is no distance (it is far below on the long axis)
    row = geometry_row(_ellipses()[2].center, _ellipses()[2].semi_axes())
    assert ellipse_lower_bound(2.0 + 1.7 * math.cos(-1.2), 1.0 + 1.7 * math.sin(-1.2), row) < 0.05


def _governor(obstacle: Ellipse, wheel_accel: float = 60.0) -> BrakingGovernor:
    governor = BrakingGovernor(
        wheel_accel=wheel_accel,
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
        obstacles=(geometry_row(obstacle.center, obstacle.semi_axes()),),
    )
    return governor


def _braking_manoeuvre(
    governor: BrakingGovernor, state: tuple[float, float, float], command: tuple[float, float]
) -> np.ndarray:
    """The controlled point along "``command`` for one period, then braking", integrated
    with 20 substeps per period on the unicycle whose wheels follow the commands exactly
    (the model the certificate bounds, with ``e_s = 0``). Returns ``(K, 2)`` points."""
    x, y, theta = state
    r, half, offset = governor.wheel_radius, governor.half_track, governor.offset
    axle = np.array([x - offset * math.cos(theta), y - offset * math.sin(theta)])
    wheels = command
    points = []
    substeps = 20
    dt = governor.period / substeps
    for _ in range(1000):
        for _ in range(substeps):
            v = 0.5 * r * (wheels[0] + wheels[1])
            omega = r * (wheels[1] - wheels[0]) / (2 * half)
            axle = axle + dt * v * np.array([math.cos(theta), math.sin(theta)])
            theta += dt * omega
            points.append(axle + offset * np.array([math.cos(theta), math.sin(theta)]))
        if wheels == (0.0, 0.0):
            break
        wheels = governor.braked(wheels)
    return np.array(points)


def test_a_certified_command_brakes_before_the_obstacle_and_an_optimistic_certificate_does_not():
    rng = np.random.default_rng(3)
    obstacle = Ellipse.from_axes("W", (0.0, 0.0), (0.7, 0.25), 0.4)
    governor = _governor(obstacle)
    optimistic = _governor(obstacle, wheel_accel=240.0)  # claims 4x the braking it has
    certified = violations = optimistic_violations = 0
    a, b, angle = obstacle.semi_axes()
    c, s = math.cos(angle), math.sin(angle)
    for _ in range(300):
        # a point at a known distance along the outward normal of a boundary point
        t = rng.uniform(0, 2 * math.pi)
        foot = np.array([a * math.cos(t), b * math.sin(t)])
        normal = np.array([b * math.cos(t), a * math.sin(t)])
        normal /= np.linalg.norm(normal)
        local = foot + rng.uniform(0.005, 0.4) * normal
        x, y = c * local[0] - s * local[1], s * local[0] + c * local[1]
        theta = rng.uniform(-math.pi, math.pi)
        command = (float(rng.uniform(-50, 50)), float(rng.uniform(-50, 50)))
        for candidate, counter in ((governor, "ours"), (optimistic, "optimistic")):
            if not candidate.certified(x, y, theta, command, command):
                continue
            path = _braking_manoeuvre(governor, (x, y, theta), command)  # the true braking
            entered = bool(np.min(obstacle.w(path)) < 0)
            if counter == "ours":
                certified += 1
                violations += entered
            else:
                optimistic_violations += entered
    assert certified > 50
    assert violations == 0
    assert optimistic_violations > 0  # negative control: the check catches a wrong bound


def test_the_derived_wheel_acceleration_is_tracked_by_the_servo_and_three_times_it_is_not():
    import mujoco

    from patrolnav_mj.mujoco.controller_setup import braking_governor
    from patrolnav_mj.mujoco.scene import build_scene

    problem = pn.validate("paper-fig4")  # its governor, on the free floor of paper-fig1
    free = pn.validate("paper-fig1")
    scene = build_scene(free)
    governor = braking_governor(problem, build_scene(problem))
    assert governor is not None

    def worst_error(accel: float) -> float:
        model = scene.model
        data = mujoco.MjData(model)
        from patrolnav_mj.mujoco.controller_setup import set_initial_state

        set_initial_state(scene, data, free)
        dt = model.opt.timestep
        worst = 0.0
        command = np.zeros(2)
        # forward ramp, a turn at the yaw limit, a reversal, braking: the governor's manoeuvres
        # random targets within the governor's limits (the calibration uses fixed ones)
        rng = np.random.default_rng(11)
        targets = [governor.turn_limited(*rng.uniform(-37.5, 37.5, 2)) for _ in range(12)]
        for target in targets:
            for _ in range(int(0.5 / dt)):
                step = accel * dt
                delta = np.array(target) - command
                largest = np.max(np.abs(delta))
                if largest > step:
                    delta *= step / largest
                command = command + delta
                data.ctrl[scene.left_actuator], data.ctrl[scene.right_actuator] = command
                mujoco.mj_step(model, data)
                measured = data.qvel[[scene.left_joint_dof, scene.right_joint_dof]]
                worst = max(worst, float(np.max(np.abs(measured - command))))
        return worst

    assert worst_error(governor.wheel_accel) <= governor.servo_error
    assert worst_error(3.0 * governor.wheel_accel) > governor.servo_error  # negative control


def test_issue_22_reproducer_is_safe_and_reaches_the_path_and_collides_without_the_governor(
    monkeypatch,
):
    from patrolnav_mj.mujoco import controller_setup

    problem = pn.validate(HEADING_INTO_OBSTACLE)
    result = rollout(problem)
    assert not result.metrics.collided and not result.metrics.entered_obstacle
    assert result.metrics.min_w is not None and result.metrics.min_w > 0
    assert result.metrics.reached_path
    assert result.metrics.status == "ok"
    monkeypatch.setattr(controller_setup, "braking_governor", lambda problem, scene: None)
    unguarded = rollout(problem)
    assert unguarded.metrics.collided  # negative control: the law alone collides here


def _stress_sample(count: int, start: int = 0) -> list:
    from patrolnav_mj.scenarios.robot_stress import robot_stress_scenario

    accepted: list[ResolvedScenario] = []
    seed = start
    while len(accepted) < count:
        with contextlib.suppress(InputError):
            accepted.append(pn.validate(robot_stress_scenario(seed, duration_s=8.0)))
        seed += 1
    return accepted


@pytest.mark.parametrize("problem", _stress_sample(6), ids=lambda p: p.scenario.name)
def test_stress_scenes_never_touch_or_enter(problem):
    metrics = rollout(problem).metrics
    assert not metrics.collided and not metrics.entered_obstacle, metrics.message
    assert metrics.min_w is not None and metrics.min_w >= 0


# -- the independent family (tests/families/: written from the docs alone) -----------------


def _independent_family(count: int) -> list[str]:
    import importlib.util
    from pathlib import Path

    path = Path(__file__).parent / "families" / "independent_robot_family.py"
    spec = importlib.util.spec_from_file_location("independent_robot_family", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return list(module.generate(0, count))


def _run_guarded(text: str, duration: float | None = None) -> str:
    """Validate and run one scene: ``"refused"``, or asserts no contact and no entry."""
    import tomllib

    document = tomllib.loads(text)
    if "negative-control" in str(document.get("description", "")):
        return "negative control"  # avoidance off on purpose
    try:
        problem = pn.validate(document)
        metrics = rollout(problem, duration=duration).metrics
    except InputError:
        return "refused"
    assert not metrics.collided, (document["name"], metrics.message)
    assert not metrics.entered_obstacle, (document["name"], metrics.message)
    assert metrics.min_w is None or metrics.min_w >= 0
    return "ran"


def test_the_independent_familys_0_2_0_reproducers_neither_touch_nor_enter():
    """The 10 scenes that collided or entered a W_i at 0.2.0 (``baseline_failures/``)."""
    from pathlib import Path

    folder = Path(__file__).parent / "families" / "baseline_failures"
    files = sorted(folder.glob("*.toml"))
    assert len(files) == 10
    verdicts = [_run_guarded(path.read_text(), duration=8.0) for path in files]
    assert verdicts.count("ran") >= 7  # the others are refused for a speed they cannot hold


INDEPENDENT_SAMPLE = (3, 11, 40, 97)


@pytest.mark.parametrize("index", INDEPENDENT_SAMPLE)
def test_independent_scenes_never_touch_or_enter(index):
    text = _independent_family(max(INDEPENDENT_SAMPLE) + 1)[index]
    _run_guarded(text, duration=8.0)


@pytest.mark.slow
def test_independent_family_200_scenes_never_touch_or_enter():
    verdicts = [_run_guarded(text) for text in _independent_family(200)]
    assert verdicts.count("ran") > 150


@pytest.mark.slow
def test_stress_family_200_scenes_never_touch_or_enter():
    from patrolnav_mj.scenarios.robot_stress import robot_stress_scenario

    ran = 0
    for seed in range(200):
        try:
            problem = pn.validate(robot_stress_scenario(seed))
        except InputError:
            continue
        metrics = rollout(problem).metrics
        assert not metrics.collided and not metrics.entered_obstacle, (seed, metrics.message)
        ran += 1
    assert ran > 120
