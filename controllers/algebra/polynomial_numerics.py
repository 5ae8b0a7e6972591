r"""Numeric and certified geometry of a polynomial path ``V = {p = 0}`` in the plane.

Everything here is bounded work: fixed numbers of lines and boxes, and a
:class:`~controllers.support.budget.Deadline` checked between the steps.

* :class:`NumericPolynomial`: a polynomial with float coefficients, evaluated
  at many points at once, and enclosed over boxes by interval arithmetic
  (the naive form intersected with the centred form
  ``p(m) + grad p(box) . (box - m)``), each bound widened by a margin that
  covers the floating-point rounding of the sums.
* :func:`sample_curve`: the points where ``V`` crosses ``lines`` horizontal and
  ``lines`` vertical lines of a box, found as the real roots of the univariate
  restrictions of ``p`` (batched companion-matrix eigenvalues, then Newton
  polishing on the line), so the accuracy does not depend on the degree (the
  grid-and-Newton sampling it replaces failed for ``(x^2+y^2)^8 - 1``). Between
  two consecutive crossings of the lines the curve stays inside one cell, which
  gives the components (cells joined through the crossings).
* :func:`bounding_radius`: a certified radius outside which ``p`` has no zero,
  when the top-degree form ``p_d`` has no real zero on the unit circle (checked
  exactly with Sturm sequences): ``|p(x)| >= m r^d - sum_k S_k r^k`` with ``m``
  an interval lower bound of ``|p_d|`` on the circle and ``S_k`` the sum of the
  absolute coefficients of the degree-``k`` part.
* :func:`edge_point`: whether ``V`` meets the edge of a square, exactly (Sturm
  root counts of ``p`` on the four edges, rational coordinates).
* :func:`obstacle_clearance`: Assumption 1 for an ellipse ``W``, certified by
  branch and bound: boxes covering ``W`` are dropped when they miss ``W``
  (exact minimum of the quadratic ``w`` over the box) or when the enclosure of
  ``p`` over them excludes 0; two points of ``W`` where ``p`` has opposite
  signs prove a crossing (``W`` is convex, so the segment between them lies in
  ``W``). What is left at the resolution is reported as a near contact.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import sympy as sp

from controllers.support.budget import Deadline, TooHardError

if TYPE_CHECKING:
    from controllers.algebra.algorithm1 import Synthesis

_EPS = float(np.finfo(float).eps)

_CHUNK = 8192

EMPTY_CHECK_STEPS = 500
"""Checked steps of the empty-path check (a budget of work, not time)."""
"""Points evaluated per block (bounds the ``points x terms`` temporaries)."""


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


# -- sampling -------------------------------------------------------------------------


@dataclass(frozen=True)
class CurveSample:
    """Where ``V`` crosses the lines of a grid over the box ``[x0, x1] x [y0, y1]``.

    Attributes:
      points: ``(M, 2)`` crossing points (Newton-polished roots on the lines).
      line_axis: ``(M,)`` 0 for a vertical line ``x = const``, 1 for a horizontal one.
      line_index: ``(M,)`` index of the line.
      xs, ys: the line coordinates (sorted, the box edges included).
    """

    points: np.ndarray
    line_axis: np.ndarray
    line_index: np.ndarray
    xs: np.ndarray
    ys: np.ndarray

    def components(self) -> list[np.ndarray]:
        """Index arrays of the crossing points, one per connected component.

        Grid cells are joined through each crossing (the two cells beside it);
        the curve between consecutive crossings stays in one cell, so every
        component of ``V`` that crosses a line is one group. Two components
        closer than a cell may be counted as one. Computed once per sample (a
        sweep validates many scenarios on one cached path sample).
        """
        return list(self._components)

    @cached_property
    def _components(self) -> tuple[np.ndarray, ...]:
        found = tuple(self._find_components())
        for indices in found:
            indices.setflags(write=False)
        return found

    def _find_components(self) -> list[np.ndarray]:
        nx, ny = len(self.xs) - 1, len(self.ys) - 1
        parent = list(range(nx * ny))

        def find(a: int) -> int:
            while parent[a] != a:
                parent[a] = parent[parent[a]]
                a = parent[a]
            return a

        def cell(i: int, j: int) -> int:
            return min(max(i, 0), nx - 1) * ny + min(max(j, 0), ny - 1)

        tolerance = 1e-9 * max(self.xs[-1] - self.xs[0], self.ys[-1] - self.ys[0])
        first_cell = []
        for (x, y), axis, index in zip(self.points, self.line_axis, self.line_index, strict=True):
            # the cells on both sides of the line; a crossing at a grid node joins all four
            if axis == 0:  # on x = xs[index]
                low = int(np.searchsorted(self.ys, y - tolerance)) - 1
                high = int(np.searchsorted(self.ys, y + tolerance)) - 1
                cells = [cell(i, j) for i in (index - 1, index) for j in range(low, high + 1)]
            else:  # on y = ys[index]
                low = int(np.searchsorted(self.xs, x - tolerance)) - 1
                high = int(np.searchsorted(self.xs, x + tolerance)) - 1
                cells = [cell(i, j) for i in range(low, high + 1) for j in (index - 1, index)]
            root = find(cells[0])
            for other in cells[1:]:
                other_root = find(other)
                if other_root != root:
                    parent[other_root] = root
            first_cell.append(cells[0])
        groups: dict[int, list[int]] = {}
        for k, a in enumerate(first_cell):
            groups.setdefault(find(a), []).append(k)
        return [np.array(g) for g in groups.values()]


def sample_curve(
    p: NumericPolynomial,
    box: tuple[float, float, float, float],
    lines: int,
    deadline: Deadline,
    through: Sequence[Sequence[float]] = (),
) -> CurveSample:
    """Crossings of ``V`` with ``lines + 1`` vertical and horizontal lines of ``box``.

    Lines through each point of ``through`` inside the box are added: through the
    critical points of ``p`` they cross every bounded component of ``V`` (each one
    encloses a critical point: ``p`` vanishes on it, so it has an extremum inside),
    however small.
    """
    x0, x1, y0, y1 = box
    extra = np.asarray(through, dtype=float).reshape(-1, 2)
    xs = _lines(x0, x1, lines, extra[:, 0])
    ys = _lines(y0, y1, lines, extra[:, 1])
    found, axes, indices = [], [], []
    for axis, levels, (lo, hi) in ((0, xs, (y0, y1)), (1, ys, (x0, x1))):
        deadline.check("sampling the path")
        roots, which = _line_roots(p, axis, levels, lo, hi)
        if len(roots):
            points = np.empty((len(roots), 2))
            points[:, axis] = levels[which]
            points[:, 1 - axis] = roots
            found.append(points)
            axes.append(np.full(len(roots), axis))
            indices.append(which)
    if not found:
        empty = np.empty((0, 2))
        return CurveSample(empty, np.empty(0, int), np.empty(0, int), xs, ys)
    return CurveSample(np.concatenate(found), np.concatenate(axes), np.concatenate(indices), xs, ys)


def _lines(low: float, high: float, count: int, extra: np.ndarray) -> np.ndarray:
    """``count + 1`` equally spaced values of ``[low, high]`` and the ``extra`` ones inside it."""
    uniform = np.linspace(low, high, count + 1)
    extra = extra[(extra > low) & (extra < high)]
    spacing = (high - low) / count
    extra = extra[np.min(np.abs(extra[:, None] - uniform[None, :]), axis=1) > 1e-6 * spacing]
    return np.unique(np.concatenate([uniform, extra]))


def _line_roots(
    p: NumericPolynomial, axis: int, levels: np.ndarray, lo: float, hi: float
) -> tuple[np.ndarray, np.ndarray]:
    """Real roots in ``[lo, hi]`` of ``p`` restricted to the lines ``x_axis = level``.

    Returns the roots (the free coordinate) and the index of each root's line. A
    line on which ``p`` vanishes identically gives no root (``V`` then contains a
    whole line and is unbounded, which the edge check reports).
    """
    free = 1 - axis
    degree = int(p.exponents[:, free].max()) if p.terms else 0
    # coefficients of the univariate restriction: (L, degree + 1), ascending powers
    level_powers = levels[:, None] ** p.exponents[:, axis][None, :]
    terms = level_powers * p.coefficients[None, :]
    coefficients = np.zeros((len(levels), degree + 1))
    magnitudes = np.zeros((len(levels), degree + 1))
    for power in range(degree + 1):
        mask = p.exponents[:, free] == power
        coefficients[:, power] = terms[:, mask].sum(axis=1)
        magnitudes[:, power] = np.abs(terms[:, mask]).sum(axis=1)
    tiny = np.abs(coefficients) <= p.rounding(magnitudes) + 1e-300
    coefficients[tiny] = 0.0
    all_roots, all_lines = [], []
    nonzero = coefficients != 0
    tops = np.where(nonzero.any(axis=1), degree - np.argmax(nonzero[:, ::-1], axis=1), -1)
    for top in np.unique(tops[tops > 0]):
        rows = np.nonzero(tops == top)[0]
        candidates = _batched_roots(coefficients[rows, : top + 1])
        for row, roots in zip(rows, candidates, strict=True):
            real = roots[np.abs(roots.imag) <= 1e-6 * (1 + np.abs(roots))].real
            if len(real) == 0:
                continue
            real = _polish(coefficients[row, : top + 1], magnitudes[row, : top + 1], real)
            keep = np.isfinite(real) & (real >= lo) & (real <= hi)
            real = np.unique(np.round(real[keep], 12))
            all_roots.append(real)
            all_lines.append(np.full(len(real), row))
    if not all_roots:
        return np.empty(0), np.empty(0, int)
    return np.concatenate(all_roots), np.concatenate(all_lines)


def _batched_roots(c: np.ndarray) -> np.ndarray:
    """Roots ``(R, deg)`` of the polynomials ``sum_k c[r, k] t^k`` (one degree, ``c[r, -1] != 0``).

    The eigenvalues of the companion matrices, in one batched LAPACK call.
    """
    count, size = c.shape[0], c.shape[1] - 1
    companion = np.zeros((count, size, size))
    companion[:, 0, :] = -c[:, -2::-1] / c[:, -1:]
    if size > 1:
        companion[:, np.arange(1, size), np.arange(size - 1)] = 1.0
    return np.linalg.eigvals(companion)


def _polish(c: np.ndarray, magnitude: np.ndarray, roots: np.ndarray) -> np.ndarray:
    """Newton steps on ``sum c_k t^k``; roots whose residual stays large become NaN."""
    flipped = c[::-1]
    derivative = np.polyder(flipped)
    t = roots.astype(float)
    for _ in range(6):
        value = np.polyval(flipped, t)
        slope = np.polyval(derivative, t) if len(derivative) else np.zeros_like(t)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(slope != 0, value / slope, 0.0)
        step = np.where(np.abs(step) < 1e-3 * (1 + np.abs(t)), step, 0.0)
        t = t - step
    size = np.polyval(magnitude[::-1], np.abs(t))
    value = np.abs(np.polyval(flipped, t))
    return np.where(value <= 1e-9 * size + 1e-300, t, np.nan)


# -- boundedness ----------------------------------------------------------------------


def bounding_radius(
    expression: sp.Expr, variables: Sequence[sp.Symbol], deadline: Deadline
) -> float | None:
    """A certified ``R`` with ``p != 0`` wherever ``|x| > R``, or ``None`` (no certificate).

    There is one when the top-degree form has no real zero on the unit circle.
    """
    x, y = variables
    poly = sp.Poly(expression, x, y)
    d = poly.total_degree()
    if d == 0:
        return None
    top = sp.Poly.from_dict({m: c for m, c in poly.terms() if sum(m) == d}, x, y)
    u = sp.Symbol("u")
    on_lines = sp.Poly(top.as_expr().subs({x: 1, y: u}), u)
    if top.as_expr().subs({x: 0, y: 1}) == 0 or on_lines.count_roots() > 0:
        return None
    deadline.check("bounding the path")
    top_numeric = NumericPolynomial.from_expression(top.as_expr(), (x, y))
    m = _circle_lower_bound(top_numeric, deadline)
    if m is None or m <= 0:
        return None
    sums = [0.0] * d
    for monomial, coefficient in poly.terms():
        k = sum(monomial)
        if k < d:
            sums[k] += abs(float(coefficient))
    if not any(sums):
        return 0.0

    def excess(r: float) -> float:
        # (m r^d - sum_k S_k r^k) / r^d: increasing in r, and no overflow for large r
        return m - sum(s * r ** (k - d) for k, s in enumerate(sums) if s)

    high = 1.0
    while excess(high) <= 0:
        high *= 2.0
        if high > 1e12:
            return None
    low = 0.0
    for _ in range(80):
        middle = (low + high) / 2
        if middle == 0:
            break
        low, high = (middle, high) if excess(middle) <= 0 else (low, middle)
    return high * (1 + 1e-9)


def _circle_lower_bound(top: NumericPolynomial, deadline: Deadline) -> float | None:
    """Interval lower bound of ``|p_d|`` on the unit circle (``None``: not found)."""
    gradient = [top.derivative(0), top.derivative(1)]
    starts = np.linspace(0.0, 2 * np.pi, 129)
    arcs = np.stack([starts[:-1], starts[1:]], axis=1)
    bound = math.inf
    for _ in range(14):
        deadline.check("bounding the path")
        lo, hi = _arc_boxes(arcs)
        e_lo, e_hi = top.enclosure(lo, hi, gradient)
        decided = (e_lo > 0) | (e_hi < 0)
        if np.any(decided):
            bound = min(bound, float(np.min(np.minimum(np.abs(e_lo), np.abs(e_hi))[decided])))
        arcs = arcs[~decided]
        if len(arcs) == 0:
            return bound
        if len(arcs) > 20000:
            return None
        middle = arcs.mean(axis=1)
        arcs = np.concatenate(
            [np.stack([arcs[:, 0], middle], 1), np.stack([middle, arcs[:, 1]], 1)]
        )
    return None


def _arc_boxes(arcs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Boxes ``(B, 2)`` containing the arcs ``[t0, t1]`` of the unit circle."""
    t0, t1 = arcs[:, 0], arcs[:, 1]
    cos_pair = np.stack([np.cos(t0), np.cos(t1)], 1)
    sin_pair = np.stack([np.sin(t0), np.sin(t1)], 1)
    x_lo, x_hi = cos_pair.min(1), cos_pair.max(1)
    y_lo, y_hi = sin_pair.min(1), sin_pair.max(1)
    for angle in (0.0, np.pi / 2, np.pi, 1.5 * np.pi, 2 * np.pi):
        inside = (t0 <= angle) & (angle <= t1)
        x_lo = np.where(inside, np.minimum(x_lo, math.cos(angle)), x_lo)
        x_hi = np.where(inside, np.maximum(x_hi, math.cos(angle)), x_hi)
        y_lo = np.where(inside, np.minimum(y_lo, math.sin(angle)), y_lo)
        y_hi = np.where(inside, np.maximum(y_hi, math.sin(angle)), y_hi)
    pad = 4 * _EPS
    return (
        np.stack([x_lo - pad, y_lo - pad], 1),
        np.stack([x_hi + pad, y_hi + pad], 1),
    )


