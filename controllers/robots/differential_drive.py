"""From the paper's virtual command to wheel speeds of a differential-drive robot.

The chain, evaluated at every control step from the measured pose
``(x, y, theta)`` of the controlled point ``P`` (``l`` ahead of the axle):

0. ``F0``'s approach to the path is limited to ``NORMAL_RATE`` (60/s) times the
   distance (:func:`controllers.fields.switching_law.normal_limited`: a steep path's
   normal gain is beyond what the sampled robot can follow; inactive on the
   paper's circle);
1. the supervisory closed loop (17): ``u = F0 + sigma K`` with ``sigma`` from
   rule (14); above ``speed_cap`` the share of ``F0`` along the path is shortened
   first (:func:`controllers.fields.switching_law.approach_first`: the approach to
   the path keeps its rate whatever ``u_p``), then the command is scaled as a whole;
   *sampled-data sliding*: inside the band ``|phi| / |grad phi| < band`` of the
   switching curve where both one-sided fields point at it (``a+ > 0 > a-``),
   the command is the Filippov equivalent field ``F0 + sigma_eq K``,
   ``sigma_eq = -(grad phi . F0) / (grad phi . K)``, capped, plus a normal
   pull ``-k (phi / |grad phi|) n`` back onto the curve. (Applying rule (14)
   at a sampling rate would make the command flip between ``F0 + K`` and
   ``F0 - K``, nearly opposite directions, at every step: chattering.)
   Elsewhere the branch has a hysteresis of ``hysteresis`` metres across the
   curve (the controller keeps the branch in force). Under the robust rule
   (:mod:`controllers.fields.switching_law`) the command passes the barrier filter,
   and where sampled sliding would break the barrier constraint the controller
   commits to the branch ``sign(u_p)`` until rule (14) agrees with it again
   past the hysteresis (a second piece of state: committed or not); the speed
   cap falls near the buffer (:func:`controllers.fields.switching_law.braking_cap`).
2. the command is scaled as a whole to ``|u| <= speed_cap``;
3. point-offset feedback linearization: ``(v, omega)`` with ``Pdot = u``;
4. differential-drive inverse kinematics ``w_R,L = (v +- omega b / 2) / r``;
5. saturation: both wheels are scaled by one factor so that
   ``max |w| <= w_max``; the curvature ``omega / v`` (and the direction of
   ``Pdot``) is kept.
6. with a governor (the robust rule in MuJoCo): the robot's limits and the braking
   certificate of :mod:`controllers.robots.braking_governor`, from the measured wheel
   speeds.

Units: m, s, rad; wheel speeds in rad/s.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from controllers.fields.supervisory import SupervisoryField
from controllers.fields.switching_law import (
    BRANCH_OUTPUTS,
    NORMAL_RATE,
    Out,
    approach_first,
    capped,
    equivalent_sigma,
    guarded,
    normal_limited,
    rule_sigma,
    safety_excess,
)
from controllers.robots.braking_governor import BrakingGovernor
from controllers.robots.kinematic_models import point_offset_linearization

NO_BRANCH = 0.0
"""The controller's branch before its first command and while sliding."""


@dataclass(frozen=True)
class DifferentialDrive:
    """Wheel geometry: radius ``r`` (m), track ``b`` (m, between wheel centres), limit (rad/s)."""

    wheel_radius: float
    track_width: float
    max_wheel_speed: float

    def wheel_speeds(self, v: float, omega: float) -> tuple[float, float]:
        """``(w_left, w_right)`` (rad/s) for speed ``v`` (m/s) and yaw rate ``omega`` (rad/s)."""
        half = 0.5 * self.track_width
        return (v - omega * half) / self.wheel_radius, (v + omega * half) / self.wheel_radius

    def body_velocity(self, left: float, right: float) -> tuple[float, float]:
        """``(v, omega)`` of wheel speeds (the forward kinematics)."""
        v = 0.5 * self.wheel_radius * (left + right)
        omega = self.wheel_radius * (right - left) / self.track_width
        return v, omega

    def command_wheels(
        self, ux: float, uy: float, theta: float, offset: float
    ) -> tuple[float, float]:
        """Saturated ``(w_left, w_right)`` (rad/s) moving the controlled point at ``(ux, uy)``.

        Point-offset linearization: the point ``offset`` (m) ahead of the axle, heading
        ``theta`` (rad), commanded at ``(ux, uy)`` (m/s).
        """
        v, omega = point_offset_linearization(ux, uy, theta, offset)
        left, right = self.wheel_speeds(v, omega)
        return self.saturate(left, right)

    def saturate(self, left: float, right: float) -> tuple[float, float]:
        """Scale both wheels by one factor so neither exceeds the limit (keeps the curvature)."""
        largest = max(abs(left), abs(right))
        if largest <= self.max_wheel_speed:
            return left, right
        scale = self.max_wheel_speed / largest
        return left * scale, right * scale


