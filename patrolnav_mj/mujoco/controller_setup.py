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
import math
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Protocol

import mujoco
import numpy as np

from controllers.robots.c_controller import NativeController, native_controller
from controllers.robots.c_dispatch import Dispatcher
from controllers.robots.differential_drive import DifferentialDrive, PatrolController
from controllers.robots.law_controller import LawController
from controllers.scenario.laws import baseline_law
from controllers.scenario.resolved import ResolvedScenario
from patrolnav_mj.mujoco.scene import SceneModel

SPEED_CAP_FRACTION = 0.75
"""The command speed cap as a fraction of the robot's top speed ``r w_max``."""


def python_controller(problem: ResolvedScenario) -> PatrolController:
    """The paper's sampled controller (Python) for the scenario's robot and speed cap."""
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


def law_controller(problem: ResolvedScenario) -> LawController | None:
    """The scenario's baseline law (``[control] law``) on the robot chain, or ``None`` (paper)."""
    name = problem.scenario.control.law
    if name == "paper":
        return None
    paper = python_controller(problem)
    law = baseline_law(problem, name, paper.speed_cap)
    return LawController(law, paper.drive, paper.offset, paper.speed_cap)


def patrol_controller(
    problem: ResolvedScenario,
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
    python = python_controller(problem)
    return native_controller(python) or python


def python_control_step(
    controller: PatrolController | LawController,
    scene: SceneModel,
    site: np.ndarray,
    xmat: np.ndarray,
    ctrl: np.ndarray,
    log: np.ndarray,
    decimation: int,
) -> Callable[[], None]:
    """The Python twin of the compiled ``patrol_step`` (same log layout).

    Called between ``mj_step1`` and ``mj_step2``, where MuJoCo would call its control
    callback: the same state, the same order, so the same trajectory bit for bit;
    no process-global callback is involved.
    """
    controller.reset()
    left_index, right_index = scene.left_actuator, scene.right_actuator
    capacity = log.shape[0]
    calls = 0
    sigma = 1.0

    def step() -> None:
        nonlocal calls, sigma
        x, y = site[0], site[1]
        theta = math.atan2(xmat[3], xmat[0])
        if calls % decimation == 0:
            left, right, sigma = controller.wheel_command(x, y, theta)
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
