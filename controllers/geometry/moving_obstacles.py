"""An obstacle that moves: ``w_i(x, t)``, its gradient and its time derivative, in one place.

A :class:`MovingEllipse` is an :class:`~controllers.geometry.obstacles.Ellipse` (the
obstacle at ``t = 0``) carried by a rigid :class:`~controllers.geometry.motions.Motion`:

    w_i(x, t) = (x - c(t))' E(t) (x - c(t)) - rho^2,   E(t) = R(theta(t)) E_0 R(theta(t))'

so that

    grad_x w_i = 2 E(t) (x - c(t)),
    dw_i/dt    = -grad_x w_i . c'(t) + (x - c)' E'(t) (x - c),
    E'(t)      = theta' (J E - E J),   J = [[0, -1], [1, 0]]
               = theta' [[-2 e01, e00 - e11], [e00 - e11, 2 e01]].

Everything that needs an obstacle's pose or its rates reads them here: the field's
data rows (:mod:`controllers.fields.moving_field`), the kinematic run's entry events,
the MuJoCo mocap bodies and the braking governor's geometry rows. Units: m, s, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.geometry.motions import Motion
from controllers.geometry.obstacles import Ellipse

BOUND_BISECTIONS = 16
"""Bisection steps of :meth:`MovingEllipse.distance_bounds_along` outside the obstacle."""

ROW = ("mx", "my", "e00", "e01", "e11", "rho2")
"""The pose of a moving obstacle at a time, as the field reads it."""

RATE_ROW = ("dmx", "dmy", "de00", "de01", "de11")
"""Its time derivative: ``c'`` and the upper triangle of ``E'``."""


@dataclass(frozen=True)
class MovingEllipse:
    """The ellipse ``start`` (its pose at ``t = 0``) moved by ``motion``.

    Attributes:
      start: the obstacle at ``t = 0`` (its centre is ``motion.center_at(0)``).
      motion: how it moves.
    """

    start: Ellipse
    motion: Motion

    @property
    def name(self) -> str:
        """The obstacle's name."""
        return self.start.name

    def _pose(self, t: float) -> tuple[float, float, float, float, float]:
        """``(mx, my, e00, e01, e11)`` at ``t``."""
        mx, my = self.motion.center_at(t)
        (a00, a01), (_, a11) = self.start.E
        turn = self.motion.turn_at(t)
        if turn == 0.0:
            return mx, my, a00, a01, a11
        c, s = math.cos(turn), math.sin(turn)
        # R E0 R' with R = [[c, -s], [s, c]]
        e00 = c * c * a00 - 2.0 * c * s * a01 + s * s * a11
        e01 = c * s * (a00 - a11) + (c * c - s * s) * a01
        e11 = s * s * a00 + 2.0 * c * s * a01 + c * c * a11
        return mx, my, e00, e01, e11

    def row(self, t: float) -> tuple[float, float, float, float, float, float]:
        """:data:`ROW` at ``t``."""
        return (*self._pose(t), self.start.rho * self.start.rho)

    def rate_row(self, t: float) -> tuple[float, float, float, float, float]:
        """:data:`RATE_ROW` at ``t``."""
        _, _, e00, e01, e11 = self._pose(t)
        vx, vy, omega = self.motion.rates(t)
        return vx, vy, -2.0 * omega * e01, omega * (e00 - e11), 2.0 * omega * e01

    def at(self, t: float) -> Ellipse:
        """The obstacle at ``t`` as a (static) :class:`Ellipse`."""
        mx, my, e00, e01, e11 = self._pose(t)
        return Ellipse(
            name=self.start.name, center=(mx, my), E=((e00, e01), (e01, e11)), rho=self.start.rho
        )

    # -- w, its gradient and its time derivative (points (N, 2) or (2,)) -----------------

    def _offsets(self, points: np.typing.ArrayLike, t: float) -> tuple[np.ndarray, np.ndarray]:
        mx, my, e00, e01, e11 = self._pose(t)
        d = np.asarray(points, float) - np.array([mx, my])
        return d, np.array([[e00, e01], [e01, e11]])

    def w(self, points: np.typing.ArrayLike, t: float) -> np.ndarray:
        """``w_i(x, t)`` at points ``(N, 2)`` -> ``(N,)``."""
        d, matrix = self._offsets(points, t)
        return np.einsum("...i,ij,...j->...", d, matrix, d) - self.start.rho**2

    def gradient(self, points: np.typing.ArrayLike, t: float) -> np.ndarray:
        """``grad_x w_i(x, t)`` -> ``(N, 2)``."""
        d, matrix = self._offsets(points, t)
        return 2.0 * d @ matrix

    def time_derivative(self, points: np.typing.ArrayLike, t: float) -> np.ndarray:
        """``dw_i/dt`` at fixed ``x`` -> ``(N,)``."""
        d, matrix = self._offsets(points, t)
        vx, vy, _ = self.motion.rates(t)
        _, _, de00, de01, de11 = self.rate_row(t)
        rate = np.array([[de00, de01], [de01, de11]])
        moving = 2.0 * d @ matrix @ np.array([vx, vy])
        return np.einsum("...i,ij,...j->...", d, rate, d) - moving

    # -- along a trajectory: samples (t_k, x_k) ------------------------------------------

    @property
    def moves(self) -> bool:
        """Whether the obstacle moves at all (a static one in a moving scene does not)."""
        return self.motion.max_speed > 0 or self.motion.max_turn_rate > 0

    def w_along(self, times: np.ndarray, points: np.ndarray) -> np.ndarray:
        """``w(x_k, t_k)`` -> ``(K,)`` (the obstacle at each sample's time, on arrays)."""
        points = np.asarray(points, float).reshape(-1, 2)
        d = points - self.motion.centers(times)
        turns = self.motion.turns(times)
        (a00, a01), (_, a11) = self.start.E
        c, s = np.cos(turns), np.sin(turns)  # turn 0: E itself, exactly
        e00 = c * c * a00 - 2.0 * c * s * a01 + s * s * a11
        e01 = c * s * (a00 - a11) + (c * c - s * s) * a01
        e11 = s * s * a00 + 2.0 * c * s * a01 + c * c * a11
        dx, dy = d[:, 0], d[:, 1]
        return e00 * dx * dx + 2.0 * e01 * dx * dy + e11 * dy * dy - self.start.rho**2

    def distance_along(self, times: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Signed Euclidean distance (m) from ``x_k`` to the obstacle at ``t_k`` -> ``(K,)``.

        Each point in the obstacle's own frame at its time, then
        :meth:`~controllers.geometry.obstacles.Ellipse.distance` of the axis-aligned
        ellipse at the origin.
        """
        local, (a, b) = self._local_along(times, points)
        frame = Ellipse.from_axes(self.name, (0.0, 0.0), (a, b), 0.0)
        return frame.distance(local)

    def frame_along(
        self, times: np.ndarray, points: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[float, float]]:
        """``(|u|, |v|, outside, (a, b))`` of :meth:`distance_along`'s ellipse at the origin.

        Where every point is outside, :func:`~controllers.geometry.obstacles.outside_distance`
        on them is :meth:`distance_along`, bit for bit (several obstacles in one call).
        """
        local, (a, b) = self._local_along(times, points)
        frame = Ellipse.from_axes(self.name, (0.0, 0.0), (a, b), 0.0)
        _, u, v, outside, axes = frame.axis_frame(local)
        return u, v, outside, axes

    def _local_along(
        self, times: np.ndarray, points: np.ndarray
    ) -> tuple[np.ndarray, tuple[float, float]]:
        """Each point in the obstacle's axis frame at its time ``(K, 2)``, and ``(a, b)``."""
        a, b, angle = self.start.semi_axes()
        points = np.atleast_2d(np.asarray(points, float))
        d = points - self.motion.centers(times)
        turns = angle + self.motion.turns(times)
        c, s = np.cos(turns), np.sin(turns)
        local = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)
        return local, (a, b)

    def distance_bounds_along(
        self, times: np.ndarray, points: np.ndarray, within: float | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Cheap ``(lower, upper)`` bounds (m) of :meth:`distance_along` -> two ``(K,)``.

        Inside (``s = |x - c|_E <= 1``, ``a >= b`` the semi-axes, ``r = |x - c|``): ``b (s - 1)``
        from above (``|v| >= b |v|_E``) and ``r (1 - 1/s)``, the signed distance to the
        boundary point on the ray from the centre, from below (``-b`` at the centre).
        Outside: the distance is ``t d(t)`` increasing in the Lagrange multiplier ``t``
        whose root :meth:`~controllers.geometry.obstacles.Ellipse.distance` bisects for;
        :data:`BOUND_BISECTIONS` steps of the same bisection bracket the root, and the
        distances at the bracket's ends bound it. ``within``: bisect only where the first
        bounds leave the point within this (m) of the smallest upper bound (``None``: all).
        """
        local, (a, b) = self._local_along(times, points)
        u, v = np.abs(local[:, 0]), np.abs(local[:, 1])
        r = np.hypot(u, v)
        s = np.hypot(u / a, v / b)
        scaled = b * (s - 1.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            radial = np.where(s > 0, r * (1.0 - 1.0 / s), -b)
        lower, upper = np.minimum(scaled, radial), np.maximum(scaled, radial)
        outside = s > 1.0
        if within is not None:
            outside &= lower <= upper.min() + within
        u, v = u[outside], v[outside]
        low, high = np.zeros_like(u), np.hypot(a * u, b * v)  # F(low) > 0 >= F(high)
        for _ in range(BOUND_BISECTIONS):
            t = (low + high) / 2
            value = (a * u / (t + a * a)) ** 2 + (b * v / (t + b * b)) ** 2 - 1
            low, high = np.where(value > 0, t, low), np.where(value > 0, high, t)

        def distance(t: np.ndarray) -> np.ndarray:
            return t * np.hypot(u / (t + a * a), v / (t + b * b))

        lower[outside], upper[outside] = distance(low), distance(high)
        return lower, upper

    # -- bounds the safety argument uses --------------------------------------------------

    def edge_speed(self, buffer: float) -> float:
        """The fastest a point of the kept set's edge ``{w_i = c_i}`` moves (m/s).

        The edge is ``W_i`` scaled about ``c`` by ``k = 1 + buffer / b``: its points lie
        within ``k a`` of the centre, so they move at most ``|c'| + |theta'| k a``.
        """
        a, b, _ = self.start.semi_axes()
        return self.motion.max_speed + self.motion.max_turn_rate * a * (1.0 + buffer / b)

    def geometry_row(self, t: float) -> tuple[float, float, float, float, float, float]:
        """The braking governor's row (centre, ``cos``, ``sin`` of the ``a`` axis, ``a``, ``b``)."""
        a, b, angle = self.start.semi_axes()
        mx, my = self.motion.center_at(t)
        turn = angle + self.motion.turn_at(t)
        return mx, my, math.cos(turn), math.sin(turn), a, b


def moved(ellipse: Ellipse, like: MovingEllipse) -> MovingEllipse:
    """``ellipse`` (centred where ``like`` starts) carried by ``like``'s motion.

    The physical obstacle inside a moving C-space ellipse moves with it.
    """
    return MovingEllipse(ellipse, like.motion)
