"""Algorithm 1 of Possieri & Sassano: vector fields that make a variety attractive.

Input: polynomials ``p = (p_1, ..., p_s)`` in ``n`` variables with rational
coefficients, ``V = V(p_1, ..., p_s)``.

1. The reduced, monic Groebner basis ``c_1 .. c_l`` of the module
   ``J = <columns of dp/dx>`` in ``Q[x]^s``, under the position-over-term
   order with ``e_1 > e_2 > ... > e_s`` and lex ``x_1 > ... > x_n`` inside a
   position (sympy: ``order='ilex', TOP=False``; Singular: ``(c, lp)``).
2. ``nu_i`` = number of basis elements whose first ``s - i`` entries vanish
   (the printed algorithm's ``n`` reads ``s``, see docs/paper.md, "Errata and readings").
3. ``lambda_i = sum_{j = nu_{i-1} + 1}^{nu_i} [c_j]_{s-i+1} c_j``.
4. ``Lambda = [lambda_s ... lambda_1]`` (an ``s x s`` matrix, lower
   triangular with sum-of-squares diagonal for this order).
5. The syzygy module of ``(dp/dx, Lambda p)``: its elements ``(g, 0)`` give
   the tangent fields ``g`` (``dp/dx g = 0``) and ``(f, 1)`` the attracting
   field (``dp/dx f = -Lambda p``), eq. (1): ``h = g u_a + f``.

Representatives (``f`` is defined modulo ``g``):

* ``f = -sum_j [c_j]_{k_j} p_{k_j} r_j`` where ``k_j`` is the leading
  position of ``c_j`` and ``r_j`` is the vector of coefficients with which the
  reduced basis element ``c_j`` is a combination of the columns of ``dp/dx``
  (tracked through sympy's extended Groebner computation and the
  inter-reduction). For the unit circle this gives ``f = -(x, y) p / 2``:
  the paper's eq. (12) is exactly ``2 f``.
* ``g``: the reduced monic Groebner basis of ``Syz(dp/dx)`` (columns). When
  ``V`` is a curve (``n = s + 1``, one column) the sign is chosen so that
  ``det[grad p_1, ..., grad p_s, g] > 0`` at generic points; in the plane
  this runs counterclockwise around ``{p < 0}``. For the circle
  ``g = (-y, x)``, eq. (12).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import sympy as sp
from sympy import QQ
from sympy.polys.distributedmodules import (
    sdm_add,
    sdm_LC,
    sdm_LM,
    sdm_LT,
    sdm_monomial_divides,
    sdm_mul_term,
    sdm_spoly,
    sdm_zero,
)

from controllers.algebra.algebra_work import ALGORITHM1_WORK, AlgebraWork
from controllers.algebra.expressions import ExpressionError
from controllers.algebra.programs import CompiledArray
from controllers.algebra.singular_set import (
    DomainCertificate,
    SingularSet,
    certify_domain,
    singular_set,
)
from controllers.support.budget import ALGORITHM1_SECONDS, run_with_time_limit

Vector = list[sp.Expr]


@dataclass(frozen=True)
class Synthesis:
    """Everything Algorithm 1 returns for one path, exact (sympy) and compiled.

    Attributes:
      variables: the ``n`` symbols.
      p: the ``s`` polynomials.
      jacobian: ``dp/dx`` as an ``s x n`` Matrix.
      basis: reduced monic module Groebner basis ``c_1 .. c_l`` (each ``s`` entries),
        in the paper's step-2 order (last position first).
      nu: ``(nu_0, nu_1, ..., nu_s)`` with ``nu_0 = 0`` and ``nu_s = l``.
      lambdas: ``(lambda_1, ..., lambda_s)``, each a vector of ``s`` entries.
      Lambda: the ``s x s`` Matrix ``[lambda_s ... lambda_1]``.
      f: ``n``-vector with ``dp/dx f = -Lambda p`` (the representative documented above).
      g: ``n x m`` Matrix whose columns span ``Syz(dp/dx)``.
      syzygies: generators of ``Syz(dp/dx, Lambda p)`` as sympy returned them
        (each ``n + 1`` entries).
      singular: where ``dp/dx`` loses rank.
      domain: the certified level ``c`` of ``D_V = {sum p_i^2 < c}``.
    """

    variables: tuple[sp.Symbol, ...]
    p: tuple[sp.Expr, ...]
    jacobian: sp.Matrix
    basis: tuple[tuple[sp.Expr, ...], ...]
    nu: tuple[int, ...]
    lambdas: tuple[tuple[sp.Expr, ...], ...]
    Lambda: sp.Matrix
    f: sp.Matrix
    g: sp.Matrix
    syzygies: tuple[tuple[sp.Expr, ...], ...]
    singular: SingularSet
    domain: DomainCertificate

    @property
    def n(self) -> int:
        """Number of variables."""
        return len(self.variables)

    @property
    def s(self) -> int:
        """Number of polynomials."""
        return len(self.p)

    def compiled(self) -> CompiledFields:
        """Compiled callables for ``p, f, g, Lambda`` (and their Jacobians)."""
        return CompiledFields(self)


class CompiledFields:
    """Numeric evaluators of a :class:`Synthesis`.

    Each attribute is a :class:`~controllers.algebra.programs.CompiledArray`: call it with
    a point ``(n,)`` or points ``(N, n)``; ``.jacobian()`` gives the derivative
    (last axis = d/dx_k); ``.scalar`` is the fast per-point path.

    Attributes:
      p: shape ``(s,)``.  f: shape ``(n,)``.  g: shape ``(n, m)``.
      Lambda: shape ``(s, s)``.
    """

    def __init__(self, synthesis: Synthesis) -> None:
        variables = synthesis.variables
        self.p = CompiledArray(list(synthesis.p), variables)
        self.f = CompiledArray(list(synthesis.f), variables)
        self.g = CompiledArray(synthesis.g.tolist(), variables) if synthesis.g.cols else None
        self.Lambda = CompiledArray(synthesis.Lambda.tolist(), variables)


def synthesize(polynomials: Sequence[sp.Expr], variables: Sequence[sp.Symbol]) -> Synthesis:
    """Run Algorithm 1 on ``p_1 .. p_s`` (expanded polynomials with rational coefficients).

    Raises:
      ExpressionError: a polynomial is zero, constant, not polynomial in
        ``variables``, has non-rational coefficients, or ``s > n``.
      TooHardError: the computation needed more than
        :data:`~controllers.algebra.algebra_work.ALGORITHM1_WORK` coefficient words of
        polynomial arithmetic (a count, the same on any machine), or, as a backstop
        for work that count does not see, more than
        :data:`~controllers.support.budget.ALGORITHM1_SECONDS` of CPU time (it runs in
        a forked child process that is killed then, see
        :mod:`controllers.support.budget`).
    """
    variables = tuple(variables)
    p = tuple(sp.expand(q) for q in polynomials)
    _check_input(p, variables)
    what = (
        "Algorithm 1 (sympy's module Groebner bases and the singular set) did not finish for "
        + _clip(", ".join(str(q) for q in p))
    )
    return run_with_time_limit(_metered_synthesize, (p, variables, what), ALGORITHM1_SECONDS, what)


def _metered_synthesize(
    p: tuple[sp.Expr, ...], variables: tuple[sp.Symbol, ...], what: str
) -> Synthesis:
    """:func:`_synthesize` under Algorithm 1's work budget (run in the forked child)."""
    with AlgebraWork(ALGORITHM1_WORK, what).metering():
        return _synthesize(p, variables)


