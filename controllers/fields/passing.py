"""The tie-break of two robots that meet: both keep to their right.

Two robots that meet head-on on their paths both brake on the robust rule's constraint
``grad h . v + dh/dt <= kappa (1 - h) |u|``
(:func:`~controllers.fields.switching_law.filtered_moving`): on the path
``K = beta p^2 g`` vanishes, so rule (14) has no branch to take, the projection removes
the whole command and they stand still facing each other (a deadlock; measured: two
robots on circles tangent at the origin stop 5 cm apart). Off the path rule (14) may
send them round the same way, or not, and its ``K`` (which grows with ``p^2``) then
pulls them back: measured, two robots that each turned right were pulled left again
and chattered in place.

The fleet's filter (:func:`passing_filtered`) sets the command's component along
``J grad h`` (``J``: a quarter turn clockwise: to the robot's right when it heads at the
other) to at least ``share`` times the speed the projection leaves across ``grad h``,
overriding a component to the left. The change is perpendicular to ``grad h``: it leaves
``grad h . v``, so the constraint holds exactly as before; two robots that meet both turn
to their own right, circle round each other the same way and pass. ``share`` is the
product of three continuous factors, so the turn never switches on at once:

* the other robots' part of ``|grad h|`` (:func:`disc_view`);
* how near the kept set's edge the robot is (:func:`passing_share`: from 0 a braking
  distance away to 1 at the edge);
* whether the pair closes in while the other does not drive away (:func:`closing_gate`,
  from the command ``u`` and the others' velocities): a robot that follows another
  driving on ahead is not turned (it slows down behind it), one that meets another head-on
  or comes up to one that stands is.

The result is no faster than ``u``. Without another robot near (``share = 0``) it is the
filter itself. Units: m/s.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from controllers.fields.switching_law import BRAKE_DISTANCE_M, length

PASS_COMMIT = 0.5
"""From this share (:func:`passing_share`) on, a robot met head-on by another commits to the
forward branch of rule (14) (:func:`head_on`; the robust rule's commitment,
``docs/safety.md``): off the path its ``K`` then carries it past the other along the offset
curve the turn put it on (measured: with rule (14)'s branch, ``K`` pulled both robots back
and they chattered in place). Committed in a queue, ``K`` carried a follower along behind
its leader and the spacing never formed: hence "head-on" only."""

PASSING_ONSET = 0.25
"""The closing gate is fully open once the pair closes at this share of the command's speed
(and fully shut once the other drives away at it)."""


def disc_view(
    x: float,
    y: float,
    rows: tuple[tuple[float, ...], ...],
    rates: tuple[tuple[float, ...], ...],
    first: int,
    dshield_x: float,
    dshield_y: float,
) -> tuple[float, float, float, float, float]:
    """The discs as robot ``j`` sees them at ``(x, y)``: ``(share, nx, ny, vx, vy)``.

    ``rows``/``rates``: the field's rows and rate rows, the discs from index ``first`` on.
    ``share = |g_d| / (|g_d| + |grad h - g_d|)`` with ``g_d = -sum c grad w / w^2`` over the
    discs; ``n = g_d / |g_d|`` (towards the others, 0 when ``g_d = 0``); ``v`` the discs'
    velocities weighted by their terms' sizes ``|c grad w / w^2|``.
    """
    gx = gy = total = vx = vy = 0.0
    for (mx, my, _, _, _, rho2, weight), rate in zip(rows[first:], rates[first:], strict=True):
        dx, dy = x - mx, y - my
        w = dx * dx + dy * dy - rho2
        inv2 = 1.0 / (w * w)
        tx = weight * 2.0 * dx * inv2
        ty = weight * 2.0 * dy * inv2
        gx = gx - tx
        gy = gy - ty
        size = length(tx, ty)
        total = total + size
        vx = vx + size * rate[0]
        vy = vy + size * rate[1]
    discs = length(gx, gy)
    rest = length(dshield_x - gx, dshield_y - gy)
    both = discs + rest
    if both <= 0 or discs <= 0:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    return discs / both, gx / discs, gy / discs, vx / total, vy / total


def head_on(view: tuple[float, float, float, float, float]) -> bool:
    """Whether to commit to the forward branch: near the others, and they come at the robot.

    ``share >= PASS_COMMIT`` and ``-n . v >= |v| / 2`` with ``|v| >= REAR_SPEED``
    (``view``: :func:`passing_filtered`'s): a robot met head-on (not one followed, nor one
    that stands in the way: the turn alone takes the robot round that).
    """
    share, nx, ny, vx, vy = view
    speed = length(vx, vy)
    return share >= PASS_COMMIT and speed >= REAR_SPEED and -(nx * vx + ny * vy) >= 0.5 * speed


def passing_share(discs: float, shield: float, norm: float, level: float) -> float:
    """``discs (1 - min(1, d / D))``: the turn's share before the closing gate.

    ``discs``: :func:`disc_view`'s share; ``d = h (1 - h / level) / |grad h|`` the
    first-order distance to the kept set's edge and ``D`` the braking distance
    (:data:`~controllers.fields.switching_law.BRAKE_DISTANCE_M`), as the braking cap's.
    """
    if norm == 0 or discs <= 0:
        return 0.0
    distance = shield * (1.0 - shield / level) / norm if shield > 0 else 0.0
    return discs * (1.0 - min(1.0, max(0.0, distance / BRAKE_DISTANCE_M)))


def closing_gate(
    ux: float, uy: float, nx: float, ny: float, vx: float, vy: float, speed: float
) -> float:
    """In ``[0, 1]``: how much the pair closes in (``n . (u - v)``) and the other stays.

    ``clip(n . (u - v) / (a |u|), 0, 1) (1 - clip(n . v / (a |u|), 0, 1))``, ``a`` =
    :data:`PASSING_ONSET`; ``n``, ``v``: :func:`disc_view`'s.
    """
    if speed <= 0:
        return 0.0
    scale = PASSING_ONSET * speed
    closing = (nx * (ux - vx) + ny * (uy - vy)) / scale
    return min(1.0, max(0.0, closing))


def passing_filtered(
    ux: float,
    uy: float,
    dshield_x: float,
    dshield_y: float,
    allowed: float,
    rate: float,
    view: tuple[float, float, float, float, float],
) -> tuple[float, float]:
    """``filtered_moving`` plus the keep-right turn (module docstring).

    ``view``: ``(share, nx, ny, vx, vy)``: :func:`passing_share`'s share with
    :func:`disc_view`'s direction and velocity.
    """
    speed = length(ux, uy)
    norm2 = dshield_x * dshield_x + dshield_y * dshield_y
    if norm2 == 0:
        return ux, uy
    vx, vy = ux, uy
    excess = dshield_x * ux + dshield_y * uy + rate - allowed * speed
    if excess > 0:
        scale = excess / norm2
        vx, vy = ux - scale * dshield_x, uy - scale * dshield_y
    share, nx, ny, ox, oy = view
    if share <= 0:
        return vx, vy
    share = share * closing_gate(ux, uy, nx, ny, ox, oy, speed)
    if share <= 0:
        return vx, vy
    norm = math.sqrt(norm2)
    ex, ey = dshield_y / norm, -dshield_x / norm  # J grad h / |grad h|: a quarter turn clockwise
    normal = (vx * dshield_x + vy * dshield_y) / norm
    along = vx * ex + vy * ey
    limit = math.sqrt(max(0.0, speed * speed - normal * normal))  # no faster than u
    wanted = max(along, share * limit)
    return vx + (wanted - along) * ex, vy + (wanted - along) * ey


REAR_SPEED = 0.05
"""m/s: below this speed a robot counts as standing (it feeds every other robot forward)."""


def rear_weight(here: Sequence[float], velocity: Sequence[float], other: Sequence[float]) -> float:
    """How much of another robot's velocity robot ``j`` feeds forward: 1 ahead, 0 behind.

    ``clip(1 + 2 n . V_j / max(|V_j|, REAR_SPEED), 0, 1)``, ``n`` the unit vector from
    ``P_j`` to ``P_k``: a robot does not flee one that comes up behind it (the follower
    keeps the pair's barrier, seeing the leader's velocity); measured without it, a
    follower pushed the robot ahead along the loop and the spacing never formed.
    """
    dx, dy = float(other[0] - here[0]), float(other[1] - here[1])
    distance = length(dx, dy)
    if distance == 0:
        return 1.0
    vx, vy = float(velocity[0]), float(velocity[1])
    along = (dx * vx + dy * vy) / distance
    return min(1.0, max(0.0, 1.0 + 2.0 * along / max(length(vx, vy), REAR_SPEED)))
