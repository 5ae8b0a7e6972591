"""The dm_control environment of a patrol scenario: Physics readouts, Task, policy, ``load``.

``load(scenario)`` returns a :class:`dm_control.rl.control.Environment`
whose actions are the two wheel speeds ``(left, right)`` in rad/s (the
velocity actuators' ``ctrl``) and whose observations are

* ``position`` ``(2,)``: the controlled point ``P`` (m);
* ``heading`` ``(1,)``: the robot's heading (rad);
* ``p`` ``(1,)``: the path polynomial at ``P`` (``p = 0`` on the path);
* ``beta`` ``(1,)``: the barrier ``sum 1 / w_i`` at ``P``;
* ``wheel_speeds`` ``(2,)``: measured wheel speeds (rad/s);
* ``path`` ``(6,)``: the signed first-order distance to the path (m, clipped), ``tanh(p)``,
  the unit normal ``grad p / |grad p|`` and the unit tangent in the patrol direction;
* ``obstacles`` ``(4 K,)``: the ``K = 3`` nearest ``W_i``: a lower bound of the distance
  (m, clipped), the unit normal ``grad w / |grad w|``, ``tanh(w)`` (padded when fewer).

The path and obstacle entries, the reward and the cost are those of the Gymnasium
environment (:mod:`patrolnav_mj.learning.features`, ``docs/learning.md``). Reward:
patrol progress at the asked speed minus the distance to the path,
``clip(v . t / v*, -1, 1) max(0, 1 - d / 0.5) - min(d, 2)`` per step (standing still
on the path scores 0, patrolling at the asked speed 1). An episode **terminates**
(discount 0) on a robot-obstacle contact or when ``P`` enters a ``W_i``, that step
scoring also the worst reward for every step left; the task's
``last_cost`` is 1 for such a step (Safety-Gymnasium's cost), else 0.

The paper's controller is a policy, :class:`PaperPolicy`, callable on a
``TimeStep``; any other policy with the same signature plugs in the same way.
The environment steps with dm_control's ``legacy_step`` (``mj_step2`` then
``mj_step1``), so an observation holds the kinematics of the current state --
what :func:`patrolnav_mj.mujoco.rollout.rollout`'s control callback sees inside
``mj_step``: a rollout through the environment equals the fast loop bit for bit
(tested).
"""

from __future__ import annotations

import collections
import math
import os
from collections.abc import Mapping
from typing import Protocol

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.mujoco import wrapper
from dm_control.rl import control
from dm_control.suite import base

from controllers.fields.switching_law import Out
from controllers.geometry.obstacles import Ellipse
from controllers.scenario.config import Scenario
from controllers.scenario.resolved import ResolvedScenario
from controllers.support.errors import InputError
from patrolnav_mj.learning.features import PatrolFeatures, terminal_penalty
from patrolnav_mj.mujoco import contacts, names
from patrolnav_mj.mujoco.controller_setup import (
    control_decimation,
    patrol_controller,
    set_initial_state,
)
from patrolnav_mj.mujoco.scene import SceneModel, build_scene

PATH_SLICE = slice(6, 12)
"""The path entries of the feature vector (:mod:`patrolnav_mj.learning.features`)."""

OBSTACLE_SLICE = slice(12, None)
"""The nearest-obstacle entries of the feature vector."""


