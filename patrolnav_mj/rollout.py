"""MuJoCo rollouts of the paper's controller on the differential-drive robot.

One loop, written for speed (plain ``mujoco.mj_step`` on one ``MjData``; no
per-step allocation): the controller runs at the control rate on the
measured pose of the controlled point, contacts are checked at every physics
step, the trajectory is logged at every step, the clearance between robot and
obstacle geoms (``mujoco.mj_geomDistance``) every ``CLEARANCE_EVERY`` steps.

The pose is read from ``MjData`` after ``mj_step``, i.e. the kinematics of
the start of that step (MuJoCo computes positions before integrating): the
controller sees its sensors with one physics step (2 ms) of latency. The
dm_control environment (:mod:`patrolnav_mj.env`) reads the same fields, so
both paths give bit-identical trajectories (tested).

A run stops early, with a metrics record saying why, on a MuJoCo warning or a
non-finite state (``status = "unstable"``) or when the controlled point makes
no progress for ``STUCK_TIME_S`` (``status = "stuck"``).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field

import mujoco
import numpy as np

from controllers.drive import DifferentialDrive, PatrolController
from controllers.kinematic import start_problems
from controllers.metrics import Metrics, path_progress
from controllers.obstacles import min_w
from controllers.scenario import Problem
from patrolnav_mj.model import SceneModel, build_scene

CLEARANCE_EVERY = 10
"""Physics steps between two clearance (``mj_geomDistance``) evaluations."""

CLEARANCE_RANGE = 1.0
"""``distmax`` of ``mj_geomDistance`` (m): farther pairs report this value."""

STUCK_TIME_S = 3.0
STUCK_DISTANCE = 0.02
"""A run is stuck when the controlled point moves less than this in ``STUCK_TIME_S``."""

WARNING_CHECK_EVERY = 50

SPEED_CAP_FRACTION = 0.75
"""The command speed cap as a fraction of the robot's top speed ``r w_max``."""


@dataclass
class RolloutResult:
    """A finished MuJoCo rollout.

    Attributes:
      t: times ``(K,)`` (s) of the logged steps, from 0.
      positions: controlled point ``(K, 2)`` (m).
      headings: ``(K,)`` (rad).
      sigma: switching sign in force at each step ``(K,)`` (|sigma| < 1: sliding).
      wheel_commands: ``(K, 2)`` commanded ``(left, right)`` wheel speeds (rad/s).
      contacts: ``(t, robot geom, obstacle geom, dist)`` of every robot-obstacle contact.
      metrics: the metrics record.
      scene: the model that was simulated.
      qpos: ``(K, nq)`` when ``record_states`` was set, else ``None``.
    """

    t: np.ndarray
    positions: np.ndarray
    headings: np.ndarray
    sigma: np.ndarray
    wheel_commands: np.ndarray
    contacts: list[tuple[float, str, str, float]]
    metrics: Metrics
    scene: SceneModel
    qpos: np.ndarray | None = None
    qvel: np.ndarray | None = field(default=None, repr=False)


def make_controller(problem: Problem, model: mujoco.MjModel) -> PatrolController:
    """The paper's controller for the scenario's robot."""
    robot = problem.scenario.robot
    cap = SPEED_CAP_FRACTION * robot.max_speed
    if problem.scenario.control.speed_limit is not None:
        cap = min(cap, problem.scenario.control.speed_limit)
    return PatrolController(
        field=problem.field,
        drive=DifferentialDrive(robot.wheel_radius, robot.track_width, robot.max_wheel_speed),
        offset=robot.offset,
        speed_cap=cap,
    )


def set_initial_state(scene: SceneModel, data: mujoco.MjData, problem: Problem) -> None:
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


def control_decimation(problem: Problem, model: mujoco.MjModel) -> int:
    """Physics steps per control step."""
    rate = problem.scenario.control.control_rate_hz
    if rate is None:
        return 1
    return max(1, round(1.0 / (rate * model.opt.timestep)))


