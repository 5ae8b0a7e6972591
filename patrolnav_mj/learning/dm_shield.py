"""The safety shield around the dm_control environment of :func:`patrolnav_mj.mujoco.env.load`.

``ShieldedEnvironment(environment)`` behaves as the environment, except that every
action (wheel speeds in rad/s, the environment's action spec) passes through the
:class:`~patrolnav_mj.learning.shield.Shield` of its scenario, once per control
period of the scenario (``[control] control_rate_hz``; every step when unset), and
the shield's answer is held in between: the same discipline as the paper's sampled
controller, so the shield's guarantee (``docs/safety.md``) holds for any policy.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from dm_control.rl import control

from controllers.support.errors import InputError
from patrolnav_mj.learning.shield import Shield, shield_of, shield_scenario
from patrolnav_mj.mujoco.controller_setup import control_decimation
from patrolnav_mj.mujoco.env import PatrolPhysics
from patrolnav_mj.scenarios.validation import validated_problem


class ShieldedEnvironment:
    """A dm_control environment whose actions pass the shield (the module docstring).

    Args:
      environment: an environment made by :func:`patrolnav_mj.mujoco.env.load`.
      barrier: the shield's barrier-filter stage.

    Attributes:
      shield: the shield; ``shield.intervened`` says whether it changed the last command.
    """

    def __init__(self, environment: control.Environment, *, barrier: bool = True) -> None:
        physics = environment.physics
        if not isinstance(physics, PatrolPhysics):
            raise InputError("ShieldedEnvironment needs an environment made by patrolnav's load")
        self._environment = environment
        problem = environment.task.problem
        guarded = shield_scenario(problem.scenario)
        if guarded.control != problem.scenario.control:
            problem = validated_problem(guarded)
        self.shield: Shield = shield_of(problem, barrier=barrier, scene=physics.scene)
        self.decimation = control_decimation(problem, physics.model.ptr)
        self._calls = 0
        self._command = np.zeros(2)

    def reset(self) -> Any:
        """Reset the environment and the shield (the robot starts at rest)."""
        self.shield.reset()
        self._calls = 0
        self._command = np.zeros(2)
        return self._environment.reset()

    def step(self, action: np.ndarray) -> Any:
        """Step with the shield's answer to ``action`` (rad/s; held between control steps)."""
        if self._calls % self.decimation == 0:
            physics = self._environment.physics
            x, y = physics.control_point()
            wheels = physics.wheel_speeds()
            state = (float(x), float(y), physics.heading(), float(wheels[0]), float(wheels[1]))
            self._command = self.shield(state, np.asarray(action, dtype=float).tolist())
        self._calls += 1
        return self._environment.step(self._command)

    def __getattr__(self, name: str) -> Any:
        """Everything else is the environment's (physics, task, specs)."""
        return getattr(self._environment, name)
