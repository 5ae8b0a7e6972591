"""The safety shield: any policy's wheel command, made one the robot's guarantee covers.

``Shield(state, command) -> command``: ``state = (x, y, theta, w_left, w_right)``
(the controlled point ``P`` in m, the heading in rad, the measured wheel speeds in
rad/s), ``command = (w_left, w_right)`` (rad/s), wanted for the next control period
``T``. The answer is built on the robust rule and the braking governor
(``docs/safety.md``, "The shield for any policy"):

1. **Barrier filter** (the robust rule, when ``barrier``): the command's velocity of
   ``P`` is projected onto the half-plane ``grad h . v <= kappa (1 - h) |u|``
   (:func:`controllers.fields.switching_law.filtered`, the nearest velocity the
   point-model argument keeps in ``{h <= 1}``) and turned back into wheel speeds.
2. **Limits**: :meth:`BrakingGovernor.turn_limited` (top wheel speed, yaw rate,
   lateral acceleration), then a **ramp**: the command moves from the previous one by
   at most ``alpha T`` (both wheels by one factor), the rate the servo calibration of
   the guarantee's assumption 1 was measured at.
3. **Certificate**: along the segment from the braked previous command
   ``b = braked(previous)`` to that ramped target, the candidate nearest the target
   (``b + 2^-k (target - b)``, ``k = 0 .. 6``) that meets the limits and that
   :meth:`BrakingGovernor.certified` certifies; when none is, ``b`` (braking): the
   manoeuvre the last certificate covers.

Every command the shield returns is therefore certified or the braking of a certified
one, so the governor's induction (``docs/safety.md``) applies to *any* sequence of
requested commands: ``P`` never enters a ``W_i``, under the governor's assumptions
and provided the returned command is applied for the period ``T`` the shield was
built for, once per period, from a start at rest.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from controllers.fields.supervisory import SupervisoryField
from controllers.fields.switching_law import Out, filtered
from controllers.robots.braking_governor import (
    SCALE_STEPS,
    BrakingGovernor,
    ellipse_lower_bound,
)
from controllers.robots.differential_drive import DifferentialDrive
from controllers.scenario.config import Scenario
from controllers.scenario.resolved import ResolvedScenario
from controllers.support.errors import InputError
from patrolnav_mj.mujoco.controller_setup import braking_governor
from patrolnav_mj.mujoco.scene import SceneModel, build_scene

STATE_SIZE = 5
"""``(x, y, theta, w_left, w_right)``."""


def _vector(value: object, size: int, what: str) -> tuple[float, ...]:
    """``value`` as ``size`` finite floats, else :class:`InputError` naming ``what``."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"shield: {what} must be {size} numbers, got {value!r:.60}") from None
    if array.shape != (size,):
        raise InputError(f"shield: {what} must have shape ({size},), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise InputError(f"shield: {what} must be finite, got {array.tolist()}")
    return tuple(float(v) for v in array)


def shield_scenario(scenario: Scenario) -> Scenario:
    """The scenario the shield guards: the robust rule on, avoidance on (every ``W_i``)."""
    control = dataclasses.replace(scenario.control, rule="robust", avoidance=True)
    return dataclasses.replace(scenario, control=control)


class Shield:
    """The shield of the module docstring for one robot, obstacle set and period.

    Args:
      governor: the robot's braking governor (its period ``T`` is the shield's).
      drive: the wheel geometry (radius, track, top speed).
      offset: ``l`` (m), the controlled point ahead of the axle.
      field: the robust closed loop whose barrier ``h`` the filter reads; ``None``: no
        barrier filter (the governor's certificate alone).

    Attributes:
      intervened: whether the last answer differs from the requested command.
      braking: whether the last answer was the braking fallback.
    """

    def __init__(
        self,
        governor: BrakingGovernor,
        drive: DifferentialDrive,
        offset: float,
        field: SupervisoryField | None = None,
    ) -> None:
        self.governor = governor
        self.drive = drive
        self.offset = offset
        self.field = field
        self._safety = None if field is None else field.safety
        self._evaluate = None if field is None else field.evaluate
        self.period = governor.period
        self._previous = (0.0, 0.0)
        self.intervened = False
        self.braking = False

    def reset(self) -> None:
        """Forget the previous command (call when the robot is put at rest)."""
        self._previous = (0.0, 0.0)
        self.intervened = False
        self.braking = False

    @property
    def previous(self) -> tuple[float, float]:
        """The last command returned (rad/s)."""
        return self._previous

    def _barrier(
        self, x: float, y: float, theta: float, left: float, right: float
    ) -> tuple[float, float]:
        """The wheel command whose velocity of ``P`` is the barrier filter's (rad/s)."""
        safety, evaluate = self._safety, self._evaluate
        if safety is None or evaluate is None:
            return left, right
        r, half, offset = self.drive.wheel_radius, 0.5 * self.drive.track_width, self.offset
        v = 0.5 * r * (left + right)
        omega = r * (right - left) / (2.0 * half)
        c, s = math.cos(theta), math.sin(theta)
        ux, uy = v * c - offset * omega * s, v * s + offset * omega * c
        values = evaluate(x, y)
        allowed = safety.bound(float(values[Out.SHIELD]))
        vx, vy = filtered(
            ux, uy, float(values[Out.DSHIELD_X]), float(values[Out.DSHIELD_Y]), allowed
        )
        if vx == ux and vy == uy:
            return left, right
        if not (math.isfinite(vx) and math.isfinite(vy)):
            return 0.0, 0.0
        return self.drive.command_wheels(vx, vy, theta, offset)

    def __call__(
        self, state: Sequence[float] | np.ndarray, command: Sequence[float] | np.ndarray
    ) -> np.ndarray:
        """The safe wheel command ``(2,)`` (rad/s) for ``state`` ``(5,)`` and ``command`` ``(2,)``.

        Call once per control period ``T`` (:attr:`period`) and apply the answer for that
        period; the shield remembers it (the braking fallback continues it).
        """
        x, y, theta, wl, wr = _vector(state, STATE_SIZE, "state (x, y, theta, w_left, w_right)")
        left, right = _vector(command, 2, "command (w_left, w_right)")
        return np.array(self.command((x, y, theta, wl, wr), (left, right)))

    def command(
        self, state: tuple[float, float, float, float, float], command: tuple[float, float]
    ) -> tuple[float, float]:
        """:meth:`__call__` on checked floats (the environments' fast path): ``(left, right)``."""
        x, y, theta, wl, wr = state
        left, right = command
        requested = (left, right)
        governor = self.governor
        left, right = self._barrier(x, y, theta, left, right)
        left, right = governor.turn_limited(left, right)
        previous = self._previous
        step = governor.wheel_accel * governor.period
        dl, dr = left - previous[0], right - previous[1]
        largest = max(abs(dl), abs(dr))
        if largest > step:
            left, right = previous[0] + dl * step / largest, previous[1] + dr * step / largest
        base = governor.braked(previous)
        bounds = [ellipse_lower_bound(x, y, row) for row in governor.obstacles]
        exact: list[tuple[float, float, float] | None] = [None] * len(governor.obstacles)
        chosen = base
        self.braking = True
        fraction = 1.0
        for _ in range(SCALE_STEPS + 1):
            candidate = (
                base[0] + fraction * (left - base[0]),
                base[1] + fraction * (right - base[1]),
            )
            fraction *= 0.5
            if governor.turn_limited(*candidate) != candidate:
                continue
            if governor.certified(x, y, theta, (wl, wr), candidate, bounds, exact):
                chosen = candidate
                self.braking = False
                break
        self._previous = chosen
        self.intervened = chosen != requested
        return chosen


def shield_parts(
    problem: ResolvedScenario, scene: SceneModel | None = None
) -> tuple[BrakingGovernor, SceneModel]:
    """The governor of ``problem`` (robust rule, avoidance on) and the scene it was built on.

    Raises:
      InputError: the robot is outside the guarantee's assumptions, or the scene has no
        obstacle to guard (the governor is the robust rule's).
    """
    if not problem.obstacles:
        raise InputError(f"{problem.scenario.name}: shield: the scenario has no obstacle to guard")
    if problem.moving:
        raise InputError(f"{problem.scenario.name}: shield: moving obstacles are not guarded yet")
    if scene is None:
        scene = build_scene(problem, visuals=False)
    governor = braking_governor(problem, scene)
    if governor is None:
        raise InputError(
            f"{problem.scenario.name}: shield: needs the robust rule with avoidance on "
            "(build it from shield_scenario(scenario))"
        )
    return governor, scene


def shield_of(
    problem: ResolvedScenario, *, barrier: bool = True, scene: SceneModel | None = None
) -> Shield:
    """The :class:`Shield` of a resolved scenario (robust rule, avoidance on).

    Its period is the scenario's control period (``[control] control_rate_hz``, else
    every physics step). ``barrier=False``: the governor's certificate alone.
    """
    governor, _ = shield_parts(problem, scene)
    robot = problem.scenario.robot
    drive = DifferentialDrive(robot.wheel_radius, robot.track_width, robot.max_wheel_speed)
    return Shield(governor, drive, robot.offset, problem.field if barrier else None)