def rollout(
    problem: Problem,
    *,
    duration: float | None = None,
    scene: SceneModel | None = None,
    progress: bool = False,
    record_states: bool = False,
) -> RolloutResult:
    """Simulate a resolved scenario in MuJoCo.

    Args:
      problem: the resolved scenario (its ``field`` decides avoidance on/off).
      duration: simulated seconds; default the scenario's ``duration_s``.
      scene: a prebuilt scene (default: built from ``problem``).
      progress: show a progress bar on stderr.
      record_states: also keep ``qpos``/``qvel`` of every step (for rendering).

    A start inside an obstacle or on the singular set is not simulated: the
    result holds the start pose only and ``metrics.status = "invalid_start"``
    with the reason (the command line rejects such scenarios earlier, exit 2).
    """
    scene = scene or build_scene(problem)
    reasons = start_problems(problem)
    if reasons:
        return _invalid_start(problem, scene, "; ".join(reasons))
    model = scene.model
    data = mujoco.MjData(model)
    set_initial_state(scene, data, problem)
    controller = make_controller(problem, model)
    duration = problem.scenario.duration_s if duration is None else float(duration)
    dt = model.opt.timestep
    steps = max(1, round(duration / dt))
    decimation = control_decimation(problem, model)

    is_robot = np.zeros(model.ngeom, dtype=bool)
    is_robot[list(scene.robot_geoms)] = True
    is_obstacle = np.zeros(model.ngeom, dtype=bool)
    is_obstacle[list(scene.obstacle_geoms)] = True
    pair_table = np.logical_or(np.outer(is_robot, is_obstacle), np.outer(is_obstacle, is_robot))

    t_log = np.empty(steps + 1)
    positions = np.empty((steps + 1, 2))
    headings = np.empty(steps + 1)
    sigmas = np.empty(steps + 1)
    commands = np.empty((steps + 1, 2))
    qpos_log = np.empty((steps + 1, model.nq)) if record_states else None
    qvel_log = np.empty((steps + 1, model.nv)) if record_states else None

    site_xpos = data.site_xpos[scene.control_site]
    base_xmat = data.xmat[scene.base_body]
    ctrl = data.ctrl
    left_index, right_index = scene.left_actuator, scene.right_actuator
    wheel_command = controller.wheel_command

    contacts: list[tuple[float, str, str, float]] = []
    contact_steps = 0
    clearance = math.inf
    status, message = "ok", ""
    stuck_window = max(1, round(STUCK_TIME_S / dt))
    bar = _progress_bar(steps, dt, enabled=progress)

    def log(k: int, sigma: float) -> None:
        t_log[k] = data.time
        positions[k, 0] = site_xpos[0]
        positions[k, 1] = site_xpos[1]
        headings[k] = math.atan2(base_xmat[3], base_xmat[0])
        sigmas[k] = sigma
        commands[k, 0] = ctrl[left_index]
        commands[k, 1] = ctrl[right_index]
        if qpos_log is not None:
            qpos_log[k] = data.qpos
            qvel_log[k] = data.qvel

    sigma = 1.0
    log(0, sigma)
    last = 0
    for k in range(steps):
        if k % decimation == 0:
            theta = math.atan2(base_xmat[3], base_xmat[0])
            left, right, sigma = wheel_command(site_xpos[0], site_xpos[1], theta)
            ctrl[left_index] = left
            ctrl[right_index] = right
        mujoco.mj_step(model, data)
        ncon = data.ncon
        if ncon:
            geoms = data.contact.geom[:ncon]
            hits = pair_table[geoms[:, 0], geoms[:, 1]]
            if hits.any():
                contact_steps += 1
                for index in np.flatnonzero(hits):
                    g1, g2 = geoms[index]
                    contacts.append(
                        (
                            float(data.time),
                            mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, int(g1)),
                            mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, int(g2)),
                            float(data.contact.dist[index]),
                        )
                    )
        log(k + 1, sigma)
        last = k + 1
        if k % CLEARANCE_EVERY == 0 and scene.obstacle_geoms:
            clearance = min(clearance, _clearance(model, data, scene))
        if k % WARNING_CHECK_EVERY == 0:
            problem_text = _instability(model, data)
            if problem_text:
                status, message = "unstable", f"t = {data.time:.3f} s: {problem_text}"
                break
            if k >= stuck_window:
                moved = np.linalg.norm(positions[k + 1] - positions[k + 1 - stuck_window])
                if moved < STUCK_DISTANCE:
                    status = "stuck"
                    message = (
                        f"t = {data.time:.3f} s: the controlled point moved {moved:.3g} m in the "
                        f"last {STUCK_TIME_S:g} s (at {positions[k + 1, 0]:.3f}, "
                        f"{positions[k + 1, 1]:.3f})"
                    )
                    break
        if bar is not None and k % 500 == 0:
            bar.update(min(500, steps - k))
    if bar is not None:
        bar.close()
    problem_text = _instability(model, data)
    if status == "ok" and problem_text:
        status, message = "unstable", f"t = {data.time:.3f} s: {problem_text}"
    if scene.obstacle_geoms:
        clearance = min(clearance, _clearance(model, data, scene))

    count = last + 1
    t = t_log[:count]
    result_positions = positions[:count]
    metrics = _metrics(
        problem,
        t,
        result_positions,
        headings[:count],
        sigmas[:count],
        contacts,
        contact_steps,
        clearance if math.isfinite(clearance) else None,
        status,
        message,
    )
    return RolloutResult(
        t=t,
        positions=result_positions,
        headings=headings[:count],
        sigma=sigmas[:count],
        wheel_commands=commands[:count],
        contacts=contacts,
        metrics=metrics,
        scene=scene,
        qpos=None if qpos_log is None else qpos_log[:count],
        qvel=None if qvel_log is None else qvel_log[:count],
    )


