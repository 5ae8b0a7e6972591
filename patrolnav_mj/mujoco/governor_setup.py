"""The braking governor of a MuJoCo run, built from the scene's MJCF, and its checks.

* :func:`braking_governor`: the governor of :mod:`controllers.robots.braking_governor`
  with the drive's limits (:mod:`patrolnav_mj.mujoco.drive_dynamics`) and the measured
  servo errors (a calibration rollout, cached per robot);
* :func:`robot_guarantee`: the line ``patrolnav validate`` prints;
* :func:`patrol_speed_problem`: why the robot cannot patrol at the speed asked;
* :func:`python_cap`, :func:`control_decimation`: the command speed cap and the control rate.
"""

from __future__ import annotations

import dataclasses
import math
import threading
from pathlib import Path

import mujoco
import numpy as np

from controllers.fields.switching_law import Out
from controllers.robots.braking_governor import BrakingGovernor, geometry_row
from controllers.scenario.resolved import ResolvedScenario
from controllers.sim.outcome import PATROL_SPEED_FRACTION
from controllers.support.errors import InputError
from controllers.support.regular_files import file_sha256
from patrolnav_mj.mujoco.drive_dynamics import (
    ERROR_MARGIN,
    DriveDynamics,
    drive_dynamics,
    drive_problems,
    measured_servo_error,
)
from patrolnav_mj.mujoco.scene import SceneModel
from patrolnav_mj.scenarios.moving_checks import robot_moving_problem
from patrolnav_mj.scenarios.validation import static_share

SPEED_CAP_FRACTION = 0.75
"""The command speed cap as a fraction of the robot's top speed ``r w_max``."""


def control_decimation(problem: ResolvedScenario, model: mujoco.MjModel) -> int:
    """Physics steps per control step."""
    rate = problem.scenario.control.control_rate_hz
    if rate is None:
        return 1
    return max(1, round(1.0 / (rate * model.opt.timestep)))


APPROACH_YAW_SHARE = 0.5
"""The approach rate under the speed cap is this share of the robot's yaw-rate limit."""


def scene_dynamics(problem: ResolvedScenario, scene: SceneModel) -> DriveDynamics:
    """The drive of the scene's robot at the scenario's control period."""
    robot = problem.scenario.robot
    model = scene.model
    period = control_decimation(problem, model) * model.opt.timestep
    return drive_dynamics(
        model,
        base_body=scene.base_body,
        left_actuator=scene.left_actuator,
        right_actuator=scene.right_actuator,
        left_joint_dof=scene.left_joint_dof,
        wheel_radius=robot.wheel_radius,
        track_width=robot.track_width,
        max_wheel_speed=robot.max_wheel_speed,
        period=period,
    )


def approach_rate(problem: ResolvedScenario, scene: SceneModel) -> float:
    """The normal gain (1/s) where the speed cap shortens the patrol share of ``F0``.

    :data:`APPROACH_YAW_SHARE` of the robot's yaw-rate limit ``omega_max``
    (:mod:`patrolnav_mj.mujoco.drive_dynamics`): a point-offset robot correcting a
    normal offset at rate ``k`` turns its heading at about ``k`` times its heading
    error, so ``k <= omega_max / 2`` asks at most half of the yaw rate the wheels
    can give with torque to spare (the rest is the governor's)
    (:func:`controllers.fields.switching_law.approach_first`).
    """
    return APPROACH_YAW_SHARE * scene_dynamics(problem, scene).max_yaw_rate


