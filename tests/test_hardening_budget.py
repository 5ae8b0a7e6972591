"""Bounded work (issue 11, point 2): Algorithm 1 and the certificates stop within a budget.

Each refused case runs the real console script, asserts exit status 2, exactly
one line on stderr naming the budget and what ran out (no traceback), that the
folder it ran in is unchanged, and a time bound: CPU seconds of the process and
everything it forked (``os.wait4``; load-independent) and a generous wall-clock
bound. The negative controls are the heaviest accepted inputs, which must finish
under the same budget (so the budget is not simply "refuse everything slow"),
and the budget machinery itself is checked on a function that would never end.

Before the budget: ``validate`` on the first path ran over 300 s and ``synth``
over 120 s; now both stop when Algorithm 1 has done 2 million coefficient words of
polynomial arithmetic (a count, about 1.5 CPU seconds here; a CPU-seconds budget
before 0.4.1: 20 s, and 4 s before 0.3.0, which
refused the valid degree-60 path under load).
"""

from __future__ import annotations

import os
import textwrap
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from controllers.algebra.algebra_work import ALGORITHM1_WORK
from controllers.support import budget
from controllers.support.errors import InputError
from tests.hardening_helpers import run_measured

OFFENDER = "(x^2+y^2-1)*(1 + (x^2 + y^2)^7/1000) + x^5*y^5/1000"
WORK_LINE = f"too hard to check within {ALGORITHM1_WORK} coefficient words of polynomial arithmetic"


def scenario(path: str, extra: str = "") -> str:
    return f'name = "b"\n[path]\nexpressions = ["{path}"]\n' + textwrap.dedent(extra)


# (id, command, file text or None, fragments of the one line, CPU bound s, wall bound s)
REFUSED = [
    (
        "synth-offender",
        ["synth", OFFENDER],
        None,
        [WORK_LINE, "Algorithm 1", "did not finish for x**16/1000"],
        12.0,
        90.0,
    ),
    (
        "validate-offender",
        ["validate", "s.toml"],
        scenario(OFFENDER),
        [f"s.toml: {WORK_LINE}", "Algorithm 1", "x**16/1000"],
        12.0,
        90.0,
    ),
    (
        # an obstacle filling the unit circle 1e-5 inside it: the certificate would need
        # boxes of 1e-5 all along the circle; it stops at its box budget, naming a point
        "validate-obstacle-hugging-the-path",
        ["validate", "s.toml"],
        scenario(
            "x^2 + y^2 - 1",
            """
            [[obstacles]]
            name = "inner"
            center = [0.0, 0.0]
            semi_axes = [0.99999, 0.99999]
            """,
        ),
        ["obstacles[0] (inner): Assumption 1", "too hard to check within 200000 boxes", "near ("],
        4.0,
        20.0,
    ),
]

ACCEPTED = [
    # the heaviest inputs that must pass: degree 60, and the 3-D circle of the tests
    ("synth-degree-60", ["synth", "(x^2+y^2)^30 - 1"], None, budget.ALGORITHM1_SECONDS, 30.0),
    ("synth-3d-circle", ["synth", "x^2 + y^2 - 1", "z"], None, budget.ALGORITHM1_SECONDS, 30.0),
    (
        "validate-circle-with-obstacle",
        ["validate", "s.toml"],
        scenario(
            "x^2 + y^2 - 1",
            """
            [[obstacles]]
            name = "inner"
            w = "x^2 + y^2 - 0.998"
            [control]
            rule = "rule14"  # Assumption 1 only: the robust rule's buffer refuses it
            """,
        ),
        4.0,
        20.0,
    ),
]


def run_cli(args: list[str], folder: Path, text: str | None) -> dict:
    """Run ``patrolnav ARGS`` in ``folder``; status, output, CPU and wall seconds."""
    return run_measured(args, folder, text)


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """Every CLI case, two at a time."""
    cases = [(c[0], c[1], c[2]) for c in REFUSED] + [(c[0], c[1], c[2]) for c in ACCEPTED]
    with ThreadPoolExecutor(max_workers=2) as pool:
        futures = {
            name: pool.submit(run_cli, args, tmp_path_factory.mktemp(name), text)
            for name, args, text in cases
        }
        return {name: future.result() for name, future in futures.items()}