class PatrolPhysics(dm_mujoco.Physics):
    """Physics with readouts named by quantity. Call :meth:`attach` once after construction."""

    scene: SceneModel

    def attach(self, scene: SceneModel) -> PatrolPhysics:
        """Remember the scene's ids (the robot and obstacle geoms, the control site)."""
        self.scene = scene
        return self

    def control_point(self) -> np.ndarray:
        """``(x, y)`` of the controlled point ``P`` (m), from the ``control_point_pos`` sensor."""
        return np.array(self.named.data.sensordata[names.SENSOR_CONTROL_POINT][:2])

    def heading(self) -> float:
        """Heading of the robot base (rad), from the ``base_heading`` sensor (its x axis)."""
        axis = self.named.data.sensordata[names.SENSOR_HEADING]
        return math.atan2(float(axis[1]), float(axis[0]))

    def pose(self) -> np.ndarray:
        """``(x, y, theta)`` of ``P`` and the heading."""
        x, y = self.control_point()
        return np.array([x, y, self.heading()])

    def wheel_speeds(self) -> np.ndarray:
        """Measured ``(left, right)`` wheel speeds (rad/s), from the ``jointvel`` sensors."""
        readings = self.named.data.sensordata
        return np.array(
            [
                float(readings[names.SENSOR_LEFT_WHEEL_SPEED][0]),
                float(readings[names.SENSOR_RIGHT_WHEEL_SPEED][0]),
            ]
        )

    def base_velocity(self) -> np.ndarray:
        """Planar velocity ``(vx, vy)`` of the robot base (m/s), from ``base_velocity``."""
        return np.array(self.named.data.sensordata[names.SENSOR_BASE_VELOCITY][:2])

    def touching_obstacle(self) -> bool:
        """Whether the robot touches an obstacle now (MuJoCo's contact sensor, no Python loop)."""
        return contacts.touching_obstacle(self.model.ptr, self.data.ptr, self.scene)

    def robot_obstacle_contacts(self) -> list[tuple[str, str, float]]:
        """``(robot geom, obstacle geom, dist)`` for every current robot-obstacle contact."""
        return contacts.robot_obstacle_contacts(self.model.ptr, self.data.ptr, self.scene)

    def clearance(self, distmax: float = contacts.CLEARANCE_RANGE) -> float:
        """Smallest signed distance between robot and obstacle geoms (``mj_geomDistance``, m)."""
        return contacts.clearance(self.model.ptr, self.data.ptr, self.scene, distmax)


class PatrolTask(base.Task):
    """Reach and patrol the scenario's path; see the module docstring for observations/reward."""

    def __init__(
        self,
        problem: ResolvedScenario,
        random: int | np.random.RandomState | None = None,
        obstacles: tuple[Ellipse, ...] | None = None,
    ) -> None:

        super().__init__(random=random)
        if problem.moving:
            raise InputError(
                f"{problem.scenario.name}: the dm_control environment does not take moving "
                "obstacles yet (patrolnav run and pn.rollout do)"
            )
        self.problem = problem
        self._values = problem.field.evaluate
        self.features = PatrolFeatures(
            problem, obstacles=obstacles, wheel_scale=problem.scenario.robot.max_wheel_speed
        )
        self._before = (0.0, 0.0, 0.0)
        self.last_cost = 0.0
        """1.0 when the last step ended in a contact or inside a ``W_i``, else 0.0."""

    def initialize_episode(self, physics: PatrolPhysics) -> None:
        """Place the robot at the scenario's start pose, at rest (deterministic)."""
        set_initial_state(physics.scene, physics.data.ptr, self.problem)
        self.last_cost = 0.0

    def before_step(self, action: np.ndarray, physics: PatrolPhysics) -> None:
        """Remember where ``P`` is and the time (the reward's velocity), then set the action."""
        x, y = physics.control_point()
        self._before = (float(x), float(y), float(physics.data.time))
        super().before_step(action, physics)

    def get_observation(self, physics: PatrolPhysics) -> collections.OrderedDict[str, np.ndarray]:
        """Position, heading, p and beta at ``P``, wheel speeds, the path and obstacle features."""
        x, y = physics.control_point()
        values = self._values(x, y)
        heading = physics.heading()
        wheels = physics.wheel_speeds()
        features = self.features.observation(
            float(x), float(y), heading, (float(wheels[0]), float(wheels[1]))
        )
        return collections.OrderedDict(
            position=np.array([x, y]),
            heading=np.array([heading]),
            p=np.array([values[Out.P]]),
            beta=np.array([values[Out.BETA]]),
            wheel_speeds=wheels,
            path=features[PATH_SLICE],
            obstacles=features[OBSTACLE_SLICE],
        )

    def unsafe(self, physics: PatrolPhysics) -> bool:
        """Whether the robot touches an obstacle or ``P`` is inside a ``W_i`` now."""
        x, y = physics.control_point()
        return physics.touching_obstacle() or self.features.entered(float(x), float(y))

    def get_reward(self, physics: PatrolPhysics) -> float:
        """Patrol progress minus distance (:meth:`PatrolFeatures.score`); sets :attr:`last_cost`."""
        x, y = physics.control_point()
        bx, by, before = self._before
        dt = float(physics.data.time) - before
        unsafe = self.unsafe(physics)
        self.last_cost = 1.0 if unsafe else 0.0
        if dt <= 0:
            return 0.0
        reward = self.features.score((bx, by), (float(x), float(y)), dt, unsafe).reward
        if unsafe:
            remaining = self.problem.scenario.duration_s - float(physics.data.time)
            reward += terminal_penalty(remaining, dt)
        return reward

    def get_termination(self, physics: PatrolPhysics) -> float | None:
        """``0.0`` (terminal, discount 0) on a contact or an entry into a ``W_i``, else ``None``."""
        return 0.0 if self.unsafe(physics) else None


