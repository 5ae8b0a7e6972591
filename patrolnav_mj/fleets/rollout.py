"""A fleet's MuJoCo rollout: every robot in one scene, the whole control step in C.

The loop is ``mujoco.mj_step(model, data, nstep)`` in chunks; inside each physics step
MuJoCo's control callback (the process-wide dispatcher) runs the C step of
:mod:`patrolnav_mj.mujoco.c_step` bound to the fleet's owner table (every contact
scanned: a robot against an obstacle or two robots is a logged pair), which runs the
compiled fleet step (:class:`~controllers.fleet.c_fleet.NativeFleet`: every
``decimation`` physics steps, each robot's command from one snapshot of the fleet). No
Python runs per step, per robot or not. Without a C compiler a fleet rollout is refused
(``RuntimeError``); the Python fleet (:class:`~controllers.fleet.controller.FleetController`,
the same commands bit for bit, tested) serves the kinematic model and the tests.

After each chunk the state is checked (a MuJoCo warning or a non-finite state ends the run
``unstable`` at the chunk's end). Each robot gets its own verdict from its own log and
the pairs it was in (:mod:`patrolnav_mj.fleets.result`). Units: m, s, rad.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from controllers.fleet.c_fleet import MemberArrays, NativeFleet
from controllers.fleet.controller import FleetController
from controllers.fleet.members import Fleet
from controllers.robots.braking_governor import BrakingGovernor
from controllers.robots.c_dispatch import dispatcher
from controllers.robots.c_layout import LOG_COLUMNS, LOG_HEADING, LOG_POSITION
from controllers.scenario.config import RobotConfig
from patrolnav_mj.fleets.scene import FleetScene, build_fleet_scene
from patrolnav_mj.mujoco.c_step import PAIR_COLUMNS, BoundStep, step_library
from patrolnav_mj.mujoco.controller_setup import compiled_controller_installed, set_initial_state
from patrolnav_mj.mujoco.governor_setup import approach_rate, braking_governor, control_decimation
from patrolnav_mj.mujoco.run_checks import instability
from patrolnav_mj.mujoco.scene import SceneModel, build_scene

CHUNK_STEPS = 1000
"""Physics steps per ``mj_step(nstep)`` call between two checks."""

PAIRS_PER_STEP = 8
"""Room in the contact-pair log per physics step."""


@dataclass(frozen=True)
class FleetLog:
    """What a fleet rollout recorded.

    Attributes:
      t: ``(K + 1,)`` s, the control steps' times and the end.
      log: ``(K + 1, N, 6)`` per control step and robot :data:`LOG_COLUMNS` (``P``,
        heading, ``sigma``, the wheel commands), then the state at the end (its ``sigma``
        and commands the last step's).
      factors: ``(K + 1, N)`` the spacing term's patrol-speed factors.
      pairs: ``(M, 4)`` the contact pairs ``(physics step, geom, geom, dist)``.
      contact_steps: physics steps with a logged pair.
      steps: physics steps run; status, message: ``"ok"`` or ``"unstable"`` and why.
      timestep: the physics step (s); period: the control period (s).
    """

    t: np.ndarray
    log: np.ndarray
    factors: np.ndarray
    pairs: np.ndarray
    contact_steps: int
    steps: int
    status: str
    message: str
    timestep: float
    period: float


def _single_scenes(fleet: Fleet) -> list[SceneModel]:
    """Each robot's single-robot scene (the governor's drive is measured on it), shared by size."""
    cache: dict[tuple[RobotConfig, float | None], SceneModel] = {}
    scenes = []
    for member in fleet.members:
        scenario = member.problem.scenario
        key = (scenario.robot, scenario.control.control_rate_hz)
        if key not in cache:
            cache[key] = build_scene(member.problem, visuals=False)
        scenes.append(cache[key])
    return scenes


def fleet_controller(fleet: Fleet, model: mujoco.MjModel) -> tuple[FleetController, int]:
    """The fleet's controllers with each robot's braking governor, and the decimation."""
    scenes = _single_scenes(fleet)
    governors: list[BrakingGovernor | None] = []
    rates = []
    for member, scene in zip(fleet.members, scenes, strict=True):
        governors.append(braking_governor(member.problem, scene, others=fleet.size > 1))
        rates.append(approach_rate(member.problem, scene))
    decimation = control_decimation(fleet.members[0].problem, model)
    period = decimation * model.opt.timestep
    return FleetController(fleet, period, governors=governors, approach_rates=rates), decimation


def run_fleet(
    fleet: Fleet,
    *,
    duration: float | None = None,
    scene: FleetScene | None = None,
    progress: Callable[[int, int], None] | None = None,
    record_states: bool = False,
) -> tuple[FleetLog, FleetScene, np.ndarray | None]:
    """Simulate the fleet in MuJoCo (module docstring).

    Returns the log, the scene and, with ``record_states``, ``qpos`` of every control step
    ``(K, nq)`` (videos), else ``None``. ``progress(done, total)``: after each chunk.
    """
    scene = scene or build_fleet_scene(fleet, visuals=False)
    model = scene.model
    data = mujoco.MjData(model)
    if scene.single is not None:  # a fleet of one: the single robot's start, as its rollout's
        set_initial_state(scene.single, data, fleet.members[0].problem)
    mujoco.mj_forward(model, data)
    duration = fleet.scenario.duration_s if duration is None else duration
    steps = max(1, round(duration / model.opt.timestep))
    commander, decimation = fleet_controller(fleet, model)
    capacity = -(-steps // decimation) + 1
    library = step_library()
    dispatch = dispatcher()
    if library is None or dispatch is None:
        raise RuntimeError("a fleet rollout needs the C step (no C compiler found)")
    native = NativeFleet(commander, decimation, capacity)
    arrays = [
        MemberArrays(
            site=data.site_xpos[robot.control_site],
            xmat=data.xmat[robot.base_body],
            qvel=data.qvel,
            ctrl=data.ctrl,
            left=robot.left_actuator,
            right=robot.right_actuator,
            left_dof=robot.left_joint_dof,
            right_dof=robot.right_joint_dof,
        )
        for robot in scene.robots
    ]
    native.bind(arrays)
    step = BoundStep(library, native, model, data, (), (), 0, 1, 0.0, steps * PAIRS_PER_STEP // 4)
    step.bind_owners(scene.owners())
    states = np.zeros((capacity, model.nq)) if record_states else None
    status, message, done = "ok", "", 0
    with compiled_controller_installed(dispatch, data, step):
        while done < steps:
            chunk = min(CHUNK_STEPS, steps - done)
            if states is None:
                mujoco.mj_step(model, data, nstep=chunk)
            else:  # the state of every control step (the one its command saw)
                for k in range(done, done + chunk):
                    if k % decimation == 0:
                        states[k // decimation] = data.qpos
                    mujoco.mj_step(model, data)
            done += chunk
            problem = instability(model, data)
            if problem:
                status, message = "unstable", f"by t = {done * model.opt.timestep:.3f} s: {problem}"
                break
            if progress is not None:
                progress(done, steps)
    calls, contact_steps, pairs_seen, _, _ = step.results()
    if calls != done:
        raise RuntimeError(f"the C step ran {calls} times for {done} physics steps")
    pairs = step.pairs[: min(pairs_seen, len(step.pairs))].copy()
    controls = native.steps
    # the state after the last step closes the log (as a single robot's rollout's does)
    last = native.log[controls - 1].copy()
    mujoco.mj_kinematics(model, data)
    for j, robot in enumerate(scene.robots):
        site, xmat = data.site_xpos[robot.control_site], data.xmat[robot.base_body]
        last[j, LOG_POSITION] = site[:2]
        last[j, LOG_HEADING] = math.atan2(xmat[3], xmat[0])
    t = np.arange(controls + 1) * commander.period
    if done % decimation:  # the last control period was cut short
        t[-1] = done * model.opt.timestep
    log = np.concatenate([native.log[:controls], last[None]])
    factors = np.concatenate([native.factors[:controls], native.factors[controls - 1 : controls]])
    if states is not None:
        states = states[:controls]
    end = FleetLog(
        t, log, factors, pairs, contact_steps, done, status, message,
        model.opt.timestep, commander.period,
    )  # fmt: skip
    return end, scene, states


__all__ = ["LOG_COLUMNS", "PAIR_COLUMNS", "FleetLog", "fleet_controller", "run_fleet"]
