"""What hides the trail: the obstacles (:class:`Prisms`) and the robot (:class:`Silhouette`).

A moving camera does not read the depth buffer: the only things on the floor
besides the robot are the obstacles, extruded prisms whose image hides what lies
behind them; the robot's silhouette (a convex region around every part of it,
casters included) is never drawn over. :func:`blend` composites the trail's
colour into a frame. Used by :mod:`patrolnav_mj.video.trail`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from patrolnav_mj.video.coverage import TRAIL_RGB

ALL = slice(None)
"""Every point (the default selection of :meth:`Prisms.hide_prepared`)."""


@dataclass(frozen=True)
class Prisms:
    """The physical obstacles as vertical elliptic prisms ``(x - c)' E (x - c) <= rho^2``.

    Attributes:
      centres: ``(n, 2)`` (m).
      matrices: ``E`` ``(n, 2, 2)``.
      rho: ``(n,)`` (m).
      height: the prisms' height (m); they stand on the floor.
    """

    centres: np.ndarray
    matrices: np.ndarray
    rho: np.ndarray
    height: float

    def hide(self, origin: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Which of ``points`` ``(N, 3)`` (m) a prism hides from ``origin`` ``(3,)`` (m).

        The segment from ``origin`` to a point crosses prism ``i``'s ellipse for the
        ``t`` in ``[t1, t2]`` where a quadratic in ``t`` is negative; the segment's
        height falls along it, so it passes through the prism exactly when that
        interval meets ``[0, 1]`` and the height at ``min(t2, 1)`` is at most the
        prism's. Exact for the ellipse (the meshes are polygons inscribed in it).
        """
        return self.hide_prepared(origin, self.prepare(points))

    def prepare(self, points: np.ndarray) -> PreparedPoints:
        """The parts of :meth:`hide`'s quadratics that do not depend on the camera.

        With ``q = P - c_i`` and ``s = C - c_i`` (camera ``C``) the quadratic's
        coefficients are ``a = q'Eq - 2 (Eq).s + s'Es``, ``b = 2 (Eq).s - 2 s'Es``,
        ``c = s'Es - rho^2``: ``q'Eq`` and ``Eq`` are computed once per point.
        """
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        relative = points[None, :, :2] - self.centres[:, None, :]  # (n, N, 2)
        turned = relative @ self.matrices.transpose(0, 2, 1)  # E q (E symmetric)
        return PreparedPoints(points, (turned * relative).sum(axis=2), turned)

    def hide_prepared(
        self, origin: np.ndarray, prepared: PreparedPoints, keep: slice | np.ndarray = ALL
    ) -> np.ndarray:
        """:meth:`hide` for prepared points (``keep``: which of them), from ``origin``."""
        points = prepared.points[keep]
        if len(self.rho) == 0 or len(points) == 0:
            return np.zeros(len(points), dtype=bool)
        s = origin[:2] - self.centres  # (n, 2)
        es = (self.matrices @ s[:, :, None])[:, :, 0]  # (n, 2)
        ses = (es * s).sum(axis=1)[:, None]  # (n, 1)
        cross = (prepared.turned[:, keep] @ s[:, :, None])[:, :, 0]  # (Eq).s, (n, N)
        a = prepared.quadratic[:, keep] - 2.0 * cross + ses
        b = 2.0 * cross - 2.0 * ses
        c = ses - (self.rho**2)[:, None]
        disc = b * b - 4.0 * a * c
        crosses = (disc >= 0) & (a > 1e-12)
        root = np.sqrt(np.where(crosses, disc, 0.0))
        safe = 2.0 * np.where(crosses, a, 1.0)
        t1, t2 = (-b - root) / safe, (-b + root) / safe
        z = origin[2] + np.clip(t2, 0.0, 1.0) * (points[:, 2] - origin[2])
        return np.any(crosses & (t2 >= 0) & (t1 <= 1) & (z <= self.height), axis=0)


@dataclass(frozen=True)
class PreparedPoints:
    """Points ``(N, 3)`` and, per prism, ``q'Eq`` ``(n, N)`` and ``Eq`` ``(n, N, 2)``."""

    points: np.ndarray
    quadratic: np.ndarray
    turned: np.ndarray