def edge_point(
    expression: sp.Expr, variables: Sequence[sp.Symbol], half: Fraction, deadline: Deadline
) -> tuple[float, float] | None:
    """A point where ``V`` meets the edge of ``[-half, half]^2`` (exact root counts), else None."""
    x, y = variables
    h = sp.Rational(half.numerator, half.denominator)
    for fixed, free, value in ((y, x, h), (y, x, -h), (x, y, h), (x, y, -h)):
        deadline.check("bounding the path")
        restricted = sp.Poly(sp.expand(expression.subs(fixed, value)), free)
        if restricted.is_zero:
            return _point(fixed is x, float(value), 0.0)
        if restricted.degree() <= 0:
            continue
        if restricted.count_roots(-h, h) > 0:
            intervals = restricted.intervals(inf=-h, sup=h, eps=sp.Rational(1, 10**6))
            where = float((intervals[0][0][0] + intervals[0][0][1]) / 2)
            return _point(fixed is x, float(value), where)
    return None


def _point(fixed_is_x: bool, value: float, other: float) -> tuple[float, float]:
    return (value, other) if fixed_is_x else (other, value)


# -- Assumption 1 ---------------------------------------------------------------------


@dataclass(frozen=True)
class Clearance:
    """The verdict of :func:`obstacle_clearance`.

    Attributes:
      status: ``"clear"`` (certified: ``p != 0`` on ``W``), ``"meets"`` (a point
        of ``V`` inside ``W`` was proved by a sign change) or ``"close"`` (not
        decided down to the resolution: a contact or a gap below it).
      point: where, for ``"meets"`` and ``"close"``.
      boxes: how many boxes were examined.
    """

    status: str
    point: tuple[float, float] | None
    boxes: int


