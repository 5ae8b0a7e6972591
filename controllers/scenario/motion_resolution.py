"""The motions of a scenario's obstacles, resolved: one :class:`MovingEllipse` per obstacle.

A scenario with no ``motion`` table resolves to no motions at all (every consumer then
takes the static code paths, unchanged). In a scenario with one, every obstacle gets a
:class:`~controllers.geometry.moving_obstacles.MovingEllipse`; a static one has the
zero velocity (``c(t) = c0 + 0 t = c0`` exactly). ``circle`` and ``polyline`` motions
place the obstacle's centre at ``t = 0`` themselves: a ``center`` key, or the centre of
a polynomial ``w``, must agree with it. Errors name the key.
"""

from __future__ import annotations

import math
from dataclasses import replace

from controllers.geometry.motions import Motion, motion_from
from controllers.geometry.moving_obstacles import MovingEllipse
from controllers.geometry.obstacles import Ellipse
from controllers.scenario.config import MotionConfig, ObstacleConfig, Scenario
from controllers.support.errors import InputError

PLACED = ("circle", "polyline")
"""Motions that place the obstacle's centre at ``t = 0``."""

CENTER_TOLERANCE = 1e-6
"""How far (m) a given centre may be from where a ``circle`` or ``polyline`` motion starts."""


def has_motion(scenario: Scenario) -> bool:
    """Whether an obstacle of the scenario moves."""
    return any(obstacle.motion is not None for obstacle in scenario.obstacles)


def config_motion(config: MotionConfig, origin: tuple[float, float] | None) -> Motion:
    """The motion of a ``motion`` table (``origin``: the obstacle's centre at ``t = 0``)."""
    return motion_from(
        config.kind,
        origin,
        velocity=config.velocity,
        center=config.center,
        radius=config.radius,
        period_s=config.period_s,
        phase_deg=config.phase_deg,
        waypoints=config.waypoints,
        speed=config.speed,
        rate_deg_s=config.rate_deg_s,
    )


def placed_config(config: ObstacleConfig) -> ObstacleConfig:
    """The obstacle with its ``center`` set where a ``circle`` or ``polyline`` motion starts.

    Raises:
      InputError: the motion is malformed, or a given centre is not where it starts.
    """
    if config.motion is None or config.motion.kind not in PLACED:
        return config
    start = config_motion(config.motion, None).center_at(0.0)
    if config.w is not None:
        return config  # checked against the ellipse's centre in obstacle_motion
    if config.center is not None:
        gap = math.hypot(config.center[0] - start[0], config.center[1] - start[1])
        if gap > CENTER_TOLERANCE:
            raise InputError(
                f"center: a {config.motion.kind!r} motion places the centre at "
                f"({start[0]:.6g}, {start[1]:.6g}) at t = 0 (omit center), got "
                f"({config.center[0]:.6g}, {config.center[1]:.6g})"
            )
    return replace(config, center=start)


def obstacle_motion(config: ObstacleConfig, ellipse: Ellipse) -> MovingEllipse:
    """The C-space ellipse ``ellipse`` (at ``t = 0``) with its motion (none: standing still)."""
    if config.motion is None:
        return MovingEllipse(ellipse, Motion("linear", origin=ellipse.center))
    motion = config_motion(config.motion, ellipse.center)
    start = motion.center_at(0.0)
    gap = math.hypot(ellipse.center[0] - start[0], ellipse.center[1] - start[1])
    if gap > CENTER_TOLERANCE:
        raise InputError(
            f"w: a {config.motion.kind!r} motion starts at ({start[0]:.6g}, {start[1]:.6g}), "
            f"the ellipse w's centre is ({ellipse.center[0]:.6g}, {ellipse.center[1]:.6g})"
        )
    return MovingEllipse(ellipse, motion)
