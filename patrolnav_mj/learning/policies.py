"""Reference policies of the Gymnasium environment: the paper's law, straight-to-path, random.

Each is ``policy(observation) -> action`` (a normalised ``(2,)`` ``float32`` action of
``action_mode="wheels"``) for one :class:`~patrolnav_mj.learning.gym_env.PatrolEnv`;
the first two read the environment's state (``env.state()``: the exact pose and
wheel speeds, which the observation holds clipped) and follow its resets.

* :class:`PaperLawPolicy`: the paper's sampled controller with the scenario's rule
  (:func:`patrolnav_mj.mujoco.controller_setup.python_controller`, with the robust
  rule's braking governor at the environment's control period);
* :class:`StraightToPathPolicy`: drive ``P`` straight at the nearest point of the path
  and stop there (reaches the path, never patrols);
* :class:`RandomPolicy`: a random joystick, uniform actions held for ``hold`` steps;
* :class:`ObstacleSeekingPolicy`: the adversary: ``P`` driven at the nearest obstacle's
  centre at full speed (what a shield must stop).

:func:`evaluate` runs a policy for a number of seeded episodes and counts returns,
contacts and entries.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import numpy as np

from controllers.robots.differential_drive import DifferentialDrive, PatrolController
from controllers.support.errors import InputError
from patrolnav_mj.learning.gym_env import PatrolEnv
from patrolnav_mj.mujoco.controller_setup import python_cap, python_controller


def _normalised(env: PatrolEnv, left: float, right: float) -> np.ndarray:
    unit = env.wheel_unit
    return np.clip(np.array([left / unit, right / unit], np.float32), -1.0, 1.0)


def _wheels_mode(env: PatrolEnv) -> None:
    if env.action_mode != "wheels":
        raise InputError("the reference policies need action_mode='wheels'")


class PaperLawPolicy:
    """The paper's law as a policy (the module docstring)."""

    def __init__(self, env: PatrolEnv) -> None:
        _wheels_mode(env)
        self.env = env
        self._episode = -2
        self._key: object = None
        self.controller: PatrolController | None = None

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        """The law's wheel command for the environment's current state, normalised."""
        env = self.env
        if env.scene.key != self._key or self.controller is None:
            self.controller = python_controller(env.problem, env.scene.scene)
            self._key = env.scene.key
        if env.episode != self._episode:
            self.controller.reset()
            self._episode = env.episode
        x, y, theta, wl, wr = env.state()
        left, right, _ = self.controller.wheel_command(x, y, theta, (wl, wr))
        return _normalised(env, left, right)


class StraightToPathPolicy:
    """Head ``P`` straight at the nearest path point at up to the command cap; stop on it.

    Args:
      env: the environment.
      gain: the approach rate (1/s): the commanded speed is ``gain`` times the distance.
    """

    def __init__(self, env: PatrolEnv, gain: float = 2.0) -> None:
        _wheels_mode(env)
        if not (math.isfinite(gain) and gain > 0):
            raise InputError(f"gain must be a positive number (got {gain!r})")
        self.env = env
        self.gain = gain

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        """The wheel command towards the path's nearest point, normalised."""
        env = self.env
        problem = env.problem
        x, y, theta, _, _ = env.state()
        foot = problem.geometry.project(np.array([[x, y]]))[0]
        ux, uy = self.gain * (foot[0] - x), self.gain * (foot[1] - y)
        if not (math.isfinite(ux) and math.isfinite(uy)):
            return np.zeros(2, np.float32)
        speed = math.hypot(ux, uy)
        cap = python_cap(problem)
        if speed > cap:
            ux, uy = ux * cap / speed, uy * cap / speed
        robot = problem.scenario.robot
        drive = DifferentialDrive(robot.wheel_radius, robot.track_width, robot.max_wheel_speed)
        left, right = drive.command_wheels(ux, uy, theta, robot.offset)
        return _normalised(env, left, right)


