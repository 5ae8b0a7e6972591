"""Distance to the path ``V = {p = 0}`` and its tangent direction, for metrics.

The distance is measured to the foot found by Newton's projection
``x <- x - p grad p / |grad p|^2`` (quadratically convergent onto ``V`` from
nearby points; for the circle it lands on the radial foot, so the distance is
exactly ``|r - 1|``).
"""

from __future__ import annotations

import math

import numpy as np

from controllers.algebra.path_synthesis import PathSynthesis
from controllers.algebra.programs import CompiledArray

_NEWTON_STEPS = 30


class PathGeometry:
    """Numeric geometry of a planar path ``p(x, y) = 0`` (``s = 1``, ``n = 2``).

    ``synthesis``: Algorithm 1's, or a star-shaped path's (the same ``p`` and ``g`` the
    closed loop uses).
    """

    def __init__(self, synthesis: PathSynthesis) -> None:
        self._p = CompiledArray(synthesis.p[0], synthesis.variables)
        self._grad = self._p.jacobian()
        self._g = CompiledArray(list(synthesis.g[:, 0]), synthesis.variables)

    def p(self, points: np.ndarray) -> np.ndarray:
        """``p`` at points ``(N, 2)`` -> ``(N,)``."""
        return self._p(np.atleast_2d(points))

    def first_order_distance(self, x: float, y: float) -> float:
        """``|p| / |grad p|`` at one point (scalar fast path; ``inf`` where ``grad p = 0``)."""
        value = self._p.scalar(x, y)[0]
        gx, gy = self._grad.scalar(x, y)
        norm = math.hypot(gx, gy)
        return abs(value) / norm if norm > 0 else math.inf

    def gradient(self, points: np.ndarray) -> np.ndarray:
        """``grad p`` at points ``(N, 2)`` -> ``(N, 2)``."""
        return self._grad(np.atleast_2d(points))

    def project(self, points: np.ndarray) -> np.ndarray:
        """Newton feet on ``V`` of points ``(N, 2)`` -> ``(N, 2)`` (NaN where ``grad p = 0``)."""
        x = np.array(np.atleast_2d(points), dtype=float)
        for _ in range(_NEWTON_STEPS):
            value = self._p(x)
            gradient = self._grad(x)
            norm2 = np.sum(gradient**2, axis=1)
            with np.errstate(divide="ignore", invalid="ignore"):
                step = (value / norm2)[:, None] * gradient
            x = x - step
            if np.all(np.abs(value) < 1e-15):
                break
        return x

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Distance from points ``(N, 2)`` to their Newton foot on ``V`` -> ``(N,)``."""
        points = np.atleast_2d(np.asarray(points, float))
        return np.linalg.norm(points - self.project(points), axis=1)

    def tangent(self, points: np.ndarray) -> np.ndarray:
        """Unit tangent ``g / |g|`` at points ``(N, 2)`` -> ``(N, 2)`` (the patrol direction)."""
        g = self._g(np.atleast_2d(points))
        norm = np.linalg.norm(g, axis=1, keepdims=True)
        with np.errstate(divide="ignore", invalid="ignore"):
            return g / norm
