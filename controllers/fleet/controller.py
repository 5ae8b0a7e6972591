"""The fleet's control step: every robot's chain among the others, from one snapshot.

:class:`FleetController` holds one sampled controller per robot
(:class:`~controllers.robots.moving_controller.MovingPatrolController` on the robot's
:class:`~controllers.fleet.field.FleetField`). At each control step, from the robots'
controlled points ``P`` ``(N, 2)`` and headings of that instant, in this order:

1. the velocities ``V_k = (P_k - P_k^-) / T`` of the points since the last control step
   (``T``: the control period; zero at the first step);
2. the spacing term's factors (:func:`spacing_factors`: the shared loop's phases, the slot
   errors, the factors);
3. for each robot ``j`` in order: its field gets the others' ``P_k`` and ``V_k`` and its
   factor; the braking governor (physical robots) the others' discs as rows
   ``(P_k, 1, 0, rho_jk, rho_jk)`` with approach speed the other's command cap (it closes
   at most that fast until the next control step); then its command.

The compiled twin is ``csrc/fleet_chain.c`` (:mod:`controllers.fleet.c_fleet`): the same
operations in the same order. Units: m, s, rad.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from controllers.fields.moving_field import SHIELD_T
from controllers.fields.passing import (
    disc_view,
    passing_filtered,
    passing_share,
    patrol_direction,
    responsibility,
)
from controllers.fields.switching_law import Out, braking_cap, length
from controllers.fleet.field import FleetField
from controllers.fleet.members import Fleet
from controllers.fleet.phase import slot_errors, speed_factors
from controllers.robots.braking_governor import BrakingGovernor
from controllers.robots.differential_drive import DifferentialDrive, PatrolController
from controllers.robots.moving_controller import MovingPatrolController, governor_at

PassingView = tuple[float, float, float, float, float, float, float, float]
NO_VIEW: PassingView = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
"""``(share, nx, ny, vx, vy, tx, ty, pace)``: :func:`~controllers.fields.passing.passing_filtered`'s
view."""

SPEED_CAP_FRACTION = 0.75
"""The command's speed cap: this share of the robot's top speed ``r w_max`` (as in MuJoCo)."""


def speed_cap(fleet: Fleet, j: int) -> float:
    """Robot ``j``'s command cap (m/s): :data:`SPEED_CAP_FRACTION` of ``r w_max``, or the limit."""
    scenario = fleet.members[j].problem.scenario
    cap = SPEED_CAP_FRACTION * scenario.robot.max_speed
    if scenario.control.speed_limit is not None:
        cap = min(cap, scenario.control.speed_limit)
    return cap


def spacing_factors(fleet: Fleet, positions: np.ndarray) -> np.ndarray:
    """``(N,)`` patrol-speed factors at points ``(N, 2)`` (1 for robots off the shared loop)."""
    factors = np.ones(fleet.size)
    loop = fleet.loop
    if loop is None:
        return factors
    shared = [j for j in range(fleet.size) if fleet.members[j].shared]
    phases = [loop.phase_of(float(positions[j, 0]), float(positions[j, 1])) for j in shared]
    control = fleet.scenario.control
    speed = control.speed if control.speed is not None else 1.0
    errors = slot_errors(phases, loop.length)
    settings = fleet.scenario.fleet
    values = speed_factors(errors, speed, settings.spacing_gain, settings.speed_share)
    for j, value in zip(shared, values, strict=True):
        factors[j] = value
    return factors


