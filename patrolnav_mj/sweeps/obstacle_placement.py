"""Place a run's generated obstacles by rejection, counted against the probe's budget.

:func:`_place_obstacles` draws each obstacle of the ``[obstacles]`` generator
(:func:`draw` for its random keys) until one lies at least ``path_clearance`` from the
base scenario's certified path samples, :data:`START_CLEARANCE` from the start and
:data:`OBSTACLE_GAP` from the others (:func:`_clear_of`, exact distances only where
the bounds cannot decide); every attempt is spent on an :class:`_Attempts` counter, so
:func:`patrolnav_mj.sweeps.expand.probe_placement` bounds its work in attempts. Used by
:mod:`patrolnav_mj.sweeps.expand`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from controllers.geometry.obstacles import Ellipse
from controllers.scenario.config import MotionConfig, ObstacleConfig, Scenario
from patrolnav_mj.sweeps.spec_types import Distribution, ObstacleAxes

START_CLEARANCE = 0.3
"""A generated obstacle keeps at least this far (m, C-space) from the start."""

OBSTACLE_GAP = 0.3
"""Generated obstacles keep at least this far (m) from each other."""


class _BudgetSpentError(Exception):
    """The probe's attempts are spent."""


class _Attempts:
    """Counts placement attempts against a budget (``None``: unbounded)."""

    def __init__(self, budget: int | None) -> None:
        self.budget = budget
        self.used = 0

    def spend(self) -> None:
        self.used += 1
        if self.budget is not None and self.used > self.budget:
            self.used = self.budget
            raise _BudgetSpentError


def draw(distribution: Distribution, rng: np.random.Generator) -> Any:
    """One value of a distribution (a Python scalar)."""
    kind, values = distribution.kind, distribution.values
    if kind == "choice":
        return values[int(rng.integers(len(values)))]
    low, high = values
    if kind == "uniform":
        return float(rng.uniform(low, high))
    if kind == "loguniform":
        return float(math.exp(rng.uniform(math.log(low), math.log(high))))
    if kind == "normal":
        return float(rng.normal(low, high))
    return int(rng.integers(low, high + 1))  # integers, inclusive


def _place_obstacles(
    scenario: Scenario,
    path_samples: np.ndarray,
    count: int,
    generator: ObstacleAxes,
    chosen: dict[str, Any],
    rng: np.random.Generator,
    counter: _Attempts,
) -> tuple[list[ObstacleConfig], str, dict[str, Any]]:
    """``count`` obstacles by rejection; ``(configs, error, the first one's drawn values)``.

    Each attempt is counted on ``counter`` (the probe's budget). The checks are those of
    the eager expansion, decision for decision; only the cheap ones come first and the
    exact distances are computed where they can decide (:func:`_clear_of`).
    """
    start = np.array([[scenario.start.x, scenario.start.y]])
    placed: list[tuple[ObstacleConfig, np.ndarray]] = []
    values = generator.values
    drawn: dict[str, Any] = {}
    for number in range(count):
        for _attempt in range(generator.attempts):
            counter.spend()
            sample = {
                key: draw(value, rng)
                if isinstance(value, Distribution)
                else chosen[f"obstacles.{key}"]
                for key, value in values.items()
                if key != "count"
            }
            semi_major = float(sample["semi_major"])
            semi_minor = float(sample.get("semi_minor", semi_major))
            semi_minor = min(semi_minor, semi_major)
            distance = float(sample["distance"])
            bearing = math.radians(float(sample.get("bearing_deg", rng.uniform(0, 360))))
            angle = float(sample.get("angle_deg", 0.0))
            center = (
                round(distance * math.cos(bearing), 6),
                round(distance * math.sin(bearing), 6),
            )
            axes = (round(semi_major, 6), round(semi_minor, 6))
            candidate = Ellipse.from_axes("c", center, axes, math.radians(angle))
            if not _clear_of(candidate, axes, start, START_CLEARANCE):
                continue
            if len(path_samples) and not _clear_of(
                candidate, axes, path_samples, generator.path_clearance
            ):
                continue
            if any(not _clear_of(candidate, axes, edge, OBSTACLE_GAP) for _, edge in placed):
                continue
            config = ObstacleConfig(
                name=f"G{number + 1}",
                center=center,
                semi_axes=axes,
                angle_deg=round(angle, 4),
                space=generator.space,
                motion=_motion(sample, bearing),
            )
            placed.append((config, candidate.boundary(128)))
            if number == 0:
                drawn = {
                    f"obstacles.{key}": float(value)
                    for key, value in sample.items()
                    if isinstance(values[key], Distribution)
                }
            break
        else:
            return (
                [c for c, _ in placed],
                f"could not place generated obstacle {number + 1} of {count} in "
                f"{generator.attempts} attempts (clear of the path, the start and the others)",
                drawn,
            )
    return [c for c, _ in placed], "", drawn


def _motion(sample: dict[str, Any], bearing: float) -> MotionConfig | None:
    """A generated obstacle's motion, ``None`` without a speed or at speed 0.

    ``speed`` (m/s) towards ``heading_deg`` (default: the origin, ``bearing + 180``
    degrees).
    """
    speed = float(sample.get("speed", 0.0))
    if speed <= 0.0:
        return None
    heading = sample.get("heading_deg")
    toward = math.radians(float(heading)) if heading is not None else bearing + math.pi
    velocity = (round(speed * math.cos(toward), 6), round(speed * math.sin(toward), 6))
    return MotionConfig(kind="linear", velocity=velocity)


_BOUND_SLACK = 1e-9
"""Relative and absolute slack (m) of the distance bounds of :func:`_clear_of`."""


def _clear_of(
    candidate: Ellipse, axes: tuple[float, float], points: np.ndarray, clearance: float
) -> bool:
    """``min(candidate.distance(points)) > clearance``, computed where it can decide.

    The signed distance from a point at ``r`` from the centre to an ellipse of semi-axes
    ``a >= b`` lies in ``[r - a, r - b]`` (every boundary point is within ``a`` of the
    centre, and the boundary point on the ray to the point is at least ``b`` from it). So
    only the points whose lower bound is at most the least upper bound can hold the
    minimum; the exact distance (the same elementwise computation) is taken on those
    alone, and not at all when the bounds decide: the least lower bound clears
    ``clearance``, or the least upper bound does not. The bounds get a slack of ``1e-9``
    (relative and absolute), far above the distance's rounding (checked against the
    eager expansion on 1 300 runs: the same decisions).
    """
    a = max(axes) * (1 + _BOUND_SLACK) + _BOUND_SLACK
    b = min(axes) * (1 - _BOUND_SLACK) - _BOUND_SLACK
    radii = np.hypot(points[:, 0] - candidate.center[0], points[:, 1] - candidate.center[1])
    nearest = float(radii.min())
    if nearest - a > clearance:
        return True
    if nearest - b < clearance:
        return False
    candidates = points[radii - a <= nearest - b]
    return bool(np.min(candidate.distance(candidates)) > clearance)