def _clip(text: str, length: int = 60) -> str:
    return text if len(text) <= length else text[: length - 3] + "..."


def _synthesize(p: tuple[sp.Expr, ...], variables: tuple[sp.Symbol, ...]) -> Synthesis:
    """Algorithm 1 proper (checked input); run under the time limit by :func:`synthesize`."""
    s, n = len(p), len(variables)
    jacobian = sp.Matrix(p).jacobian(variables)

    ring = QQ.old_poly_ring(*variables, order="lex")
    columns = [[jacobian[i, j] for i in range(s)] for j in range(n)]
    basis, relations = _reduced_basis_with_relations(ring, columns, s, n)

    positions = [_leading_position(c) for c in basis]
    nu = [0] + [sum(1 for k in positions if k >= s - i) for i in range(1, s + 1)]
    lambdas = []
    for i in range(1, s + 1):
        lam = [sp.Integer(0)] * s
        for j in range(nu[i - 1], nu[i]):
            weight = basis[j][s - i]
            lam = [sp.expand(a + weight * b) for a, b in zip(lam, basis[j], strict=True)]
        lambdas.append(tuple(lam))
    Lambda = sp.Matrix(s, s, lambda row, col: lambdas[s - 1 - col][row])

    # f = -sum_j [c_j]_k p_k r_j  (k = leading position of c_j), so dp/dx f = -Lambda p.
    f = [sp.Integer(0)] * n
    for c, r, k in zip(basis, relations, positions, strict=True):
        weight = c[k] * p[k]
        f = [a - weight * b for a, b in zip(f, r, strict=True)]
    f = sp.Matrix([sp.expand(e) for e in f])

    g = _tangent_syzygies(ring, jacobian, columns, s, n)
    Lambda_p = list(Lambda * sp.Matrix(p))
    extended = ring.free_module(s).submodule(*[col for col in columns], Lambda_p)
    syzygy_module = extended.syzygy_module()
    syzygies = tuple(tuple(ring.to_sympy(e) for e in gen) for gen in syzygy_module.gens)

    singular = singular_set(p, variables, jacobian)
    domain = certify_domain(p, variables, Lambda, singular)
    return Synthesis(
        variables=variables,
        p=p,
        jacobian=jacobian,
        basis=tuple(tuple(c) for c in basis),
        nu=tuple(nu),
        lambdas=tuple(lambdas),
        Lambda=Lambda.applyfunc(sp.expand),
        f=f,
        g=g,
        syzygies=syzygies,
        singular=singular,
        domain=domain,
    )


