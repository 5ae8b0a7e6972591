"""Compiled callables against sympy's own evaluation and finite differences."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from tests.conftest import PATHS


def _sympy_values(expressions, variables, point):
    values = {v: sp.Float(c, 30) for v, c in zip(variables, point, strict=True)}
    return np.array([float(sp.N(e.subs(values), 30)) for e in expressions])


@pytest.mark.parametrize("name", list(PATHS))
def test_compiled_fields_match_sympy_evaluation(syntheses, name):
    result = syntheses[name]
    fields = result.compiled()
    rng = np.random.default_rng(11)
    points = rng.uniform(-2.5, 2.5, size=(8, result.n))
    pairs = [
        (fields.p, list(result.p)),
        (fields.f, list(result.f)),
        (fields.g, list(result.g)),
        (fields.Lambda, list(result.Lambda)),
    ]
    for compiled, expressions in pairs:
        batch = compiled(points)
        assert batch.shape == (len(points), *compiled.shape)
        for row, point in zip(batch, points, strict=True):
            expected = _sympy_values(expressions, result.variables, point)
            np.testing.assert_allclose(row.reshape(-1), expected, rtol=1e-12, atol=1e-12)
            single = compiled(point)
            np.testing.assert_allclose(single, row, rtol=1e-14, atol=1e-14)
            np.testing.assert_allclose(compiled.scalar(*point), expected, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", list(PATHS))
def test_jacobians_match_central_differences(syntheses, name):
    result = syntheses[name]
    fields = result.compiled()
    rng = np.random.default_rng(5)
    step = 1e-6
    for compiled in (fields.p, fields.f, fields.g, fields.Lambda):
        jacobian = compiled.jacobian()
        assert jacobian.shape == (*compiled.shape, result.n)
        for point in rng.uniform(-1.5, 1.5, size=(5, result.n)):
            analytic = jacobian(point)
            for k in range(result.n):
                shift = np.zeros(result.n)
                shift[k] = step
                numeric = (compiled(point + shift) - compiled(point - shift)) / (2 * step)
                scale = 1.0 + np.abs(analytic[..., k])
                assert np.all(np.abs(numeric - analytic[..., k]) <= 1e-6 * scale)


def test_bad_point_shapes_are_rejected(syntheses):
    fields = syntheses["circle"].compiled()
    with pytest.raises(ValueError, match="2 coordinates"):
        fields.f(np.zeros(3))
    with pytest.raises(ValueError, match=r"\(N, 2\)"):
        fields.f(np.zeros((4, 3)))


def test_program_functions_never_parse_text():
    """A string is refused, not handed to sympify (which would evaluate it as code)."""
    import pytest

    from controllers.algebra.programs import program_functions

    x = sp.Symbol("x")
    assert program_functions([x**2 + 1, 3, 2.5]) == {}
    with pytest.raises(TypeError):
        program_functions(["__import__('os').system('echo hacked')"])
