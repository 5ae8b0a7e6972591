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

from controllers.fields.switching_law import NORMAL_RATE
from controllers.robots.c_controller import NativeController, native_controller
from controllers.robots.c_dispatch import Dispatcher
from controllers.robots.differential_drive import DifferentialDrive, PatrolController
from controllers.robots.law_controller import LawController
from controllers.robots.moving_controller import MovingPatrolController
from controllers.scenario.law_registry import PAPER_LAW
from controllers.scenario.laws import baseline_law
from controllers.scenario.resolved import ResolvedScenario
from patrolnav_mj.mujoco.governor_setup import (
    SPEED_CAP_FRACTION,
    approach_rate,
    braking_governor,
    control_decimation,
    patrol_speed_problem,
    python_cap,
    robot_guarantee,
)
from patrolnav_mj.mujoco.scene import SceneModel

__all__ = [
    "SPEED_CAP_FRACTION",
    "CompiledStep",
    "braking_governor",
    "compiled_controller_installed",
    "control_decimation",
    "law_controller",
    "patrol_controller",
    "patrol_speed_problem",
    "python_cap",
    "python_control_step",
    "python_controller",
    "robot_guarantee",
    "set_initial_state",
]


def python_controller(
    problem: ResolvedScenario, scene: SceneModel | None = None
) -> PatrolController:
    """The paper's sampled controller (Python) for the scenario's robot and speed cap.

    With the ``scene`` the robot runs in, the robust rule's controller gets the braking
    governor of that robot (:func:`braking_governor`) and every rule the robot's
    approach rate (:func:`~patrolnav_mj.mujoco.governor_setup.approach_rate`).
    """
    robot = problem.scenario.robot
    parts = dict(
        field=problem.field,
        drive=DifferentialDrive(robot.wheel_radius, robot.track_width, robot.max_wheel_speed),
        offset=robot.offset,
        speed_cap=python_cap(problem),
        governor=None if scene is None else braking_governor(problem, scene),
        approach_rate=NORMAL_RATE if scene is None else approach_rate(problem, scene),
    )
    if problem.moving:  # the time-varying barrier (a static scene never takes this path)
        return MovingPatrolController(**parts, timed=problem.timed_field)  # type: ignore[arg-type]
    return PatrolController(**parts)  # type: ignore[arg-type]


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
