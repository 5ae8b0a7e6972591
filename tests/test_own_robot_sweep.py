"""A sweep takes the robot as an axis: several model files (issue 25, item 3).

``"robot.mjcf" = ["a.xml", "b.xml"]`` (relative to the spec) runs each scene with each
robot. Checked against an independent computation: each row equals ``patrolnav run``
of the row's own scenario, and the rows of the two robots differ (their inferred
sizes are the models'). Negative controls: a missing model file and an axis that also
varies a size read from the model are refused with one line, exit 2.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from patrolnav_mj.cli import main
from patrolnav_mj.sweeps.sweep import run_sweep
from patrolnav_mj.sweeps.table import read_rows

ROBOTS = Path(__file__).resolve().parent / "robots"

SPEC = """
name = "robots"
base = "paper-fig1"
duration_s = 1.5
[axes]
"robot.mjcf" = ["motorbot.xml", "backwards.xml"]
"""


def _spec(tmp_path: Path, text: str = SPEC) -> Path:
    for name in ("motorbot.xml", "backwards.xml"):
        shutil.copy(ROBOTS / name, tmp_path / name)
    path = tmp_path / "spec.toml"
    path.write_text(text)
    return path


def test_the_robot_model_is_a_sweep_axis(tmp_path, capsys):
    report = run_sweep(_spec(tmp_path), tmp_path / "out", workers=1, progress=False)
    rows = read_rows(report.folder).to_pylist()
    assert len(rows) == 2
    for row, name in zip(rows, ("motorbot.xml", "backwards.xml"), strict=True):
        assert str(tmp_path / name) in row["scenario_toml"]
        assert row["outcome"] not in ("invalid", "error"), row["message"]
    assert rows[0]["final_state"] != rows[1]["final_state"]
    for row in rows:
        scenario = tmp_path / f"{row['scenario']}.toml"
        scenario.write_text(row["scenario_toml"])
        metrics = tmp_path / f"{row['scenario']}.json"
        assert main(["run", str(scenario), "--json", str(metrics), "-q", "--exit-zero"]) == 0
        expected = json.loads(metrics.read_text())
        for key, value in expected.items():
            if key != "scenario":
                assert row[key] == value, key
    capsys.readouterr()


def test_a_model_that_needs_a_hint_makes_that_run_invalid_and_says_why(tmp_path):
    """A robot whose heading is ambiguous (no ``forward`` hint): its runs say so, alone."""
    shutil.copy(ROBOTS / "sideways.xml", tmp_path / "sideways.xml")
    spec = _spec(tmp_path, SPEC.replace("motorbot.xml", "sideways.xml"))
    rows = read_rows(run_sweep(spec, tmp_path / "out", workers=1, progress=False).folder)
    first, second = rows.to_pylist()
    assert first["outcome"] == "invalid" and "ambiguous heading" in first["message"]
    assert second["outcome"] != "invalid"


def test_a_missing_model_file_is_one_line_exit_2(tmp_path, capsys):
    spec = _spec(tmp_path, SPEC.replace("backwards.xml", "nowhere.xml"))
    assert main(["sweep", str(spec), "-o", str(tmp_path / "out"), "-q"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and 'no robot model file "nowhere.xml"' in err
    assert not (tmp_path / "out").exists()


def test_varying_a_size_read_from_the_model_is_refused(tmp_path, capsys):
    spec = _spec(tmp_path, SPEC + '"robot.wheel_radius" = [0.05, 0.06]\n')
    assert main(["sweep", str(spec), "-o", str(tmp_path / "out"), "-q"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "robot.wheel_radius: read from robot.mjcf" in err


def test_a_model_table_carries_the_hints_that_model_needs(tmp_path):
    """``{ file = "sideways.xml", forward = "-y" }``: the hint goes with that model only;
    the run equals ``patrolnav run`` of its own scenario (which carries the hint)."""
    shutil.copy(ROBOTS / "sideways.xml", tmp_path / "sideways.xml")
    text = SPEC.replace('"motorbot.xml"', '{ file = "sideways.xml", forward = "-y" }')
    rows = read_rows(
        run_sweep(_spec(tmp_path, text), tmp_path / "out", workers=1, progress=False).folder
    ).to_pylist()
    first, second = rows
    assert first["outcome"] not in ("invalid", "error"), first["message"]
    assert first["param.robot.mjcf"] == str(tmp_path / "sideways.xml")
    assert 'forward = "-y"' in first["scenario_toml"]
    assert "forward" not in second["scenario_toml"]  # the other model gets no hint
    # the processes backend sends the hint to its workers
    processes = run_sweep(
        _spec(tmp_path, text), tmp_path / "p", workers=2, backend="processes", progress=False
    )
    again = read_rows(processes.folder).to_pylist()
    assert [row["final_state"] for row in again] == [row["final_state"] for row in rows]


def test_a_bad_model_table_is_one_line_exit_2(tmp_path, capsys):
    for table, fragment in (
        ('{ file = "backwards.xml", heading = "-y" }', "unknown key 'heading'"),
        ('{ forward = "-y" }', "a model table needs file"),
        ('{ file = "backwards.xml", forward = "up" }', "forward: expected one of"),
    ):
        spec = _spec(tmp_path, SPEC.replace('"motorbot.xml"', table))
        assert main(["sweep", str(spec), "-o", str(tmp_path / "out"), "-q"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and fragment in err, err
        assert not (tmp_path / "out").exists()
