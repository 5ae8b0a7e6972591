"""Elliptical obstacles: recognition of the paper's quadratic forms, distance, barrier."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from controllers.algebra.expressions import parse_variables
from controllers.geometry.obstacles import Ellipse, ObstacleError, barrier_expression

VARIABLES = parse_variables("x,y")


def test_paper_w1_is_recognised_exactly():
    w1 = Ellipse.from_expression("W1", "0.5*(x-3.5)^2 + 0.25*y^2 - 1", VARIABLES)
    assert w1.center == (3.5, 0.0)
    assert w1.E == ((0.5, 0.0), (0.0, 0.25))
    assert w1.rho == 1.0
    a, b, _ = w1.semi_axes()
    assert (a, b) == pytest.approx((2.0, np.sqrt(2.0)))
    x, y = VARIABLES
    assert (
        sp.expand(
            w1.expression(VARIABLES)
            - (sp.Rational(1, 2) * (x - sp.Rational(7, 2)) ** 2 + y**2 / 4 - 1)
        )
        == 0
    )


def test_rotated_quadratic_form_matches_axes_construction():
    # build from axes, write w out, recognise it again
    shape = Ellipse.from_axes("R", (1.0, -2.0), (1.5, 0.5), np.deg2rad(30))
    text_form = Ellipse.from_polynomial("R", shape.expression(VARIABLES), VARIABLES)
    points = np.random.default_rng(0).uniform(-4, 4, size=(50, 2))
    np.testing.assert_allclose(text_form.w(points), shape.w(points), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("x^2 - y^2 - 1", "not positive definite"),
        ("x^2 + y^2 + 1", "no interior"),
        ("x^2 + y^2", "no interior"),
        ("x^4 + y^2 - 1", "must be quadratic"),
        ("x + y - 1", "must be quadratic"),
        ("-(x^2 + y^2) + 1", "not positive definite"),
        ("x*y - 1", "not positive definite"),
        ("sin(x)", "function calls are not allowed"),
    ],
)
def test_non_ellipses_are_rejected_with_the_obstacle_name(text, fragment):
    with pytest.raises(ObstacleError) as caught:
        Ellipse.from_expression("Wbad", text, VARIABLES)
    assert fragment in str(caught.value) and "Wbad" in str(caught.value)


def test_distance_matches_a_dense_polygon():
    shape = Ellipse.from_axes("E", (0.5, 1.0), (2.0, 0.7), 0.4)
    rng = np.random.default_rng(3)
    points = rng.uniform(-4, 5, size=(300, 2))
    polygon = shape.boundary(200_000)
    brute = np.min(np.linalg.norm(points[:, None, :] - polygon[None, ::10, :], axis=-1), axis=1)
    # refine brute force near its minimum with the full polygon
    refined = np.array([np.min(np.linalg.norm(polygon - p, axis=1)) for p in points])
    assert np.all(refined <= brute + 1e-12)
    signed = shape.distance(points)
    inside = shape.w(points) < 0
    np.testing.assert_allclose(np.abs(signed), refined, atol=2e-6)
    assert np.all((signed < 0) == inside)


def test_barrier_gradient_matches_finite_differences():
    obstacles = [
        Ellipse.from_expression("W1", "0.5*(x-3.5)^2 + 0.25*y^2 - 1", VARIABLES),
        Ellipse.from_expression("W2", "(x+2)^2 + (y-2)^2 - 1", VARIABLES),
    ]
    beta = barrier_expression(obstacles, VARIABLES)
    x, y = VARIABLES
    value = sp.lambdify((x, y), beta)
    gradient = sp.lambdify((x, y), [sp.diff(beta, x), sp.diff(beta, y)])
    h = 1e-6
    for point in [(5.0, 0.0), (0.0, 0.0), (-1.0, 3.5), (2.0, -2.0)]:
        fd = [
            (value(point[0] + h, point[1]) - value(point[0] - h, point[1])) / (2 * h),
            (value(point[0], point[1] + h) - value(point[0], point[1] - h)) / (2 * h),
        ]
        np.testing.assert_allclose(gradient(*point), fd, rtol=1e-6, atol=1e-8)
    # and it equals sum 1/w_i evaluated directly
    for point in [(5.0, 0.0), (0.5, 0.5)]:
        direct = sum(1.0 / float(o.w(np.array(point))) for o in obstacles)
        assert value(*point) == pytest.approx(direct, rel=1e-12)
