"""A control-barrier-function safety filter for a planar single integrator (exact QP).

For barriers ``h_i(x) >= 0`` (the safe set) and the integrator ``xdot = u``, the
filter returns the command closest to a reference that keeps every barrier's
decay rate bounded (Ames et al., "Control barrier functions: theory and
applications", ECC 2019)::

    u* = argmin |u - u_ref|^2  subject to  grad h_i(x) . u >= -alpha h_i(x)  for every i.

With ``u`` in the plane the QP has at most two active constraints at its
optimum, so :func:`barrier_filter` solves it exactly by enumeration: the
reference itself, its projection onto each constraint's boundary line, and the
intersection of each pair of lines; the feasible candidate nearest to the
reference is the optimum (the QP is strictly convex, the optimum satisfies KKT
with an active set of at most two independent rows). ``O(m^2)`` for ``m``
barriers, no iteration, no tolerance.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

FEASIBILITY_TOLERANCE = 1e-12
"""Slack (relative to the row norm) accepted on a constraint, for round-off."""


def barrier_filter(
    ux: float,
    uy: float,
    rows: Sequence[tuple[float, float, float]],
) -> tuple[float, float, bool]:
    """The command nearest to ``(ux, uy)`` with ``a . u >= b`` for every row ``(ax, ay, b)``.

    Args:
      ux: the reference command's x component (m/s).
      uy: its y component (m/s).
      rows: the constraints ``(ax, ay, b)``: ``ax ux + ay uy >= b`` (for a CBF,
        ``a = grad h_i``, ``b = -alpha h_i``).

    Returns:
      ``(ux, uy, feasible)``: the optimum, or, when no command satisfies every row
      (the robot is already past a barrier), the candidate with the smallest worst
      violation and ``feasible = False``.
    """
    if _feasible(ux, uy, rows):
        return ux, uy, True
    candidates: list[tuple[float, float]] = []
    for ax, ay, b in rows:
        norm2 = ax * ax + ay * ay
        if norm2 == 0.0:
            continue
        shift = (b - (ax * ux + ay * uy)) / norm2
        if shift > 0:  # only a violated row can be active at the optimum
            candidates.append((ux + shift * ax, uy + shift * ay))
    for i in range(len(rows)):
        a1x, a1y, b1 = rows[i]
        for j in range(i + 1, len(rows)):
            a2x, a2y, b2 = rows[j]
            det = a1x * a2y - a1y * a2x
            if abs(det) <= 1e-14 * (math.hypot(a1x, a1y) * math.hypot(a2x, a2y) + 1e-300):
                continue
            candidates.append(((b1 * a2y - a1y * b2) / det, (a1x * b2 - b1 * a2x) / det))
    best: tuple[float, float] | None = None
    best_distance = math.inf
    for cx, cy in candidates:
        if _feasible(cx, cy, rows):
            distance = (cx - ux) ** 2 + (cy - uy) ** 2
            if distance < best_distance:
                best, best_distance = (cx, cy), distance
    if best is not None:
        return best[0], best[1], True
    # infeasible: the candidate whose worst violation is smallest
    fallback = min(
        [*candidates, (ux, uy)], key=lambda c: _worst_violation(c[0], c[1], rows), default=(ux, uy)
    )
    return fallback[0], fallback[1], False


def _feasible(ux: float, uy: float, rows: Sequence[tuple[float, float, float]]) -> bool:
    for ax, ay, b in rows:
        slack = FEASIBILITY_TOLERANCE * (math.hypot(ax, ay) * math.hypot(ux, uy) + abs(b) + 1e-300)
        if ax * ux + ay * uy < b - slack:
            return False
    return True


def _worst_violation(ux: float, uy: float, rows: Sequence[tuple[float, float, float]]) -> float:
    return max((b - (ax * ux + ay * uy) for ax, ay, b in rows), default=0.0)
