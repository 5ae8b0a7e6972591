"""The switching law of the closed loop (17), written once.

Everything that decides the command from the field values at a point lives
here, as small scalar functions; the kinematic integrator
(:mod:`controllers.sim.filippov`), the sampled Python controller
(:mod:`controllers.robots.differential_drive`) and the compiled controller
(:mod:`controllers.robots.c_controller`,
whose C is checked against these functions on random states to 1e-12) all use
it. The argument for the robust rule is in ``docs/safety.md``.

Two rules (``[control] rule``):

* ``"paper"``: rule (14) exactly: ``sigma = +1`` where ``phi <= 0``, ``-1`` otherwise,
  with Filippov sliding on ``phi = 0`` (the equivalent control
  ``sigma_eq = -(grad phi . F0) / (grad phi . K)``).
* ``"robust"`` (default): the same law, plus

  1. a *safety filter* on the shield ``h = sum c_i / w_i`` (a control barrier
     function; ``beta`` with weights that make ``h <= 1`` the set ``buffer`` metres
     from every ``W_i``): the command ``u`` is projected onto the half-plane
     ``grad h . v <= kappa (1 - h) |u|`` (closed form, one constraint;
     homogeneous in ``u``, so invariant under speed caps and time
     reparametrisations; Lipschitz);
  2. a *commitment* that leaves a sliding motion which runs into that
     constraint: the branch ``c = sign(u_p)`` (the patrol direction) is kept
     until rule (14) agrees with it again (past a hysteresis in the sampled
     controller), instead of sliding into a deadlock on ``phi = 0``.

  Then ``h(t) <= max(h(0), 1)`` along every solution, so the controlled point
  never enters a ``W_i``, and stays ``buffer`` metres from every ``W_i`` when it
  starts in ``{h <= 1}``.

Units: path units (= m) and time units (= s in MuJoCo mode).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum

from controllers.geometry.obstacles import Ellipse
from controllers.support.errors import InputError

RULES = ("robust", "rule14")
"""The switching rules: ``"robust"`` (default) and ``"rule14"`` (the paper's rule (14) alone)."""

RENAMED_RULES = {"paper": "rule14"}
"""Old spellings of a rule that still work (with a :class:`RenamedWarning`): before
0.4.1 rule (14) alone was ``"paper"``, also the name of a law."""


class RenamedWarning(FutureWarning):
    """An old spelling was used and still works; the message says what replaced it."""


def canonical_rule(rule: str, where: str = "control.rule") -> str:
    """``rule`` with an old spelling replaced by its new name (a :class:`RenamedWarning`).

    Raises:
      InputError: ``rule`` is neither a rule of :data:`RULES` nor an old spelling.
    """
    import warnings

    if rule in RENAMED_RULES:
        new = RENAMED_RULES[rule]
        warnings.warn(
            RenamedWarning(f'{where} = "{rule}" is now "{new}" (the old name still works)'),
            stacklevel=3,
        )
        return new
    if rule not in RULES:
        raise InputError(f"{where} must be one of {', '.join(RULES)} (got {rule!r})")
    return rule


DEFAULT_BUFFER_M = 0.05
"""Default safety buffer (m): the robust rule keeps the controlled point this far from every W_i."""

DEFAULT_SAFETY_RATE = 4.0
"""Default ``kappa`` (1/m) of the safety constraint ``grad h . u <= kappa (1 - h) |u|``."""


class Out(IntEnum):
    """Names of the field outputs (:data:`~controllers.fields.supervisory.FIELD_OUTPUTS`)."""

    F0X = 0
    F0Y = 1
    KX = 2
    KY = 3
    PHI = 4
    DPHI_X = 5
    DPHI_Y = 6
    BETA = 7
    P = 8
    DELTA = 9
    DBETA_X = 10
    DBETA_Y = 11
    DP_X = 12
    DP_Y = 13
    SHIELD = 14
    DSHIELD_X = 15
    DSHIELD_Y = 16


BRANCH_OUTPUTS = slice(Out.F0X, Out.DPHI_Y + 1)
"""The outputs rule (14) reads, in order: ``F0x, F0y, Kx, Ky, phi, dphi/dx, dphi/dy``."""


@dataclass(frozen=True)
class SafetyFilter:
    """The control-barrier constraint of the robust rule.

    Its barrier is the *shield* ``h = sum_i c_i / w_i`` (a field output), with
    ``c_i = rho_i^2 ((1 + buffer / b_i)^2 - 1)`` and ``b_i`` the smallest semi-axis of
    ``W_i``; the kept set is ``{h <= 1}``. Outside the obstacles every term is
    positive, so ``h <= 1`` gives ``w_i >= c_i`` for each ``i``: the level set
    ``{w_i = c_i}`` is ``W_i`` scaled about its centre by ``1 + buffer / b_i``, which is
    at least ``buffer`` from ``W_i`` (``docs/safety.md``). The weights make the buffer
    the same for large and small obstacles (``beta = sum 1/w_i`` itself weighs them
    by their size).

    Attributes:
      weights: ``c_i`` per obstacle.
      rate: ``kappa`` (1 / path unit: per metre travelled).
      buffer: the distance (path units) the kept set keeps from every ``W_i``.
      level: the level of the kept set ``{h <= level}``, 1.
    """

    weights: tuple[float, ...]
    rate: float
    buffer: float
    level: float = 1.0

    @classmethod
    def for_obstacles(
        cls, obstacles: Sequence[Ellipse], buffer: float, rate: float
    ) -> SafetyFilter:
        """The weights ``c_i`` of the obstacles for a buffer (m) and ``kappa`` (1/m)."""
        if not (math.isfinite(buffer) and buffer > 0):
            raise InputError(f"safety buffer must be > 0 (got {buffer})")
        if not (math.isfinite(rate) and rate > 0):
            raise InputError(f"safety rate must be > 0 (got {rate})")
        weights = tuple(
            obstacle.rho**2 * ((1.0 + buffer / obstacle.semi_axes()[1]) ** 2 - 1.0)
            for obstacle in obstacles
        )
        return cls(weights, rate, buffer)

    def bound(self, shield: float) -> float:
        """The largest allowed ``dh/ds`` (per path unit): ``kappa (1 - h)``."""
        return self.rate * (self.level - shield)


def length(x: float, y: float) -> float:
    """``sqrt(x^2 + y^2)``, written so that the C controller computes it bit for bit alike.

    (``math.hypot`` has CPython's own algorithm, not libm's ``hypot``.)
    """
    return math.sqrt(x * x + y * y)


def rule_sigma(phi: float) -> float:
    """Rule (14): ``+1`` where ``phi <= 0``, else ``-1``."""
    return 1.0 if phi <= 0 else -1.0


def commit_sign(u_p: float) -> float:
    """The branch the robust rule commits to: the patrol direction ``sign(u_p)`` (+1 for 0)."""
    return -1.0 if u_p < 0 else 1.0


def equivalent_sigma(normal_F0: float, normal_K: float, correction: float = 0.0) -> float:
    """Filippov's ``sigma_eq = -(grad phi . F0 + correction) / (grad phi . K)``."""
    return -(normal_F0 + correction) / normal_K


APPROACH_SHARE = 0.5
"""Under the speed cap the approach to the path keeps at least this share of the rate it
has without the patrol term (:func:`approach_first`)."""


def approach_first(
    F0x: float,
    F0y: float,
    Kx: float,
    Ky: float,
    sigma: float,
    cap: float,
    p: float,
    dp_x: float,
    dp_y: float,
    rate: float,
) -> tuple[float, float]:
    """``F0 + sigma K``, its patrol share shortened where the speed cap would stall the approach.

    With ``F0 = F0_n + F0_t`` (along ``grad p`` and across it: the patrol term ``u_p g``
    and ``f``'s tangential share) and ``n = F0_n + sigma K``, the command is
    ``n + s F0_t`` with the largest ``s`` in ``[0, 1]`` such that
    ``|n + s F0_t| <= max(cap, |n|) / APPROACH_SHARE``. ``K`` and ``F0_t`` are tangent to
    the level sets of ``p``, so once the caller scales the command to the cap
    (:func:`capped`) ``dp/dt`` is at least ``APPROACH_SHARE`` of its value without the
    patrol term: the approach of Theorem 1 keeps its rate whatever ``u_p`` (scaling
    ``F0 + sigma K`` as a whole slows it by ``|F0 + sigma K| / cap``, and a large
    ``|u_p|`` would never reach the path within a run). Where the cap does not bind,
    or the patrol term is small beside ``n`` (the paper's scenes), ``s = 1``: the
    command is ``F0 + sigma K`` exactly and the orbit is the paper's.

    Where the patrol share is shortened, ``F0_n`` is also limited to ``rate`` (1/s) times
    the first-order distance ``|p| / |grad p|``, as :func:`normal_limited` limits it
    at ``NORMAL_RATE``: the robot's approach rate (half its yaw-rate limit,
    :func:`patrolnav_mj.mujoco.governor_setup.approach_rate`). Scaling the whole
    command had lowered the normal gain by ``|F0 + sigma K| / cap``; without this
    limit a steep path's gain would come back in full and the robot would oscillate
    across the path.
    """
    ux, uy = F0x + sigma * Kx, F0y + sigma * Ky
    norm2 = dp_x * dp_x + dp_y * dp_y
    if length(ux, uy) <= cap or norm2 == 0:
        return ux, uy
    k = (F0x * dp_x + F0y * dp_y) / norm2
    nx, ny = k * dp_x + sigma * Kx, k * dp_y + sigma * Ky
    bound = max(cap, length(nx, ny)) / APPROACH_SHARE
    if length(ux, uy) <= bound:
        return ux, uy
    tx, ty = F0x - k * dp_x, F0y - k * dp_y
    norm = math.sqrt(norm2)
    limit = rate * abs(p) / norm
    if abs(k) * norm > limit:
        k = math.copysign(limit, k) / norm
        nx, ny = k * dp_x + sigma * Kx, k * dp_y + sigma * Ky
        bound = max(cap, length(nx, ny)) / APPROACH_SHARE
    a = tx * tx + ty * ty
    b = nx * tx + ny * ty
    c = nx * nx + ny * ny - bound * bound
    s = min(1.0, max(0.0, (-b + math.sqrt(b * b - a * c)) / a))
    return nx + s * tx, ny + s * ty


def capped(ux: float, uy: float, cap: float) -> tuple[float, float]:
    """Scale ``u`` to ``|u| <= cap`` keeping its direction (a time reparametrisation)."""
    speed = length(ux, uy)
    if speed > cap:
        return ux * cap / speed, uy * cap / speed
    return ux, uy


def safety_excess(ux: float, uy: float, dbeta_x: float, dbeta_y: float, allowed: float) -> float:
    """``grad h . u - allowed |u|``: > 0 when ``u`` breaks the barrier constraint.

    ``allowed = kappa (1 - h)`` (:meth:`SafetyFilter.bound`), per unit of path length.
    """
    return dbeta_x * ux + dbeta_y * uy - allowed * length(ux, uy)


def filtered(
    ux: float, uy: float, dbeta_x: float, dbeta_y: float, allowed: float
) -> tuple[float, float]:
    """The closest command to ``u`` with ``grad h . v <= allowed |u|`` (a projection).

    The half-plane's offset scales with the nominal speed ``|u|``: the map is
    positively homogeneous (a speed cap or the stiff start of the paper's scenes
    scale it, they do not change it) and Lipschitz in ``u`` and in the state. The
    correction is along ``grad h`` only, so the component of ``u`` along the
    obstacle's edge is kept and the approach slows down. (A first version turned
    ``u`` at constant speed towards the edge; that map jumps where ``u`` points
    straight at an obstacle, and in pockets between obstacles the closed loop
    chattered there.)

    Where ``grad h = 0`` the constraint does not depend on ``u`` and ``u`` is kept.
    """
    excess = dbeta_x * ux + dbeta_y * uy - allowed * length(ux, uy)
    if excess <= 0:
        return ux, uy
    norm2 = dbeta_x * dbeta_x + dbeta_y * dbeta_y
    if norm2 == 0:
        return ux, uy
    scale = excess / norm2
    return ux - scale * dbeta_x, uy - scale * dbeta_y


def filtered_moving(
    ux: float, uy: float, dbeta_x: float, dbeta_y: float, allowed: float, rate: float
) -> tuple[float, float]:
    """:func:`filtered` with the obstacles' motion fed forward.

    The constraint is ``grad h . v + dh/dt <= allowed |u|``.

    ``rate`` is ``dh/dt`` at the point (the shield's change as the obstacles move,
    :mod:`controllers.fields.moving_field`). The correction is along ``grad h`` only and
    cancels the part of ``dh/dt`` the constraint does not allow, so along the closed loop
    ``d/dt h(x(t), t) <= kappa (1 - h) |u|``: the kept set ``{h <= 1}`` stays invariant while
    the obstacles move (``docs/safety.md``, "Moving obstacles"). With ``rate = 0`` it is
    :func:`filtered` (the same operations plus ``+ 0.0``). Unlike :func:`filtered` the map
    is not homogeneous in ``u``: a speed cap is applied before it, never after.
    """
    excess = dbeta_x * ux + dbeta_y * uy + rate - allowed * length(ux, uy)
    if excess <= 0:
        return ux, uy
    norm2 = dbeta_x * dbeta_x + dbeta_y * dbeta_y
    if norm2 == 0:
        return ux, uy
    scale = excess / norm2
    return ux - scale * dbeta_x, uy - scale * dbeta_y


BRAKE_DISTANCE_M = 0.5
"""Sampled robust controller: the speed cap falls linearly over this distance to the buffer."""

MIN_SPEED_FRACTION = 0.05
"""... down to this fraction of the cap at the buffer's edge (so the robot can still turn)."""


def braking_cap(
    cap: float,
    shield: float,
    dshield_x: float,
    dshield_y: float,
    level: float,
    ux: float,
    uy: float,
) -> float:
    """The sampled robust controller's speed cap near the buffer (an orbit-preserving slow-down).

    ``d = h (1 - h / level) / |grad h|`` is the first-order distance from the
    point to the buffer's edge ``{h = h_max}`` (the level ``1/h = 1/h_max`` of
    the smooth function ``1/h``, divided by its gradient), and
    ``c = max(0, grad h . u / (|grad h| |u|))`` how much the nominal command
    ``u`` (before the filter) heads into the obstacles: the more the filter has to
    bend it, the slower the robot must go to follow the bend. The cap is
    ``cap (1 - (1 - MIN_SPEED_FRACTION) c (1 - min(1, d / BRAKE_DISTANCE_M)))``: full
    speed beyond ``BRAKE_DISTANCE_M`` or along the edge, down to
    ``MIN_SPEED_FRACTION * cap`` when heading straight at it: a robot with limited wheel
    speed then turns in a shorter distance where the filter bends the command
    (``docs/safety.md``). Scaling the command changes neither the constraint (it is
    homogeneous in ``u``) nor the orbit.
    """
    norm = length(dshield_x, dshield_y)
    speed = length(ux, uy)
    if norm == 0 or speed == 0 or not math.isfinite(level):
        return cap
    heading_in = max(0.0, (dshield_x * ux + dshield_y * uy) / (norm * speed))
    distance = shield * (1.0 - shield / level) / norm if shield > 0 else 0.0
    closeness = 1.0 - min(1.0, max(0.0, distance / BRAKE_DISTANCE_M))
    return cap * (1.0 - (1.0 - MIN_SPEED_FRACTION) * heading_in * closeness)


NORMAL_RATE = 60.0
"""Sampled controller: the approach to the path is at most this rate (1/s) times the distance."""


def normal_limited(
    ux: float, uy: float, p: float, dp_x: float, dp_y: float, rate: float = NORMAL_RATE
) -> tuple[float, float]:
    """``u`` with its component along ``grad p`` limited to ``rate * |p| / |grad p|``.

    ``|p| / |grad p|`` is the first-order distance to the path. Along the closed loop
    ``dp/dt = -2 delta Lambda p``: the normal convergence rate is ``2 delta Lambda``,
    which for a steep path (``x^4 + y^4 - 400``: ``|grad p|`` ~ 360 on it) is far above
    what a robot sampled at 500 Hz with saturating wheels can follow; it then
    oscillates across the path with its wheels saturated in opposite directions and
    barely patrols. Limiting that rate keeps the tangential part of the command (the
    patrol) whole. For the paper's circle the rate is ``2 r^2`` (50/s at the start
    ``r = 5``), below the limit: nothing changes there.
    """
    norm2 = dp_x * dp_x + dp_y * dp_y
    if norm2 == 0:
        return ux, uy
    norm = math.sqrt(norm2)
    normal = (ux * dp_x + uy * dp_y) / norm
    limit = rate * abs(p) / norm
    if abs(normal) <= limit:
        return ux, uy
    excess = (normal - math.copysign(limit, normal)) / norm
    return ux - excess * dp_x, uy - excess * dp_y


def guarded(
    ux: float,
    uy: float,
    cap: float,
    shield: float,
    dshield_x: float,
    dshield_y: float,
    safety: SafetyFilter,
) -> tuple[float, float, float]:
    """The sampled robust controller's last stage: ``(ux, uy, cap)`` filtered and braked.

    :func:`filtered` on the nominal command ``u``, and :func:`braking_cap` from how much
    ``u`` heads into the obstacles; the caller then caps the command to ``cap``.
    """
    allowed = safety.bound(shield)
    vx, vy = filtered(ux, uy, dshield_x, dshield_y, allowed)
    return vx, vy, braking_cap(cap, shield, dshield_x, dshield_y, safety.level, ux, uy)
