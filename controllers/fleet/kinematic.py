"""A fleet in the kinematic model: every robot's controlled point, sampled at the control rate.

Each robot ``j`` runs the paper's sampled controller chain among moving obstacles
(:class:`~controllers.robots.moving_controller.MovingPatrolController`, without the
physical robot's governor) on its :class:`~controllers.fleet.field.FleetField`; at each
control step (period ``dt``), in the robots' order and all from the same state:

(:class:`~controllers.fleet.controller.FleetController`)

1. the shared path's phases, each robot's slot error and speed factor
   (:mod:`controllers.fleet.phase`);
2. each robot's field gets the others' points and their velocities of the last step;
3. each robot's command ``u_j``; then every point moves ``P_j += u_j dt`` (the virtual
   integrator (4) under a zero-order hold, exact for it).

An entry is a point inside another robot's disc (``|P_j - P_k| < rho_jk``) or inside a
``W_i`` (checked at every step). Units: m, s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.fleet.controller import FleetController
from controllers.fleet.members import Fleet

CONTROL_RATE_HZ = 100.0
"""The kinematic fleet's control rate (the MuJoCo fleet runs at the scenario's)."""


@dataclass(frozen=True)
class FleetTrace:
    """A fleet run's samples (one per control step, and the end).

    Attributes:
      names: the robots' names ``(N,)``.
      t: ``(K,)`` s.
      positions: ``(K, N, 2)`` the controlled points (m).
      factors: ``(K, N)`` the spacing term's patrol-speed factors (1: off the shared path).
      radii: ``(N, N)`` the pairs' discs ``rho_jk`` (m).
    """

    names: tuple[str, ...]
    t: np.ndarray
    positions: np.ndarray
    factors: np.ndarray
    radii: np.ndarray


def run_fleet_kinematic(
    fleet: Fleet,
    *,
    duration: float | None = None,
    rate_hz: float = CONTROL_RATE_HZ,
    feed_forward: bool = True,
    stopped: tuple[int, ...] = (),
    passing: bool = True,
) -> FleetTrace:
    """Simulate the fleet's points (module docstring); ``stopped``: robots held still.

    A stopped robot does not move (a robot that broke down in the way); the others see it.
    ``feed_forward=False`` / ``passing=False``: the negative controls of the discs' ``dh/dt``
    and of the keep-right turn.
    """
    duration = fleet.scenario.duration_s if duration is None else duration
    dt = 1.0 / rate_hz
    steps = math.ceil(duration * rate_hz - 1e-9)
    commander = FleetController(fleet, dt, feed_forward=feed_forward, passing=passing)
    n = fleet.size
    positions = np.zeros((steps + 1, n, 2))
    factors = np.ones((steps + 1, n))
    here = fleet.starts()
    positions[0] = here
    moving = np.array([j not in stopped for j in range(n)])
    for k in range(steps):
        commands = commander.virtual_commands(here, k * dt)
        here = here + np.where(moving[:, None], commands, 0.0) * dt
        positions[k + 1] = here
        factors[k] = commander.factors
    factors[steps] = factors[steps - 1] if steps else 1.0
    t = np.arange(steps + 1) * dt
    return FleetTrace(fleet.names, t, positions, factors, fleet.radii())
