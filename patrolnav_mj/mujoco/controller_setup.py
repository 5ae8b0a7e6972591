"""The controller of a MuJoCo run: which one, its start state, and how it is called.

* :func:`python_controller` / :func:`patrol_controller`: the paper's sampled
  controller in Python, or compiled to C when a compiler is available (the two
  agree to 1e-12, tested);
* :func:`set_initial_state`, :func:`control_decimation`: the start pose and the
  control rate;
* :func:`python_control_step`: the Python controller between ``mj_step1`` and
  ``mj_step2``; :func:`compiled_controller_installed`: the compiled one registered
  with the process-wide MuJoCo control-callback dispatcher for one ``MjData``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Protocol

import mujoco
import numpy as np

from controllers.fields.switching_law import Out
from controllers.robots.braking_governor import BrakingGovernor, geometry_row
from controllers.robots.c_controller import NativeController, native_controller
from controllers.robots.c_dispatch import Dispatcher
from controllers.robots.differential_drive import DifferentialDrive, PatrolController
from controllers.robots.law_controller import LawController
from controllers.scenario.law_registry import PAPER_LAW
from controllers.scenario.laws import baseline_law
from controllers.scenario.resolved import ResolvedScenario
from controllers.sim.outcome import PATROL_SPEED_FRACTION
from controllers.support.errors import InputError
from patrolnav_mj.mujoco.drive_dynamics import (
    ERROR_MARGIN,
    drive_dynamics,
    drive_problems,
    measured_servo_error,
)
from patrolnav_mj.mujoco.scene import SceneModel

SPEED_CAP_FRACTION = 0.75
"""The command speed cap as a fraction of the robot's top speed ``r w_max``."""


def python_controller(
    problem: ResolvedScenario, scene: SceneModel | None = None
) -> PatrolController:
    """The paper's sampled controller (Python) for the scenario's robot and speed cap.

    With the ``scene`` the robot runs in, the robust rule's controller gets the braking
    governor of that robot (:func:`braking_governor`).
    """
    robot = problem.scenario.robot
    return PatrolController(
        field=problem.field,
        drive=DifferentialDrive(robot.wheel_radius, robot.track_width, robot.max_wheel_speed),
        offset=robot.offset,
        speed_cap=python_cap(problem),
        governor=None if scene is None else braking_governor(problem, scene),
    )