class RandomPolicy:
    """Uniform random actions in ``[-1, 1]^2``, each held for ``hold`` steps (a joystick).

    Args:
      seed: the generator's seed (the same seed, the same actions).
      hold: environment steps each action is held (``1``: a fresh action every step).
    """

    def __init__(self, seed: int, hold: int = 10) -> None:
        if isinstance(hold, bool) or not isinstance(hold, int) or hold < 1:
            raise InputError(f"hold must be a positive integer, not {hold!r}")
        self.rng = np.random.default_rng(seed)
        self.hold = hold
        self._count = 0
        self._action = np.zeros(2, np.float32)

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        """The current random action."""
        if self._count % self.hold == 0:
            self._action = self.rng.uniform(-1.0, 1.0, 2).astype(np.float32)
        self._count += 1
        return self._action


class ObstacleSeekingPolicy:
    """Drive ``P`` straight at the nearest ``W_i``'s centre at ``speed`` m/s (the adversary).

    Args:
      env: the environment.
      speed: the commanded speed of ``P`` (m/s; the wheels saturate beyond the robot's).
    """

    def __init__(self, env: PatrolEnv, speed: float = 2.0) -> None:
        _wheels_mode(env)
        self.env = env
        self.speed = speed

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        """The wheel command at the nearest obstacle, normalised (zero without obstacles)."""
        env = self.env
        x, y, theta, _, _ = env.state()
        obstacles = env.features.obstacles
        if not obstacles:
            return np.zeros(2, np.float32)
        target = min(obstacles, key=lambda o: math.hypot(o.center[0] - x, o.center[1] - y))
        dx, dy = target.center[0] - x, target.center[1] - y
        norm = math.hypot(dx, dy) or 1.0
        robot = env.problem.scenario.robot
        drive = DifferentialDrive(robot.wheel_radius, robot.track_width, robot.max_wheel_speed)
        left, right = drive.command_wheels(
            self.speed * dx / norm, self.speed * dy / norm, theta, robot.offset
        )
        return _normalised(env, left, right)


@dataclass
class EpisodeStats:
    """What :func:`evaluate` counts over its episodes.

    Attributes:
      episodes: how many ran.
      returns: each episode's return (sum of rewards).
      unsafe_episodes: episodes with at least one contact or entry into a ``W_i``.
      contact_episodes, entry_episodes: episodes with a contact, with an entry.
      contact_steps, entry_steps: steps ending in a contact, inside a ``W_i``.
      steps: environment steps in all; braking_steps: steps the shield braked.
    """

    episodes: int = 0
    returns: list[float] = field(default_factory=list)
    unsafe_episodes: int = 0
    contact_episodes: int = 0
    entry_episodes: int = 0
    contact_steps: int = 0
    entry_steps: int = 0
    steps: int = 0
    braking_steps: int = 0

    @property
    def mean_return(self) -> float:
        """The mean return (NaN without episodes)."""
        return float(np.mean(self.returns)) if self.returns else math.nan


def evaluate(
    env: PatrolEnv,
    policy_of: Callable[[int], Callable[[np.ndarray], np.ndarray]],
    seeds: Iterable[int],
) -> EpisodeStats:
    """Run one episode per seed (``env.reset(seed=s)``, then ``policy_of(s)``) and count."""
    stats = EpisodeStats()
    for seed in seeds:
        observation, _ = env.reset(seed=seed)
        policy = policy_of(seed)
        total = 0.0
        contact = entered = False
        while True:
            observation, reward, terminated, truncated, info = env.step(policy(observation))
            total += float(reward)
            stats.steps += 1
            stats.contact_steps += bool(info["contact"])
            stats.entry_steps += bool(info["entered"])
            stats.braking_steps += bool(info["shield_braking"])
            contact = contact or bool(info["contact"])
            entered = entered or bool(info["entered"])
            if terminated or truncated:
                break
        stats.episodes += 1
        stats.returns.append(total)
        stats.contact_episodes += contact
        stats.entry_episodes += entered
        stats.unsafe_episodes += contact or entered
    return stats