@pytest.mark.parametrize(
    ("name", "fragments", "cpu_bound", "wall_bound"),
    [(c[0], c[3], c[4], c[5]) for c in REFUSED],
    ids=[c[0] for c in REFUSED],
)
def test_too_hard_input_stops_within_its_budget(results, name, fragments, cpu_bound, wall_bound):
    result = results[name]
    err = result["stderr"]
    assert result["status"] == 2, (name, err)
    assert err.count("\n") == 1 and err.startswith("patrolnav: error: "), err
    assert "Traceback" not in err
    for fragment in fragments:
        assert fragment in err, (fragment, err)
    assert result["stdout"] == ""
    assert result["unchanged"]
    assert result["cpu"] < cpu_bound, result
    assert result["wall"] < wall_bound, result


@pytest.mark.parametrize(
    ("name", "cpu_bound", "wall_bound"),
    [(c[0], c[3], c[4]) for c in ACCEPTED],
    ids=[c[0] for c in ACCEPTED],
)
def test_heaviest_valid_inputs_finish_within_the_budget(results, name, cpu_bound, wall_bound):
    result = results[name]
    assert result["status"] == 0, (name, result["stderr"])
    assert result["stderr"] == ""
    assert result["stdout"]
    assert result["cpu"] < cpu_bound + 2.0, result  # + interpreter start-up and imports
    assert result["wall"] < wall_bound, result


def _forever() -> None:
    while True:
        pass


def _answer(value: int) -> int:
    return value * 2


def _refuse() -> None:
    raise InputError("refused in the child")


def _children() -> set[int]:
    folder = Path(f"/proc/{os.getpid()}/task")
    found = set()
    for task in folder.iterdir():
        text = (task / "children").read_text() if (task / "children").exists() else ""
        found |= {int(pid) for pid in text.split()}
    return found


@pytest.mark.skipif(not hasattr(os, "fork"), reason="no fork: no limit is applied")
def test_the_limit_really_stops_the_work(monkeypatch):
    monkeypatch.setenv("PATROLNAV_CHECK_BUDGET_S", "1")  # 1 CPU second for a 20 s budget
    before = _children()
    start = time.monotonic()
    with pytest.raises(budget.TooHardError, match=r"too hard to check within 1 s: endless"):
        budget.run_with_time_limit(_forever, (), budget.ALGORITHM1_SECONDS, "endless")
    assert time.monotonic() - start < 6.0
    assert _children() <= before  # the child was killed and reaped


@pytest.mark.skipif(not hasattr(os, "fork"), reason="no fork: no limit is applied")
def test_the_limit_passes_results_and_errors_through():
    assert budget.run_with_time_limit(_answer, (21,), 4.0, "answer") == 42
    with pytest.raises(InputError, match="refused in the child"):
        budget.run_with_time_limit(_refuse, (), 4.0, "refuse")


def test_a_deadline_counts_steps_and_names_the_work():
    deadline = budget.Deadline(3, "spinning")
    for _ in range(3):
        deadline.check()  # not spent yet, however long the steps take
    with pytest.raises(budget.TooHardError, match=r"within 3 steps: spinning \(step\)"):
        deadline.check("step")


def test_the_budget_scale_is_checked(monkeypatch):
    monkeypatch.setenv("PATROLNAV_CHECK_BUDGET_S", "-3")
    with pytest.raises(InputError, match="PATROLNAV_CHECK_BUDGET_S: must be in"):
        budget.scaled(1.0)
    monkeypatch.setenv("PATROLNAV_CHECK_BUDGET_S", "40")
    assert budget.scaled(budget.ALGORITHM1_SECONDS) == 40.0
