"""Assumption 1 for an ellipse ``W`` against a polynomial path, certified by branch and bound.

:func:`obstacle_clearance`: boxes covering ``W`` are dropped when they miss ``W``
(exact minimum of the quadratic ``w`` over the box) or when the enclosure of ``p``
over them (:class:`~controllers.algebra.polynomial_numerics.NumericPolynomial`)
excludes 0; two points of ``W`` where ``p`` has opposite signs prove a crossing
(``W`` is convex, so the segment between them lies in ``W``). What is left at the
resolution is reported as a near contact.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from controllers.algebra.polynomial_numerics import (
    _EPS,
    NumericPolynomial,
)
from controllers.support.budget import Deadline, TooHardError


@dataclass(frozen=True)
class Clearance:
    """The verdict of :func:`obstacle_clearance`.

    Attributes:
      status: ``"clear"`` (certified: ``p != 0`` on ``W``), ``"meets"`` (a point
        of ``V`` inside ``W`` was proved by a sign change) or ``"close"`` (not
        decided down to the resolution: a contact or a gap below it).
      point: where, for ``"meets"`` and ``"close"``.
      boxes: how many boxes were examined.
    """

    status: str
    point: tuple[float, float] | None
    boxes: int


def obstacle_clearance(
    p: NumericPolynomial,
    center: Sequence[float],
    matrix: np.ndarray,
    rho: float,
    *,
    resolution: float,
    max_boxes: int,
    deadline: Deadline,
    what: str,
) -> Clearance:
    """Decide whether ``V`` meets ``W = {(x - c)' E (x - c) <= rho^2}`` (see the module doc)."""
    gradient = [p.derivative(0), p.derivative(1)]
    c = np.asarray(center, dtype=float)
    E = np.asarray(matrix, dtype=float)
    inverse = np.linalg.inv(E)
    extent = rho * np.sqrt(np.diag(inverse)) * (1 + 1e-9) + 1e-12 * (1 + np.abs(c))
    lo, hi = (c - extent)[None, :], (c + extent)[None, :]
    examined = 0
    while len(lo):
        deadline.check(what)
        examined += len(lo)
        if examined > max_boxes:
            size = float(np.max(hi - lo))
            raise TooHardError(
                f"too hard to check within {max_boxes} boxes: {what} (the path runs within "
                f"about {size:.2g} of the obstacle near {_centre(lo)})"
            )
        touches = _min_w(lo, hi, c, E, rho) <= 0
        lo, hi = lo[touches], hi[touches]
        e_lo, e_hi = p.enclosure(lo, hi, gradient)
        open_ = ~((e_lo > 0) | (e_hi < 0))  # NaN (overflow) stays open
        lo, hi = lo[open_], hi[open_]
        if not len(lo):
            break
        crossing = _sign_change(p, lo, hi, c, E, rho)
        if crossing is not None:
            return Clearance("meets", crossing, examined)
        if float(np.max(hi - lo)) <= resolution:
            mid = (lo + hi) / 2
            nearest = int(np.argmin(np.abs(p(mid))))
            return Clearance("close", (float(mid[nearest, 0]), float(mid[nearest, 1])), examined)
        lo, hi = _split(lo, hi)
    return Clearance("clear", None, examined)


def _centre(lo: np.ndarray) -> str:
    x, y = lo[0]
    return f"({x:.4g}, {y:.4g})"


def _w(points: np.ndarray, c: np.ndarray, E: np.ndarray, rho: float) -> np.ndarray:
    d = points - c
    return np.einsum("ni,ij,nj->n", d, E, d) - rho**2


def _min_w(lo: np.ndarray, hi: np.ndarray, c: np.ndarray, E: np.ndarray, rho: float) -> np.ndarray:
    """Minimum of the convex quadratic ``w`` over each box (exact, up to rounding; rounded down).

    The centre inside the box gives ``-rho^2``; otherwise the minimum lies on an
    edge, where ``w`` is a convex quadratic of one variable.
    """
    best = np.full(len(lo), np.inf)
    inside = np.all((lo <= c) & (c <= hi), axis=1)
    best[inside] = -(rho**2)
    for axis in (0, 1):
        free = 1 - axis
        for bound in (lo, hi):
            fixed = bound[:, axis] - c[axis]
            # w = E_ff t^2 + 2 E_af fixed t + E_aa fixed^2 - rho^2 over t in the box
            t = -E[axis, free] * fixed / E[free, free]
            t = np.clip(t, lo[:, free] - c[free], hi[:, free] - c[free])
            value = (
                E[free, free] * t**2
                + 2 * E[axis, free] * fixed * t
                + E[axis, axis] * fixed**2
                - rho**2
            )
            best = np.minimum(best, value)
    scale = rho**2 + np.abs(E).sum() * (np.abs(lo - c) + np.abs(hi - c)).max(axis=1) ** 2
    return best - 16 * _EPS * scale


def _sign_change(
    p: NumericPolynomial,
    lo: np.ndarray,
    hi: np.ndarray,
    c: np.ndarray,
    E: np.ndarray,
    rho: float,
) -> tuple[float, float] | None:
    """A zero of ``p`` inside ``W`` proved by opposite signs at two points of ``W``."""
    mid = (lo + hi) / 2
    points = np.concatenate([mid, lo, hi, np.stack([lo[:, 0], hi[:, 1]], 1)])
    points = np.concatenate([points, np.stack([hi[:, 0], lo[:, 1]], 1)])
    # strictly inside W, beyond the rounding of w, so that the segment lies in W
    d2 = np.sum((points - c) ** 2, axis=1)
    margin_w = 64 * _EPS * (rho**2 + np.abs(E).sum() * d2)
    points = points[_w(points, c, E, rho) < -margin_w]
    if not len(points):
        return None
    values = p(points)
    margin = p.rounding(p.magnitude(points))
    negative = values < -margin
    positive = values > margin
    if not (np.any(negative) and np.any(positive)):
        return None
    a = points[int(np.argmax(np.where(negative, -values, -np.inf)))]
    b = points[int(np.argmax(np.where(positive, values, -np.inf)))]
    # bisect the segment a-b (inside W, W is convex) for the point of V on it
    pa = float(p(a[None, :])[0])
    for _ in range(60):
        m = (a + b) / 2
        pm = float(p(m[None, :])[0])
        if pm == 0:
            break
        if (pm < 0) == (pa < 0):
            a, pa = m, pm
        else:
            b = m
    m = (a + b) / 2
    return float(m[0]), float(m[1])


def _split(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    mid = (lo + hi) / 2
    new_lo, new_hi = [], []
    for take_x in (False, True):
        for take_y in (False, True):
            new_lo.append(
                np.stack(
                    [np.where(take_x, mid[:, 0], lo[:, 0]), np.where(take_y, mid[:, 1], lo[:, 1])],
                    1,
                )
            )
            new_hi.append(
                np.stack(
                    [np.where(take_x, hi[:, 0], mid[:, 0]), np.where(take_y, hi[:, 1], mid[:, 1])],
                    1,
                )
            )
    return np.concatenate(new_lo), np.concatenate(new_hi)