def _invalid_start(problem: Problem, scene: SceneModel, reason: str) -> RolloutResult:
    x, y = problem.start_point
    theta = problem.start_heading
    metrics = Metrics(
        scenario=problem.scenario.name,
        mode="mujoco",
        duration_s=0.0,
        collided=False,
        first_contact_s=None,
        contact_steps=0,
        min_clearance_m=None,
        reached_path=False,
        time_to_path_s=None,
        path_error_rms_m=None,
        patrol_speed_mean=None,
        switches=0,
        final_state=(x, y, theta),
        model="differential-drive",
        status="invalid_start",
        message=reason,
    )
    return RolloutResult(
        t=np.zeros(1),
        positions=np.array([[x, y]]),
        headings=np.array([theta]),
        sigma=np.ones(1),
        wheel_commands=np.zeros((1, 2)),
        contacts=[],
        metrics=metrics,
        scene=scene,
    )


def _clearance(model: mujoco.MjModel, data: mujoco.MjData, scene: SceneModel) -> float:
    """Smallest signed distance between a robot geom and an obstacle geom (m), capped."""
    best = CLEARANCE_RANGE
    for obstacle in scene.obstacle_geoms:
        for robot_geom in scene.robot_geoms:
            distance = mujoco.mj_geomDistance(
                model, data, robot_geom, obstacle, CLEARANCE_RANGE, None
            )
            best = min(best, distance)
    return best


def _instability(model: mujoco.MjModel, data: mujoco.MjData) -> str:
    """A message when MuJoCo raised a warning or the state is not finite, else ``""``."""
    for index, warning in enumerate(data.warning):
        if warning.number > 0:
            name = mujoco.mjtWarning(index).name
            return f"MuJoCo warning {name} (x{warning.number})"
    if not (np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))):
        return "non-finite state"
    return ""


def _progress_bar(steps: int, dt: float, *, enabled: bool):  # noqa: ANN202
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(
        total=steps,
        unit="step",
        desc=f"simulating {steps * dt:g} s",
        file=sys.stderr,
        leave=False,
        disable=not sys.stderr.isatty(),
    )


def _metrics(
    problem: Problem,
    t: np.ndarray,
    positions: np.ndarray,
    headings: np.ndarray,
    sigma: np.ndarray,
    contacts: list,
    contact_steps: int,
    clearance: float | None,
    status: str,
    message: str,
) -> Metrics:
    velocities = np.gradient(positions, t, axis=0) if len(t) > 1 else np.zeros_like(positions)
    progress = path_progress(t, positions, velocities, problem.geometry)
    sliding = np.abs(sigma) < 1.0 - 1e-12
    sign = np.sign(sigma)
    crossings = int(np.sum((sign[1:] != sign[:-1]) & ~sliding[1:] & ~sliding[:-1]))
    entries = int(np.sum(sliding[1:] & ~sliding[:-1]))
    exits = int(np.sum(~sliding[1:] & sliding[:-1]))
    sliding_time = float(np.sum(np.diff(t)[sliding[:-1]])) if len(t) > 1 else 0.0
    smallest_w = float(min_w(problem.obstacles, positions).min()) if problem.obstacles else None
    return Metrics(
        scenario=problem.scenario.name,
        mode="mujoco",
        duration_s=float(t[-1]),
        collided=bool(contacts),
        first_contact_s=contacts[0][0] if contacts else None,
        contact_steps=contact_steps,
        min_clearance_m=clearance,
        reached_path=progress.reached,
        time_to_path_s=progress.time_to_path,
        path_error_rms_m=progress.error_rms,
        patrol_speed_mean=progress.patrol_speed,
        switches=crossings,
        final_state=(float(positions[-1, 0]), float(positions[-1, 1]), float(headings[-1])),
        min_w=smallest_w,
        model="differential-drive",
        sliding_entries=entries,
        sliding_exits=exits,
        sliding_time_s=sliding_time,
        status=status,
        message=message,
    )
