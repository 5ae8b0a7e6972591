"""The tie-break of two robots that meet: both keep to their right.

Two robots that meet head-on on their paths both brake on the robust rule's constraint
``grad h . v + dh/dt <= kappa (1 - h) |u|``
(:func:`~controllers.fields.switching_law.filtered_moving`):
on the path ``K = beta p^2 g`` vanishes, so rule (14) has no branch to pick, the
projection removes the whole command and they stand still facing each other (a
deadlock; measured: two robots on circles tangent at the origin stop 5 cm apart). The
fleet's filter (:func:`passing_filtered`) sets the (projected) command's component along
``J grad h`` (``J``: a quarter turn clockwise) to at least ``share`` times the speed the
projection leaves across ``grad h`` (``share``: :func:`passing_share`, the other robots'
part of ``|grad h|``, growing continuously as the robot nears the kept set's edge, so the
turn never switches on at once and chatters), overriding a component to the left (rule
(14) may pick a branch that sends the two robots the same way; the paper's ``K`` vanishes
on the path, and the projection alone deadlocks):
the change is perpendicular to ``grad h``, so it leaves ``grad h . v`` and the
constraint exactly as they were, and it turns each robot to its own right, so two robots
meeting circle round each other the same way and pass. The result is no faster than the
command ``u``. Without another robot near
(``share = 0``) it is the filter itself, bit for bit. Units: m/s.
"""

from __future__ import annotations

import math

from controllers.fields.switching_law import BRAKE_DISTANCE_M, length


def passing_filtered(
    ux: float,
    uy: float,
    dshield_x: float,
    dshield_y: float,
    allowed: float,
    rate: float,
    share: float,
) -> tuple[float, float]:
    """``filtered_moving`` plus the keep-right turn (module docstring); ``share`` in ``[0, 1]``."""
    speed = length(ux, uy)
    norm2 = dshield_x * dshield_x + dshield_y * dshield_y
    if norm2 == 0:
        return ux, uy
    vx, vy = ux, uy
    excess = dshield_x * ux + dshield_y * uy + rate - allowed * speed
    if excess > 0:
        scale = excess / norm2
        vx, vy = ux - scale * dshield_x, uy - scale * dshield_y
    if share <= 0:
        return vx, vy
    norm = math.sqrt(norm2)
    ex, ey = dshield_y / norm, -dshield_x / norm  # J grad h / |grad h|: a quarter turn clockwise
    normal = (vx * dshield_x + vy * dshield_y) / norm
    along = vx * ex + vy * ey
    limit = math.sqrt(max(0.0, speed * speed - normal * normal))  # no faster than u
    wanted = max(along, share * limit)
    return vx + (wanted - along) * ex, vy + (wanted - along) * ey


def passing_share(discs: float, shield: float, norm: float, level: float) -> float:
    """How much of the keep-right turn is in force: ``discs (1 - min(1, d / D))``.

    ``discs``: :func:`disc_share`; ``d = h (1 - h / level) / |grad h|`` the first-order
    distance to the kept set's edge and ``D`` the braking distance
    (:data:`~controllers.fields.switching_law.BRAKE_DISTANCE_M`), as the braking cap's: it
    grows continuously from 0 a braking distance from the edge to ``discs`` at it.
    """
    if norm == 0 or discs <= 0:
        return 0.0
    distance = shield * (1.0 - shield / level) / norm if shield > 0 else 0.0
    return discs * (1.0 - min(1.0, max(0.0, distance / BRAKE_DISTANCE_M)))


def disc_share(
    x: float,
    y: float,
    rows: tuple[tuple[float, ...], ...],
    first: int,
    dshield_x: float,
    dshield_y: float,
) -> float:
    """The discs' part of ``|grad h|`` at ``(x, y)``: ``|g_d| / (|g_d| + |grad h - g_d|)``.

    ``rows``: the field's rows (:data:`~controllers.fields.field_composition.OBSTACLE_DATA`),
    the discs from index ``first`` on; ``g_d = -sum c grad w / w^2`` over the discs.
    """
    gx = gy = 0.0
    for mx, my, _, _, _, rho2, weight in rows[first:]:
        dx, dy = x - mx, y - my
        w = dx * dx + dy * dy - rho2
        inv2 = 1.0 / (w * w)
        gx = gx - weight * 2.0 * dx * inv2
        gy = gy - weight * 2.0 * dy * inv2
    discs = length(gx, gy)
    rest = length(dshield_x - gx, dshield_y - gy)
    total = discs + rest
    return discs / total if total > 0 else 0.0