class TimeStep(Protocol):
    """What a policy reads of a ``dm_env.TimeStep``: the observation of :class:`PatrolTask`."""

    @property
    def observation(self) -> Mapping[str, np.ndarray]:
        """The observations by name (see the module docstring)."""
        ...


class PaperPolicy:
    """The paper's controller as a policy: ``policy(time_step) -> (left, right)`` (rad/s).

    With the ``scene`` it acts in, the robust rule's braking governor reads the
    observation's wheel speeds (:mod:`controllers.robots.braking_governor`).
    """

    def __init__(
        self, problem: ResolvedScenario, decimation: int = 1, scene: SceneModel | None = None
    ) -> None:
        self.controller = patrol_controller(problem, scene)
        self.decimation = decimation
        self._calls = 0
        self._action = np.zeros(2)
        self.last_sigma = 1.0

    def __call__(self, time_step: TimeStep) -> np.ndarray:
        """The wheel command for the observation of ``time_step``."""
        if self._calls % self.decimation == 0:
            observation = time_step.observation
            x, y = observation["position"]
            speeds = observation["wheel_speeds"]
            left, right, self.last_sigma = self.controller.wheel_command(
                x, y, observation["heading"][0], (float(speeds[0]), float(speeds[1]))
            )
            self._action = np.array([left, right])
        self._calls += 1
        return self._action


def load(
    scenario: Scenario | ResolvedScenario,
    *,
    avoidance: bool | None = None,
    environment_kwargs: dict[str, object] | None = None,
    render_preset: str = "cpu",
) -> control.Environment:
    """A dm_control Environment of a scenario (one physics step per environment step).

    Args:
      scenario: a :class:`Scenario` (validated and resolved here) or a :class:`ResolvedScenario`.
      avoidance: override the scenario's ``control.avoidance``.
      environment_kwargs: passed to :class:`dm_control.rl.control.Environment`.
      render_preset: ``"cpu"`` (default): ``physics.render`` uses the fast visual preset of
        the videos (no shadows, reflections or multisampling: about 10x faster on a
        software renderer such as llvmpipe); ``"default"``: MuJoCo's own visuals.
    """
    from patrolnav_mj.mujoco.visual import apply_preset

    if render_preset not in ("cpu", "default"):
        raise InputError(f"unknown render preset {render_preset!r} (cpu or default)")
    if isinstance(scenario, Scenario):
        from patrolnav_mj.scenarios.validation import validated_problem

        problem = validated_problem(scenario, avoidance=avoidance)
    else:
        problem = scenario
    scene = build_scene(problem)
    apply_preset(scene.model, render_preset)
    physics = PatrolPhysics.from_model(wrapper.MjModel(scene.model)).attach(scene)
    task = PatrolTask(problem, obstacles=scene.cspace)
    kwargs: dict[str, object] = {
        "time_limit": problem.scenario.duration_s,
        "control_timestep": scene.model.opt.timestep,
        "legacy_step": True,
    }
    kwargs.update(environment_kwargs or {})
    return control.Environment(physics, task, **kwargs)


def paper_policy(environment: control.Environment) -> PaperPolicy:
    """The paper's policy for an environment made by :func:`load`."""
    problem = environment.task.problem
    decimation = control_decimation(problem, environment.physics.model.ptr)
    physics = environment.physics
    scene = physics.scene if isinstance(physics, PatrolPhysics) else None
    return PaperPolicy(problem, decimation, scene)
