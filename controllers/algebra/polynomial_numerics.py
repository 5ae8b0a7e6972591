r"""Numeric and certified geometry of a polynomial path ``V = {p = 0}`` in the plane.

Everything here is bounded work: fixed numbers of lines and boxes, and a
:class:`~controllers.support.budget.Deadline` checked between the steps.

* :class:`NumericPolynomial` (here): a polynomial with float coefficients, evaluated
  at many points at once, and enclosed over boxes by interval arithmetic
  (the naive form intersected with the centred form
  ``p(m) + grad p(box) . (box - m)``), each bound widened by a margin that
  covers the floating-point rounding of the sums;
* :mod:`controllers.algebra.curve_sampling`: where ``V`` crosses a grid's lines;
* :mod:`controllers.algebra.curve_bounds`: a certified radius outside which ``V``
  has no point, and exact edge crossings;
* :mod:`controllers.algebra.obstacle_certificate`: Assumption 1 for an ellipse;
* :func:`certainly_empty` (here): a curve provably without a real point.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import sympy as sp

from controllers.support.budget import Deadline, TooHardError

if TYPE_CHECKING:
    from controllers.algebra.algorithm1 import Synthesis

_EPS = float(np.finfo(float).eps)

_CHUNK = 8192
"""Points evaluated per block (bounds the ``points x terms`` temporaries)."""

EMPTY_CHECK_STEPS = 500
"""Checked steps of the empty-path check (a budget of work, not time)."""


class NumericPolynomial:
    """``sum_t a_t x^(e_t)`` with float coefficients, for arrays of points.

    Attributes:
      exponents: ``(T, n)`` integer exponents.
      coefficients: ``(T,)`` floats.
      degree: total degree (``0`` for the zero polynomial).
    """

    def __init__(self, exponents: np.ndarray, coefficients: np.ndarray) -> None:
        exponents = np.asarray(exponents, dtype=int)
        coefficients = np.asarray(coefficients, dtype=float)
        keep = coefficients != 0
        self.exponents = exponents[keep].reshape(-1, exponents.shape[1])
        self.coefficients = coefficients[keep]
        self.n = exponents.shape[1]
        self.degree = int(self.exponents.sum(axis=1).max()) if len(self.coefficients) else 0
        self._top = self.exponents.max(axis=0) if len(self.coefficients) else np.zeros(self.n, int)

    @classmethod
    def from_expression(
        cls, expression: sp.Expr, variables: Sequence[sp.Symbol]
    ) -> NumericPolynomial:
        """From an exact polynomial in ``variables``."""
        poly = sp.Poly(expression, *variables)
        monoms = poly.monoms() or [(0,) * len(variables)]
        coeffs = [float(c) for c in poly.coeffs()] or [0.0]
        return cls(np.array(monoms, dtype=int).reshape(-1, len(variables)), np.array(coeffs))

    @property
    def terms(self) -> int:
        """Number of nonzero terms."""
        return len(self.coefficients)

    def derivative(self, k: int) -> NumericPolynomial:
        """``d/dx_k``."""
        e = self.exponents.copy()
        factor = e[:, k].astype(float)
        e[:, k] = np.maximum(e[:, k] - 1, 0)
        return NumericPolynomial(e, self.coefficients * factor)

    def _term_values(self, points: np.ndarray) -> np.ndarray:
        """``(N, T)`` values of the monomials times their coefficients."""
        values = np.broadcast_to(self.coefficients, (len(points), self.terms)).copy()
        for k in range(self.n):
            powers = np.cumprod(
                np.concatenate(
                    [np.ones((len(points), 1)), np.repeat(points[:, k : k + 1], self._top[k], 1)],
                    axis=1,
                ),
                axis=1,
            )
            values *= powers[:, self.exponents[:, k]]
        return values

    def __call__(self, points: np.typing.ArrayLike) -> np.ndarray:
        """Values at points ``(N, n)`` -> ``(N,)``."""
        return self._summed(points, absolute=False)

    def magnitude(self, points: np.typing.ArrayLike) -> np.ndarray:
        """``sum_t |a_t x^(e_t)|`` at points: the scale of the rounding error of a value."""
        return self._summed(points, absolute=True)

    def _summed(self, points: np.typing.ArrayLike, *, absolute: bool) -> np.ndarray:
        """The sum of the terms (or of their absolute values) at points, in chunks."""
        points = np.atleast_2d(np.asarray(points, dtype=float))
        if self.terms == 0:
            return np.zeros(len(points))
        out = np.empty(len(points))
        for start in range(0, len(points), _CHUNK):
            terms = self._term_values(points[start : start + _CHUNK])
            out[start : start + len(terms)] = (np.abs(terms) if absolute else terms).sum(axis=1)
        return out

    def rounding(self, magnitude: np.ndarray) -> np.ndarray:
        """A bound on the rounding error of a value whose terms sum to ``magnitude`` in size."""
        return 4.0 * _EPS * (self.terms + self.degree + 2) * magnitude

    def naive_enclosure(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Interval enclosure of the values over boxes ``[lo, hi]`` (``(B, n)`` each)."""
        count = len(lo)
        if self.terms == 0:
            return np.zeros(count), np.zeros(count)
        term_lo = np.ones((count, self.terms))
        term_hi = np.ones((count, self.terms))
        for k in range(self.n):
            p_lo, p_hi = _interval_powers(lo[:, k], hi[:, k], int(self._top[k]))
            a, b = p_lo[:, self.exponents[:, k]], p_hi[:, self.exponents[:, k]]
            products = np.stack([term_lo * a, term_lo * b, term_hi * a, term_hi * b])
            term_lo, term_hi = products.min(axis=0), products.max(axis=0)
        c = self.coefficients
        scaled_lo = np.where(c >= 0, c * term_lo, c * term_hi)
        scaled_hi = np.where(c >= 0, c * term_hi, c * term_lo)
        size = np.maximum(np.abs(scaled_lo), np.abs(scaled_hi)).sum(axis=1)
        margin = self.rounding(size)
        return scaled_lo.sum(axis=1) - margin, scaled_hi.sum(axis=1) + margin

    def enclosure(
        self, lo: np.ndarray, hi: np.ndarray, gradient: Sequence[NumericPolynomial]
    ) -> tuple[np.ndarray, np.ndarray]:
        """Naive enclosure intersected with the centred (mean-value) form."""
        naive_lo, naive_hi = self.naive_enclosure(lo, hi)
        mid = (lo + hi) / 2
        value = self(mid)
        margin = self.rounding(self.magnitude(mid))
        centred_lo, centred_hi = value - margin, value + margin
        for k, derivative in enumerate(gradient):
            g_lo, g_hi = derivative.naive_enclosure(lo, hi)
            d_lo, d_hi = lo[:, k] - mid[:, k], hi[:, k] - mid[:, k]
            products = np.stack([g_lo * d_lo, g_lo * d_hi, g_hi * d_lo, g_hi * d_hi])
            slack = 4 * _EPS * np.abs(products).max(axis=0)  # rounding of products and sums
            centred_lo = centred_lo + products.min(axis=0) - slack
            centred_hi = centred_hi + products.max(axis=0) + slack
        return np.maximum(naive_lo, centred_lo), np.minimum(naive_hi, centred_hi)