class FleetPatrolController(MovingPatrolController):
    """Robot ``j``'s sampled controller: :class:`MovingPatrolController` with the keep-right turn.

    ``passing = False`` leaves the turn out (the negative control of the tie-break; the
    Python controller only).

    Both filters of the chain (the robust rule's and the moving one) are
    :func:`~controllers.fields.passing.passing_filtered`, with the other robots' share of
    ``grad h``, their direction and velocity (:func:`~controllers.fields.passing.disc_view`).
    """

    passing: bool = True

    def _view(self, values: Sequence[float], x: float, y: float) -> PassingView:
        """The keep-right turn's view at ``(x, y)`` (:func:`disc_view`, the patrol direction)."""
        field = self.timed
        assert isinstance(field, FleetField) and self._safety is not None
        shield, dsx, dsy = values[Out.SHIELD], values[Out.DSHIELD_X], values[Out.DSHIELD_Y]
        rows, rates = field.rows(self.time)
        discs, nx, ny, vx, vy = disc_view(x, y, rows, rates, field.statics, dsx, dsy)
        share = passing_share(discs, shield, length(dsx, dsy), self._safety.level)
        tx, ty = patrol_direction(values[Out.DP_X], values[Out.DP_Y], field.side)
        return share, nx, ny, vx, vy, tx, ty, field.pace

    def _before_branch(self, values: Sequence[float], x: float, y: float) -> None:
        """The keep-right view of this command (both filters of the chain read it)."""
        passing = self._safety is not None and self.passing
        self._pass_view = self._view(values, x, y) if passing else NO_VIEW

    def _guarded(
        self, ux: float, uy: float, cap: float, values: Sequence[float], x: float, y: float
    ) -> tuple[float, float, float]:
        """:func:`~controllers.fields.switching_law.guarded` with the keep-right turn."""
        safety = self._safety
        assert safety is not None
        shield, dsx, dsy = values[Out.SHIELD], values[Out.DSHIELD_X], values[Out.DSHIELD_Y]
        view = self._pass_view
        vx, vy = passing_filtered(ux, uy, dsx, dsy, safety.bound(shield), 0.0, view)
        return vx, vy, braking_cap(cap, shield, dsx, dsy, safety.level, ux, uy)

    def virtual_command(self, x: float, y: float) -> tuple[float, float, float]:
        """The chain's command, then the moving filter with the keep-right turn."""
        ux, uy, sigma = PatrolController.virtual_command(self, x, y)
        safety = self._safety
        if safety is None:
            return ux, uy, sigma
        values = self._last
        allowed = safety.bound(values[Out.SHIELD])
        dsx, dsy = values[Out.DSHIELD_X], values[Out.DSHIELD_Y]
        vx, vy = passing_filtered(ux, uy, dsx, dsy, allowed, values[SHIELD_T], self._pass_view)
        return vx, vy, sigma


