"""Issue 23 item 6: the summary says where the clearance is capped, and breaks rates down.

Independent computations: counts and Wilson intervals of hand-made rows, per value,
against :func:`summarize`'s breakdown; on a real MuJoCo sweep, the rows' own clearances
(those at exactly the cap) against the summary's ``at_cap``. Negative control: a
kinematic run at 1 m is not capped (the cap is MuJoCo's).
"""

from __future__ import annotations

import json

import pytest

from patrolnav_mj.sweeps.spec import parse_spec
from patrolnav_mj.sweeps.summary import CLEARANCE_CAP_M, markdown, summarize, wilson
from patrolnav_mj.sweeps.sweep import breakdown_axes, run_sweep
from patrolnav_mj.sweeps.table import read_rows


def _row(rule: str, outcome: str, clearance: float | None, mode: str = "mujoco") -> dict:
    return {
        "outcome": outcome,
        "mode": mode,
        "collided": outcome == "collision",
        "entered_obstacle": outcome == "collision",
        "min_clearance_m": clearance,
        "param.control.rule": rule,
    }


def test_the_cap_is_mujocos_clearance_range():
    from patrolnav_mj.mujoco.contacts import CLEARANCE_RANGE

    assert CLEARANCE_CAP_M == CLEARANCE_RANGE


def test_the_breakdown_and_the_cap_count_what_the_rows_say():
    rows = (
        [_row("robust", "ok", 1.0)] * 5
        + [_row("robust", "ok", 0.4)] * 3
        + [_row("rule14", "collision", -0.01)] * 2
        + [_row("rule14", "ok", 1.0)]
        + [_row("rule14", "invalid", None)]
        + [_row("rule14", "ok", 1.0, mode="kinematic")]  # not capped: kinematic
    )
    document = summarize(rows, axes=("control.rule", "control.u_p"))
    assert document["clearance_m"]["at_cap"] == 6 and document["clearance_m"]["cap_m"] == 1.0
    by_rule = {entry["value"]: entry for entry in document["by_axis"]["control.rule"]}
    assert list(by_rule) == ["robust", "rule14"]  # first-appearance (grid) order
    assert "control.u_p" not in document["by_axis"]  # no such column: one value (None)
    robust, paper = by_rule["robust"], by_rule["rule14"]
    assert (robust["runs"], robust["simulated"], robust["at_cap"]) == (8, 8, 5)
    assert (paper["runs"], paper["simulated"], paper["at_cap"]) == (5, 4, 1)
    assert robust["rates"]["success"]["count"] == 8
    assert paper["rates"]["collision"]["count"] == 2
    assert paper["rates"]["collision"]["ci95"] == pytest.approx(list(wilson(2, 4)))
    assert robust["median_clearance_m"] == 1.0  # 5 of 8 at 1.0
    assert paper["median_clearance_m"] == pytest.approx((-0.01 + 1.0) / 2)  # -.01 -.01 1 1
    text = markdown(document, "t")
    assert "6 runs never came closer and count as 1 m" in text
    assert "| robust | 8 | 1.000 [" in text and "| rule14 | 4 | 0.500 [" in text
    # negative control: no MuJoCo run at the cap, no sentence about it
    quiet = summarize([_row("robust", "ok", 0.5), _row("rule14", "ok", 1.0, "kinematic")])
    assert quiet["clearance_m"]["at_cap"] == 0
    assert "never came closer" not in markdown(quiet, "t")


SPEC = """
name = "far"
base = "paper-fig1"
seed = 4
samples = 2
duration_s = 1.0
chunk_size = 4

[axes]
"control.rule" = ["robust", "rule14"]
"control.u_p" = { choice = [0.5, 1.0] }

[obstacles]
count = 1
semi_major = 0.4
distance = { uniform = [2.5, 5.0] }
"""


def test_a_mujoco_sweep_reports_its_capped_runs_and_the_rules_side_by_side(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    assert breakdown_axes(parse_spec(SPEC)) == ("control.rule", "control.u_p")
    report = run_sweep(spec, tmp_path / "out", backend="threads", workers=2, progress=False)
    rows = read_rows(report.folder).to_pylist()
    at_cap = [row for row in rows if row["min_clearance_m"] == CLEARANCE_CAP_M]
    assert at_cap  # the far obstacles: some runs never within 1 m
    document = json.loads((report.folder / "summary.json").read_text())
    assert document["clearance_m"]["at_cap"] == len(at_cap)
    by_rule = {entry["value"]: entry for entry in document["by_axis"]["control.rule"]}
    for rule in ("robust", "rule14"):
        mine = [row for row in rows if row["param.control.rule"] == rule]
        assert by_rule[rule]["runs"] == len(mine) == 2
        assert by_rule[rule]["at_cap"] == sum(row in at_cap for row in mine)
        assert by_rule[rule]["rates"]["success"]["count"] == sum(
            row["outcome"] == "ok" for row in mine
        )
    text = (report.folder / "summary.md").read_text()
    assert "By control.rule:" in text and f"{len(at_cap)} runs never came closer" in text
    assert (report.folder / "summary.png").stat().st_size > 1000