def _interval_powers(lo: np.ndarray, hi: np.ndarray, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """Enclosures of ``[lo, hi]^e`` for ``e = 0 .. degree``: two ``(B, degree + 1)`` arrays."""
    e = np.arange(degree + 1)
    a = lo[:, None] ** e
    b = hi[:, None] ** e
    odd = (e % 2 == 1)[None, :]
    straddles = ((lo < 0) & (hi > 0))[:, None]
    negative = (hi <= 0)[:, None]
    low = np.where(odd, a, np.where(straddles, 0.0, np.where(negative, b, a)))
    high = np.where(odd, b, np.where(straddles, np.maximum(a, b), np.where(negative, a, b)))
    low[:, 0] = high[:, 0] = 1.0
    # rounding of the powers themselves: widen by a relative ulp count
    spread = (degree + 1) * 2 * _EPS
    return low - spread * np.abs(low), high + spread * np.abs(high)


def certainly_empty(result: Synthesis) -> bool:
    """True when a planar curve provably has no real point (certified radius, no crossing).

    ``bounding_radius`` certifies ``p != 0`` outside a disc; inside, lines through
    every critical point of ``p`` cross each bounded component (:func:`sample_curve`).
    Without a certificate (or for ``s != 1``, ``n != 2``) this says ``False``.
    """
    if result.s != 1 or result.n != 2:
        return False
    p, variables = result.p[0], result.variables
    from controllers.algebra.curve_bounds import bounding_radius
    from controllers.algebra.curve_sampling import sample_curve

    try:
        deadline = Deadline(EMPTY_CHECK_STEPS, "the empty-path check")
        radius = bounding_radius(p, variables, deadline)
        if radius is None:
            return False
        singular = result.singular
        through = [pt for pt in (singular.real_points or ()) if len(pt) == 2]
        box = (-radius, radius, -radius, radius)
        numeric = NumericPolynomial.from_expression(p, variables)
        sample = sample_curve(numeric, box, 400, deadline, through=through)
    except (TooHardError, ValueError, TypeError):
        return False
    return len(sample.points) == 0