def _check_input(p: Sequence[sp.Expr], variables: Sequence[sp.Symbol]) -> None:
    if not p:
        raise ExpressionError("no polynomial given")
    if not variables:
        raise ExpressionError("no variable given")
    if len(p) > len(variables):
        raise ExpressionError(f"{len(p)} polynomials in {len(variables)} variables: need s <= n")
    for index, q in enumerate(p, start=1):
        if q == 0:
            raise ExpressionError(f"p{index} is identically zero")
        try:
            poly = sp.Poly(q, *variables, domain=QQ)
        except (sp.PolynomialError, sp.CoercionFailed):
            raise ExpressionError(
                f"p{index} = {q} is not a polynomial with rational coefficients in "
                + ", ".join(map(str, variables))
            ) from None
        if poly.is_ground:
            raise ExpressionError(f"p{index} = {q} is a nonzero constant: the path is empty")


def _leading_position(vector: Sequence[sp.Expr]) -> int:
    """Index of the first nonzero entry (the leading position under POT with e1 > e2 > ...)."""
    return next(k for k, entry in enumerate(vector) if entry != 0)


def _reduced_basis_with_relations(
    ring: Any, columns: list[Vector], s: int, n: int
) -> tuple[list[Vector], list[Vector]]:
    """Reduced monic Groebner basis of ``<columns>`` with each element's coefficients.

    Returns ``(basis, relations)`` in the paper's step-2 order, where
    ``basis[j] = sum_m relations[j][m] * columns[m]``.
    """
    # sympy's module code cannot take a zero generator: leave zero columns out and put
    # zeros back into the transition vectors
    kept = [k for k, column in enumerate(columns) if any(entry != 0 for entry in column)]
    module = ring.free_module(s).submodule(*[columns[k] for k in kept], order="ilex", TOP=False)
    order = module.order
    gb, gbe = module._groebner(extended=True)  # minimal basis and transition vectors
    domain = ring.dom
    pairs = []
    for element, phantom in zip(gb, gbe, strict=True):
        inverse = domain.quo(domain.one, sdm_LC(element, domain))
        zero_monomial = (0,) * len(ring.gens)
        pairs.append(
            (
                sdm_mul_term(element, (zero_monomial, inverse), order, domain),
                sdm_mul_term(phantom, (zero_monomial, inverse), order, domain),
            )
        )
    reduced = []
    for index, (element, phantom) in enumerate(pairs):
        others = [pair for k, pair in enumerate(pairs) if k != index]
        reduced.append(_tail_reduce(element, phantom, others, order, domain))
    vectors = []
    for e, r in reduced:
        full = [ring.convert(0)] * n
        for position, value in zip(kept, ring._sdm_to_vector(r, len(kept)), strict=True):
            full[position] = value
        vectors.append((ring._sdm_to_vector(e, s), full))
    converted = [([ring.to_sympy(x) for x in e], [ring.to_sympy(x) for x in r]) for e, r in vectors]
    # step 2 order: elements living in the last positions first; inside a
    # block, sympy's order (stable sort).
    converted.sort(key=lambda pair: -_leading_position(pair[0]))
    return [c for c, _ in converted], [r for _, r in converted]