def braking_governor(problem: ResolvedScenario, scene: SceneModel) -> BrakingGovernor | None:
    """The robot's braking governor, from the scene's model; ``None`` off the robust rule.

    The governor guards the C-space ellipses the field avoids (none without avoidance:
    the negative control stays one), with the drive's ``alpha`` and ``e_s``
    (:mod:`patrolnav_mj.mujoco.drive_dynamics`) at the scenario's control period.
    """
    field = problem.field
    if field.safety is None:
        return None
    robot = problem.scenario.robot
    model = scene.model
    period = control_decimation(problem, model) * model.opt.timestep
    dynamics = drive_dynamics(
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
    speed_problem = patrol_speed_problem(problem, governor, python_cap(problem))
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


_SERVO_ERRORS: dict[tuple[float, ...], tuple[float, float, float]] = {}
_SERVO_LOCK = threading.Lock()


def _servo_error(
    problem: ResolvedScenario, scene: SceneModel, governor: BrakingGovernor
) -> tuple[float, float, float]:
    """The measured servo error of the governor's manoeuvres: ``(e_s, E_w, H_w)``.

    ``E_w`` over windows as long as the longest braking, ``w_top / alpha + T``.

    :func:`~patrolnav_mj.mujoco.drive_dynamics.measured_servo_error`, cached per robot,
    timestep and limits: a sweep over obstacles measures once.
    """
    robot = problem.scenario.robot
    model = scene.model
    key = (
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


def set_initial_state(scene: SceneModel, data: mujoco.MjData, problem: ResolvedScenario) -> None:
    """Place the robot so its controlled point is at the scenario's start, at rest."""
    model = scene.model
    mujoco.mj_resetData(model, data)
    theta = problem.start_heading
    x, y = problem.start_point
    offset = problem.scenario.robot.offset
    address = scene.free_qpos
    data.qpos[address : address + 3] = [
        x - offset * math.cos(theta),
        y - offset * math.sin(theta),
        problem.scenario.robot.wheel_radius,
    ]
    data.qpos[address + 3 : address + 7] = [math.cos(theta / 2), 0.0, 0.0, math.sin(theta / 2)]
    mujoco.mj_forward(model, data)


def control_decimation(problem: ResolvedScenario, model: mujoco.MjModel) -> int:
    """Physics steps per control step."""
    rate = problem.scenario.control.control_rate_hz
    if rate is None:
        return 1
    return max(1, round(1.0 / (rate * model.opt.timestep)))


def law_controller(problem: ResolvedScenario) -> LawController | None:
    """The scenario's baseline law (``[control] law``) on the robot chain, or ``None`` (paper)."""
    name = problem.scenario.control.law
    if name == PAPER_LAW:
        return None
    paper = python_controller(problem)
    law = baseline_law(problem, name, paper.speed_cap)
    return LawController(law, paper.drive, paper.offset, paper.speed_cap)


def patrol_controller(
    problem: ResolvedScenario, scene: SceneModel | None = None
) -> PatrolController | NativeController | LawController:
    """The scenario's controller: the paper's, compiled when a C compiler is available.

    The paper's controllers (Python and compiled) have ``wheel_command(x, y, theta)``
    and ``reset()``; the compiled one also runs as a MuJoCo control callback. They agree
    to 1e-12 (tested). A scenario with a baseline ``[control] law`` gets its
    :class:`LawController` (Python).
    """
    baseline = law_controller(problem)
    if baseline is not None:
        return baseline
    python = python_controller(problem, scene)
    return native_controller(python) or python


def python_control_step(
    controller: PatrolController | LawController,
    scene: SceneModel,
    site: np.ndarray,
    xmat: np.ndarray,
    ctrl: np.ndarray,
    log: np.ndarray,
    decimation: int,
    qvel: np.ndarray | None = None,
) -> Callable[[], None]:
    """The Python twin of the compiled ``patrol_step`` (same log layout).

    ``qvel``: the ``MjData``'s velocities, where the wheel speeds the governor reads are
    (``None``: read as zero, for controllers without a governor).

    Called between ``mj_step1`` and ``mj_step2``, where MuJoCo would call its control
    callback: the same state, the same order, so the same trajectory bit for bit;
    no process-global callback is involved.
    """
    controller.reset()
    left_index, right_index = scene.left_actuator, scene.right_actuator
    left_dof, right_dof = scene.left_joint_dof, scene.right_joint_dof
    speeds = np.zeros(max(left_dof, right_dof) + 1) if qvel is None else qvel
    capacity = log.shape[0]
    calls = 0
    sigma = 1.0

    def step() -> None:
        nonlocal calls, sigma
        x, y = site[0], site[1]
        theta = math.atan2(xmat[3], xmat[0])
        if calls % decimation == 0:
            wheels = (float(speeds[left_dof]), float(speeds[right_dof]))
            left, right, sigma = controller.wheel_command(x, y, theta, wheels)
            ctrl[left_index] = left
            ctrl[right_index] = right
        if calls < capacity:
            log[calls] = (x, y, theta, sigma, ctrl[left_index], ctrl[right_index])
        calls += 1

    return step


@dataclass
class _Installation:
    """The dispatcher as MuJoCo's control callback: how many rollouts use it, what it replaced."""

    count: int = 0
    previous: object = None
    """The callback before the first rollout (``mujoco.get_mjcb_control()``; only given back)."""


_INSTALL_LOCK = threading.Lock()
_INSTALLED = _Installation()


class CompiledStep(Protocol):
    """A C step for the dispatcher: ``step(context)`` at these addresses."""

    @property
    def step_address(self) -> int:
        """Address of ``void step(void *context)``."""
        ...

    @property
    def context_address(self) -> int:
        """Address of its context."""
        ...


@contextlib.contextmanager
def compiled_controller_installed(
    dispatch: Dispatcher | None, data: mujoco.MjData, compiled: CompiledStep | None
) -> Iterator[None]:
    """Register this rollout's compiled step with the process-wide dispatcher.

    ``compiled``: a :class:`~controllers.robots.c_controller.NativeController`, or the
    rollout's C step (:mod:`patrolnav_mj.mujoco.c_step`), which runs the controller.

    MuJoCo's control callback is global to the process; the dispatcher of
    :mod:`controllers.robots.c_dispatch` is installed while at least one compiled
    rollout runs (the previous callback is put back after the last one) and runs,
    for each ``MjData``, the controller registered for it: rollouts in threads do
    not see each other's controllers.
    """
    if compiled is None or dispatch is None:
        yield
        return
    with _INSTALL_LOCK:
        if _INSTALLED.count == 0:
            _INSTALLED.previous = mujoco.get_mjcb_control()
            mujoco.set_mjcb_control(dispatch.callback)
        _INSTALLED.count += 1
    dispatch.register(data._address, compiled.step_address, compiled.context_address)
    try:
        yield
    finally:
        dispatch.unregister(data._address)
        with _INSTALL_LOCK:
            _INSTALLED.count -= 1
            if _INSTALLED.count == 0:
                mujoco.set_mjcb_control(_INSTALLED.previous)
                _INSTALLED.previous = None
