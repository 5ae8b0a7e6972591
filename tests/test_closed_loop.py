"""The supervisory field (17) against the paper's formulas written out independently."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp


def _paper_field(problem):
    """Eqs. (12), (16), (17) for the unit circle, typed in from the paper (delta = u_p = 1)."""
    X, Y = sp.symbols("X Y", real=True)
    p = X**2 + Y**2 - 1
    f = sp.Matrix([-X * p, -Y * p])  # eq. (12)
    g = sp.Matrix([-Y, X])
    beta = sum(1 / o.expression((X, Y)) for o in problem.obstacles)
    switching = X * sp.diff(beta, Y) - Y * sp.diff(beta, X)  # the set Lambda of (16)
    plus = f + g + beta * p**2 * g
    minus = f + g - beta * p**2 * g
    return (
        sp.lambdify((X, Y), switching),
        sp.lambdify((X, Y), list(plus)),
        sp.lambdify((X, Y), list(minus)),
    )


@pytest.mark.parametrize("name", ["paper-fig2", "paper-fig3", "paper-fig4"])
def test_field_is_the_papers_17_with_16(paper_problems, name):
    problem = paper_problems[name]
    switching, plus, minus = _paper_field(problem)
    rng = np.random.default_rng(1)
    points = rng.uniform(-6, 7, size=(400, 2))
    points = points[np.min([o.w(points) for o in problem.obstacles], axis=0) > 0.05]
    for point in points:
        values = problem.field.values(point)
        expected_phi = switching(*point)
        assert values.phi == pytest.approx(expected_phi, rel=1e-9, abs=1e-9)
        rule = problem.field.rule_field(point)
        expected = plus(*point) if expected_phi <= 0 else minus(*point)
        np.testing.assert_allclose(rule, expected, rtol=1e-9, atol=1e-9)


def test_without_obstacles_the_field_is_eq_15(paper_problems):
    problem = paper_problems["paper-fig1"]
    for point in [(5.0, 0.0), (0.3, -0.2), (-2.0, 1.5)]:
        X, Y = point
        p = X * X + Y * Y - 1
        expected = np.array([-X * p - Y, -Y * p + X])  # f + g u_p, eq. (15)
        np.testing.assert_allclose(problem.field.rule_field(point), expected, rtol=1e-12)


def test_gradient_of_phi_matches_finite_differences(paper_problems):
    field = paper_problems["paper-fig4"].field
    h = 1e-6
    for point in [(5.0, 0.0), (1.5, 2.6), (0.2, -1.3)]:
        analytic = field.values(point).grad_phi
        fd = [
            (
                field.values((point[0] + h, point[1])).phi
                - field.values((point[0] - h, point[1])).phi
            )
            / (2 * h),
            (
                field.values((point[0], point[1] + h)).phi
                - field.values((point[0], point[1] - h)).phi
            )
            / (2 * h),
        ]
        np.testing.assert_allclose(analytic, fd, rtol=1e-5, atol=1e-6)


def test_magnitude_at_the_start_matches_spec(paper_problems):
    # docs/paper.md ("Filippov and the stiff start"): at x0 = (5, 0) |beta p^2 g| is about
    # 2e4 (fig2's single obstacle)
    values = paper_problems["paper-fig2"].field.values((5.0, 0.0))
    assert np.linalg.norm(values.K) == pytest.approx(8 * 24**2 * 5, rel=1e-12)


def test_delta_expression_must_stay_positive(paper_problems):
    from controllers.fields.supervisory import SupervisoryField
    from controllers.support.errors import InputError

    synthesis = paper_problems["paper-fig1"].synthesis
    with pytest.raises(InputError, match="delta"):
        SupervisoryField(synthesis, (), delta=-1.0)
    field = SupervisoryField(synthesis, (), delta="1 + x^2")
    assert field.values((2.0, 0.0)).delta == 5.0
