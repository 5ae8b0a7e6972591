"""What a run says about moving obstacles: ``w_i(x(t), t)``, the clearance, the closest approach.

Used by the kinematic metrics and the MuJoCo rollout metrics when a scene has a moving
obstacle (:attr:`controllers.scenario.resolved.ResolvedScenario.moving`); static scenes
never call it. Units: m, s.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from controllers.geometry.moving_obstacles import MovingEllipse
from controllers.geometry.obstacles import outside_distance

APPROACH_SAMPLES = 4000
"""At most this many samples of a run enter the distance computation (evenly spaced,
plus the sample of the smallest ``w`` of each obstacle)."""

NEAR_MARGIN = 1e-6
"""Of those samples, the exact distance is computed only where the cheap lower bound
(:meth:`~controllers.geometry.moving_obstacles.MovingEllipse.distance_bounds_along`) is
within this (m) of the smallest upper bound: every other sample is farther by more than
the distance computation's error, so the smallest distance and its sample are the same
(``tests/test_moving_metrics_bounds.py`` compares with every sample computed)."""


@dataclass(frozen=True)
class Approach:
    """The closest approach of the controlled point to one moving ``W_i``.

    Attributes:
      obstacle: its name.
      distance_m: the smallest Euclidean distance to ``W_i(t)`` over the samples (m).
      t_s: when (s).
    """

    obstacle: str
    distance_m: float
    t_s: float

    def to_dict(self) -> dict[str, object]:
        """The JSON-ready record."""
        return {"obstacle": self.obstacle, "distance_m": self.distance_m, "t_s": self.t_s}


def moving_w_values(
    motions: Sequence[MovingEllipse], times: np.ndarray, positions: np.ndarray
) -> np.ndarray:
    """``w_i(x_k, t_k)`` -> ``(K, M)`` (K obstacles, M samples)."""
    return np.array([m.w_along(times, positions) for m in motions]).reshape(len(motions), -1)


def _subsample(count: int, extra: Sequence[int]) -> np.ndarray:
    step = max(1, count // APPROACH_SAMPLES)
    return np.unique(np.concatenate([np.arange(0, count, step), np.asarray(extra, int)]))


def moving_clearance(
    motions: Sequence[MovingEllipse],
    times: np.ndarray,
    positions: np.ndarray,
    values: np.ndarray | None = None,
) -> tuple[float | None, float | None, tuple[Approach, ...]]:
    """``(min distance to any W_i(t), min w_i, closest approach of each moving W_i)``."""
    if not motions or len(times) == 0:
        return None, None, ()
    if values is None:
        values = moving_w_values(motions, times, positions)
    index = _subsample(len(times), [int(np.argmin(row)) for row in values])
    sampled_t, sampled_x = times[index], positions[index]
    nears = [_near(motion, sampled_t, sampled_x) for motion in motions]
    rows = _distances(motions, sampled_t, sampled_x, nears)
    nearest = np.inf
    approaches = []
    for motion, near, row in zip(motions, nears, rows, strict=True):
        k = int(np.argmin(row))
        nearest = float(np.minimum(nearest, row[k]))  # NaN stays NaN, as numpy's min
        if motion.moves:
            approaches.append(Approach(motion.name, float(row[k]), float(sampled_t[near][k])))
    return nearest, float(values.min()), tuple(approaches)


def _distances(
    motions: Sequence[MovingEllipse],
    times: np.ndarray,
    points: np.ndarray,
    nears: list[np.ndarray],
) -> list[np.ndarray]:
    """``distance_along`` of each motion at its samples ``nears[i]``, bit for bit.

    The obstacles whose samples are all outside share one bisection
    (:func:`~controllers.geometry.obstacles.outside_distance` is elementwise); the others
    take their own :meth:`~controllers.geometry.moving_obstacles.MovingEllipse.distance_along`.
    """
    rows: list[np.ndarray | None] = [None] * len(motions)
    shared: list[tuple[int, np.ndarray, np.ndarray, float, float]] = []
    for i, (motion, near) in enumerate(zip(motions, nears, strict=True)):
        u, v, outside, (a, b) = motion.frame_along(times[near], points[near])
        if outside.all():
            shared.append((i, u, v, a, b))
        else:
            rows[i] = motion.distance_along(times[near], points[near])
    if shared:
        together = np.split(
            outside_distance(
                np.concatenate([s[1] for s in shared]),
                np.concatenate([s[2] for s in shared]),
                np.concatenate([np.full(len(s[1]), s[3]) for s in shared]),
                np.concatenate([np.full(len(s[1]), s[4]) for s in shared]),
            ),
            np.cumsum([len(s[1]) for s in shared]),
        )
        for (i, *_), row in zip(shared, together, strict=False):
            rows[i] = row
    return [row if row is not None else np.empty(0) for row in rows]


def _near(motion: MovingEllipse, times: np.ndarray, points: np.ndarray) -> np.ndarray:
    """The samples that may hold the smallest distance (:data:`NEAR_MARGIN`), in order."""
    lower, upper = motion.distance_bounds_along(times, points, NEAR_MARGIN)
    if not (np.isfinite(lower).all() and np.isfinite(upper).all()):
        return np.arange(len(times))  # a non-finite sample: every one, as before
    return np.flatnonzero(lower <= upper.min() + NEAR_MARGIN)
