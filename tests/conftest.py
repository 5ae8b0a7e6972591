"""Shared fixtures: the five Algorithm 1 inputs of the foundation issue."""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

PATHS = {
    "circle": (["x^2 + y^2 - 1"], "x,y"),
    "ellipse": (["x^2/4 + y^2 - 1"], "x,y"),
    "quartic": (["x^4 + y^4 - 1"], "x,y"),
    "cassini": (["((x-1)^2 + y^2)*((x+1)^2 + y^2) - 2"], "x,y"),
    "circle3d": (["x^2 + y^2 - 1", "z"], "x,y,z"),
}


@pytest.fixture(scope="session")
def syntheses():
    """Algorithm 1 results for every entry of PATHS (computed once per session)."""
    from controllers.algorithm1 import synthesize
    from controllers.expressions import parse_polynomial, parse_variables

    results = {}
    for name, (texts, names) in PATHS.items():
        variables = parse_variables(names)
        results[name] = synthesize([parse_polynomial(t, variables) for t in texts], variables)
    return results
