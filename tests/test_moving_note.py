"""An accepted scene with moving obstacles says what its guarantee covers (one note line).

The point model keeps the buffer from every moving ``W_i``; the MuJoCo robot's clearance
among them is measured, not proven (``docs/safety.md``, "Moving obstacles"). A user who
reads "OK" must not take it for the static scenes' guarantee.
"""

from __future__ import annotations

import warnings

import pytest

import patrolnav_mj as pn
from patrolnav_mj.cli.parser import main
from patrolnav_mj.scenarios.files import dump_scenario, scenario_from_document
from patrolnav_mj.scenarios.moving_checks import MovingObstaclesNote
from tests.moving_scenes import SCENES


def test_validate_says_the_robots_clearance_is_measured_not_proven(tmp_path, capsys):
    path = tmp_path / "moving.toml"
    path.write_text(dump_scenario(scenario_from_document(SCENES["head-on"])))
    assert main(["validate", str(path)]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("patrolnav: note: ")
    assert "moving obstacle(s)" in err and "measured, not proven" in err
    with pytest.warns(MovingObstaclesNote):
        pn.validate(path)


def test_negative_control_a_static_scene_has_no_such_note():
    with warnings.catch_warnings():
        warnings.simplefilter("error", MovingObstaclesNote)
        pn.validate("paper-fig4")