def braking_governor(
    problem: ResolvedScenario, scene: SceneModel, *, others: bool = False
) -> BrakingGovernor | None:
    """The robot's braking governor, from the scene's model; ``None`` off the robust rule.

    The governor guards the C-space ellipses the field avoids (none without avoidance:
    the negative control stays one), with the drive's ``alpha`` and ``e_s``
    (:mod:`patrolnav_mj.mujoco.drive_dynamics`) at the scenario's control period.
    ``others``: a fleet's robot, which has the other robots to guard even where its own
    scene has no obstacle (the fleet adds their rows).
    """
    field = problem.field
    if field.safety is None and not (others and field.avoidance and field.rule == "robust"):
        return None
    robot = problem.scenario.robot
    model = scene.model
    period = control_decimation(problem, model) * model.opt.timestep
    dynamics = scene_dynamics(problem, scene)
    problems = drive_problems(dynamics, robot.wheel_radius)
    if problems:
        raise InputError(
            f"{problem.scenario.name}: robot: outside the robot's guarantee (docs/safety.md): "
            + "; ".join(problems)
        )
    accel = dynamics.wheel_accel
    half = 0.5 * robot.track_width
    governor = BrakingGovernor(
        wheel_accel=accel,
        max_yaw_rate=dynamics.max_yaw_rate,
        max_lateral_accel=dynamics.max_lateral_accel,
        max_wheel_speed=dynamics.max_wheel_speed,
        period=period,
        servo_error=dynamics.servo_error,
        speed_error=0.0,
        error_distance=0.0,
        heading_drift=0.0,
        tail=0.0,
        wheel_radius=robot.wheel_radius,
        half_track=half,
        offset=robot.offset,
        obstacles=tuple(geometry_row(o.center, o.semi_axes()) for o in field.obstacles),
    )
    moving_problem = robot_moving_problem(
        problem, accel, dynamics.max_yaw_rate, dynamics.max_wheel_speed
    )
    if moving_problem is not None:
        raise InputError(f"{problem.scenario.name}: {moving_problem}")
    check, standing = problem, governor
    if problem.moving:  # the patrol among the obstacles that stand still
        check = static_share(problem)
        kept = [k for k, moving in enumerate(problem.motions) if not moving.moves]
        standing = dataclasses.replace(
            governor, obstacles=tuple(governor.obstacles[k] for k in kept)
        )
    speed_problem = patrol_speed_problem(check, standing, python_cap(problem))
    if speed_problem is not None:
        raise InputError(f"{problem.scenario.name}: {speed_problem}")
    measured, drift, turn = _servo_error(problem, scene, governor) if accel > 0 else (0, 0, 0)
    error = max(dynamics.servo_error, ERROR_MARGIN * measured + accel * period)
    speed_error = robot.wheel_radius * error * math.hypot(1.0, robot.offset / half)
    quantization = robot.wheel_radius * accel * period * math.hypot(1.0, robot.offset / half)
    window = governor.max_wheel_speed / accel + period if accel > 0 else 0.0
    return dataclasses.replace(
        governor,
        servo_error=error,
        speed_error=speed_error,
        error_distance=ERROR_MARGIN * drift + quantization * window,
        heading_drift=ERROR_MARGIN * turn + (robot.wheel_radius * accel * period / half) * window,
        tail=speed_error * error / accel if accel > 0 else 0.0,
    )


def robot_guarantee(problem: ResolvedScenario) -> str:
    """The robot's side of ``patrolnav validate``: one line of the governor's quantities.

    Builds the scene (no visuals) and the governor, so a robot or a speed outside the
    guarantee's assumptions raises :class:`~controllers.support.errors.InputError` here,
    before any run. Empty when the robust rule is off (nothing to guard).
    """
    from patrolnav_mj.mujoco.scene import build_scene

    governor = braking_governor(problem, build_scene(problem, visuals=False))
    if governor is None:
        return ""
    return (
        f"robot guarantee (docs/safety.md): wheels brake at {governor.wheel_accel:.3g} rad/s^2, "
        f"servo error <= {governor.servo_error:.3g} rad/s, turns within "
        f"{governor.max_yaw_rate:.3g} rad/s and {governor.max_lateral_accel:.3g} m/s^2, "
        f"wheels within {governor.max_wheel_speed:.3g} rad/s, control period "
        f"{1000 * governor.period:.3g} ms"
    )


CURVATURE_STEP = 1e-4
"""Step (m) of the central difference of the path's tangent that gives its curvature."""


