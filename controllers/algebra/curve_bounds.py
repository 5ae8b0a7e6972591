"""Certified bounds of a polynomial path: a radius outside which it has no point, edge crossings.

* :func:`bounding_radius`: a certified radius outside which ``p`` has no zero,
  when the top-degree form ``p_d`` has no real zero on the unit circle (checked
  exactly with Sturm sequences): ``|p(x)| >= m r^d - sum_k S_k r^k`` with ``m``
  an interval lower bound of ``|p_d|`` on the circle and ``S_k`` the sum of the
  absolute coefficients of the degree-``k`` part.
* :func:`edge_point`: whether ``V`` meets the edge of a square, exactly (Sturm
  root counts of ``p`` on the four edges, rational coordinates).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from fractions import Fraction

import numpy as np
import sympy as sp

from controllers.algebra.polynomial_numerics import (
    _EPS,
    NumericPolynomial,
)
from controllers.support.budget import Deadline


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
