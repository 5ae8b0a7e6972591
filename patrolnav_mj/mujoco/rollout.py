"""MuJoCo rollouts of the paper's controller on the differential-drive robot.

One loop, in two implementations with the same results bit for bit (tested): the
controller runs at the control rate on the measured pose of the controlled point,
contacts are checked at every physics step, the trajectory is logged at every
step, the clearance between robot and obstacle geoms (``mujoco.mj_geomDistance``)
every ``CLEARANCE_EVERY`` steps (the C step leaves out the distances a conservative
bound proves cannot change it: the same clearance bit for bit, see
:mod:`patrolnav_mj.mujoco.c_step`). With the compiled controller this per-step work
runs in C inside ``mj_step`` and Python steps long chunks without the GIL
(:mod:`patrolnav_mj.mujoco.c_step`, the default); the step-by-step Python loop
(``loop="python"``) calls ``mj_step`` once a step.

Moving obstacles (:attr:`ResolvedScenario.moving`) take the same two loops. In the C
loop the compiled moving controller
(:class:`~controllers.robots.c_moving.MovingNativeController`) puts the obstacles' rows
of each control step's time into its field and governor, and the C step puts the mocap
bodies at the next step's poses and counts their contact sensors; their clearance is
never skipped (a moving obstacle has no static bound). The Python loop (``loop="python"``,
the reference: the Python ``MovingPatrolController`` unless ``native=True``) moves the
bodies and sets the controller's clock before each step. Both give the same run bit for
bit (``tests/test_moving_c_twin.py``). A baseline law (gvf-cbf with its ``dh/dt`` term)
runs in Python in the step-by-step loop, as on static scenes.

The controller runs inside each step, after MuJoCo has computed the positions
of the current state (``mj_step1``, or the control callback of ``mj_step``)
and before it integrates: it sees the pose of the state it acts on, without
delay. The dm_control environment (:mod:`patrolnav_mj.mujoco.env`) reads the
same quantities from the robot's sensors, and both give bit-identical
trajectories (tested).

A run stops early, with a metrics record saying why, on a MuJoCo warning or a
non-finite state (``status = "unstable"``) or when the controlled point makes
no progress for ``STUCK_TIME_S`` (``status = "stuck"``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from controllers.robots.c_controller import LOG_COLUMNS, NativeController, native_controller
from controllers.robots.c_dispatch import Dispatcher, dispatcher
from controllers.robots.differential_drive import PatrolController
from controllers.robots.law_controller import LawController
from controllers.scenario.resolved import ResolvedScenario
from patrolnav_mj.mujoco.c_chunks import run_chunks
from patrolnav_mj.mujoco.c_step import (
    CLEARANCE_BOUND_TOLERANCE,
    STUCK_MARGIN,
    BoundStep,
    StepLibrary,
    step_library,
)
from patrolnav_mj.mujoco.contacts import (
    CLEARANCE_RANGE,
    clearance_bounds,
    robot_obstacle_contacts,
)
from patrolnav_mj.mujoco.contacts import clearance as clearance_of
from patrolnav_mj.mujoco.controller_setup import (
    compiled_controller_installed,
    control_decimation,
    law_controller,
    python_control_step,
    python_controller,
    set_initial_state,
)
from patrolnav_mj.mujoco.moving_loop import move_in_c, obstacle_clock
from patrolnav_mj.mujoco.moving_scene import contact_sensors
from patrolnav_mj.mujoco.rollout_result import (
    RolloutResult,
    RunEnd,
    finished_rollout,
    invalid_start_result,
)
from patrolnav_mj.mujoco.run_checks import (
    STUCK_DISTANCE,
    STUCK_TIME_S,
    WARNING_CHECK_EVERY,
    instability,
    progress_bar,
    stuck_message,
)
from patrolnav_mj.mujoco.scene import SceneModel, build_scene

if TYPE_CHECKING:
    from tqdm import tqdm

__all__ = ["CLEARANCE_EVERY", "RolloutResult", "RunEnd", "finished_rollout", "rollout"]

CLEARANCE_EVERY = 10
"""Physics steps between two clearance (``mj_geomDistance``) evaluations."""


def rollout(
    problem: ResolvedScenario,
    *,
    duration: float | None = None,
    scene: SceneModel | None = None,
    progress: bool = False,
    record_states: bool = False,
    native: bool | None = None,
    controller: PatrolController | LawController | None = None,
    loop: str = "auto",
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
      controller: drive the robot with this Python controller instead of the scenario's
        (e.g. a baseline law in a :class:`~controllers.robots.law_controller.LawController`,
        ``python -m bench compare``); it runs in Python, at the scenario's control rate.
        Default: the scenario's ``[control] law`` (the paper's, or a baseline).
      loop: ``"auto"`` (default): with the compiled controller, the loop's per-step work
        runs in C too (:mod:`patrolnav_mj.mujoco.c_step`: long ``mj_step`` chunks
        without the GIL, so rollouts in threads run in parallel); ``"python"``: the
        step-by-step loop in Python (a moving scene's reference: with the Python
        controller unless ``native=True``). Both give the same run bit for bit (tested).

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
        return invalid_start_result(problem, scene, "; ".join(problem.start_problems))
    model = scene.model
    data = mujoco.MjData(model)
    set_initial_state(scene, data, problem)
    duration = problem.scenario.duration_s if duration is None else float(duration)
    dt = model.opt.timestep
    steps = max(1, round(duration / dt))
    decimation = control_decimation(problem, model)

    if loop not in ("auto", "python"):
        raise ValueError(f"loop must be 'auto' or 'python' (got {loop!r})")
    if problem.moving and loop == "python" and native is None:
        native = False  # the reference of a moving scene: the Python controller and loop
    if controller is not None and native is True:
        raise ValueError("a custom controller runs in Python: native=True does not apply")
    python: PatrolController | LawController
    if controller is None:
        controller = law_controller(problem)  # a baseline [control] law, or None
    if controller is None:
        paper = python_controller(problem, scene)
        python, compiled = paper, None if native is False else native_controller(paper)
    else:
        python, compiled = controller, None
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
            site,
            xmat,
            data.ctrl,
            scene.left_actuator,
            scene.right_actuator,
            log,
            decimation,
            data.qvel,
            (scene.left_joint_dof, scene.right_joint_dof),
            timestep=dt,
        )
        python_step = None
    else:
        python_step = python_control_step(
            python, scene, site, xmat, data.ctrl, log, decimation, data.qvel
        )
    qpos_log = np.empty((steps + 1, model.nq)) if record_states else None
    qvel_log = np.empty((steps + 1, model.nv)) if record_states else None
    library = step_library() if compiled is not None and loop == "auto" else None
    bar = progress_bar(steps, dt, enabled=progress)
    move = obstacle_clock(problem, model, python)
    arrays = _Run(scene, data, log, steps, qpos_log, qvel_log, bar, move, problem)
    try:
        if compiled is not None and dispatch is not None and library is not None:
            try:
                end, done = _chunked_loop(library, compiled, dispatch, arrays)
            except _PairLogFullError:  # a run in heavy contact: every pair kept, in Python
                return rollout(
                    problem,
                    duration=duration,
                    scene=scene,
                    progress=progress,
                    record_states=record_states,
                    native=native,
                    loop="python",
                )
        else:
            end, done = _stepwise_loop(compiled, dispatch, python_step, arrays)
    finally:
        if bar is not None:
            bar.close()
    return finished_rollout(
        problem,
        scene,
        data,
        log,
        done,
        end,
        qpos_log=qpos_log,
        qvel_log=qvel_log,
        native=compiled is not None,
    )


@dataclass(frozen=True)
class _Run:
    """What a stepping loop works on: the scene and its ``MjData``, the logs, the bar.

    ``log`` is ``(steps + 1, len(LOG_COLUMNS))``; ``qpos_log``/``qvel_log`` ``(steps + 1,
    nq/nv)`` when the states are recorded.
    """

    scene: SceneModel
    data: mujoco.MjData
    log: np.ndarray
    steps: int
    qpos_log: np.ndarray | None
    qvel_log: np.ndarray | None
    bar: tqdm | None
    move: Callable[[mujoco.MjData, float], None] | None = None
    problem: ResolvedScenario | None = None
    """Moving obstacles: puts them (mocap bodies, the controller's clock) at a time (s)."""


def _stepwise_loop(
    compiled: NativeController | None,
    dispatch: Dispatcher | None,
    python_step: Callable[[], None] | None,
    run: _Run,
) -> tuple[RunEnd, int]:
    """The loop in Python: ``mj_step`` (or ``mj_step1``, the controller, ``mj_step2``) per step.

    Returns the run's end and the number of steps taken.
    """
    scene, data, log, steps, bar = run.scene, run.data, run.log, run.steps, run.bar
    qpos_log, qvel_log = run.qpos_log, run.qvel_log
    model = scene.model
    dt = model.opt.timestep
    contact_sensor = int(model.sensor_adr[scene.contact_sensor])
    sensordata = data.sensordata
    sensors = []  # moving obstacles: their mocap bodies' contact sensors too
    if run.problem is not None and run.move is not None:
        sensors = contact_sensors(model, run.problem, scene.contact_sensor)
    contacts: list[tuple[float, str, str, float]] = []
    contact_steps = 0
    clearance = math.inf
    status, message = "ok", ""
    stuck_window = max(1, round(STUCK_TIME_S / dt))
    done = 0
    move = run.move
    with compiled_controller_installed(dispatch, data, compiled):
        for k in range(steps):
            if move is not None:
                move(data, k * dt)
            if qpos_log is not None and qvel_log is not None:
                qpos_log[k] = data.qpos
                qvel_log[k] = data.qvel
            if python_step is None:
                mujoco.mj_step(model, data)  # the dispatcher runs this rollout's controller
            else:
                mujoco.mj_step1(model, data)
                python_step()
                mujoco.mj_step2(model, data)
            done = k + 1
            if sensordata[contact_sensor] or (sensors and any(sensordata[sensors])):
                contact_steps += 1
                contacts.extend(
                    (k * dt, *pair) for pair in robot_obstacle_contacts(model, data, scene)
                )
            if k % CLEARANCE_EVERY == 0 and scene.obstacle_geoms:
                clearance = min(clearance, clearance_of(model, data, scene))
            if k % WARNING_CHECK_EVERY == 0:
                status, message = _checks(model, data, log, k, stuck_window)
                if status != "ok":
                    break
            if bar is not None and k % 500 == 0:
                bar.update(min(500, steps - k))
    if move is not None:
        move(data, done * dt)  # the obstacles where the last state sees them (as the C step)
    return RunEnd(contacts, contact_steps, clearance, status, message), done


def _checks(
    model: mujoco.MjModel, data: mujoco.MjData, log: np.ndarray, k: int, stuck_window: int
) -> tuple[str, str]:
    """The loop's check after step ``k``: ``(status, message)``, ``("ok", "")`` when it passes."""
    dt = model.opt.timestep
    problem_text = instability(model, data)
    if problem_text:
        return "unstable", f"t = {k * dt:.3f} s: {problem_text}"
    message = stuck_message(log, k, stuck_window, dt)
    if message:
        return "stuck", message
    return "ok", ""


def _chunked_loop(
    library: StepLibrary, compiled: NativeController, dispatch: Dispatcher, run: _Run
) -> tuple[RunEnd, int]:
    """The same loop with its per-step work in C (:mod:`patrolnav_mj.mujoco.c_step`).

    Long ``mj_step(nstep)`` chunks without the GIL; the same run and end bit for bit.
    """
    scene, data, log, steps, bar = run.scene, run.data, run.log, run.steps, run.bar
    qpos_log, qvel_log = run.qpos_log, run.qvel_log
    model = scene.model
    dt = model.opt.timestep
    step = BoundStep(
        library,
        compiled,
        model,
        data,
        scene.robot_geoms,
        scene.obstacle_geoms,
        int(model.sensor_adr[scene.contact_sensor]),
        CLEARANCE_EVERY,
        CLEARANCE_RANGE,
        steps,
    )
    step.measure_clearance_from(scene.clearance_geoms)
    # data holds the initial state after mj_forward; a moving obstacle has no bound (NaN)
    step.bound_clearance(clearance_bounds(model, data, scene), CLEARANCE_BOUND_TOLERANCE)
    if run.problem is not None and run.problem.moving:
        move_in_c(step, compiled, run.problem, scene, data)
    if qpos_log is not None and qvel_log is not None:
        step.record_states(qpos_log, qvel_log)
    stuck_window = max(1, round(STUCK_TIME_S / dt))
    step.screen_stuck(log, WARNING_CHECK_EVERY, stuck_window, STUCK_DISTANCE * STUCK_MARGIN)
    ended = ["ok", ""]

    def check(k: int) -> bool:
        ended[:] = _checks(model, data, log, k, stuck_window)
        return ended[0] != "ok"

    shown = [0]

    def on_progress(done: int) -> None:
        if bar is not None:
            bar.update(done - shown[0])
            shown[0] = done

    # the dispatcher runs the C step, which runs the controller
    with compiled_controller_installed(dispatch, data, step):
        done = run_chunks(model, data, step, steps, check, WARNING_CHECK_EVERY, on_progress)
    calls, contact_steps, pairs_seen, _, clearance = step.results()
    if calls != done:
        raise RuntimeError(f"the C step ran {calls} times for {done} physics steps")
    if pairs_seen > len(step.pairs):
        raise _PairLogFullError(pairs_seen)
    pairs = step.pairs[: min(pairs_seen, len(step.pairs))]
    contacts = [
        (int(k) * dt, _geom_name(model, int(g1)), _geom_name(model, int(g2)), float(dist))
        for k, g1, g2, dist in pairs
    ]
    return RunEnd(contacts, contact_steps, clearance, ended[0], ended[1]), done


class _PairLogFullError(Exception):
    """More robot-obstacle contact pairs than the C step's log holds (the run is redone)."""


def _geom_name(model: mujoco.MjModel, geom: int) -> str:
    """A geom's name as the contact list of the step-by-step loop names it."""
    return mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, geom) or str(geom)
