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
    from controllers.algebra.algorithm1 import synthesize
    from controllers.algebra.expressions import parse_polynomial, parse_variables

    results = {}
    for name, (texts, names) in PATHS.items():
        variables = parse_variables(names)
        results[name] = synthesize([parse_polynomial(t, variables) for t in texts], variables)
    return results


@pytest.fixture(scope="session")
def paper_problems():
    """The four built-in paper scenarios, resolved."""
    from patrolnav_mj.scenarios.files import load_builtin
    from patrolnav_mj.scenarios.validation import validated_problem

    return {f"paper-fig{k}": validated_problem(load_builtin(f"paper-fig{k}")) for k in range(1, 5)}


@pytest.fixture(scope="session")
def paper_runs(paper_problems):
    """Kinematic runs (virtual integrator, default accuracy) of the four paper scenarios."""
    from controllers.sim.kinematic import run_kinematic

    return {name: run_kinematic(problem) for name, problem in paper_problems.items()}


@pytest.fixture(scope="session")
def mujoco_runs(paper_problems):
    """MuJoCo rollouts of the four paper scenarios (states recorded)."""
    from patrolnav_mj.mujoco.rollout import rollout

    return {name: rollout(problem, record_states=True) for name, problem in paper_problems.items()}
