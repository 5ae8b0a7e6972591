"""Property-based robustness: random valid scenarios never crash; random text is never evaluated.

A few examples run in the default suite; ``pytest -m slow`` runs many more.
"""

from __future__ import annotations

import builtins
import contextlib

import numpy as np
import pytest
import sympy
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from controllers.algebra.expressions import ExpressionError, parse_polynomial, parse_variables
from controllers.sim.kinematic import run_kinematic
from controllers.support.errors import InputError
from patrolnav_mj.scenarios.files import dump_scenario, parse_scenario
from patrolnav_mj.scenarios.random_scenarios import random_scenario
from patrolnav_mj.scenarios.validation import validated_problem

SEEDS = st.integers(min_value=0, max_value=2**31 - 1)
FAST = settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
THOROUGH = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _check_kinematic(seed):
    scenario = random_scenario(seed)
    assert parse_scenario(dump_scenario(scenario)) == scenario
    problem = validated_problem(scenario)
    assert problem.field.rule == "robust"  # the default
    run = run_kinematic(problem, duration=3.0)
    metrics = run.metrics
    assert not metrics.collided  # the closed loop keeps the controlled point out of every W_i
    assert metrics.entered_obstacle is False
    if problem.obstacles:  # and so does the dense output between the samples
        times = np.linspace(0.0, run.trajectory.t[-1], 3000)
        points = run.trajectory.state_at(times)[:, :2]
        assert min(float(o.w(points).min()) for o in problem.obstacles) > 0
    assert metrics.final_state is not None


def _check_mujoco(seed, duration=1.5):
    from patrolnav_mj.mujoco.rollout import rollout

    problem = validated_problem(random_scenario(seed))
    metrics = rollout(problem, duration=duration).metrics
    assert metrics.status in ("ok", "stuck")
    assert metrics.contact_steps == 0
    assert metrics.min_w is None or metrics.min_w >= 0  # the controlled point stays out too


@FAST
@given(SEEDS)
def test_random_scenarios_validate_and_run_kinematically(seed):
    _check_kinematic(seed)


@FAST
@given(SEEDS)
def test_random_scenarios_run_in_mujoco(seed):
    _check_mujoco(seed)


@pytest.mark.slow
@THOROUGH
@given(SEEDS)
def test_many_random_scenarios_kinematic(seed):
    _check_kinematic(seed)


@pytest.mark.slow
@THOROUGH
@given(SEEDS)
def test_many_random_scenarios_mujoco(seed):
    _check_mujoco(seed, duration=10.0)


@contextlib.contextmanager
def forbid_evaluation(*, include_exec=True):
    """Inside the block, any call of eval/sympify/parse_expr (and exec) fails the test.

    ``include_exec=False`` allows ``exec``: sympy's lambdify compiles the code it
    prints from our own expression trees with it (never user text).
    """

    def forbidden(*args, **kwargs):
        raise AssertionError("user text reached an evaluator")

    saved = builtins.eval, builtins.exec, sympy.sympify, sympy.parsing.sympy_parser.parse_expr
    real_eval, real_exec = builtins.eval, builtins.exec

    def text_guard(real):
        # text is what must never be evaluated; code objects are Python's own imports
        # (sympy imports some modules lazily, the first time they are needed)
        def guarded(source, *args, **kwargs):
            if isinstance(source, str | bytes):
                forbidden()
            return real(source, *args, **kwargs)

        return guarded

    builtins.eval = text_guard(real_eval)
    if include_exec:
        builtins.exec = text_guard(real_exec)
    sympy.sympify = sympy.parsing.sympy_parser.parse_expr = forbidden
    try:
        yield
    finally:
        builtins.eval, builtins.exec, sympy.sympify, sympy.parsing.sympy_parser.parse_expr = saved


@settings(max_examples=300, deadline=None)
@given(st.text(max_size=80))
def test_random_expression_text_is_rejected_or_parsed_never_evaluated(text):
    variables = parse_variables("x,y")
    try:
        with forbid_evaluation():
            result = parse_polynomial(text, variables)
    except ExpressionError as error:
        assert "\n" not in str(error)
        return
    assert result.free_symbols <= set(variables)
    domain = sympy.Poly(result, *variables).domain
    assert domain.is_ZZ or domain.is_QQ  # exact rational coefficients


PYTHONISH = st.sampled_from(
    ["__import__", "os", "(", ")", "x", "y", "**", "^", ".", "[", "]", "lambda", ":", "1", "0.5",
     "'", '"', ",", "+", "-", "*", "/", "sin", "exec", "=", " ", "{", "}", "@", "%", "~", "j"]
)  # fmt: skip


@settings(max_examples=300, deadline=None)
@given(st.lists(PYTHONISH, max_size=25).map("".join))
def test_python_like_text_is_rejected_or_parsed_never_evaluated(text):
    try:
        with forbid_evaluation():
            result = parse_polynomial(text, parse_variables("x,y"))
    except ExpressionError:
        return
    assert {str(s) for s in result.free_symbols} <= {"x", "y"}


@settings(max_examples=40, deadline=None)
@given(st.text(max_size=60))
def test_random_text_in_a_scenario_file_is_a_clean_error(text):
    document = f'name = "r"\n[path]\nexpressions = [{_toml_string(text)}]\n'
    try:
        with forbid_evaluation():  # reading the file and parsing its text: no evaluator at all
            scenario = parse_scenario(document)
            parse_polynomial(scenario.path.expressions[0], parse_variables("x,y"))
    except InputError as error:
        assert "\n" not in str(error)
    try:
        with forbid_evaluation(include_exec=False):  # the whole validation, synthesis included
            validated_problem(parse_scenario(document))
    except InputError as error:
        assert "\n" not in str(error)


def _toml_string(text):
    import json

    return json.dumps(text)


def test_the_trap_catches_text_evaluation():
    # negative control: the guard used above does fire on evaluated text
    with pytest.raises(AssertionError, match="reached an evaluator"), forbid_evaluation():
        eval("1 + 1")
    with pytest.raises(AssertionError, match="reached an evaluator"), forbid_evaluation():
        sympy.sympify("x + 1")
    with pytest.raises(AssertionError, match="reached an evaluator"), forbid_evaluation():
        exec("y = 2")
