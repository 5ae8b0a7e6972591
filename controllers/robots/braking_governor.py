"""The robot's safety layer: wheel commands that can always brake before an obstacle.

The robust rule keeps the *commanded* motion of the controlled point ``P`` out of
every C-space ellipse ``W_i`` (``docs/safety.md``). A physical robot cannot follow a
command that jumps: its wheels are driven by torque-limited servos, so a wheel's
speed changes at a bounded rate, and a robot heading into an obstacle at speed
needs room to stop. This module is the stage between the law and the wheels that
makes the guarantee hold for the robot (the argument: ``docs/safety.md``, "The
robot's guarantee: the braking governor"):

1. **Limits.** The law's wheel target is scaled down (both wheels by one factor, so
   the direction of ``P``'s motion is kept) to the top wheel speed, the yaw rate and
   the lateral acceleration the robot holds (:meth:`BrakingGovernor.turn_limited`).
2. **The certificate.** A candidate command ``c`` is applied only if applying it for
   one period and then ramping the commands to zero at ``alpha`` keeps ``P`` off
   every ``W_i``, bounded from the measured wheel speeds, the exact distance to each
   ellipse (:func:`ellipse_distance`) and the convexity of each ``W_i``
   (:meth:`BrakingGovernor.certified`); else the largest of ``c / 2^k`` that is,
   refined by bisection towards ``c / 2^(k-1)`` (:data:`REFINE_STEPS`).
3. **Braking.** When none is certified the previous command is ramped toward zero
   (:meth:`BrakingGovernor.braked`): the manoeuvre the last certificate covers, so
   by induction ``P`` never reaches a ``W_i``.

Units: m, s, rad; wheel speeds in rad/s. The C controller
(:mod:`controllers.robots.c_controller`) runs the same operations in the same order
(tested bit for bit).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

ELLIPSE_GEOMETRY = ("mx", "my", "cos", "sin", "a", "b")
"""Per obstacle, what the governor reads: centre, rotation of the ``a`` axis, ``a >= b``."""

SCALE_STEPS = 6
"""How often :meth:`BrakingGovernor.command` halves a target that is not certified."""

REFINE_STEPS = 4
"""Bisection steps of :meth:`BrakingGovernor.command` between the first certified half
``c / 2^k`` and the uncertified ``c / 2^(k-1)``: the command returned is within
``2^-REFINE_STEPS`` of the largest certified scale there (a halving alone lost up to
half the speed near obstacles: robots at 50-200 Hz ended "not patrolling" at 0.35-0.5 of
the speed asked, ``tests/test_governor_refinement.py``). Every command returned is
itself certified, so the guarantee's argument is unchanged."""

BISECTION_STEPS = 80
"""Bisection steps of :func:`ellipse_distance` (a fixed count: the same work every call)."""


