"""Where a polynomial path ``V = {p = 0}`` crosses the lines of a grid (bounded work).

:func:`sample_curve`: the points where ``V`` crosses ``lines`` horizontal and
``lines`` vertical lines of a box, found as the real roots of the univariate
restrictions of ``p`` (batched companion-matrix eigenvalues, then Newton
polishing on the line), so the accuracy does not depend on the degree (the
grid-and-Newton sampling it replaces failed for ``(x^2+y^2)^8 - 1``). Between
two consecutive crossings of the lines the curve stays inside one cell, which
gives the components (cells joined through the crossings).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from controllers.algebra.polynomial_numerics import (
    NumericPolynomial,
)
from controllers.support.budget import Deadline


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
