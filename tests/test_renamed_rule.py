"""Rule (14) alone is ``rule = "rule14"`` (issue 24, item 1); the old ``"paper"`` still works.

Before 0.4.1 ``"paper"`` named a law, a rule and, in the comparison, the robust rule.
The old spelling must keep working wherever a user wrote it (a scenario file, the
command line, the Python API, a sweep axis), give the same run bit for bit, and say
once what replaced it. (``tests/test_sweep_floor_rows.py`` and ``tests/test_sweep_lazy.py``
keep ``"control.rule" = ["robust", "paper"]`` on purpose: their rows, pinned before the
rename, stay bit for bit.)
"""

from __future__ import annotations

import json
import warnings

import pytest

import patrolnav_mj as pn
from controllers.fields.switching_law import RULES, RenamedWarning, canonical_rule
from controllers.scenario.config import ControlConfig
from controllers.support.errors import InputError
from patrolnav_mj.cli.parser import main

SCENE = """
name = "renamed"
duration_s = 3.0
[path]
expressions = ["x^2 + y^2 - 1"]
[start]
x = 2.0
y = 0.0
[control]
rule = "{rule}"
[[obstacles]]
name = "W1"
center = [2.5, 2.5]
semi_axes = [0.4, 0.3]
"""


def test_the_rules_are_robust_and_rule14():
    assert RULES == ("robust", "rule14")
    with pytest.warns(RenamedWarning, match='control.rule = "paper" is now "rule14"'):
        assert ControlConfig(rule="paper").rule == "rule14"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the new names warn about nothing
        assert ControlConfig(rule="rule14").rule == "rule14"
        assert canonical_rule("robust") == "robust"
    with pytest.raises(InputError, match="must be one of robust, rule14"):
        canonical_rule("magic")


def test_a_scenario_file_with_the_old_name_runs_the_same_and_says_what_replaced_it(
    tmp_path, capsys
):
    outputs = {}
    for rule in ("paper", "rule14"):
        path = tmp_path / f"{rule}.toml"
        path.write_text(SCENE.format(rule=rule))
        report = tmp_path / f"{rule}.json"
        status = main(["run", str(path), "--kinematic", "--json", str(report), "-q"])
        outputs[rule] = (status, capsys.readouterr().err, json.loads(report.read_text()))
    old, new = outputs["paper"], outputs["rule14"]
    assert old[0] == new[0]
    assert (
        old[1].strip()
        == 'patrolnav: note: control.rule = "paper" is now "rule14" (the old name still works)'
    )
    assert new[1] == ""  # negative control: the new name says nothing
    old[2].pop("scenario", None), new[2].pop("scenario", None)
    assert old[2] == new[2]


def test_the_command_line_and_the_api_take_the_old_name(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(SCENE.format(rule="robust"))
    assert main(["validate", str(path), "--rule", "paper"]) == 0
    assert '"paper" is now "rule14"' in capsys.readouterr().err
    with pytest.warns(RenamedWarning):
        problem = pn.validate(str(path), rule="paper")
    assert problem.field.rule == "rule14" and problem.field.safety is None
    assert pn.validate(str(path)).field.safety is not None  # robust: the shield is on
