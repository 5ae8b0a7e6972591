r"""The singular set of a path and the certified region D_V of Algorithm 1.

Singular set: the points where ``dp/dx`` (``s x n``) loses rank, i.e. the
common zeros of its ``s x s`` minors. There ``g`` and ``Lambda`` vanish and so
does the field ``h``: for the unit circle it is the origin, and the domain of
attraction is ``R^2 \\ {0}``.

D_V (steps 4-5): ``sum p_i^2`` decreases along ``h`` at the rate
``2 p' Lambda p``. The level ``c`` is certified when, inside
``D_V = {sum p_i^2 < c}``, the symmetric part of ``Lambda`` is positive
semidefinite and ``p' Lambda p > 0`` off ``V`` (a strict form of step 5: then
no invariant set other than subsets of ``V`` exists in ``D_V``). The largest
such ``c`` is the smallest value of ``sum p_i^2`` on the *bad set*.

* ``s = 1`` and a zero-dimensional singular ideal (every example of the
  paper): ``Lambda = sum c_j^2`` vanishes exactly at the real singular points,
  so ``c = min p^2`` over those not on ``V`` -- exact.
* Otherwise: sampled. A grid of stated spacing in a stated box, refined by
  local minimisation of ``p' Lambda_sym p / |p|^2``; a point is bad when that
  ratio is below ``BAD_RATIO`` or ``Lambda_sym`` has a negative eigenvalue.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import sympy as sp

REAL_TOLERANCE = 1e-10
"""Largest imaginary part of a root still taken as real."""

ON_PATH_TOLERANCE = 1e-9
"""|p| below which a singular point is taken to lie on the path."""

SAMPLE_BOX = 4.0
"""Half-width of the box sampled when D_V cannot be certified exactly."""

SAMPLE_POINTS_PER_AXIS = {1: 4001, 2: 401, 3: 81}
"""Grid size per axis of the sampled certificate (odd, so the origin is a node)."""

BAD_RATIO = 1e-9
"""A sampled point is bad when ``p' Lambda_sym p < BAD_RATIO |p|^2``."""


@dataclass(frozen=True)
class SingularSet:
    """Where ``dp/dx`` loses rank.

    Attributes:
      equations: a lex Groebner basis of the ideal of maximal minors (``()`` when
        the Jacobian has full rank everywhere, i.e. the ideal is ``<1>``).
      zero_dimensional: the set is finite (over C).
      real_points: its real points, sorted, when the set is finite; else ``None``.
      description: one human-readable line.
    """

    equations: tuple[sp.Expr, ...]
    zero_dimensional: bool
    real_points: tuple[tuple[float, ...], ...] | None
    exact_points: tuple[tuple[sp.Expr, ...], ...] | None
    description: str

    @property
    def empty(self) -> bool:
        """True when the Jacobian has full rank everywhere (over C)."""
        return not self.equations

    def distance(self, point: Sequence[float]) -> float | None:
        """Euclidean distance from ``point`` to the real singular points, when known.

        ``inf`` if there are none, ``None`` if the set is not finite (use the
        Jacobian's smallest singular value instead).
        """
        if self.empty:
            return float("inf")
        if self.real_points is None:
            return None
        if not self.real_points:
            return float("inf")
        here = np.asarray(point, dtype=float)
        return float(min(np.linalg.norm(here - np.asarray(q)) for q in self.real_points))


@dataclass(frozen=True)
class DomainCertificate:
    """The level ``c`` of ``D_V = {x : sum p_i^2(x) < c}``.

    Attributes:
      c: the exact level when it is a sympy number, else ``None``.
      c_float: ``float(c)``; ``None`` when there is no finite bound (``D_V`` is
        all of ``R^n``) or no certificate.
      method: ``"exact"``, ``"sampled"`` or ``"none"``.
      detail: how it was obtained (box, resolution) or why there is none.
    """

    c: sp.Expr | None
    c_float: float | None
    method: str
    detail: str


def singular_set(
    p: Sequence[sp.Expr], variables: Sequence[sp.Symbol], jacobian: sp.Matrix
) -> SingularSet:
    """Compute the singular set of ``V(p)`` from the maximal minors of ``jacobian``."""
    s, n = jacobian.shape
    minors = [
        sp.expand(jacobian.extract(list(range(s)), list(cols)).det())
        for cols in itertools.combinations(range(n), s)
    ]
    minors = [m for m in minors if m != 0]
    if not minors:
        return SingularSet((), False, None, None, "dp/dx never has full rank")
    basis = sp.groebner(minors, *variables, order="lex")
    if list(basis.exprs) == [1]:
        return SingularSet((), True, (), (), "empty: dp/dx has full rank everywhere")
    equations = tuple(basis.exprs)
    if not basis.is_zero_dimensional:
        text = ", ".join(f"{e} = 0" for e in equations)
        return SingularSet(equations, False, None, None, f"positive-dimensional: {text}")
    exact = []
    real = []
    for solution in sp.solve_poly_system(list(equations), *variables) or []:
        numeric = [complex(sp.N(value, 30)) for value in solution]
        if all(abs(z.imag) <= REAL_TOLERANCE for z in numeric):
            exact.append(tuple(sp.nsimplify(v) if v.is_number else v for v in solution))
            real.append(tuple(z.real for z in numeric))
    order = sorted(range(len(real)), key=lambda k: real[k])
    real_points = tuple(real[k] for k in order)
    exact_points = tuple(exact[k] for k in order)
    if real_points:
        listed = ", ".join("(" + ", ".join(str(v) for v in pt) + ")" for pt in exact_points)
        description = f"finite: {len(real_points)} real point(s) {listed}"
    else:
        description = "finite, with no real point"
    return SingularSet(equations, True, real_points, exact_points, description)


