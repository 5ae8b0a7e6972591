"""MuJoCo rollouts of the paper's controller on the differential-drive robot.

One loop, written for speed (plain ``mujoco.mj_step`` on one ``MjData``; no
per-step allocation): the controller runs at the control rate on the
measured pose of the controlled point, contacts are checked at every physics
step, the trajectory is logged at every step, the clearance between robot and
obstacle geoms (``mujoco.mj_geomDistance``) every ``CLEARANCE_EVERY`` steps.

The pose is read from ``MjData`` after ``mj_step``, i.e. the kinematics of
the start of that step (MuJoCo computes positions before integrating): the
controller sees its sensors with one physics step (2 ms) of latency. The
dm_control environment (:mod:`patrolnav_mj.mujoco.env`) reads the same fields, so
both paths give bit-identical trajectories (tested).

A run stops early, with a metrics record saying why, on a MuJoCo warning or a
non-finite state (``status = "unstable"``) or when the controlled point makes
no progress for ``STUCK_TIME_S`` (``status = "stuck"``).
"""

from __future__ import annotations

import contextlib
import math
import sys
import threading
from collections.abc import Iterator
from dataclasses import dataclass, field

import mujoco
import numpy as np

from controllers.geometry.obstacles import min_w
from controllers.robots.c_controller import LOG_COLUMNS, native_controller
from controllers.robots.c_dispatch import dispatcher
from controllers.robots.differential_drive import DifferentialDrive, PatrolController
from controllers.scenario.resolved import ResolvedScenario
from controllers.sim.metrics import (
    SETTLE_TIME,
    Metrics,
    expected_patrol_speed,
    failed_run_metrics,
    obstacle_entry,
    path_progress,
    reach_tolerance,
)
from controllers.sim.outcome import Outcome, outcome
from patrolnav_mj.mujoco.contacts import clearance as clearance_of
from patrolnav_mj.mujoco.contacts import robot_obstacle_contacts
from patrolnav_mj.mujoco.scene import SceneModel, build_scene

CLEARANCE_EVERY = 10
"""Physics steps between two clearance (``mj_geomDistance``) evaluations."""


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
    native: bool = False
    problem: ResolvedScenario | None = field(default=None, repr=False)

    @property
    def pose(self) -> np.ndarray:
        """``(K, 3)``: the axle centre ``(x, y)`` (m) and the heading (rad).

        The axle centre is ``offset`` behind the controlled point along the heading.
        """
        offset = self.problem.scenario.robot.offset if self.problem is not None else 0.0
        return np.column_stack(
            [
                self.positions[:, 0] - offset * np.cos(self.headings),
                self.positions[:, 1] - offset * np.sin(self.headings),
                self.headings,
            ]
        )

    @property
    def min_w(self) -> np.ndarray:
        """``(K,)``: ``min_i w_i`` at the controlled point (``+inf`` without obstacles)."""
        obstacles = self.problem.obstacles if self.problem is not None else ()
        return min_w(obstacles, self.positions)

    @property
    def outcome(self) -> Outcome:
        """The verdict and exit status of the run (:func:`controllers.sim.outcome.outcome`)."""
        return outcome(self.metrics)


def make_controller(problem: ResolvedScenario, model: mujoco.MjModel) -> PatrolController:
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


def controller_for(problem: ResolvedScenario, model: mujoco.MjModel | None = None) -> object:
    """The compiled controller when a C compiler is available, else the Python one.

    Both have ``wheel_command(x, y, theta)`` and ``reset()``; the compiled one also
    runs as a MuJoCo control callback. They agree to 1e-12 (tested).
    """
    python = make_controller(problem, model)
    return native_controller(python) or python


