"""Elliptical obstacles (Definition 1, eq. (3)) and the barrier ``beta = sum_i 1 / w_i``.

An obstacle is the region ``W_i = {x : w_i(x) <= 0}`` of the plane with

    w_i(x) = (x - m_i)' E_i (x - m_i) - rho_i^2,     E_i = E_i' > 0,  rho_i > 0.

The ellipses live in the configuration space of the controlled point (the
paper's Definition 1). Units are path units (metres in the MuJoCo scenes).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import sympy as sp

from controllers.algebra.expressions import parse_polynomial
from controllers.support.errors import InputError

_BOUNDARY_SAMPLES = 4096


class ObstacleError(InputError):
    """An obstacle description is not a proper ellipse; the message names the obstacle."""


@dataclass(frozen=True)
class Ellipse:
    """The C-space obstacle ``W = {x : (x - m)' E (x - m) - rho^2 <= 0}``.

    Attributes:
      name: label used in messages and MJCF names.
      center: ``m``, shape ``(2,)``, path units.
      E: symmetric positive definite ``(2, 2)`` matrix (row-major tuple).
      rho: radius ``rho > 0``; ``w`` has units of path units squared.
      exact: the exact sympy ``w`` when the obstacle was given as an expression,
        in the symbols ``exact_variables``.
    """

    name: str
    center: tuple[float, float]
    E: tuple[tuple[float, float], tuple[float, float]]
    rho: float
    exact: sp.Expr | None = None
    exact_variables: tuple[sp.Symbol, ...] | None = None

    def __post_init__(self) -> None:
        matrix = self.matrix
        values = np.concatenate([np.asarray(self.center, float), matrix.ravel(), [self.rho]])
        if not np.all(np.isfinite(values)):
            raise ObstacleError(f"obstacle {self.name!r}: non-finite parameter")
        if abs(matrix[0, 1] - matrix[1, 0]) > 1e-12 * (1 + np.abs(matrix).max()):
            raise ObstacleError(f"obstacle {self.name!r}: E is not symmetric")
        if np.linalg.eigvalsh(matrix)[0] <= 0:
            raise ObstacleError(
                f"obstacle {self.name!r}: E is not positive definite (not an ellipse)"
            )
        if not self.rho > 0:
            raise ObstacleError(f"obstacle {self.name!r}: rho must be > 0 (got {self.rho})")

    # -- construction -------------------------------------------------------------------

    @classmethod
    def from_expression(cls, name: str, text: str, variables: Sequence[sp.Symbol]) -> Ellipse:
        """Recognise ``w`` given as a quadratic polynomial, e.g. ``"0.5*(x-3.5)^2 + 0.25*y^2 - 1"``.

        Raises:
          ObstacleError: not quadratic, quadratic part not positive definite, or empty interior.
        """
        try:
            w = parse_polynomial(text, variables)
        except InputError as error:
            raise ObstacleError(f"obstacle {name!r}: {error}") from None
        return cls.from_polynomial(name, w, variables)

    @classmethod
    def from_polynomial(cls, name: str, w: sp.Expr, variables: Sequence[sp.Symbol]) -> Ellipse:
        """Recognise an exact quadratic polynomial ``w`` in the two ``variables``."""
        if len(variables) != 2:
            raise ObstacleError(f"obstacle {name!r}: obstacles are planar (2 variables)")
        x, y = variables
        poly = sp.Poly(sp.expand(w), x, y)
        if poly.total_degree() != 2:
            raise ObstacleError(
                f"obstacle {name!r}: w must be quadratic in {x}, {y} (degree {poly.total_degree()})"
            )
        a = poly.coeff_monomial(x**2)
        b = poly.coeff_monomial(x * y)
        c = poly.coeff_monomial(y**2)
        d = poly.coeff_monomial(x)
        e = poly.coeff_monomial(y)
        f = poly.coeff_monomial(1)
        A = sp.Matrix([[a, b / 2], [b / 2, c]])
        if not (a > 0 and A.det() > 0):
            raise ObstacleError(
                f"obstacle {name!r}: the quadratic part of w is not positive definite "
                "(not an ellipse)"
            )
        center = -A.inv() * sp.Matrix([d, e]) / 2
        rho2 = sp.expand((center.T * A * center)[0] - f)  # exact: the inputs are exact
        if not rho2 > 0:
            raise ObstacleError(f"obstacle {name!r}: the region w <= 0 has no interior (empty)")
        return cls(
            name=name,
            center=(float(center[0]), float(center[1])),
            E=((float(A[0, 0]), float(A[0, 1])), (float(A[1, 0]), float(A[1, 1]))),
            rho=math.sqrt(float(rho2)),
            exact=sp.expand(w),
            exact_variables=(x, y),
        )

    @classmethod
    def from_axes(
        cls,
        name: str,
        center: Sequence[float],
        semi_axes: Sequence[float],
        angle_rad: float = 0.0,
    ) -> Ellipse:
        """The ellipse with the given centre, semi-axes ``(a, b)`` and angle of the ``a`` axis."""
        a, b = (float(v) for v in semi_axes)
        if not (a > 0 and b > 0 and math.isfinite(a) and math.isfinite(b)):
            raise ObstacleError(f"obstacle {name!r}: semi-axes must be finite and > 0")
        c, s = math.cos(angle_rad), math.sin(angle_rad)
        rotation = np.array([[c, -s], [s, c]])
        matrix = rotation @ np.diag([1 / a**2, 1 / b**2]) @ rotation.T
        matrix = (matrix + matrix.T) / 2
        return cls(
            name=name,
            center=(float(center[0]), float(center[1])),
            E=((matrix[0, 0], matrix[0, 1]), (matrix[1, 0], matrix[1, 1])),
            rho=1.0,
        )

    # -- geometry -----------------------------------------------------------------------

    @property
    def matrix(self) -> np.ndarray:
        """``E`` as a ``(2, 2)`` array."""
        return np.array(self.E, dtype=float)

    def semi_axes(self) -> tuple[float, float, float]:
        """``(a, b, angle)``: semi-axes ``a >= b`` (path units) and the angle of ``a`` (rad).

        The angle is in ``(-pi/2, pi/2]`` (an axis has no direction: the eigenvector's
        sign is arbitrary, so ``20 deg`` could otherwise come out as ``-160 deg``).
        """
        values, vectors = np.linalg.eigh(self.matrix)  # ascending: largest axis first
        a, b = self.rho / np.sqrt(values)
        angle = math.atan2(vectors[1, 0], vectors[0, 0])
        if angle <= -math.pi / 2:
            angle += math.pi
        elif angle > math.pi / 2:
            angle -= math.pi
        return float(a), float(b), angle

    def expression(self, variables: Sequence[sp.Symbol]) -> sp.Expr:
        """``w`` as a sympy expression (exact when given as an expression)."""
        if self.exact is not None and self.exact_variables is not None:
            mapping = dict(zip(self.exact_variables, variables, strict=True))
            return self.exact.subs(mapping, simultaneous=True)
        x, y = variables
        dx, dy = x - self.center[0], y - self.center[1]
        (e11, e12), (_, e22) = self.E
        return sp.expand(e11 * dx**2 + 2 * e12 * dx * dy + e22 * dy**2 - self.rho**2)

    def w(self, points: np.typing.ArrayLike) -> np.ndarray:
        """``w`` at points ``(N, 2)`` -> ``(N,)`` (or a point ``(2,)`` -> scalar array)."""
        d = np.asarray(points, float) - np.asarray(self.center)
        return np.einsum("...i,ij,...j->...", d, self.matrix, d) - self.rho**2

    def boundary(self, count: int = 256) -> np.ndarray:
        """``count`` points of ``dW`` (closed polygon, counterclockwise), shape ``(count, 2)``."""
        a, b, angle = self.semi_axes()
        t = np.linspace(0, 2 * np.pi, count, endpoint=False)
        local = np.stack([a * np.cos(t), b * np.sin(t)], axis=-1)
        c, s = math.cos(angle), math.sin(angle)
        return local @ np.array([[c, s], [-s, c]]) + np.asarray(self.center)

    def axis_frame(
        self, points: np.typing.ArrayLike
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, tuple[float, float]]:
        """``(local (N, 2), |u|, |v|, outside (N,), (a, b))``: the points in the axes' frame."""
        points = np.atleast_2d(np.asarray(points, float))
        a, b, angle = self.semi_axes()
        c, s = math.cos(angle), math.sin(angle)
        local = (points - np.asarray(self.center)) @ np.array([[c, -s], [s, c]])
        y0, y1 = np.abs(local[:, 0]), np.abs(local[:, 1])
        outside = (y0 / a) ** 2 + (y1 / b) ** 2 > 1.0
        return local, y0, y1, outside, (a, b)

    def distance(self, points: np.typing.ArrayLike) -> np.ndarray:
        """Signed Euclidean distance to ``dW`` (> 0 outside, < 0 inside), path units.

        Outside points: the exact foot of the perpendicular, by bisection on the
        Lagrange multiplier (Eberly, "Distance from a point to an ellipse").
        Inside points: the nearest vertex of a 4096-gon on ``dW``, refined by a
        ternary search of the boundary parameter around it.
        """
        local, y0, y1, outside, (a, b) = self.axis_frame(points)
        result = np.empty(len(local))
        if np.any(outside):
            result[outside] = outside_distance(y0[outside], y1[outside], a, b)
        if np.any(~outside):
            inside_index = np.flatnonzero(~outside)
            for chunk in np.array_split(inside_index, max(1, len(inside_index) // 512)):
                result[chunk] = -_inside_distance(local[chunk, 0], local[chunk, 1], a, b)
        return result


def outside_distance(
    u: np.ndarray, v: np.ndarray, a: float | np.ndarray, b: float | np.ndarray
) -> np.ndarray:
    """Distance from outside points ``(|u|, |v|)`` (axis frame) to the ellipse ``(a, b)``.

    The exact foot of the perpendicular by bisection on the Lagrange multiplier (Eberly);
    elementwise, so ``a`` and ``b`` may be arrays like ``u`` (several ellipses at once,
    each point the same result as alone).
    """
    low = np.zeros_like(u)
    high = np.hypot(a * u, b * v) + 1e-300  # F(high) <= 0 (each term <= (a u / t)^2)
    for _ in range(200):
        t = (low + high) / 2
        value = (a * u / (t + a * a)) ** 2 + (b * v / (t + b * b)) ** 2 - 1
        low = np.where(value > 0, t, low)
        high = np.where(value > 0, high, t)
    t = (low + high) / 2
    foot_u = a * a * u / (t + a * a)
    foot_v = b * b * v / (t + b * b)
    return np.hypot(u - foot_u, v - foot_v)


def _inside_distance(u: np.ndarray, v: np.ndarray, a: float, b: float) -> np.ndarray:
    """Distance from inside points (axis frame) to the ellipse ``(a, b)``.

    The nearest vertex of a 4096-gon, refined by a ternary search of the
    boundary parameter around it.
    """
    count = _BOUNDARY_SAMPLES
    t = np.linspace(0, 2 * np.pi, count, endpoint=False)
    gaps = np.hypot(u[:, None] - a * np.cos(t), v[:, None] - b * np.sin(t))
    best = t[np.argmin(gaps, axis=1)]
    low, high = best - 2 * np.pi / count, best + 2 * np.pi / count

    def gap(angle: np.ndarray) -> np.ndarray:
        return np.hypot(u - a * np.cos(angle), v - b * np.sin(angle))

    for _ in range(80):
        m1 = low + (high - low) / 3
        m2 = high - (high - low) / 3
        closer = gap(m1) < gap(m2)
        high = np.where(closer, m2, high)
        low = np.where(closer, low, m1)
    return gap((low + high) / 2)


def barrier_expression(obstacles: Sequence[Ellipse], variables: Sequence[sp.Symbol]) -> sp.Expr:
    """``beta = sum_i 1 / w_i`` (Problem 2's barrier; 0 without obstacles)."""
    return sp.Add(*[1 / obstacle.expression(variables) for obstacle in obstacles])


def min_w(obstacles: Sequence[Ellipse], points: np.typing.ArrayLike) -> np.ndarray:
    """``min_i w_i`` at points ``(N, 2)`` -> ``(N,)`` (``+inf`` without obstacles)."""
    points = np.atleast_2d(np.asarray(points, float))
    if not obstacles:
        return np.full(len(points), np.inf)
    return np.min([obstacle.w(points) for obstacle in obstacles], axis=0)
