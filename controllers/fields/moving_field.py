"""The closed loop (17) with time-varying barriers: obstacles that move.

With the obstacles of :mod:`controllers.geometry.moving_obstacles`, ``w_i = w_i(x, t)``
and every obstacle term of the field is evaluated at the obstacle's pose at ``t``
(the same composition, :func:`controllers.fields.field_composition.compose`, on the
rows of that time). Three time derivatives at fixed ``x`` are added
(:data:`TIME_OUTPUTS`), from ``dw_i/dt`` and ``d(grad w_i)/dt``:

    dh/dt    = -sum_i c_i (dw_i/dt) / w_i^2                    (the shield)
    dbeta/dt = -sum_i (dw_i/dt) / w_i^2
    dphi/dt  = (d grad beta / dt) . g,
    d grad beta / dt = -sum_i (grad w_i' / w_i^2 - 2 grad w_i (dw_i/dt) / w_i^3)
    grad w_i' = 2 E' (x - c) - 2 E c'

The robust rule uses ``dh/dt`` as a feed-forward (``switching_law.filtered_moving``:
``grad h . v + dh/dt <= kappa (1 - h) |u|``) and sliding uses ``dphi/dt`` in the
equivalent control (``sigma_eq = -(grad phi . F0 + dphi/dt) / (grad phi . K)``); the
argument is in ``docs/safety.md``, "Moving obstacles". A scene without a moving
obstacle never builds this field: its runs are the static ones, bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from controllers.fields.field_composition import FIELD_HEADER, compose
from controllers.fields.supervisory import SupervisoryField
from controllers.fields.switching_law import SafetyFilter
from controllers.geometry.moving_obstacles import MovingEllipse
from controllers.geometry.obstacles import Ellipse

TIME_OUTPUTS = ("dshield_dt", "dphi_dt", "dbeta_dt")
"""The outputs after :data:`~controllers.fields.field_composition.FIELD_OUTPUTS`."""

SHIELD_T = 17
"""Index of ``dh/dt`` in a moving field's outputs."""

PHI_T = 18
"""Index of ``dphi/dt``."""

BETA_T = 19
"""Index of ``dbeta/dt``."""

Number = Any


def time_terms(
    x: Number,
    y: Number,
    gx: Number,
    gy: Number,
    rows: Sequence[Sequence[float]],
    rates: Sequence[Sequence[float]],
    barrier: float | None = None,
) -> tuple[Number, Number, Number]:
    """``(dh/dt, dphi/dt, dbeta/dt)`` at ``(x, y)`` (floats or arrays) for ``g = (gx, gy)``.

    ``rows``: per obstacle ``(mx, my, e00, e01, e11, rho2, c)``; ``rates``: its
    :data:`~controllers.geometry.moving_obstacles.RATE_ROW`; ``barrier``: the rows (the
    first) in ``beta`` (the rest only in ``h``: a fleet's discs); default all.
    """
    ht = bt = gtx = gty = 0.0
    first = len(rows) if barrier is None else barrier
    for index, ((mx, my, e00, e01, e11, rho2, c), (vx, vy, d00, d01, d11)) in enumerate(
        zip(rows, rates, strict=True)
    ):
        dx = x - mx
        dy = y - my
        w = e00 * dx * dx + 2.0 * e01 * dx * dy + e11 * dy * dy - rho2
        wx = 2.0 * (e00 * dx + e01 * dy)
        wy = 2.0 * (e01 * dx + e11 * dy)
        wt = d00 * dx * dx + 2.0 * d01 * dx * dy + d11 * dy * dy - (wx * vx + wy * vy)
        wtx = 2.0 * (d00 * dx + d01 * dy) - 2.0 * (e00 * vx + e01 * vy)
        wty = 2.0 * (d01 * dx + d11 * dy) - 2.0 * (e01 * vx + e11 * vy)
        inv2 = 1.0 / (w * w)
        inv3 = inv2 / w
        ht = ht - c * wt * inv2
        if index < first:
            bt = bt - wt * inv2
            gtx = gtx - (wtx * inv2 - 2.0 * wx * wt * inv3)
            gty = gty - (wty * inv2 - 2.0 * wy * wt * inv3)
    return ht, gtx * gx + gty * gy, bt


