"""Verdicts that depend only on the input (issue 22, item 5): budgets count work, not time.

Each check runs the same input quiet and with the machine loaded by CPU hogs (two
busy processes on this 2-core machine) and compares the verdicts. Before, the
kinematic integrator had a 60 s wall-clock budget and Algorithm 1 a 4 s CPU budget:
the valid degree-60 path was refused on a loaded machine.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import time
from collections.abc import Iterator

import patrolnav_mj as pn
from controllers.algebra.algebra_work import ALGORITHM1_WORK
from controllers.sim.filippov import IntegratorOptions
from controllers.sim.outcome import outcome
from tests.hardening_helpers import run_measured


def _spin(seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        pass


@contextlib.contextmanager
def cpu_hogs(count: int = 2, seconds: float = 120.0) -> Iterator[None]:
    """``count`` busy processes for at most ``seconds`` (ended on exit)."""
    context = multiprocessing.get_context("fork")
    hogs = [context.Process(target=_spin, args=(seconds,), daemon=True) for _ in range(count)]
    for hog in hogs:
        hog.start()
    try:
        yield
    finally:
        for hog in hogs:
            hog.kill()
            hog.join()


def _kinematic_verdict(evaluations: int) -> tuple[str, str]:
    from controllers.sim.kinematic import kinematic_outcome_metrics

    problem = pn.validate("paper-fig4")
    options = IntegratorOptions(max_evaluations=evaluations)
    verdict = outcome(kinematic_outcome_metrics(problem, options=options))
    return verdict.name, verdict.message


def test_the_kinematic_verdict_is_the_same_loaded_and_quiet():
    quiet = _kinematic_verdict(1500)
    with cpu_hogs():
        loaded = _kinematic_verdict(1500)
    assert quiet == loaded
    assert quiet[0] == "unstable" and "budget exhausted" in quiet[1]
    # negative control: the budget is what decides (a large one lets the run finish)
    assert _kinematic_verdict(1_000_000)[0] == "ok"


def test_algorithm1_accepts_the_degree_60_path_under_load_and_refuses_the_offender(tmp_path):
    """Algorithm 1's budget counts coefficient words, so the degree-60 circle (refused under
    load with 0.2.0's 4 CPU seconds) passes loaded and the offender is refused by the count."""
    from tests.test_hardening_budget import OFFENDER, WORK_LINE

    with cpu_hogs():
        accepted = run_measured(["synth", "(x^2+y^2)^30 - 1"], tmp_path, None)
        refused = run_measured(["synth", OFFENDER], tmp_path, None)
    assert accepted["status"] == 0, accepted["stderr"]
    assert refused["status"] == 2
    assert WORK_LINE in refused["stderr"]


def test_the_certificates_count_steps_so_validate_says_the_same_loaded_and_quiet(tmp_path):
    from tests.test_hardening_validation import ACCEPTED

    text = dict(ACCEPTED)["thin-tilted-ellipse-far-away"]
    quiet = run_measured(["validate", "s.toml"], tmp_path, text)
    with cpu_hogs():
        loaded = run_measured(["validate", "s.toml"], tmp_path, text)
    assert quiet["status"] == loaded["status"] == 0
    assert quiet["stdout"] == loaded["stdout"]


def _synthesis_work(text: str, limit: float = 1e12) -> tuple[int, str]:
    """Algorithm 1 on ``text`` in this process under a meter: (words counted, verdict)."""
    import sympy as sp

    from controllers.algebra.algebra_work import AlgebraWork
    from controllers.algebra.algorithm1 import _synthesize
    from controllers.support.budget import TooHardError

    x, y = sp.symbols("x y")
    meter = AlgebraWork(limit, "test")
    try:
        with meter.metering():
            _synthesize((sp.expand(sp.sympify(text.replace("^", "**"))),), (x, y))
    except TooHardError as error:
        return meter.done, str(error)
    return meter.done, "ok"


def test_algorithm1_work_is_a_function_of_the_input_loaded_or_quiet():
    quiet = _synthesis_work("(x^2+y^2)^8 - 1")
    with cpu_hogs():
        loaded = _synthesis_work("(x^2+y^2)^8 - 1")
    assert quiet == loaded and quiet[1] == "ok"
    assert 1000 < quiet[0] < ALGORITHM1_WORK / 100


def test_the_meter_counts_coefficient_words_of_module_arithmetic():
    """An independent count: one sdm_add of two known module polynomials."""
    from sympy import QQ
    from sympy.polys.distributedmodules import sdm_add, sdm_from_dict
    from sympy.polys.orderings import lex

    from controllers.algebra.algebra_work import AlgebraWork

    big = QQ(2**130 + 1, 3)  # 3 words of numerator + 1 of denominator
    f = sdm_from_dict({(0, 1, 0): big, (0, 0, 1): QQ(1)}, lex)
    g = sdm_from_dict({(1, 0, 0): QQ(5, 7)}, lex)
    meter = AlgebraWork(1e9, "test")
    with meter.metering():
        import sympy.polys.distributedmodules as distributed

        result = distributed.sdm_add(f, g, lex, QQ)
    assert result == sdm_add(f, g, lex, QQ)
    assert meter.done == 4 + 2 + 2
    # the patch ends with the block
    assert distributed.sdm_add is sdm_add


def test_the_work_count_decides_and_a_smaller_budget_refuses_a_valid_path():
    """Negative control: the degree-16 circle passes the budget, not one below its own count."""
    work, verdict = _synthesis_work("(x^2+y^2)^8 - 1")
    assert verdict == "ok"
    refused_at, message = _synthesis_work("(x^2+y^2)^8 - 1", limit=work // 2)
    assert "coefficient words" in message and work // 2 < refused_at <= work
    # the offender runs out of the real budget (about 1.5 CPU seconds here)
    from tests.test_hardening_budget import OFFENDER

    spent, message = _synthesis_work(OFFENDER, limit=ALGORITHM1_WORK)
    assert spent > ALGORITHM1_WORK and "coefficient words" in message
