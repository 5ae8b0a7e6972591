"""Generated families of scenes built to break the switching law.

:func:`sliding_trap_family` puts an obstacle between the start and the path,
with the start on (or just beside) the symmetry axis that the obstacle and
the path share: there the switching curve ``phi = 0`` runs along the axis,
the paper's rule (14) slides along it, and ``F0`` carries the sliding motion
into the obstacle (issue: the README's own example). Circle and ellipse
paths, two obstacle sizes, both patrol directions, starts on the axis and
1 cm beside it, axes along x and y. Every scene satisfies Assumption 1 and
starts outside the robust rule's safety buffer; the family is deterministic.
"""

from __future__ import annotations

import itertools
import math

from controllers.scenario.config import (
    ControlConfig,
    ObstacleConfig,
    PathConfig,
    Scenario,
    StartConfig,
)

PATHS = (
    ("circle", "x^2 + y^2 - 1", 1.0, 1.0),
    ("ellipse", "x^2/4 + y^2 - 1", 2.0, 1.0),
    ("wide-ellipse", "x^2/9 + y^2/4 - 1", 3.0, 2.0),
)
"""``(label, p, semi-axis along x, semi-axis along y)``."""

SIZES = ((0.5, 0.9), (0.8, 1.6))
"""Obstacle semi-axes ``(radial, tangential)`` (m)."""

GAP_TO_PATH = 0.6
"""Distance (m) from the path to the obstacle's near side, along the axis."""

START_GAP = 0.25
"""Distance (m) from the obstacle's far side to the start, along the axis."""


def sliding_trap_family(duration_s: float = 20.0) -> list[Scenario]:
    """48 scenes: 3 paths x 2 axes x 2 sizes x 2 start offsets x 2 patrol directions."""
    scenes = []
    for (label, expression, ax, ay), axis, (radial, tangential), offset, u_p in itertools.product(
        PATHS, ("x", "y"), SIZES, (0.0, 0.01), (1.0, -1.0)
    ):
        reach = ax if axis == "x" else ay
        center_distance = reach + GAP_TO_PATH + radial
        start_distance = center_distance + radial + START_GAP
        if axis == "x":
            center = (center_distance, 0.0)
            semi_axes = (radial, tangential)
            start = (start_distance, offset)
        else:
            center = (0.0, center_distance)
            semi_axes = (tangential, radial)
            start = (offset, start_distance)
        name = f"trap-{label}-{axis}-r{radial:g}-off{offset * 100:g}cm-{'ccw' if u_p > 0 else 'cw'}"
        scenes.append(
            Scenario(
                name=name,
                description="sliding trap: obstacle between the start and the path, on an axis",
                path=PathConfig(expressions=(expression,)),
                obstacles=(
                    ObstacleConfig(name="W1", center=center, semi_axes=semi_axes, angle_deg=0.0),
                ),
                start=StartConfig(x=start[0], y=start[1]),
                control=ControlConfig(u_p=u_p),
                duration_s=duration_s,
            )
        )
    return scenes


def start_angle(scene: Scenario) -> float:
    """The polar angle (rad) of a scene's start (for tables)."""
    return math.atan2(scene.start.y, scene.start.x)


def pocket_family(count: int = 30, seed: int = 7, duration_s: float = 20.0) -> list[Scenario]:
    """Three-wall pockets, the robot starting inside (found by an adversarial probe).

    A back wall between the start and the circle path and two side walls, tilted
    up to 15 degrees, leave a concave pocket whose corners the robust rule's first
    version ran into in MuJoCo (the kinematic runs collapsed there). Random
    (``numpy.random.default_rng(seed)``): back wall at ``x`` in [2.2, 2.6], pocket
    half-height in [0.4, 0.7], side-wall half-length in [0.6, 1.0]; the start inside
    with a random heading; ``u_p`` in {1, -1, 5}.
    """
    import numpy as np

    rng = np.random.default_rng(seed)
    scenes = []
    for index in range(count):
        back = float(rng.uniform(2.2, 2.6))
        half = float(rng.uniform(0.4, 0.7))
        length = float(rng.uniform(0.6, 1.0))
        side_x = back + 0.35 + 0.8 * length
        walls = (
            ObstacleConfig(name="Back", center=(back, 0.0), semi_axes=(0.35, half + 0.3)),
            ObstacleConfig(
                name="Top",
                center=(side_x, half + 0.3),
                semi_axes=(length, 0.3),
                angle_deg=float(rng.uniform(-15, 15)),
            ),
            ObstacleConfig(
                name="Bot",
                center=(side_x, -half - 0.3),
                semi_axes=(length, 0.3),
                angle_deg=float(rng.uniform(-15, 15)),
            ),
        )
        start = StartConfig(
            x=round(back + 0.35 + float(rng.uniform(0.2, 0.8)), 3),
            y=round(float(rng.uniform(-0.3, 0.3)) * half, 3),
            theta_deg=round(float(rng.uniform(-180, 180)), 1),
        )
        u_p = float(rng.choice([1.0, -1.0, 5.0]))
        scenes.append(
            Scenario(
                name=f"pocket-{index}",
                description="three-wall pocket around the start (adversarial family)",
                path=PathConfig(expressions=("x^2 + y^2 - 1",)),
                obstacles=walls,
                start=start,
                control=ControlConfig(u_p=u_p),
                duration_s=duration_s,
            )
        )
    return scenes