class MovingField:
    """The supervisory field of a scene whose obstacles move (``evaluate(x, y, t)``).

    Args:
      static: the field at ``t = 0`` (its path program, gains, rule and weights).
      motions: one moving ellipse per obstacle of ``static`` (the same order).
      feed_forward: ``False`` reports ``dh/dt = dphi/dt = 0`` (the obstacles still move):
        the negative control of the time-derivative term.

    It offers what the integrator and the controllers read of a
    :class:`~controllers.fields.supervisory.SupervisoryField` (``safety``,
    ``has_switching``, ``commit_sign``, ``rule``, ``program``), with ``timed = True``
    and ``evaluate`` taking the time.
    """

    timed = True

    def __init__(
        self,
        static: SupervisoryField,
        motions: Sequence[MovingEllipse],
        *,
        feed_forward: bool = True,
    ) -> None:
        if len(motions) != len(static.obstacles):
            raise ValueError("one motion per obstacle")
        self.static = static
        self.motions = tuple(motions)
        self.program = static.program
        self.safety: SafetyFilter | None = static.safety
        self.rule = static.rule
        self.commit_sign = static.commit_sign
        self.avoidance = static.avoidance
        self.speed = static.speed
        self.u_p = static.u_p
        self.shield_weights = static.shield_weights
        avoiding = bool(static.shield_weights)
        # phi = 0 everywhere can hold at t = 0 and not later (an obstacle that translates)
        translating = any(m.motion.max_speed > 0 for m in self.motions)
        self.has_switching = avoiding and (static.has_switching or translating)
        self._avoided = self.motions if avoiding else ()
        self._header = tuple(float(v) for v in static.data[: len(FIELD_HEADER) - 1])
        self._path = static.program.compiled.scalar
        self.feed_forward = feed_forward
        self._cached_t: float | None = None
        self._cached: tuple[tuple[tuple[float, ...], ...], tuple[tuple[float, ...], ...]] = (
            (),
            (),
        )

    @property
    def obstacles(self) -> tuple[Ellipse, ...]:
        """The obstacles at ``t = 0``."""
        return self.static.obstacles

    def rows(self, t: float) -> tuple[tuple[tuple[float, ...], ...], tuple[tuple[float, ...], ...]]:
        """The obstacle rows (with the shield weights) and their rates at ``t``."""
        if t != self._cached_t:
            rows = tuple(
                (*m.row(t), c) for m, c in zip(self._avoided, self.shield_weights, strict=True)
            )
            rates = tuple(m.rate_row(t) if self.feed_forward else (0.0,) * 5 for m in self._avoided)
            self._cached = (rows, rates)
            self._cached_t = t
        return self._cached

    def evaluate(self, x: float, y: float, t: float) -> tuple[float, ...]:
        """The outputs (:data:`FIELD_OUTPUTS` then :data:`TIME_OUTPUTS`) at ``(x, y)``, ``t``."""
        rows, rates = self.rows(t)
        path = self._path(x, y)
        try:
            values = compose(x, y, path, self._header, rows, math.sqrt)
            extra = time_terms(x, y, path[2], path[3], rows, rates, self._header[5])
        except (ZeroDivisionError, OverflowError, ValueError):
            return tuple(float(v) for v in self.batch(np.array([[x, y]]), t)[0])
        return (*values, *extra)

    def batch(self, points: np.ndarray, t: float) -> np.ndarray:
        """The outputs at points ``(N, 2)`` at one time -> ``(N, 20)``."""
        points = np.asarray(points, dtype=float)
        rows, rates = self.rows(t)
        x, y = points[:, 0], points[:, 1]
        with np.errstate(all="ignore"):
            path = tuple(self.program.compiled(points).T)
            columns = (
                *compose(x, y, path, self._header, rows, np.sqrt),
                *time_terms(x, y, path[2], path[3], rows, rates, self._header[5]),
            )
        return np.stack([np.broadcast_to(np.asarray(c, float), x.shape) for c in columns], axis=1)

    def obstacles_at(self, t: float) -> tuple[Ellipse, ...]:
        """Every obstacle's ellipse at ``t``."""
        return tuple(m.at(t) for m in self.motions)


def min_w_moving(motions: Sequence[MovingEllipse], t: np.ndarray, points: np.ndarray) -> np.ndarray:
    """``min_i w_i(x_k, t_k)`` along samples ``(t_k, x_k)`` -> ``(K,)`` (``inf``: no obstacle)."""
    if not motions:
        return np.full(len(points), np.inf)
    return np.min(np.array([moving_w(m, t, points) for m in motions]), axis=0)


def moving_w(motion: MovingEllipse, t: np.ndarray, points: np.ndarray) -> np.ndarray:
    """``w(x_k, t_k)`` of one moving obstacle along samples."""
    return np.array(
        [float(motion.w(point, float(time))) for time, point in zip(t, points, strict=True)]
    )


Evaluate = Callable[[float, float, float], tuple[float, ...]]
