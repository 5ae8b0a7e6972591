"""The right-hand side of the hybrid run: the closed loop (17) in each mode, and its budget.

:class:`ModeDynamics` evaluates the supervisory field at a state of the lift, forms the
command of a mode (a branch through the robust rule's safety filter, or the
Filippov equivalent field when sliding), applies the speed limit, and counts the
field evaluations against :class:`~controllers.sim.hybrid_trajectory.IntegratorOptions`'
budget (work, not time). Used by :func:`controllers.sim.filippov.simulate`.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from controllers.fields.moving_field import PHI_T, SHIELD_T, MovingField
from controllers.fields.supervisory import SupervisoryField
from controllers.fields.switching_law import (
    BRANCH_OUTPUTS,
    Out,
    capped,
    equivalent_sigma,
    filtered,
    filtered_moving,
    safety_excess,
)
from controllers.robots.kinematic_models import Lift
from controllers.sim.hybrid_trajectory import (
    NON_FINITE_VALUES,
    SLIDING,
    IntegratorOptions,
    SimulationError,
    branch_sign,
)


class ModeDynamics:
    """Right-hand sides and event functions of each mode, on a lift."""

    def __init__(
        self, field: SupervisoryField | MovingField, lift: Lift, options: IntegratorOptions
    ) -> None:
        self.field = field
        self.lift = lift
        self.options = options
        self.evaluate: Callable[..., tuple[float, ...]] = field.evaluate
        self.limit = options.speed_limit
        self.gain = options.sliding_gain
        self.safety = field.safety
        self.evaluations = 0
        self.timed = bool(getattr(field, "timed", False))
        """A field of moving obstacles (:class:`~controllers.fields.moving_field.MovingField`):
        every evaluation takes the time, the filter feeds ``dh/dt`` forward, sliding
        adds ``dphi/dt`` to the equivalent control and the speed limit acts before the
        filter."""

    def _check_budget(self, t: float) -> None:
        options = self.options
        if self.evaluations > options.max_evaluations:
            raise SimulationError(
                f"budget exhausted at t = {t:.6g}: more than {options.max_evaluations} field "
                "evaluations (the integrator's steps collapsed: a cusp or a near-contact?)"
            )

    def _values(self, state: np.ndarray, t: float = 0.0) -> tuple[float, ...]:
        x, y = self.lift.position(state)
        try:
            values = self.evaluate(x, y, t) if self.timed else self.evaluate(x, y)
        except (OverflowError, ZeroDivisionError):
            # a trial step far outside the scene: non-finite values make the solver
            # reject the step and shrink it
            return NON_FINITE_VALUES
        if values[Out.DELTA] <= 0:
            raise SimulationError(f"delta(x) = {values[Out.DELTA]:.6g} <= 0 at ({x:.6g}, {y:.6g})")
        return values

    def _scaled(self, ux: float, uy: float) -> tuple[float, float]:
        if self.limit is None:
            return ux, uy
        return capped(ux, uy, self.limit)

    def command(self, state: np.ndarray, mode: int, t: float = 0.0) -> tuple[float, float]:
        """The (filtered, speed-limited) virtual command in ``mode`` (``t``: moving obstacles)."""
        values = self._values(state, t)
        F0x, F0y, Kx, Ky = values[Out.F0X : Out.KY + 1]
        if mode == SLIDING:
            sigma = self._sliding_sigma(values)
            return self._scaled(F0x + sigma * Kx, F0y + sigma * Ky)
        sigma = branch_sign(mode) if self.field.has_switching else 1
        if self.timed:  # the cap first: the feed-forward of dh/dt does not scale
            return self._safe(values, *self._scaled(F0x + sigma * Kx, F0y + sigma * Ky))
        return self._scaled(*self._safe(values, F0x + sigma * Kx, F0y + sigma * Ky))

    def _safe(self, values: tuple[float, ...], ux: float, uy: float) -> tuple[float, float]:
        """The robust rule's safety filter (identity under the paper's rule)."""
        if self.safety is None:
            return ux, uy
        allowed = self.safety.bound(values[Out.SHIELD])
        if self.timed:
            return filtered_moving(
                ux, uy, values[Out.DSHIELD_X], values[Out.DSHIELD_Y], allowed, values[SHIELD_T]
            )
        return filtered(ux, uy, values[Out.DSHIELD_X], values[Out.DSHIELD_Y], allowed)

    def safety_excess(self, state: np.ndarray, t: float = 0.0) -> float:
        """Robust rule: how far the sliding (equivalent) field breaks the barrier constraint."""
        values = self._values(state, t)
        F0x, F0y, Kx, Ky = values[Out.F0X : Out.KY + 1]
        sigma = self._sliding_sigma(values)
        allowed = self.safety.bound(values[Out.SHIELD]) if self.safety else math.inf
        ux, uy = F0x + sigma * Kx, F0y + sigma * Ky
        if self.timed:
            ux, uy = self._scaled(ux, uy)
            excess = safety_excess(ux, uy, values[Out.DSHIELD_X], values[Out.DSHIELD_Y], allowed)
            return excess + values[SHIELD_T]
        return safety_excess(ux, uy, values[Out.DSHIELD_X], values[Out.DSHIELD_Y], allowed)

    def _sliding_sigma(self, values: tuple[float, ...]) -> float:
        F0x, F0y, Kx, Ky, phi, dpx, dpy = values[BRANCH_OUTPUTS]
        if self.timed:
            return self.sliding_sigma_from(F0x, F0y, Kx, Ky, phi, dpx, dpy, values[PHI_T])
        return self.sliding_sigma_from(F0x, F0y, Kx, Ky, phi, dpx, dpy)

    def sliding_sigma_from(
        self,
        F0x: float,
        F0y: float,
        Kx: float,
        Ky: float,
        phi: float,
        dpx: float,
        dpy: float,
        phi_rate: float | None = None,
    ) -> float:
        """``sigma_eq`` of the equivalent field (with the drift correction ``k phi``).

        :func:`~controllers.fields.switching_law.equivalent_sigma`, the sampled
        controller's definition, with the correction that pulls back onto ``phi = 0``.
        """
        normal_F0 = dpx * F0x + dpy * F0y
        normal_K = dpx * Kx + dpy * Ky
        if phi_rate is not None:  # moving obstacles: phi(x, t) also changes at fixed x
            normal_F0 = normal_F0 + phi_rate
        if normal_K == 0:
            return math.copysign(math.inf, -normal_F0)
        return equivalent_sigma(normal_F0, normal_K, self.gain * phi)

    def rates(self, t: float, state: np.ndarray, mode: int) -> np.ndarray:
        """``d state / dt`` in ``mode`` (and the budget check, every 256 evaluations)."""
        self.evaluations += 1
        if self.evaluations & 255 == 0:
            self._check_budget(t)
        ux, uy = self.command(state, mode, t)
        return self.lift.rates(state, ux, uy)

    def phi(self, state: np.ndarray, t: float = 0.0) -> float:
        """The switching function ``dbeta/dx . g`` at the state's controlled point."""
        return self._values(state, t)[Out.PHI]

    def one_sided(self, state: np.ndarray, t: float = 0.0) -> tuple[float, float]:
        """``(a+, a-) = (grad phi . F+ (+ dphi/dt), grad phi . F- (+ dphi/dt))`` (filtered)."""
        values = self._values(state, t)
        F0x, F0y, Kx, Ky, _, dpx, dpy = values[BRANCH_OUTPUTS]
        if self.timed:
            plus = self._safe(values, *self._scaled(F0x + Kx, F0y + Ky))
            minus = self._safe(values, *self._scaled(F0x - Kx, F0y - Ky))
            rate = values[PHI_T]
            return (
                dpx * plus[0] + dpy * plus[1] + rate,
                dpx * minus[0] + dpy * minus[1] + rate,
            )
        plus = self._safe(values, F0x + Kx, F0y + Ky)
        minus = self._safe(values, F0x - Kx, F0y - Ky)
        return dpx * plus[0] + dpy * plus[1], dpx * minus[0] + dpy * minus[1]

    def sliding_sigma(self, state: np.ndarray, t: float = 0.0) -> float:
        """``sigma_eq`` at a state."""
        return self._sliding_sigma(self._values(state, t))