SILHOUETTE_DIRECTIONS = 16
"""Half-planes of a :class:`Silhouette` (its sides are within 2 % of the points' hull)."""


@dataclass(frozen=True)
class Silhouette:
    """A convex region of the image holding given points: the intersection of half-planes.

    ``normals`` ``(D, 2)`` are unit directions, ``support`` ``(D,)`` the largest
    ``normal . point`` over the points: a pixel is inside when ``normal . pixel <=
    support`` for every direction. With 16 directions the region exceeds the points'
    convex hull by at most 2 % of its size; it always contains it.
    """

    normals: np.ndarray
    support: np.ndarray

    @classmethod
    def of(cls, points: np.ndarray, directions: int = SILHOUETTE_DIRECTIONS) -> Silhouette:
        """The silhouette of points ``(N, 2)`` (pixels)."""
        angles = np.linspace(0.0, 2 * math.pi, directions, endpoint=False)
        normals = np.column_stack([np.cos(angles), np.sin(angles)])
        return cls(normals, (points @ normals.T).max(axis=0))

    def box(self) -> tuple[float, float, float, float]:
        """``(left, top, right, bottom)`` (pixels) around it (the axis directions)."""
        quarter = len(self.support) // 4
        right, bottom = self.support[0], self.support[quarter]
        left, top = -self.support[2 * quarter], -self.support[3 * quarter]
        return float(left), float(top), float(right), float(bottom)

    def outside(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Which points ``(x, y)`` ``(N,)`` (pixels) are outside the region."""
        left, top, right, bottom = self.box()
        keep = (x < left) | (x > right) | (y < top) | (y > bottom)
        near = np.flatnonzero(~keep)
        if len(near):
            values = np.column_stack([x[near], y[near]]) @ self.normals.T
            keep[near] = np.any(values > self.support, axis=1)
        return keep


def outside_silhouette(
    flat: np.ndarray, silhouette: Silhouette | None, image_width: int
) -> np.ndarray:
    """Which pixels ``flat`` ``(N,)`` have their centre outside ``silhouette`` (``None``: all)."""
    if silhouette is None:
        return np.ones(len(flat), dtype=bool)
    rows, columns = np.divmod(flat, image_width)
    return silhouette.outside(columns + 0.5, rows + 0.5)


RGB = np.dtype((np.void, 3))
"""One pixel of an ``(H, W, 3)`` uint8 image as a single item: fancy indexing moves
whole pixels at once, about three times faster than rows of three bytes."""


def pixels_of(frame: np.ndarray) -> np.ndarray:
    """The pixels of ``frame`` ``(H, W, 3)`` uint8 as a flat ``(H W,)`` array of :data:`RGB`.

    A view: writing to it writes the frame.
    """
    return frame.reshape(-1, 3).view(RGB).reshape(-1)


def as_pixels(colours: np.ndarray) -> np.ndarray:
    """Colours ``(N, 3)`` uint8 as ``(N,)`` :data:`RGB` items (for :func:`pixels_of`)."""
    return np.ascontiguousarray(colours, dtype=np.uint8).view(RGB).reshape(-1)


def blend(
    frame: np.ndarray,
    flat: np.ndarray,
    alpha: np.ndarray,
    rgb: Sequence[float] | np.ndarray = TRAIL_RGB,
    opacity: float = 1.0,
) -> None:
    """Blend ``rgb`` into ``frame`` ``(H, W, 3)`` uint8 at pixels ``flat`` (in place).

    ``alpha`` ``(N,)`` is each pixel's coverage, scaled by ``opacity``.
    """
    if len(flat) == 0:
        return
    pixels = pixels_of(frame)
    under = pixels[flat].view(np.uint8).reshape(-1, 3)
    a = (alpha * np.float32(opacity))[:, None]
    colour = np.asarray(rgb, dtype=np.float32)
    pixels[flat] = as_pixels((under * (1.0 - a) + colour * a + 0.5).astype(np.uint8))
