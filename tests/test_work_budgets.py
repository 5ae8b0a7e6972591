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
from controllers.sim.filippov import IntegratorOptions
from controllers.sim.outcome import outcome
from controllers.support import budget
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
    """Algorithm 1's budget stays CPU seconds (its work is big-integer arithmetic in C), with
    a margin: the degree-60 circle, refused under load with 0.2.0's 4 s, passes loaded."""
    from tests.test_hardening_budget import OFFENDER

    with cpu_hogs():
        accepted = run_measured(["synth", "(x^2+y^2)^30 - 1"], tmp_path, None)
        refused = run_measured(["synth", OFFENDER], tmp_path, None)
    assert accepted["status"] == 0, accepted["stderr"]
    assert refused["status"] == 2
    assert f"too hard to check within {budget.ALGORITHM1_SECONDS:g} s" in refused["stderr"]


def test_the_certificates_count_steps_so_validate_says_the_same_loaded_and_quiet(tmp_path):
    from tests.test_hardening_validation import ACCEPTED

    text = dict(ACCEPTED)["thin-tilted-ellipse-far-away"]
    quiet = run_measured(["validate", "s.toml"], tmp_path, text)
    with cpu_hogs():
        loaded = run_measured(["validate", "s.toml"], tmp_path, text)
    assert quiet["status"] == loaded["status"] == 0
    assert quiet["stdout"] == loaded["stdout"]