class FleetController:
    """The fleet's controllers and their shared step (module docstring).

    Args:
      fleet: the resolved fleet.
      governors: per robot its braking governor on its static obstacles (``None``: the
        kinematic model, or off the robust rule); default none.
      period: the control period ``T`` (s).
      feed_forward: ``False``: the discs' ``dh/dt`` is zero (the negative control).
      approach_rates: per robot the chain's normal gain (1/s); default the chain's.
      passing: ``False``: no keep-right turn (the negative control of the tie-break).
    """

    def __init__(
        self,
        fleet: Fleet,
        period: float,
        *,
        governors: Sequence[BrakingGovernor | None] | None = None,
        feed_forward: bool = True,
        approach_rates: Sequence[float] | None = None,
        passing: bool = True,
    ) -> None:
        self.fleet = fleet
        self.period = float(period)
        n = fleet.size
        starts = fleet.starts()
        radii = fleet.radii()
        self.caps = np.array([speed_cap(fleet, j) for j in range(n)])
        self.others = [[k for k in range(n) if k != j] for j in range(n)]
        self.fields: list[FleetField] = []
        self.controllers: list[FleetPatrolController] = []
        self._governors: list[BrakingGovernor | None] = []
        for j, member in enumerate(fleet.members):
            problem = member.problem
            robot = problem.scenario.robot
            others = self.others[j]
            field = FleetField(
                problem,
                [fleet.members[k].name for k in others],
                starts[others],
                radii[j, others],
                feed_forward=feed_forward,
            )
            governor = None if governors is None else governors[j]
            if governor is not None and field.static.safety is not None:
                governor = dataclasses.replace(
                    governor,
                    obstacles=(
                        *governor.obstacles,
                        *(_disc_row(starts[k], radii[j, k]) for k in others),
                    ),
                    approach=(0.0,) * (len(governor.obstacles) + len(others)),
                )
            else:
                governor = None
            extra = {} if approach_rates is None else {"approach_rate": approach_rates[j]}
            controller = FleetPatrolController(
                field=field.static,
                drive=DifferentialDrive(
                    robot.wheel_radius, robot.track_width, robot.max_wheel_speed
                ),
                offset=robot.offset,
                speed_cap=float(self.caps[j]),
                governor=governor,
                timed=field,
                **extra,  # type: ignore[arg-type]
            )
            controller._base_governor = governor  # the rows are the fleet's (observe)
            controller.passing = passing
            self.fields.append(field)
            self.controllers.append(controller)
            self._governors.append(governor)
        self.reset()

    def reset(self) -> None:
        """Forget the branches and the last positions (the start of an episode)."""
        for controller in self.controllers:
            controller.reset()
        self._previous: np.ndarray | None = None
        self.factors = np.ones(self.fleet.size)
        self.velocities = np.zeros((self.fleet.size, 2))

    def observe(self, positions: np.ndarray, t: float) -> None:
        """Steps 1-2 and each field's and governor's view of the others (module docstring)."""
        positions = np.asarray(positions, float)
        if self._previous is None:
            velocities = np.zeros_like(positions)
        else:
            velocities = (positions - self._previous) / self.period
        self._previous = positions.copy()
        self.velocities = velocities
        self.factors = spacing_factors(self.fleet, positions)
        radii = self.fleet.radii()
        self.reaches = [
            stopping_reach(governor, length(float(v[0]), float(v[1])))
            for governor, v in zip(self._governors, velocities, strict=True)
        ]
        for j, (field, controller) in enumerate(zip(self.fields, self.controllers, strict=True)):
            others = self.others[j]
            seen = np.array(
                [
                    responsibility(positions[j], velocities[j], positions[k], velocities[k])
                    for k in others
                ]
            )
            fed = velocities[others] * seen[:, None] if others else velocities[others]
            field.track(positions[others], fed, float(self.factors[j]), t)
            controller.time = t
            governor = self._governors[j]
            if governor is not None:
                statics = len(governor.obstacles) - len(others)
                rows = governor.obstacles[:statics] + tuple(
                    _disc_row(positions[k], radii[j, k] + self.reaches[k]) for k in others
                )
                controller.governor = governor_at(governor, rows)

    def virtual_commands(self, positions: np.ndarray, t: float) -> np.ndarray:
        """``(N, 2)``: every robot's command ``u_j`` (m/s) at points ``(N, 2)`` (kinematic)."""
        self.observe(positions, t)
        out = np.zeros((self.fleet.size, 2))
        for j, controller in enumerate(self.controllers):
            ux, uy, _ = controller.virtual_command(float(positions[j, 0]), float(positions[j, 1]))
            out[j] = ux, uy
        return out

    def wheel_commands(
        self, positions: np.ndarray, headings: np.ndarray, wheels: np.ndarray, t: float
    ) -> np.ndarray:
        """``(N, 3)``: every robot's ``(w_left, w_right, sigma)`` (rad/s) (the physical robots).

        ``wheels``: ``(N, 2)`` the measured wheel speeds (rad/s).
        """
        self.observe(positions, t)
        out = np.zeros((self.fleet.size, 3))
        for j, controller in enumerate(self.controllers):
            x, y = float(positions[j, 0]), float(positions[j, 1])
            measured = (float(wheels[j, 0]), float(wheels[j, 1]))
            out[j] = super(MovingPatrolController, controller).wheel_command(
                x, y, float(headings[j]), measured
            )
        return out


def stopping_reach(governor: BrakingGovernor | None, speed: float) -> float:
    """How far (m) a robot's ``P`` may still go if it brakes now, at ``P``'s speed ``speed``.

    ``speed (T + w_top / (2 alpha)) + min(e_v (2 T + share w_top / alpha), E_w) + tail``
    (``share = min(1, speed / (r w_top))``), from its governor: one period at the speed,
    then the wheels ramp down at ``alpha`` from at most ``w_top`` with ``P``'s speed
    falling alike, plus the wheels' errors over that time as its own certificate counts
    them (``docs/fleet.md``, "Robots as moving discs"). 0 without a governor (kinematic).
    """
    if governor is None:
        return 0.0
    ramp = governor.period + governor.max_wheel_speed / (2.0 * governor.wheel_accel)
    top = governor.wheel_radius * governor.max_wheel_speed
    share = min(1.0, speed / top)
    window = 2.0 * governor.period + share * governor.max_wheel_speed / governor.wheel_accel
    error = min(governor.speed_error * window, governor.error_distance)
    return speed * ramp + error + governor.tail


def _disc_row(center: np.ndarray, radius: float) -> tuple[float, ...]:
    """The governor's row of a disc (``ELLIPSE_GEOMETRY`` of the braking governor)."""
    return float(center[0]), float(center[1]), 1.0, 0.0, float(radius), float(radius)