def _tail_reduce(element, phantom, others, order, domain):  # noqa: ANN001, ANN202
    """Fully reduce ``element`` modulo ``others``, tracking its transition vector.

    ``element`` is monic with an irreducible leading term (a minimal basis);
    every reduction step is applied to ``phantom`` too.
    """
    done = sdm_zero()
    rest, rest_phantom = element, phantom
    while rest:
        divisor = next(
            (pair for pair in others if sdm_monomial_divides(sdm_LM(pair[0]), sdm_LM(rest))),
            None,
        )
        if divisor is None:
            done = sdm_add(done, [sdm_LT(rest)], order, domain)
            rest = rest[1:]
            continue
        rest, rest_phantom = sdm_spoly(
            rest, divisor[0], order, domain, phantom=(rest_phantom, divisor[1])
        )
    return done, rest_phantom


def _tangent_syzygies(
    ring: Any, jacobian: sp.Matrix, columns: list[Vector], s: int, n: int
) -> sp.Matrix:
    """Columns spanning ``Syz(dp/dx)``: reduced monic basis, oriented for curves."""
    syzygies = ring.free_module(s).submodule(*columns).syzygy_module(order="ilex", TOP=False)
    module = ring.free_module(n).submodule(*syzygies.gens, order="ilex", TOP=False)
    order = module.order
    domain = ring.dom
    gb = list(module._groebner())
    zero_monomial = (0,) * len(ring.gens)
    monic = [
        sdm_mul_term(e, (zero_monomial, domain.quo(domain.one, sdm_LC(e, domain))), order, domain)
        for e in gb
        if e
    ]
    reduced = []
    for index, element in enumerate(monic):
        others = [(e, sdm_zero()) for k, e in enumerate(monic) if k != index]
        reduced.append(_tail_reduce(element, sdm_zero(), others, order, domain)[0])
    vectors = [[ring.to_sympy(x) for x in ring._sdm_to_vector(e, n)] for e in reduced]
    if not vectors:
        return sp.zeros(n, 0)
    g = sp.Matrix.hstack(*[sp.Matrix(v) for v in vectors])
    if n == s + 1 and g.cols == 1:
        orientation = sp.expand(sp.Matrix.hstack(jacobian.T, g).det())
        if _typical_sign(orientation, jacobian.free_symbols or set()) < 0:
            g = -g
    return g


def _typical_sign(expression: sp.Expr, symbols: set[sp.Symbol]) -> int:
    """Sign of ``expression`` at most points.

    The majority sign over a fixed deterministic lattice of 199 points in ``[-3, 3]^n``.
    """
    if expression == 0:
        return 0
    ordered = sorted(expression.free_symbols, key=str)
    if not ordered:
        return 1 if expression > 0 else -1
    function = sp.lambdify(ordered, expression, modules="math")
    total = 0.0
    for k in range(1, 200):
        point = [
            3.0 * (2.0 * ((k * (0.5 + 0.6180339887 * (m + 1))) % 1.0) - 1.0)
            for m in range(len(ordered))
        ]
        total += 1.0 if function(*point) > 0 else -1.0
    return 1 if total >= 0 else -1