def ellipse_distance(x: float, y: float, geometry: Sequence[float]) -> tuple[float, float, float]:
    """``(d, nx, ny)``: distance (m) from ``(x, y)`` to the filled ellipse and the unit normal.

    ``geometry`` is one :data:`ELLIPSE_GEOMETRY` row; ``n`` is the gradient of the distance
    (from the nearest point of the ellipse to ``(x, y)``); inside (or on) the ellipse
    ``d = 0`` and ``n`` is the outward normal of the ellipse's level set through the
    point. Eberly's method ("Distance from a point to an ellipse"): bisection on the
    Lagrange multiplier, at most :data:`BISECTION_STEPS` steps.
    """
    mx, my, c, s, a, b = geometry
    dx = x - mx
    dy = y - my
    u = c * dx + s * dy
    v = -s * dx + c * dy
    y0 = abs(u)
    y1 = abs(v)
    z0 = y0 / a
    z1 = y1 / b
    g = z0 * z0 + z1 * z1 - 1.0
    if g <= 0.0:
        gu = u / (a * a)
        gv = v / (b * b)
        norm = math.sqrt(gu * gu + gv * gv)
        if norm == 0.0:
            return 0.0, 1.0, 0.0
        return 0.0, (c * gu - s * gv) / norm, (s * gu + c * gv) / norm
    if y1 == 0.0:
        x0 = a
        x1 = 0.0
    elif y0 == 0.0:
        x0 = 0.0
        x1 = b
    else:
        r0 = (a / b) * (a / b)
        n0 = r0 * z0
        s0 = z1 - 1.0
        s1 = math.sqrt(n0 * n0 + z1 * z1) - 1.0
        root = s0
        for _ in range(BISECTION_STEPS):
            root = 0.5 * (s0 + s1)
            if root in (s0, s1):
                break
            ratio0 = n0 / (root + r0)
            ratio1 = z1 / (root + 1.0)
            value = ratio0 * ratio0 + ratio1 * ratio1 - 1.0
            if value > 0.0:
                s0 = root
            elif value < 0.0:
                s1 = root
            else:
                break
        x0 = r0 * y0 / (root + r0)
        x1 = y1 / (root + 1.0)
    ex = math.copysign(y0 - x0, u)
    ey = math.copysign(y1 - x1, v)
    distance = math.sqrt(ex * ex + ey * ey)
    return distance, (c * ex - s * ey) / distance, (s * ex + c * ey) / distance


def ellipse_lower_bound(x: float, y: float, geometry: Sequence[float]) -> float:
    """A cheap lower bound (m) of :func:`ellipse_distance`: ``b (|x - m|_E - 1)``.

    For ``y`` in the ellipse ``|x - y| >= b |x - y|_E >= b (|x - m|_E - 1)``.
    """
    mx, my, c, s, a, b = geometry
    dx = x - mx
    dy = y - my
    z0 = (c * dx + s * dy) / a
    z1 = (-s * dx + c * dy) / b
    return b * (math.sqrt(z0 * z0 + z1 * z1) - 1.0)


def geometry_row(
    center: Sequence[float], semi_axes: tuple[float, float, float]
) -> tuple[float, ...]:
    """The :data:`ELLIPSE_GEOMETRY` row of an ellipse (centre; ``(a, b, angle)``)."""
    a, b, angle = semi_axes
    return (float(center[0]), float(center[1]), math.cos(angle), math.sin(angle), a, b)


def closing_share(nx: float, ny: float, vx: float, vy: float, norm: float, spread: float) -> float:
    """The share of ``P``'s motion towards an obstacle of outward normal ``(nx, ny)``.

    ``min(1, max(0, -n . v / |v|) + delta)`` for the command's velocity ``v`` (norm
    ``|v|``) and the spread ``delta`` of its direction; 1 where the direction is unknown
    (``delta >= 1`` or ``v = 0``).
    """
    if norm <= 0.0 or spread >= 1.0:
        return 1.0
    return min(1.0, max(0.0, -(nx * vx + ny * vy) / norm) + spread)