def obstacle_clearance(
    p: NumericPolynomial,
    center: Sequence[float],
    matrix: np.ndarray,
    rho: float,
    *,
    resolution: float,
    max_boxes: int,
    deadline: Deadline,
    what: str,
) -> Clearance:
    """Decide whether ``V`` meets ``W = {(x - c)' E (x - c) <= rho^2}`` (see the module doc)."""
    gradient = [p.derivative(0), p.derivative(1)]
    c = np.asarray(center, dtype=float)
    E = np.asarray(matrix, dtype=float)
    inverse = np.linalg.inv(E)
    extent = rho * np.sqrt(np.diag(inverse)) * (1 + 1e-9) + 1e-12 * (1 + np.abs(c))
    lo, hi = (c - extent)[None, :], (c + extent)[None, :]
    examined = 0
    while len(lo):
        deadline.check(what)
        examined += len(lo)
        if examined > max_boxes:
            size = float(np.max(hi - lo))
            raise TooHardError(
                f"too hard to check within {max_boxes} boxes: {what} (the path runs within "
                f"about {size:.2g} of the obstacle near {_centre(lo)})"
            )
        touches = _min_w(lo, hi, c, E, rho) <= 0
        lo, hi = lo[touches], hi[touches]
        e_lo, e_hi = p.enclosure(lo, hi, gradient)
        open_ = ~((e_lo > 0) | (e_hi < 0))  # NaN (overflow) stays open
        lo, hi = lo[open_], hi[open_]
        if not len(lo):
            break
        crossing = _sign_change(p, lo, hi, c, E, rho)
        if crossing is not None:
            return Clearance("meets", crossing, examined)
        if float(np.max(hi - lo)) <= resolution:
            mid = (lo + hi) / 2
            nearest = int(np.argmin(np.abs(p(mid))))
            return Clearance("close", (float(mid[nearest, 0]), float(mid[nearest, 1])), examined)
        lo, hi = _split(lo, hi)
    return Clearance("clear", None, examined)


