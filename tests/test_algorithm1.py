"""Algorithm 1 checked against identities and independent sympy computations."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from sympy import QQ

from tests.conftest import PATHS


@pytest.mark.parametrize("name", list(PATHS))
def test_fields_solve_the_defining_equations_symbolically(syntheses, name):
    result = syntheses[name]
    p = sp.Matrix(result.p)
    assert (result.jacobian * result.f + result.Lambda * p).applyfunc(sp.expand) == sp.zeros(
        result.s, 1
    )
    assert (result.jacobian * result.g).applyfunc(sp.expand) == sp.zeros(result.s, result.g.cols)


@pytest.mark.parametrize("name", list(PATHS))
def test_g_spans_the_whole_kernel_at_random_points(syntheses, name):
    result = syntheses[name]
    rng = np.random.default_rng(7)
    J = sp.lambdify(result.variables, result.jacobian, "numpy")
    G = sp.lambdify(result.variables, result.g, "numpy")
    for point in rng.uniform(-2, 2, size=(25, result.n)):
        jac = np.asarray(J(*point), float)
        kernel_dimension = result.n - np.linalg.matrix_rank(jac)
        assert np.linalg.matrix_rank(np.asarray(G(*point), float)) == kernel_dimension


def test_circle_matches_the_paper_eq_12(syntheses):
    result = syntheses["circle"]
    X, Y = result.variables
    p = X**2 + Y**2 - 1
    assert sp.expand(result.Lambda[0, 0] - (X**2 + Y**2)) == 0
    paper_f = sp.Matrix([-X * p, -Y * p])
    paper_g = sp.Matrix([-Y, X])
    assert (2 * result.f - paper_f).applyfunc(sp.expand) == sp.zeros(2, 1)
    assert result.g == paper_g


@pytest.mark.parametrize("name", ["circle", "ellipse", "quartic", "cassini"])
def test_module_basis_equals_the_independent_ideal_basis_when_s_is_1(syntheses, name):
    # For s = 1 the module <dp/dx> is the ideal of the partial derivatives;
    # sympy's ideal Groebner code (a different algorithm) gives the reduced basis.
    result = syntheses[name]
    ideal = sp.groebner(list(result.jacobian), *result.variables, order="lex")
    ours = sorted((sp.expand(c[0]) for c in result.basis), key=sp.default_sort_key)
    theirs = sorted((sp.expand(e) for e in ideal.exprs), key=sp.default_sort_key)
    assert ours == theirs


def test_3d_circle_basis_nu_and_lambda(syntheses):
    result = syntheses["circle3d"]
    x, y, _z = result.variables
    # hand computation (docs/paper.md reading of steps 2-4 with n -> s)
    assert result.basis == ((0, 1), (x, 0), (y, 0))
    assert result.nu == (0, 1, 3)
    assert result.Lambda == sp.Matrix([[x**2 + y**2, 0], [0, 1]])


@pytest.mark.parametrize("name", list(PATHS))
def test_syzygy_module_is_generated_by_g_and_f(syntheses, name):
    # Syz(dp/dx, Lambda p) (sympy's own computation) == <(g, 0), (f, 1)>
    result = syntheses[name]
    ring = QQ.old_poly_ring(*result.variables)
    columns = [list(result.jacobian[:, j]) for j in range(result.n)]
    lam_p = list(result.Lambda * sp.Matrix(result.p))
    syz = ring.free_module(result.s).submodule(*columns, lam_p).syzygy_module()
    ours = [[*list(result.g[:, k]), 0] for k in range(result.g.cols)] + [[*list(result.f), 1]]
    generated = ring.free_module(result.n + 1).submodule(*ours)
    assert generated == syz


def test_singular_sets(syntheses):
    assert syntheses["circle"].singular.real_points == ((0.0, 0.0),)
    assert syntheses["cassini"].singular.real_points == ((-1.0, 0.0), (0.0, 0.0), (1.0, 0.0))
    assert syntheses["quartic"].singular.real_points == ((0.0, 0.0),)
    circle3d = syntheses["circle3d"].singular
    assert not circle3d.zero_dimensional and circle3d.real_points is None
    x, y, _ = syntheses["circle3d"].variables
    assert set(circle3d.equations) == {x, y}


@pytest.mark.parametrize(
    ("name", "level"), [("circle", 1), ("ellipse", 1), ("quartic", 1), ("cassini", 1)]
)
def test_exact_domain_level(syntheses, name, level):
    # p^2 at the real singular points off V: circle p(0)=-1; Cassini p(0,0)=-1, p(+-1,0)=-2
    domain = syntheses[name].domain
    assert domain.method == "exact"
    assert domain.c == level


def test_sampled_domain_level_for_the_3d_circle(syntheses):
    # p' Lambda p = (x^2+y^2) p1^2 + z^2 vanishes off V only at the origin, |p|^2 = 1
    domain = syntheses["circle3d"].domain
    assert domain.method == "sampled"
    assert domain.c_float == pytest.approx(1.0, abs=1e-6)
    assert "spacing" in domain.detail


def test_rejects_bad_inputs():
    from controllers.algebra.algorithm1 import synthesize
    from controllers.algebra.expressions import ExpressionError, parse_variables

    x, y = parse_variables("x,y")
    with pytest.raises(ExpressionError, match="nonzero constant"):
        synthesize([sp.Integer(3)], (x, y))
    with pytest.raises(ExpressionError, match="identically zero"):
        synthesize([sp.Integer(0)], (x, y))
    with pytest.raises(ExpressionError, match="s <= n"):
        synthesize([x, y, x + y], (x, y))


def test_a_line_has_an_unbounded_domain():
    from controllers.algebra.algorithm1 import synthesize
    from controllers.algebra.expressions import parse_variables

    x, y = parse_variables("x,y")
    result = synthesize([x - 2 * y], (x, y))
    assert result.singular.empty
    assert result.domain.c_float is None and "all of R^n" in result.domain.detail
    assert (result.jacobian * result.f + result.Lambda * sp.Matrix(result.p)).applyfunc(
        sp.expand
    ) == sp.zeros(1, 1)


@pytest.mark.parametrize("text", ["x", "y", "x - 2*y", "x^2 + y - 1", "y^3 - x"])
def test_paths_whose_jacobian_has_a_zero_column(text):
    # dp/dx = (1, 0) for p = x: sympy's module code needs the zero column left out
    # (found by the property-based test with the text 'x')
    from controllers.algebra.algorithm1 import synthesize
    from controllers.algebra.expressions import parse_polynomial, parse_variables

    variables = parse_variables("x,y")
    result = synthesize([parse_polynomial(text, variables)], variables)
    p = sp.Matrix(result.p)
    assert (result.jacobian * result.f + result.Lambda * p).applyfunc(sp.expand) == sp.zeros(1, 1)
    assert (result.jacobian * result.g).applyfunc(sp.expand) == sp.zeros(1, 1)
    assert result.g.cols == 1 and result.g != sp.zeros(2, 1)