def python_cap(problem: ResolvedScenario) -> float:
    """The command speed cap (m/s): :data:`SPEED_CAP_FRACTION` of ``r w_max``, or the limit."""
    robot = problem.scenario.robot
    cap = SPEED_CAP_FRACTION * robot.max_speed
    if problem.scenario.control.speed_limit is not None:
        cap = min(cap, problem.scenario.control.speed_limit)
    return cap


def patrol_speed_problem(
    problem: ResolvedScenario, governor: BrakingGovernor, cap: float
) -> str | None:
    """Why the robot cannot patrol the path at the speed the law asks, or ``None``.

    At each certified path sample the law asks ``v = min(|F0 + K|, cap)``; a robot on
    a curve of curvature ``k`` turns at ``omega = v k`` and its outer wheel runs at
    ``v (1 + k b / 2) / r``, so the governor's limits allow at most
    ``min(sqrt(a_lat / k), omega_max / k, r w_top / (1 + k b / 2))``, and the braking
    certificate at most the ``v`` with ``T v + v^2 / (2 r alpha) + tail <= d``, ``d`` the
    distance to the nearest ``W_i`` (it slows the robot below that). With the robot at
    ``min(asked, allowed)`` at each sample, its mean patrol speed is their harmonic mean
    (the samples weigh alike); below the run verdict's ``PATROL_SPEED_FRACTION`` of the
    mean asked speed the run could only end "not patrolling", so the scenario is refused
    with the point that limits it most, the speeds and the limits.
    """
    samples = problem.path_samples
    if samples is None or len(samples) == 0:
        return None
    geometry = problem.geometry
    tangent = geometry.tangent(samples)
    ahead = geometry.tangent(samples + CURVATURE_STEP * tangent)
    behind = geometry.tangent(samples - CURVATURE_STEP * tangent)
    curvature = np.hypot(*(ahead - behind).T) / (2.0 * CURVATURE_STEP)
    values = problem.field.batch(samples)
    asked = np.minimum(
        np.hypot(values[:, Out.F0X] + values[:, Out.KX], values[:, Out.F0Y] + values[:, Out.KY]),
        cap,
    )
    with np.errstate(divide="ignore", invalid="ignore"):
        grip = np.sqrt(governor.max_lateral_accel / curvature)
        yaw = governor.max_yaw_rate / curvature
    wheels = (
        governor.wheel_radius * governor.max_wheel_speed / (1.0 + curvature * governor.half_track)
    )
    allowed = np.minimum(np.minimum(grip, yaw), wheels)
    if governor.obstacles:
        # braking: the governor keeps the stopping distance T v + v^2 / (2 r alpha) + tail
        # (straight ahead) within the distance d to the nearest W_i
        deceleration = governor.wheel_radius * governor.wheel_accel
        period = governor.period
        fastest = float(np.max(asked[np.isfinite(asked)], initial=0.0))
        need = period * fastest + fastest * fastest / (2.0 * deceleration) + governor.tail
        clearance = np.full(len(samples), np.inf)
        for obstacle, row in zip(problem.field.obstacles, governor.obstacles, strict=True):
            mx, my, c, s, a, b = row
            dx, dy = samples[:, 0] - mx, samples[:, 1] - my
            bound = b * (np.hypot((c * dx + s * dy) / a, (-s * dx + c * dy) / b) - 1.0)
            near = bound < need  # only there can the braking room limit the speed
            if np.any(near):
                exact = np.maximum(obstacle.distance(samples[near]), 0.0)
                clearance[near] = np.minimum(clearance[near], exact)
        room = np.maximum(clearance - governor.tail, 0.0)
        stopping = deceleration * (-period + np.sqrt(period * period + 2.0 * room / deceleration))
        allowed = np.minimum(allowed, stopping)
    finite = np.isfinite(asked) & (asked > 0)
    if not np.any(finite):
        return None
    reachable = np.minimum(asked[finite], allowed[finite])
    predicted = 1.0 / float(np.mean(1.0 / np.maximum(reachable, 1e-12)))  # time-weighted
    wanted = float(np.mean(asked[finite]))
    if predicted >= PATROL_SPEED_FRACTION * wanted:
        return None
    ratio = np.where(finite, asked / allowed, 0.0)
    worst = int(np.argmax(ratio))
    x, y = samples[worst]
    return (
        f"control: the robot cannot patrol this path at the speed the law asks: at most "
        f"{predicted:.3g} m/s on average where the law asks {wanted:.3g} m/s (the run's "
        f"verdict needs {PATROL_SPEED_FRACTION:g} of it); at ({x:.4g}, {y:.4g}) it asks "
        f"{asked[worst]:.3g} m/s, where the robot can go at most "
        f"{allowed[worst]:.3g} m/s (the path's curvature {curvature[worst]:.3g} 1/m with turns "
        f"within {governor.max_lateral_accel:.3g} m/s^2 and {governor.max_yaw_rate:.3g} rad/s, "
        f"wheels within {governor.max_wheel_speed:.3g} rad/s, and braking at "
        f"{governor.wheel_radius * governor.wheel_accel:.3g} m/s^2 before the nearest obstacle); "
        "lower control.speed or u_p"
    )