def _centre(lo: np.ndarray) -> str:
    x, y = lo[0]
    return f"({x:.4g}, {y:.4g})"


def _w(points: np.ndarray, c: np.ndarray, E: np.ndarray, rho: float) -> np.ndarray:
    d = points - c
    return np.einsum("ni,ij,nj->n", d, E, d) - rho**2


def _min_w(lo: np.ndarray, hi: np.ndarray, c: np.ndarray, E: np.ndarray, rho: float) -> np.ndarray:
    """Minimum of the convex quadratic ``w`` over each box (exact, up to rounding; rounded down).

    The centre inside the box gives ``-rho^2``; otherwise the minimum lies on an
    edge, where ``w`` is a convex quadratic of one variable.
    """
    best = np.full(len(lo), np.inf)
    inside = np.all((lo <= c) & (c <= hi), axis=1)
    best[inside] = -(rho**2)
    for axis in (0, 1):
        free = 1 - axis
        for bound in (lo, hi):
            fixed = bound[:, axis] - c[axis]
            # w = E_ff t^2 + 2 E_af fixed t + E_aa fixed^2 - rho^2 over t in the box
            t = -E[axis, free] * fixed / E[free, free]
            t = np.clip(t, lo[:, free] - c[free], hi[:, free] - c[free])
            value = (
                E[free, free] * t**2
                + 2 * E[axis, free] * fixed * t
                + E[axis, axis] * fixed**2
                - rho**2
            )
            best = np.minimum(best, value)
    scale = rho**2 + np.abs(E).sum() * (np.abs(lo - c) + np.abs(hi - c)).max(axis=1) ** 2
    return best - 16 * _EPS * scale


