"""Random valid scenarios, for robustness tests (and anyone stress-testing a controller).

A path from a small family (circle, axis-aligned ellipse, superellipse
``(x/a)^4 + (y/b)^4 = 1``, all with rational coefficients), one to five
random elliptical obstacles that keep Assumption 1 with a clearance (checked
on the path's own parametrisation, independently of the validation code), and
a start outside every obstacle, away from the singular set at the origin.
``random_scenario(seed)`` is deterministic in ``seed``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from fractions import Fraction

import numpy as np

from controllers.geometry.obstacles import Ellipse
from controllers.scenario.config import (
    ControlConfig,
    ObstacleConfig,
    PathConfig,
    Scenario,
    StartConfig,
)

PATH_CLEARANCE = 0.35
"""Every obstacle stays at least this far (C-space distance) from the path."""


def _rational(value: float, denominator: int = 20) -> Fraction:
    return Fraction(round(value * denominator), denominator)


Curve = Callable[[np.ndarray], np.ndarray]
"""A parametrisation ``t (N,) -> (N, 2)`` of a closed curve, ``t`` in ``[0, 2 pi)``."""


def _path(rng: np.random.Generator) -> tuple[str, Curve]:
    """An expression and a parametrisation ``t -> (N, 2)`` of its real curve."""
    kind = rng.choice(["circle", "ellipse", "superellipse"])
    a = _rational(rng.uniform(0.8, 2.0))
    b = a if kind == "circle" else _rational(rng.uniform(0.8, 2.0))
    if kind == "superellipse":
        text = f"(x/{float(a)})^4 + (y/{float(b)})^4 - 1"

        def superellipse(t: np.ndarray) -> np.ndarray:
            c, s = np.cos(t), np.sin(t)
            return np.stack(
                [
                    float(a) * np.sign(c) * np.sqrt(np.abs(c)),
                    float(b) * np.sign(s) * np.sqrt(np.abs(s)),
                ],
                axis=-1,
            )

        return text, superellipse
    text = f"x^2/{float(a * a)} + y^2/{float(b * b)} - 1"

    def ellipse(t: np.ndarray) -> np.ndarray:
        return np.stack([float(a) * np.cos(t), float(b) * np.sin(t)], axis=-1)

    return text, ellipse


def random_scenario(seed: int, *, duration_s: float = 5.0) -> Scenario:
    """A random scenario that satisfies Assumption 1 (deterministic in ``seed``)."""
    rng = np.random.default_rng(seed)
    text, curve = _path(rng)
    samples = curve(np.linspace(0, 2 * np.pi, 2000, endpoint=False))
    radius = float(np.max(np.linalg.norm(samples, axis=1)))
    start_angle = rng.uniform(0, 2 * np.pi)
    start_radius = rng.uniform(radius + 1.5, radius + 3.5)
    start = np.array([math.cos(start_angle), math.sin(start_angle)]) * start_radius
    obstacles: list[tuple[ObstacleConfig, Ellipse]] = []
    for _ in range(200):
        if len(obstacles) >= int(rng.integers(1, 6)):
            break
        angle = rng.uniform(0, 2 * np.pi)
        distance = rng.uniform(radius + 1.0, radius + 4.0)
        center = np.array([math.cos(angle), math.sin(angle)]) * distance
        semi = (float(rng.uniform(0.4, 1.0)), float(rng.uniform(0.4, 1.0)))
        tilt = float(rng.uniform(0, 180))
        candidate = Ellipse.from_axes(
            "c", (float(center[0]), float(center[1])), semi, math.radians(tilt)
        )
        clear_of_path = np.min(candidate.distance(samples)) > PATH_CLEARANCE
        clear_of_start = float(candidate.distance(start[None, :])[0]) > 0.3
        clear_of_others = all(
            float(np.min(candidate.distance(other.boundary(128)))) > 0.3 for _, other in obstacles
        )
        if clear_of_path and clear_of_start and clear_of_others:
            config = ObstacleConfig(
                name=f"R{len(obstacles) + 1}",
                center=(round(float(center[0]), 3), round(float(center[1]), 3)),
                semi_axes=(round(semi[0], 3), round(semi[1], 3)),
                angle_deg=round(tilt, 2),
            )
            obstacles.append((config, candidate))
    return Scenario(
        name=f"random-{seed}",
        description=f"random scenario {seed}: {text} = 0 with {len(obstacles)} obstacles",
        path=PathConfig(expressions=(text,), variables=("x", "y")),
        obstacles=tuple(config for config, _ in obstacles),
        start=StartConfig(x=round(float(start[0]), 3), y=round(float(start[1]), 3)),
        control=ControlConfig(
            u_p=float(rng.choice([0.5, 1.0, -1.0])), delta=float(rng.choice([0.5, 1.0, 2.0]))
        ),
        duration_s=duration_s,
    )