_SERVO_ERRORS: dict[tuple[object, ...], tuple[float, float, float]] = {}
_SERVO_LOCK = threading.Lock()


def _model_identity(mjcf: str | None) -> str | None:
    """What tells two robot models apart in the calibration cache: the MJCF's path and bytes."""
    if mjcf is None:
        return None
    try:
        return f"{mjcf}:{file_sha256(Path(mjcf))}"
    except OSError:
        return mjcf


def _servo_error(
    problem: ResolvedScenario, scene: SceneModel, governor: BrakingGovernor
) -> tuple[float, float, float]:
    """The measured servo error of the governor's manoeuvres: ``(e_s, E_w, H_w)``.

    ``E_w`` over windows as long as the longest braking, ``w_top / alpha + T``.

    :func:`~patrolnav_mj.mujoco.drive_dynamics.measured_servo_error`, cached per robot
    (its model file and sizes), timestep and limits: a sweep over obstacles measures once.
    """
    robot = problem.scenario.robot
    model = scene.model
    key = (
        _model_identity(robot.mjcf),
        robot.wheel_radius,
        robot.track_width,
        robot.footprint_radius,
        robot.offset,
        robot.max_wheel_speed,
        model.opt.timestep,
        governor.wheel_accel,
        governor.max_yaw_rate,
        governor.max_lateral_accel,
        governor.period,
    )
    with _SERVO_LOCK:
        if key in _SERVO_ERRORS:
            return _SERVO_ERRORS[key]
    top = SPEED_CAP_FRACTION * robot.max_wheel_speed
    spin = governor.max_yaw_rate * governor.half_track / governor.wheel_radius
    targets = [
        (top, top),
        governor.turn_limited(top - spin, top + spin),
        (-top, -top),
        governor.turn_limited(-top + spin, -top - spin),
        governor.turn_limited(-spin, spin),
        governor.turn_limited(spin, -spin),
        (0.0, 0.0),
    ]
    measured = measured_servo_error(
        model,
        left_actuator=scene.left_actuator,
        right_actuator=scene.right_actuator,
        left_joint_dof=scene.left_joint_dof,
        right_joint_dof=scene.right_joint_dof,
        obstacle_geoms=scene.obstacle_geoms,
        wheel_accel=governor.wheel_accel,
        targets=targets,
        point_speed=(
            0.5 * governor.wheel_radius,
            governor.offset * governor.wheel_radius / (2.0 * governor.half_track),
        ),
        yaw_rate=governor.wheel_radius / (2.0 * governor.half_track),
        window_s=governor.max_wheel_speed / governor.wheel_accel + governor.period,
    )
    with _SERVO_LOCK:
        if len(_SERVO_ERRORS) > 256:
            _SERVO_ERRORS.clear()
        _SERVO_ERRORS[key] = measured
    return measured