def rollout(
    problem: ResolvedScenario,
    *,
    duration: float | None = None,
    scene: SceneModel | None = None,
    progress: bool = False,
    record_states: bool = False,
    native: bool | None = None,
) -> RolloutResult:
    """Simulate a resolved scenario in MuJoCo.

    Args:
      problem: the resolved scenario (its ``field`` decides avoidance on/off).
      duration: simulated seconds; default the scenario's ``duration_s``.
      scene: a prebuilt scene (default: built from ``problem``).
      progress: show a progress bar on stderr.
      record_states: also keep ``qpos``/``qvel`` of every step (for rendering).
      native: force (``True``) or forbid (``False``) the compiled controller;
        default: compiled when a C compiler is available.

    The compiled controller runs inside ``mj_step`` from MuJoCo's control callback
    (the process-wide dispatcher of :mod:`controllers.robots.c_dispatch`, which runs
    the controller registered for this rollout's ``MjData``); the Python one runs
    between ``mj_step1`` and ``mj_step2``, at the same point of the step. Either
    sees its sensors without delay, and rollouts in threads do not interfere
    (tested). The log row ``k`` is the state at ``t = k dt`` and the command
    applied from it.

    A start inside an obstacle or on the singular set is not simulated: the
    result holds the start pose only and ``metrics.status = "invalid_start"``
    with the reason (the command line rejects such scenarios earlier, exit 2).
    """
    scene = scene or build_scene(problem)
    if problem.start_problems:
        return _invalid_start(problem, scene, "; ".join(problem.start_problems))
    model = scene.model
    data = mujoco.MjData(model)
    set_initial_state(scene, data, problem)
    duration = problem.scenario.duration_s if duration is None else float(duration)
    dt = model.opt.timestep
    steps = max(1, round(duration / dt))
    decimation = control_decimation(problem, model)

    python_controller = make_controller(problem, model)
    compiled = None if native is False else native_controller(python_controller)
    if native is True and compiled is None:
        raise RuntimeError("the compiled controller is not available (no C compiler?)")
    log = np.zeros((steps + 1, len(LOG_COLUMNS)))
    site = data.site_xpos[scene.control_site]
    xmat = data.xmat[scene.base_body]
    dispatch = dispatcher() if compiled is not None else None
    if compiled is not None and dispatch is None:
        compiled = None  # the dispatcher did not build: the Python controller, same results
    if compiled is not None:
        compiled.bind(
            site, xmat, data.ctrl, scene.left_actuator, scene.right_actuator, log, decimation
        )
        python_step = None
    else:
        python_step = _python_step(python_controller, scene, site, xmat, data.ctrl, log, decimation)
    contact_sensor = int(model.sensor_adr[scene.contact_sensor])
    sensordata = data.sensordata
    qpos_log = np.empty((steps + 1, model.nq)) if record_states else None
    qvel_log = np.empty((steps + 1, model.nv)) if record_states else None

    contacts: list[tuple[float, str, str, float]] = []
    contact_steps = 0
    clearance = math.inf
    status, message = "ok", ""
    stuck_window = max(1, round(STUCK_TIME_S / dt))
    bar = _progress_bar(steps, dt, enabled=progress)
    done = 0
    with _dispatch_installed(dispatch, data, compiled):
        try:
            for k in range(steps):
                if qpos_log is not None:
                    qpos_log[k] = data.qpos
                    qvel_log[k] = data.qvel
                if python_step is None:
                    mujoco.mj_step(model, data)  # the dispatcher runs this rollout's controller
                else:
                    mujoco.mj_step1(model, data)
                    python_step()
                    mujoco.mj_step2(model, data)
                done = k + 1
                if sensordata[contact_sensor]:
                    contact_steps += 1
                    contacts.extend(
                        (k * dt, *pair) for pair in robot_obstacle_contacts(model, data, scene)
                    )
                if k % CLEARANCE_EVERY == 0 and scene.obstacle_geoms:
                    clearance = min(clearance, clearance_of(model, data, scene))
                if k % WARNING_CHECK_EVERY == 0:
                    problem_text = _instability(model, data)
                    if problem_text:
                        status, message = "unstable", f"t = {k * dt:.3f} s: {problem_text}"
                        break
                    if k >= stuck_window:
                        moved = float(np.hypot(*(log[k, :2] - log[k - stuck_window, :2])))
                        if moved < STUCK_DISTANCE:
                            status = "stuck"
                            message = (
                                f"t = {k * dt:.3f} s: the controlled point moved {moved:.3g} m in "
                                f"the last {STUCK_TIME_S:g} s (at {log[k, 0]:.3f}, {log[k, 1]:.3f})"
                            )
                            break
                if bar is not None and k % 500 == 0:
                    bar.update(min(500, steps - k))
        finally:
            if bar is not None:
                bar.close()
    # the state after the last step: kinematics without the callback
    mujoco.mj_kinematics(model, data)
    log[done, :3] = site[0], site[1], math.atan2(xmat[3], xmat[0])
    log[done, 3:] = log[done - 1, 3:]
    if qpos_log is not None:
        qpos_log[done] = data.qpos
        qvel_log[done] = data.qvel
    problem_text = _instability(model, data)
    if status == "ok" and problem_text:
        status, message = "unstable", f"t = {done * dt:.3f} s: {problem_text}"
    if scene.obstacle_geoms:
        clearance = min(clearance, clearance_of(model, data, scene))

    count = done + 1
    log = log[:count]
    t = np.arange(count) * dt
    metrics = _metrics(
        problem,
        t,
        log[:, :2],
        log[:, 2],
        log[:, 3],
        contacts,
        contact_steps,
        clearance if math.isfinite(clearance) else None,
        status,
        message,
    )
    return RolloutResult(
        t=t,
        positions=log[:, :2].copy(),
        headings=log[:, 2].copy(),
        sigma=log[:, 3].copy(),
        wheel_commands=log[:, 4:6].copy(),
        contacts=contacts,
        metrics=metrics,
        scene=scene,
        qpos=None if qpos_log is None else qpos_log[:count],
        qvel=None if qvel_log is None else qvel_log[:count],
        native=compiled is not None,
        problem=problem,
    )