def certify_domain(
    p: Sequence[sp.Expr],
    variables: Sequence[sp.Symbol],
    Lambda: sp.Matrix,
    singular: SingularSet,
) -> DomainCertificate:
    """Largest level ``c`` certified for ``D_V`` (see the module docstring)."""
    if len(p) == 1 and singular.empty:
        return DomainCertificate(
            None, None, "exact", "Lambda > 0 everywhere: D_V is all of R^n (no finite bound)"
        )
    if len(p) == 1 and singular.zero_dimensional and singular.exact_points is not None:
        values = []
        for point in singular.exact_points:
            value = sp.nsimplify(sp.simplify(p[0].subs(dict(zip(variables, point, strict=True)))))
            if value.is_real is not True:  # radicals of a real root may show an I that cancels
                value = sp.re(value)
            if abs(float(value)) > ON_PATH_TOLERANCE:
                values.append(value**2)
        if not values:
            return DomainCertificate(
                None,
                None,
                "exact",
                "Lambda vanishes only on V: D_V is all of R^n (no finite bound)",
            )
        level = min(values, key=float)
        return DomainCertificate(
            level,
            float(level),
            "exact",
            "min of p^2 over the real singular points off V, where Lambda = sum c_j^2 = 0",
        )
    return _sampled_certificate(p, variables, Lambda)


def _sampled_certificate(
    p: Sequence[sp.Expr], variables: Sequence[sp.Symbol], Lambda: sp.Matrix
) -> DomainCertificate:
    from scipy.optimize import minimize  # local import: only this fallback needs it

    from controllers.algebra.polynomial_numerics import NumericPolynomial

    n = len(variables)
    if n not in SAMPLE_POINTS_PER_AXIS:
        return DomainCertificate(
            None, None, "none", f"no certificate: sampling is only done for n <= 3 (n = {n})"
        )
    count = SAMPLE_POINTS_PER_AXIS[n]
    axis = np.linspace(-SAMPLE_BOX, SAMPLE_BOX, count)
    grid = np.stack(np.meshgrid(*([axis] * n), indexing="ij"), axis=-1).reshape(-1, n)
    symmetric = (Lambda + Lambda.T) / 2
    # term-by-term evaluators (numpy power tables): several times faster than lambdify
    # for high degrees, e.g. (x^2 + y^2)^30 - 1
    p_numeric = [NumericPolynomial.from_expression(sp.expand(q), variables) for q in p]
    L_numeric = [
        [
            NumericPolynomial.from_expression(sp.expand(symmetric[i, j]), variables)
            for j in range(len(p))
        ]
        for i in range(len(p))
    ]

    def evaluate(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        pv = np.stack([q(points) for q in p_numeric], -1)
        L = np.empty((points.shape[0], len(p), len(p)))
        for i in range(len(p)):
            for j in range(len(p)):
                L[:, i, j] = L_numeric[i][j](points)
        norm2 = np.sum(pv**2, axis=-1)
        quad = np.einsum("ni,nij,nj->n", pv, L, pv)
        eig = np.linalg.eigvalsh(L)[:, 0]
        return norm2, quad, eig

    norm2, quad, eig = evaluate(grid)
    off_path = norm2 > ON_PATH_TOLERANCE**2
    ratio = np.where(off_path, quad / np.where(off_path, norm2, 1.0), np.inf)
    bad = off_path & ((ratio < BAD_RATIO) | (eig < -BAD_RATIO))
    candidates = list(norm2[bad])
    # refine: the grid points of smallest ratio, polished by local minimisation
    column = sp.Matrix(list(p))
    scalar = sp.lambdify(
        variables, [sum(q**2 for q in p), (column.T * symmetric * column)[0, 0]], modules="math"
    )
    for start in grid[np.argsort(ratio)[:20]]:

        def objective(x: np.ndarray) -> float:
            try:
                n2, q = scalar(*x)
            except OverflowError:
                return math.inf
            return float(q / max(n2, 1e-300))

        result = minimize(
            objective, start, method="Nelder-Mead", options={"xatol": 1e-10, "fatol": 1e-14}
        )
        n2, q, _ = evaluate(result.x[None, :])
        if n2[0] > ON_PATH_TOLERANCE**2 and q[0] < BAD_RATIO * n2[0]:
            candidates.append(float(n2[0]))
    spacing = 2 * SAMPLE_BOX / (count - 1)
    detail = (
        f"grid of spacing {spacing:g} in [-{SAMPLE_BOX:g}, {SAMPLE_BOX:g}]^{n}, "
        f"refined by local minimisation; bad where p'Lambda p < {BAD_RATIO:g} |p|^2 or "
        "Lambda_sym is not PSD"
    )
    if not candidates:
        return DomainCertificate(None, None, "sampled", detail + "; no bad point found in the box")
    level = float(min(candidates))
    return DomainCertificate(None, level, "sampled", detail)