def _sign_change(
    p: NumericPolynomial,
    lo: np.ndarray,
    hi: np.ndarray,
    c: np.ndarray,
    E: np.ndarray,
    rho: float,
) -> tuple[float, float] | None:
    """A zero of ``p`` inside ``W`` proved by opposite signs at two points of ``W``."""
    mid = (lo + hi) / 2
    points = np.concatenate([mid, lo, hi, np.stack([lo[:, 0], hi[:, 1]], 1)])
    points = np.concatenate([points, np.stack([hi[:, 0], lo[:, 1]], 1)])
    # strictly inside W, beyond the rounding of w, so that the segment lies in W
    d2 = np.sum((points - c) ** 2, axis=1)
    margin_w = 64 * _EPS * (rho**2 + np.abs(E).sum() * d2)
    points = points[_w(points, c, E, rho) < -margin_w]
    if not len(points):
        return None
    values = p(points)
    margin = p.rounding(p.magnitude(points))
    negative = values < -margin
    positive = values > margin
    if not (np.any(negative) and np.any(positive)):
        return None
    a = points[int(np.argmax(np.where(negative, -values, -np.inf)))]
    b = points[int(np.argmax(np.where(positive, values, -np.inf)))]
    # bisect the segment a-b (inside W, W is convex) for the point of V on it
    pa = float(p(a[None, :])[0])
    for _ in range(60):
        m = (a + b) / 2
        pm = float(p(m[None, :])[0])
        if pm == 0:
            break
        if (pm < 0) == (pa < 0):
            a, pa = m, pm
        else:
            b = m
    m = (a + b) / 2
    return float(m[0]), float(m[1])


def _split(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    mid = (lo + hi) / 2
    new_lo, new_hi = [], []
    for take_x in (False, True):
        for take_y in (False, True):
            new_lo.append(
                np.stack(
                    [np.where(take_x, mid[:, 0], lo[:, 0]), np.where(take_y, mid[:, 1], lo[:, 1])],
                    1,
                )
            )
            new_hi.append(
                np.stack(
                    [np.where(take_x, hi[:, 0], mid[:, 0]), np.where(take_y, hi[:, 1], mid[:, 1])],
                    1,
                )
            )
    return np.concatenate(new_lo), np.concatenate(new_hi)


def certainly_empty(result: Synthesis) -> bool:
    """True when a planar curve provably has no real point (certified radius, no crossing).

    ``bounding_radius`` certifies ``p != 0`` outside a disc; inside, lines through
    every critical point of ``p`` cross each bounded component (:func:`sample_curve`).
    Without a certificate (or for ``s != 1``, ``n != 2``) this says ``False``.
    """
    if result.s != 1 or result.n != 2:
        return False
    p, variables = result.p[0], result.variables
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