def _python_step(controller, scene, site, xmat, ctrl, log, decimation):  # noqa: ANN001, ANN202
    """The Python twin of the compiled ``patrol_step`` (same log layout).

    Called between ``mj_step1`` and ``mj_step2``, where MuJoCo would call its control
    callback: the same state, the same order, so the same trajectory bit for bit;
    no process-global callback is involved.
    """
    controller.reset()
    left_index, right_index = scene.left_actuator, scene.right_actuator
    capacity = log.shape[0]
    state = {"calls": 0, "sigma": 1.0}

    def step() -> None:
        calls = state["calls"]
        x, y = site[0], site[1]
        theta = math.atan2(xmat[3], xmat[0])
        if calls % decimation == 0:
            left, right, state["sigma"] = controller.wheel_command(x, y, theta)
            ctrl[left_index] = left
            ctrl[right_index] = right
        if calls < capacity:
            log[calls] = (x, y, theta, state["sigma"], ctrl[left_index], ctrl[right_index])
        state["calls"] = calls + 1

    return step


_INSTALL_LOCK = threading.Lock()
_INSTALLED = {"count": 0, "previous": None}


@contextlib.contextmanager
def _dispatch_installed(dispatch, data: mujoco.MjData, compiled) -> Iterator[None]:  # noqa: ANN001
    """Register this rollout's compiled controller with the process-wide dispatcher.

    MuJoCo's control callback is global to the process; the dispatcher of
    :mod:`controllers.robots.c_dispatch` is installed while at least one compiled
    rollout runs (the previous callback is put back after the last one) and runs,
    for each ``MjData``, the controller registered for it: rollouts in threads do
    not see each other's controllers.
    """
    if compiled is None:
        yield
        return
    with _INSTALL_LOCK:
        if _INSTALLED["count"] == 0:
            _INSTALLED["previous"] = mujoco.get_mjcb_control()
            mujoco.set_mjcb_control(dispatch.callback)
        _INSTALLED["count"] += 1
    dispatch.register(data._address, compiled.step_address, compiled.context_address)
    try:
        yield
    finally:
        dispatch.unregister(data._address)
        with _INSTALL_LOCK:
            _INSTALLED["count"] -= 1
            if _INSTALLED["count"] == 0:
                mujoco.set_mjcb_control(_INSTALLED["previous"])
                _INSTALLED["previous"] = None


def _invalid_start(problem: ResolvedScenario, scene: SceneModel, reason: str) -> RolloutResult:
    x, y = problem.start_point
    theta = problem.start_heading
    metrics = failed_run_metrics(
        problem, "invalid_start", reason, mode="mujoco", model="differential-drive"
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
        problem=problem,
    )


def _instability(model: mujoco.MjModel, data: mujoco.MjData) -> str:
    """A message when MuJoCo raised a warning or the state is not finite, else ``""``."""
    counts = data.warning.number
    if counts.any():
        index = int(np.flatnonzero(counts)[0])
        return f"MuJoCo warning {mujoco.mjtWarning(index).name} (x{counts[index]})"
    if not (np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()):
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
    problem: ResolvedScenario,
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
    progress = path_progress(
        t,
        positions,
        velocities,
        problem.geometry,
        tolerance=reach_tolerance(problem.scenario.robot.footprint_radius),
        settle=SETTLE_TIME,
    )
    asked = None
    if progress.patrol_from is not None:
        window = positions[progress.patrol_from :: 10]
        cap = make_controller(problem, None).speed_cap
        asked = expected_patrol_speed(problem.field.batch(window), cap)
    w_values = np.array([o.w(positions) for o in problem.obstacles]) if problem.obstacles else None
    entered, entry_time, entry_name = obstacle_entry(problem.obstacles, t, positions, w_values)
    sliding = np.abs(sigma) < 1.0 - 1e-12
    sign = np.sign(sigma)
    crossings = int(np.sum((sign[1:] != sign[:-1]) & ~sliding[1:] & ~sliding[:-1]))
    entries = int(np.sum(sliding[1:] & ~sliding[:-1]))
    exits = int(np.sum(~sliding[1:] & sliding[:-1]))
    sliding_time = float(np.sum(np.diff(t)[sliding[:-1]])) if len(t) > 1 else 0.0
    smallest_w = float(w_values.min()) if w_values is not None else None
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
        entered_obstacle=entered,
        first_entry_s=entry_time,
        first_entry_obstacle=entry_name,
        first_contact_geoms=(contacts[0][1], contacts[0][2]) if contacts else None,
        patrol_speed_expected=asked,
        rule=problem.field.rule,
    )
