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
* whether the others block the robot's way (:func:`closing_gate`: the robot's patrol
  direction along its path at the command's speed, against the others' velocities): a
  robot that follows another driving on ahead as fast is not turned (it slows down behind
  it), one that meets another head-on or comes up to one that stands is. (Gated on the
  command ``u`` itself, the turn chattered behind a robot that stood on the path: the
  command swung between heading at it and back to the path.)

The result is no faster than ``u``. Without another robot near (``share = 0``) it is the
filter itself. Units: m/s.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from controllers.fields.switching_law import BRAKE_DISTANCE_M, length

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


def patrol_direction(dp_x: float, dp_y: float, side: float) -> tuple[float, float]:
    """The unit patrol direction at a point: ``side J' grad p / |grad p|`` (0 where ``grad p = 0``).

    ``J' grad p = (-dp_y, dp_x)`` is tangent to the level set of ``p`` through the point;
    ``side`` (+1 or -1) is the sign of ``g . J' grad p`` on the path times the patrol
    speed's (:func:`patrol_side`).
    """
    norm = length(dp_x, dp_y)
    if norm == 0:
        return 0.0, 0.0
    return -side * dp_y / norm, side * dp_x / norm


def patrol_side(
    g: Sequence[Sequence[float]], grad_p: Sequence[Sequence[float]], sign: float
) -> float:
    """``+1`` or ``-1``: the sign of ``sum g . J' grad p`` over path samples, times ``sign``.

    ``g``, ``grad_p``: ``(K, 2)`` at points of the path; ``sign``: the patrol speed's.
    """
    total = sum(
        float(gy) * float(px) - float(gx) * float(py)
        for (gx, gy), (px, py) in zip(g, grad_p, strict=True)
    )
    return (1.0 if total >= 0 else -1.0) * (1.0 if sign >= 0 else -1.0)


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
    tx: float, ty: float, nx: float, ny: float, vx: float, vy: float, speed: float
) -> float:
    """In ``[0, 1]``: how much the others stand in the robot's way.

    ``clip(n . (s t - v) / (a s), 0, 1) (1 - clip(t . v / (a s), 0, 1))``: the robot's way
    ``s t`` (its patrol direction ``t`` at its patrol speed ``s``) closes in on the
    others and they do not drive on along it; ``a`` = :data:`PASSING_ONSET`; ``n``, ``v``:
    :func:`disc_view`'s. A robot behind one that patrols the same way (``t . v`` at least
    ``a s``) is not turned: it waits behind (measured: turned, followers overtook, ran
    beside the robot they passed, and the spacing never formed).
    """
    if speed <= 0:
        return 0.0
    scale = PASSING_ONSET * speed
    closing = (nx * (speed * tx - vx) + ny * (speed * ty - vy)) / scale
    along = (tx * vx + ty * vy) / scale
    return min(1.0, max(0.0, closing)) * (1.0 - min(1.0, max(0.0, along)))


def passing_filtered(
    ux: float,
    uy: float,
    dshield_x: float,
    dshield_y: float,
    allowed: float,
    rate: float,
    view: tuple[float, ...],
) -> tuple[float, float]:
    """``filtered_moving`` plus the keep-right turn (module docstring).

    ``view``: ``(share, nx, ny, vx, vy, tx, ty, pace)``: :func:`passing_share`'s share,
    :func:`disc_view`'s direction and velocity, ``t`` the path's patrol direction
    (:func:`patrol_direction`) and ``pace`` the patrol speed (m/s): the gate asks whether
    the others block the robot's way at its pace, and the turn is at most that fast (far
    from the path the command is mostly the pull back to it, many times the pace: turned
    into the turn, it ran a robot beside the one it should have fallen behind).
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
    share, nx, ny, ox, oy, tx, ty, pace = view
    if share <= 0:
        return vx, vy
    share = share * closing_gate(tx, ty, nx, ny, ox, oy, pace)
    if share <= 0:
        return vx, vy
    norm = math.sqrt(norm2)
    ex, ey = dshield_y / norm, -dshield_x / norm  # J grad h / |grad h|: a quarter turn clockwise
    normal = (vx * dshield_x + vy * dshield_y) / norm
    along = vx * ex + vy * ey
    # no faster than u, and the turn at most the patrol speed
    limit = min(math.sqrt(max(0.0, speed * speed - normal * normal)), pace)
    wanted = max(along, share * limit)
    return vx + (wanted - along) * ex, vy + (wanted - along) * ey


REAR_SPEED = 0.05
"""m/s: below this speed a robot's heading does not count in :func:`responsibility`."""


def responsibility(
    here: Sequence[float],
    velocity: Sequence[float],
    other: Sequence[float],
    moving: Sequence[float],
) -> float:
    """Robot ``j``'s share ``lambda_jk`` of the pair's closing that it feeds forward.

    ``clip(1/2 + (a_j - a_k) / 2, 0, 1)``, ``a_j = n . V_j / max(|V_j|, REAR_SPEED)`` how
    much ``j`` heads at ``k`` (``n`` the unit vector from ``P_j`` to ``P_k``) and ``a_k``
    the same for ``k``; ``lambda_jk + lambda_kj = 1``. A robot following another takes it
    all (the leader does not flee it), two meeting head-on half each. The pair's argument
    (``docs/safety.md``, "A fleet") sums the two constraints with these shares.
    """
    dx, dy = float(other[0]) - float(here[0]), float(other[1]) - float(here[1])
    distance = length(dx, dy)
    if distance == 0:
        return 0.5
    vx, vy = float(velocity[0]), float(velocity[1])
    ox, oy = float(moving[0]), float(moving[1])
    mine = (dx * vx + dy * vy) / distance / max(length(vx, vy), REAR_SPEED)
    theirs = -(dx * ox + dy * oy) / distance / max(length(ox, oy), REAR_SPEED)
    return min(1.0, max(0.0, 0.5 + 0.5 * (mine - theirs)))