@dataclass(frozen=True)
class BrakingGovernor:
    """The wheel-command stage of the module docstring.

    Attributes:
      wheel_accel: ``alpha`` (rad/s^2): the largest change of a wheel command per second
        (:mod:`patrolnav_mj.mujoco.drive_dynamics` derives it from the robot's model).
      max_yaw_rate: ``omega_max`` (rad/s): targets turning faster are scaled down (both
        wheels by one factor: the direction of ``P``'s motion is kept), so the wheels'
        velocity-product torques leave the servos room to brake at ``alpha``.
      max_lateral_accel: ``a_lat`` (m/s^2): targets with ``|v omega|`` above it are scaled
        down (by ``sqrt``: ``v omega`` scales with the square) so the tyres keep their grip.
      max_wheel_speed: ``w_top`` (rad/s): targets are scaled to ``max |w| <= w_top``.
      period: ``T`` (s), the control period.
      servo_error: ``e_s`` (rad/s): how far a wheel's speed may be from its command.
      speed_error: ``e_v`` (m/s): the largest speed of ``P`` that wheel-speed errors of
        ``e_s`` cause.
      error_distance: ``E_w`` (m): the most the wheels' errors move ``P`` over any braking
        manoeuvre (measured over windows as long as the longest one, ``w_top / alpha``).
      heading_drift: ``H_w`` (rad): the most the wheels' errors turn the heading over any
        braking manoeuvre (measured likewise).
      tail: distance (m) ``P`` may still move once the commands are zero.
      wheel_radius, half_track, offset: ``r``, ``b/2``, ``l`` (m).
      obstacles: one :data:`ELLIPSE_GEOMETRY` row per C-space ellipse (each convex).
      approach: ``()`` (static obstacles), or per obstacle the fastest its boundary
        moves (m/s; 0 for one that stands still): a moving obstacle is only checked until
        the next certificate (:meth:`_clear_of_moving`), not over the braking tail: a
        robot braking to a stop cannot outrun an obstacle, and allowing for the obstacle
        there stopped the robot in its way (``docs/safety.md``, "Moving obstacles"). The
        rows are the obstacles' poses at the step.
    """

    wheel_accel: float
    max_yaw_rate: float
    max_lateral_accel: float
    max_wheel_speed: float
    period: float
    servo_error: float
    speed_error: float
    error_distance: float
    heading_drift: float
    tail: float
    wheel_radius: float
    half_track: float
    offset: float
    obstacles: tuple[tuple[float, ...], ...]
    approach: tuple[float, ...] = ()

    def turn_limited(self, left: float, right: float) -> tuple[float, float]:
        """``(left, right)`` scaled down alike to meet the three limits.

        ``|w| <= w_top``, ``|omega| <= omega_max`` and ``|v omega| <= a_lat``.
        """
        largest = max(abs(left), abs(right))
        if largest > self.max_wheel_speed:
            scale = self.max_wheel_speed / largest
            left = left * scale
            right = right * scale
        yaw = self.wheel_radius * (right - left) / (2.0 * self.half_track)
        if abs(yaw) > self.max_yaw_rate:
            scale = self.max_yaw_rate / abs(yaw)
            left = left * scale
            right = right * scale
            yaw = yaw * scale
        lateral = abs(0.5 * self.wheel_radius * (left + right) * yaw)
        if lateral > self.max_lateral_accel:
            scale = math.sqrt(self.max_lateral_accel / lateral)
            return left * scale, right * scale
        return left, right

    def braked(self, wheels: tuple[float, float]) -> tuple[float, float]:
        """``b(c)``: wheel commands ``c`` ramped toward zero by ``alpha T`` (one factor)."""
        largest = max(abs(wheels[0]), abs(wheels[1]))
        step = self.wheel_accel * self.period
        if largest <= step:
            return 0.0, 0.0
        scale = 1.0 - step / largest
        return wheels[0] * scale, wheels[1] * scale

    def certified(
        self,
        x: float,
        y: float,
        theta: float,
        wheels: tuple[float, float],
        command: tuple[float, float],
        bounds: list[float] | None = None,
        exact: list[tuple[float, float, float] | None] | None = None,
    ) -> bool:
        """Whether applying ``command`` for one period, then braking, keeps ``P`` off every ``W_i``.

        ``bounds`` (each obstacle's :func:`ellipse_lower_bound` at ``P``) and ``exact`` (its
        :func:`ellipse_distance`, ``None`` until needed, filled in here) let the candidates
        of one step share the distances, which depend on ``P`` alone.

        ``wheels`` are the measured wheel speeds ``w``, ``command`` the candidate ``c``.
        During the period the wheels move from ``w`` toward ``c``, so ``P`` travels at most
        ``T max(s(w), s(c))``; then the commands ramp from ``c`` to zero at ``alpha`` (one
        factor for both wheels: the body-frame direction of ``P``'s velocity is kept),
        ``n = ceil(1/q) - 1`` more periods with ``q = alpha T / max |c|``, in which ``P``
        travels at most ``T s(c) (n - q n (n + 1) / 2)``: ``S`` in all. The wheels' errors
        (within ``e_s`` of the commands) add ``E = min(T e_v (n + 2), E_w) + tail``. The
        direction of motion stays within ``delta`` of ``v(c)``'s (as a bound of the
        cosine): the spread ``(|v(w) - v(c)| + e_v) / s(c)`` of the period, the heading's
        turn (the same sums with ``|omega|`` for ``s``), and the heading's error
        ``min(2 r e_s / b x time, H_w)``. Along the normal ``n_i`` of obstacle ``i``, then,
        ``P`` moves at most ``S min(1, max(0, -n_i . v(c) / s(c)) + delta) + E``. Each ``W_i``
        is convex, so its distance is at least ``d_i(P) + n_i . (P' - P)`` at every later
        point ``P'``: the command is certified when ``d_i(P)`` exceeds that bound for every
        obstacle (those farther than ``S + E``, by a cheap lower bound, need no exact
        distance).
        """
        r = self.wheel_radius
        ratio = self.offset * r / (2.0 * self.half_track)
        turning = r / (2.0 * self.half_track)
        es = self.servo_error
        forward = 0.5 * r * (command[0] + command[1])
        lateral = ratio * (command[1] - command[0])
        norm = math.sqrt(forward * forward + lateral * lateral)
        fw = 0.5 * r * (wheels[0] + wheels[1])
        lw = ratio * (wheels[1] - wheels[0])
        measured = math.sqrt(fw * fw + lw * lw)
        yaw = abs(turning * (command[1] - command[0]))
        yaw_now = max(yaw, abs(turning * (wheels[1] - wheels[0])))
        largest = max(abs(command[0]), abs(command[1]))
        step = self.wheel_accel * self.period
        n = 0.0
        braking = 0.0
        if largest > 0.0:
            q = step / largest
            n = math.ceil(largest / step) - 1.0
            braking = n - q * n * (n + 1.0) * 0.5
        travel = self.period * (max(measured, norm) + norm * braking)
        error = min(self.period * self.speed_error * (n + 2.0), self.error_distance) + self.tail
        reach = travel + error
        spread = 1.0
        if norm > 0.0:
            gap = math.sqrt((fw - forward) * (fw - forward) + (lw - lateral) * (lw - lateral))
            duration = self.period * (n + 2.0) + es / self.wheel_accel
            drift = min((r * es / self.half_track) * duration, self.heading_drift)
            turn = self.period * (yaw_now + yaw * braking) + drift
            spread = (gap + self.speed_error) / norm + turn
        c = math.cos(theta)
        s = math.sin(theta)
        vx = forward * c - lateral * s
        vy = forward * s + lateral * c
        if bounds is None:
            bounds = [ellipse_lower_bound(x, y, geometry) for geometry in self.obstacles]
        if exact is None:
            exact = [None] * len(self.obstacles)
        for index, geometry in enumerate(self.obstacles):
            if self.approach and self.approach[index] > 0.0:
                moving = (max(measured, norm), vx, vy, norm, spread)
                if not self._clear_of_moving(x, y, geometry, index, moving, exact):
                    return False
                continue
            if bounds[index] > reach:
                continue
            known = exact[index]
            if known is None:
                known = exact[index] = ellipse_distance(x, y, geometry)
            distance, nx, ny = known
            closing = closing_share(nx, ny, vx, vy, norm, spread)
            if distance <= travel * closing + error:
                return False
        return True

    def _clear_of_moving(
        self,
        x: float,
        y: float,
        geometry: Sequence[float],
        index: int,
        motion: tuple[float, float, float, float, float],
        exact: list[tuple[float, float, float] | None],
    ) -> bool:
        """A moving obstacle: ``P`` does not drive into it before the next certificate.

        ``motion``: ``(s, vx, vy, |v(c)|, delta)``, the speed bound of the period, the
        command's velocity of ``P`` and the spread of its direction (:meth:`certified`).
        Over the horizon ``2 T`` the gap closes by at most ``2 T (s closing + e_v + v_i)``
        plus the tail, ``closing = min(1, max(0, -n_i . v(c) / |v(c)|) + delta)``: the part
        of ``P``'s motion towards the obstacle, as for a static one. A command that takes
        ``P`` away is therefore not slowed down (slowing down in front of an obstacle
        that closes in is what lets it hit the robot). The braking tail is not bounded here:
        a robot braking to a stop cannot outrun an obstacle, so against a moving one the
        manoeuvre that keeps the robot safe is the law's (its feed-forward moves ``P`` away
        at the obstacle's speed, ``docs/safety.md``, "Moving obstacles"), not the stop.
        """
        speed, vx, vy, norm, spread = motion
        horizon = 2.0 * self.period
        known = exact[index]
        if known is None:
            known = exact[index] = ellipse_distance(x, y, geometry)
        distance, nx, ny = known
        closing = closing_share(nx, ny, vx, vy, norm, spread)
        gap = horizon * (speed * closing + self.speed_error + self.approach[index]) + self.tail
        return distance > gap

    def command(
        self,
        x: float,
        y: float,
        theta: float,
        wheels: tuple[float, float],
        target: tuple[float, float],
        previous: tuple[float, float],
    ) -> tuple[float, float, bool]:
        """``(left, right, braking)``: the wheel commands for ``P = (x, y)``, heading ``theta``.

        ``wheels``: the measured wheel speeds (rad/s); ``previous``: the last command. The
        law's ``target`` (turn-limited) when :meth:`certified`, else the first
        ``target / 2^k`` (``k = 1 ..`` :data:`SCALE_STEPS`) that is, grown by
        :data:`REFINE_STEPS` bisection steps towards ``target / 2^(k-1)`` (a scale is
        kept only when certified); when none is, the braked ``previous`` command
        (``braking`` True): the manoeuvre the last certified command's certificate covers.

        Among moving obstacles no command may be certified while ``P`` is close to one
        (the measured speed alone fills the gap). Braking then holds the robot in the
        obstacle's way, its heading unchanged (a robot braked to a stop cannot outrun an
        obstacle), so the turn-limited ``target`` is applied instead whenever the
        obstacles that stand still certify it: the law's command, whose feed-forward
        moves ``P`` away from the moving ones (``docs/safety.md``, "Moving obstacles").
        """
        left, right = self.turn_limited(*target)
        limited = (left, right)
        bounds = [ellipse_lower_bound(x, y, geometry) for geometry in self.obstacles]
        exact: list[tuple[float, float, float] | None] = [None] * len(self.obstacles)
        for k in range(SCALE_STEPS + 1):
            if self.certified(x, y, theta, wheels, (left, right), bounds, exact):
                if k == 0:
                    return left, right, False
                low, high = 1.0, 2.0  # certified at low x (left, right), not at high x
                for _ in range(REFINE_STEPS):
                    middle = 0.5 * (low + high)
                    candidate = (left * middle, right * middle)
                    if self.certified(x, y, theta, wheels, candidate, bounds, exact):
                        low = middle
                    else:
                        high = middle
                return left * low, right * low, False
            left = 0.5 * left
            right = 0.5 * right
        if any(speed > 0.0 for speed in self.approach) and self._standing().certified(
            x, y, theta, wheels, limited
        ):
            return limited[0], limited[1], False  # a moving obstacle: the law's manoeuvre
        left, right = self.braked(previous)
        return left, right, True

    def _standing(self) -> BrakingGovernor:
        """The same governor over the obstacles that stand still (``approach`` 0) only."""
        kept = [i for i, speed in enumerate(self.approach) if speed <= 0.0]
        return dataclasses.replace(
            self, obstacles=tuple(self.obstacles[i] for i in kept), approach=()
        )