@dataclass
class PatrolController:
    """The paper's controller for a differential-drive robot (the chain of the module docstring).

    Args:
      field: the supervisory closed loop.
      drive: wheel geometry and limit.
      offset: ``l`` (m).
      speed_cap: largest ``|u|`` (m/s).
      sliding_gain: ``k`` (1/s), rate of the pull back onto the switching curve.
      band: half-width (m) of the band around the curve where sliding is applied.
      hysteresis: the branch changes only once the point is this far (m) past the
        curve, so sensor noise cannot flip it (the start sits on a repulsive part
        of the curve in the paper's scenarios).
      approach_rate: the normal gain (1/s) where the speed cap shortens the patrol share
        (:func:`controllers.fields.switching_law.approach_first`); default ``NORMAL_RATE``.
      governor: the physical robot's last stage (limited, certified wheel commands and
        braking, :mod:`controllers.robots.braking_governor`); ``None``: the wheel
        commands of the chain are applied as they are.
    """

    field: SupervisoryField
    drive: DifferentialDrive
    offset: float
    speed_cap: float
    sliding_gain: float = 10.0
    band: float = 0.05
    hysteresis: float = 0.01
    governor: BrakingGovernor | None = None
    approach_rate: float = NORMAL_RATE

    def __post_init__(self) -> None:
        self._evaluate = self.field.evaluate
        self._switching = self.field.has_switching
        self._safety = self.field.safety
        self._commit = self.field.commit_sign
        self._sigma = NO_BRANCH
        self._committed = False
        self._wheels = (0.0, 0.0)
        self.braking = False
        """Whether the governor braked at the last command."""

    def reset(self) -> None:
        """Forget the branch in force (call at the start of every episode)."""
        self._sigma = NO_BRANCH
        self._committed = False
        self._wheels = (0.0, 0.0)
        self.braking = False

    def virtual_command(self, x: float, y: float) -> tuple[float, float, float]:
        """``(ux, uy, sigma)``: the capped command of (17) at the controlled point (m/s)."""
        values = self._evaluate(x, y)
        self._before_branch(values, x, y)
        F0x, F0y, Kx, Ky, phi, dpx, dpy = values[BRANCH_OUTPUTS]
        F0x, F0y = normal_limited(F0x, F0y, values[Out.P], values[Out.DP_X], values[Out.DP_Y])
        cap = self.speed_cap
        safety = self._safety
        allowed = dbx = dby = 0.0
        if safety is not None:
            allowed = safety.bound(values[Out.SHIELD])
            dbx, dby = values[Out.DSHIELD_X], values[Out.DSHIELD_Y]
        p, px, py = values[Out.P], values[Out.DP_X], values[Out.DP_Y]
        if not self._switching:
            ux, uy = approach_first(F0x, F0y, Kx, Ky, 1.0, cap, p, px, py, self.approach_rate)
            if safety is not None:
                ux, uy, cap = self._guarded(ux, uy, cap, values, x, y)
            return (*capped(ux, uy, cap), 1.0)
        normal_F0 = dpx * F0x + dpy * F0y
        normal_K = dpx * Kx + dpy * Ky
        gradient2 = dpx * dpx + dpy * dpy
        if (
            not self._committed
            and normal_K > 0
            and normal_F0 + normal_K > 0 > normal_F0 - normal_K
            and phi * phi < self.band * self.band * gradient2
        ):
            sigma = equivalent_sigma(normal_F0, normal_K)
            ux, uy = F0x + sigma * Kx, F0y + sigma * Ky
            if safety is None or safety_excess(ux, uy, dbx, dby, allowed) < 0:
                ux, uy = capped(ux, uy, cap)
                pull = self.sliding_gain * phi / gradient2
                ux, uy = ux - pull * dpx, uy - pull * dpy
                if safety is not None:
                    ux, uy, cap = self._guarded(ux, uy, cap, values, x, y)
                self._sigma = NO_BRANCH
                return (*capped(ux, uy, cap), sigma)
            # robust rule: the sliding motion meets the barrier constraint
            self._sigma, self._committed = self._commit, True
        rule = rule_sigma(phi)
        clear = phi * phi > self.hysteresis * self.hysteresis * gradient2
        if self._committed:
            if rule == self._sigma and clear:
                self._committed = False  # rule (14) agrees again, past the hysteresis
        elif self._sigma == NO_BRANCH or clear:
            self._sigma = rule  # first step, after sliding, or clearly on one side
        sigma = self._sigma
        ux, uy = approach_first(F0x, F0y, Kx, Ky, sigma, cap, p, px, py, self.approach_rate)
        if safety is not None:
            ux, uy, cap = self._guarded(ux, uy, cap, values, x, y)
        return (*capped(ux, uy, cap), sigma)

    def _before_branch(self, values: Sequence[float], x: float, y: float) -> None:
        """What a subclass does with the field's values before rule (14) (a lone robot: none)."""

    def _guarded(
        self, ux: float, uy: float, cap: float, values: Sequence[float], x: float, y: float
    ) -> tuple[float, float, float]:
        """The robust rule's last stage at ``(x, y)`` (:func:`guarded`; a fleet's adds a turn)."""
        assert self._safety is not None
        dbx, dby = values[Out.DSHIELD_X], values[Out.DSHIELD_Y]
        return guarded(ux, uy, cap, values[Out.SHIELD], dbx, dby, self._safety)

    def wheel_command(
        self,
        x: float,
        y: float,
        theta: float,
        wheels: tuple[float, float] = (0.0, 0.0),
    ) -> tuple[float, float, float]:
        """``(w_left, w_right, sigma)`` (rad/s) for ``P = (x, y)`` and heading ``theta``.

        ``wheels``: the measured wheel speeds (rad/s), which the governor reads.
        """
        ux, uy, sigma = self.virtual_command(x, y)
        target = self.drive.command_wheels(ux, uy, theta, self.offset)
        governor = self.governor
        if governor is None:
            return (*target, sigma)
        left, right, self.braking = governor.command(x, y, theta, wheels, target, self._wheels)
        self._wheels = (left, right)
        return left, right, sigma
