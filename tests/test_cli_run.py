"""`patrolnav run --kinematic`, `scenarios` and `figures` through the command line."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from patrolnav_mj.cli import main

SPEC_KEYS = {
    "scenario", "mode", "duration_s", "collided", "first_contact_s", "contact_steps",
    "min_clearance_m", "reached_path", "time_to_path_s", "path_error_rms_m",
    "patrol_speed_mean", "switches", "final_state",
}  # fmt: skip


def test_scenarios_lists_the_paper_figures(capsys):
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    for k in range(1, 5):
        assert f"paper-fig{k}" in out


def test_run_kinematic_writes_json_and_csv(tmp_path, capsys):
    metrics_file = tmp_path / "m.json"
    csv_file = tmp_path / "t.csv"
    status = main(
        [
            "run",
            "paper-fig2",
            "--kinematic",
            "--duration",
            "5",
            "--json",
            str(metrics_file),
            "--csv",
            str(csv_file),
        ]
    )
    assert status == 0
    assert "collision:        no" in capsys.readouterr().out
    metrics = json.loads(metrics_file.read_text())
    assert set(metrics) >= SPEC_KEYS
    assert metrics["mode"] == "kinematic" and metrics["contact_steps"] is None
    assert metrics["collided"] is False and metrics["reached_path"] is True
    with csv_file.open() as handle:
        rows = list(csv.reader(handle))
    assert rows[0] == ["t", "x", "y", "theta", "mode", "ux", "uy", "min_w", "inside_w"]
    data = np.array(rows[1:], dtype=float)
    assert data[0, 1:3].tolist() == [5.0, 0.0]
    assert data[-1, 0] == pytest.approx(5.0)
    np.testing.assert_allclose(data[-1, 1:3], metrics["final_state"][:2], atol=1e-8)


def test_negative_control_reports_the_collision(capsys):
    # the point model's collision is an entry into a W_i: exit status 4, one line on stderr
    assert main(["run", "paper-fig2", "--kinematic", "--no-avoidance", "--duration", "2"]) == 4
    captured = capsys.readouterr()
    assert "collision:        YES" in captured.out
    assert captured.err.count("\n") == 1 and "entered the C-space obstacle W1" in captured.err


def test_unknown_scenario_is_one_line_status_2(tmp_path, capsys):
    out_file = tmp_path / "m.json"
    assert main(["run", "paper-fig9", "--kinematic", "--json", str(out_file)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "did you mean 'paper-fig" in err
    assert not out_file.exists()


def test_figures_are_written_and_not_blank(tmp_path):
    import matplotlib.image

    assert main(["figures", "paper-fig4", "-o", str(tmp_path)]) == 0
    for name in ("paper-fig4-trajectory.png", "paper-fig4-beta-V.png"):
        image = matplotlib.image.imread(tmp_path / name)
        assert image.shape[0] > 300 and image.shape[1] > 300
        assert image.std() > 0.05  # not a constant picture
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "paper-fig4-beta-V.png",
        "paper-fig4-trajectory.png",
    ]  # no temporary files left behind


def test_export_round_trip(tmp_path, capsys):
    from patrolnav_mj.scenarios.files import load_builtin, load_scenario

    target = tmp_path / "fig4.toml"
    assert main(["scenarios", "--export", "paper-fig4", "-o", str(target)]) == 0
    assert load_scenario(str(target)) == load_builtin("paper-fig4")


def test_run_mujoco_default_mode(tmp_path, capsys):
    metrics_file = tmp_path / "m.json"
    csv_file = tmp_path / "t.csv"
    argv = [
        "run",
        "paper-fig2",
        "--duration",
        "3",
        "--json",
        str(metrics_file),
        "--csv",
        str(csv_file),
    ]
    # 3 s is too short to reach the path: a completed run, but exit status 7
    assert main([*argv, "-q"]) == 7
    assert "path not reached" in capsys.readouterr().err
    assert main([*argv, "--exit-zero"]) == 0  # the metrics anyway (-q would print none)
    data = np.loadtxt(csv_file, delimiter=",", skiprows=1)
    assert csv_file.read_text().startswith("t,x,y,theta,axle_x,axle_y,sigma,wheel_left,")
    assert data.shape == (1501, 12) and data[-1, 0] == pytest.approx(3.0)
    metrics = json.loads(metrics_file.read_text())
    assert metrics["mode"] == "mujoco"
    assert metrics["collided"] is False and metrics["contact_steps"] == 0
    assert metrics["min_clearance_m"] > 0 and metrics["status"] == "ok"
    assert "(mujoco)" in capsys.readouterr().out


def test_figures_with_the_mujoco_run(tmp_path):
    assert main(["figures", "paper-fig2", "-o", str(tmp_path), "--mujoco", "--duration", "4"]) == 0
    assert (tmp_path / "paper-fig2-trajectory.png").stat().st_size > 10_000
