"""patrolnav sweep: specs, determinism, rows against single runs, resume, interrupts, Ray.

Independent computations: the Wilson interval against published values, the
rows against ``patrolnav run --json`` of the row's own scenario file, the fast
rollout against :func:`patrolnav_mj.mujoco.rollout.rollout`. Negative controls: a
changed seed changes the rows, a duplicated or foreign part file is refused on
resume, a bad spec writes nothing.
"""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from patrolnav_mj.cli import main
from patrolnav_mj.sweeps.expand import canonical_hash, expand
from patrolnav_mj.sweeps.spec import parse_spec
from patrolnav_mj.sweeps.summary import summarize, wilson
from patrolnav_mj.sweeps.sweep import run_sweep
from patrolnav_mj.sweeps.table import read_rows

KINEMATIC_SPEC = """
name = "kin"
base = "paper-fig1"
seed = {seed}
samples = 2
duration_s = 2.0
mode = "kinematic"
chunk_size = {chunk}

[axes]
"control.u_p" = [0.5, -1.0]
"start.bearing_deg" = {{ uniform = [0, 360] }}
"start.radius" = {{ uniform = [3.0, 4.5] }}
"""


def _spec_file(folder: Path, text: str, name: str = "spec.toml") -> Path:
    path = folder / name
    path.write_text(text)
    return path


def _rows(folder: Path) -> list[dict]:
    return read_rows(folder).to_pylist()


# -- the summary -----------------------------------------------------------------------------


def test_wilson_interval_matches_published_values():
    # Wilson 95 % intervals (Brown, Cai & DasGupta 2001; Newcombe 1998, table I)
    low, high = wilson(8, 10)
    assert low == pytest.approx(0.4902, abs=1e-4) and high == pytest.approx(0.9433, abs=1e-4)
    low, high = wilson(0, 10)
    assert low == 0.0 and high == pytest.approx(0.2775, abs=1e-4)
    low, high = wilson(10, 10)
    assert low == pytest.approx(0.7225, abs=1e-4) and high == pytest.approx(1.0)
    assert wilson(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError):
        wilson(11, 10)


def test_summary_rates_count_simulated_runs_only():
    rows = [
        {"outcome": "ok", "collided": False, "entered_obstacle": False, "min_clearance_m": 0.5},
        {
            "outcome": "collision",
            "collided": True,
            "entered_obstacle": True,
            "min_clearance_m": -1e-3,
        },
        {"outcome": "stuck", "collided": False, "entered_obstacle": False, "min_clearance_m": 0.2},
        {"outcome": "invalid", "collided": None, "entered_obstacle": None, "min_clearance_m": None},
    ]
    document = summarize(rows)
    assert document["simulated"] == 3 and document["invalid"] == 1
    assert document["rates"]["success"]["count"] == 1 and document["rates"]["success"]["of"] == 3
    assert document["rates"]["collision"]["ci95"] == pytest.approx(list(wilson(1, 3)))
    assert document["rates"]["stuck"]["count"] == 1
    assert document["clearance_m"]["q50"] == pytest.approx(0.2)


# -- specs ---------------------------------------------------------------------------------


BAD_SPECS = [
    ("unknown key", 'name = "s"\nbase = "paper-fig1"\nsed = 1\n', "did you mean 'seed'"),
    ("bad TOML", 'name = "s\n', "invalid TOML"),
    ("no base", 'name = "s"\n', "give either 'base'"),
    ("unknown base", 'name = "s"\nbase = "paper-fig9"\n', "unknown scenario"),
    ("empty grid", 'name = "s"\nbase = "paper-fig1"\n[axes]\n"control.u_p" = []\n', "at least one"),
    (
        "unknown axis",
        'name = "s"\nbase = "paper-fig1"\n[axes]\n"control.up" = [1.0]\n',
        "did you mean 'control.u_p'",
    ),
    (
        "bad distribution",
        'name = "s"\nbase = "paper-fig1"\n[axes]\n"start.x" = { uniformly = [1, 2] }\n',
        "unknown distribution",
    ),
    (
        "reversed range",
        'name = "s"\nbase = "paper-fig1"\n[axes]\n"start.x" = { uniform = [3, 2] }\n',
        "low <= high",
    ),
    (
        "bad rule",
        'name = "s"\nbase = "paper-fig1"\n[axes]\n"control.rule" = ["robust", "magic"]\n',
        "expected one of robust, rule14",
    ),
    ("unsafe name", 'name = "../x"\nbase = "paper-fig1"\n', "is not allowed"),
    (
        "too many runs",
        'name = "s"\nbase = "paper-fig1"\nsamples = 1000000\n[axes]\n"control.u_p" = [1.0, 2.0]\n',
        "at most 1000000",
    ),
    (
        "obstacle count range",
        'name = "s"\nbase = "paper-fig1"\n[obstacles]\ncount = 99\n'
        "semi_major = 0.5\ndistance = 3.0\n",
        "must be in [0, 16]",
    ),
]


@pytest.mark.parametrize(("label", "text", "expected"), BAD_SPECS, ids=[b[0] for b in BAD_SPECS])
def test_a_bad_spec_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys, label, text, expected):
    spec = _spec_file(tmp_path, text)
    output = tmp_path / "out"
    assert main(["sweep", str(spec), "-o", str(output), "-q"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert expected in err, err
    assert not output.exists()


def test_a_base_that_fails_validation_is_refused(tmp_path, capsys):
    scenario = tmp_path / "bad.toml"
    scenario.write_text(
        'name = "bad"\n[path]\nexpressions = ["x^2 + y^2 - 1"]\n'
        "[[obstacles]]\ncenter = [1.0, 0.0]\nsemi_axes = [0.3, 0.3]\n"
    )
    spec = _spec_file(tmp_path, 'name = "s"\nbase = "bad.toml"\n[axes]\n"control.u_p" = [1.0]\n')
    assert main(["sweep", str(spec), "-o", str(tmp_path / "out"), "-q"]) == 2
    err = capsys.readouterr().err
    assert "base" in err and err.count("\n") == 1
    assert not (tmp_path / "out").exists()


def test_expansion_is_deterministic_and_the_seed_matters():
    first = expand(parse_spec(KINEMATIC_SPEC.format(seed=5, chunk=2)))
    again = expand(parse_spec(KINEMATIC_SPEC.format(seed=5, chunk=3)))
    other = expand(parse_spec(KINEMATIC_SPEC.format(seed=6, chunk=2)))
    assert len(first.runs) == 4  # 2 grid values x 2 samples
    assert [r.scenario_hash for r in first.runs] == [r.scenario_hash for r in again.runs]
    assert [r.params for r in first.runs] == [r.params for r in again.runs]
    # negative control: another seed, other starts
    assert [r.scenario_hash for r in first.runs] != [r.scenario_hash for r in other.runs]
    # grid order: u_p is the grid axis, samples vary fastest
    assert [r.params["control.u_p"] for r in first.runs] == [0.5, 0.5, -1.0, -1.0]
    # polar start applied
    run = first.runs[0]
    radius = float(np.hypot(run.scenario.start.x, run.scenario.start.y))
    assert radius == pytest.approx(run.params["start.radius"], abs=1e-8)
    # the hash is of the configuration: the name does not enter, the mode does
    import dataclasses

    renamed = dataclasses.replace(run.scenario, name="elsewhere")
    assert canonical_hash(renamed, "kinematic/integrator") == run.scenario_hash
    assert canonical_hash(run.scenario, "mujoco") != run.scenario_hash


def test_generated_obstacles_keep_clear_of_the_path_and_each_other():
    spec = parse_spec(
        'name = "obs"\nbase = "paper-fig1"\nseed = 1\nsamples = 6\n'
        "[obstacles]\ncount = [2, 3]\nsemi_major = { uniform = [0.4, 0.7] }\n"
        "semi_minor = { uniform = [0.3, 0.5] }\ndistance = { uniform = [2.0, 4.0] }\n"
        "angle_deg = { uniform = [0, 180] }\n"
    )
    plan = expand(spec)
    assert len(plan.runs) == 12
    from controllers.geometry.obstacles import Ellipse

    circle = np.stack(
        [np.cos(np.linspace(0, 2 * np.pi, 400)), np.sin(np.linspace(0, 2 * np.pi, 400))], 1
    )
    for run in plan.runs:
        assert run.scenario is not None, run.error
        assert len(run.scenario.obstacles) == run.params["obstacles.count"]
        for config in run.scenario.obstacles:
            ellipse = Ellipse.from_axes(
                "e", config.center, config.semi_axes, np.radians(config.angle_deg)
            )
            assert ellipse.distance(circle).min() > 0.3


# -- running -------------------------------------------------------------------------------


def test_same_spec_and_seed_give_the_same_rows_whatever_the_engine(tmp_path):
    spec = _spec_file(tmp_path, KINEMATIC_SPEC.format(seed=3, chunk=3))
    one = run_sweep(spec, tmp_path / "a", workers=1, progress=False)
    two = run_sweep(spec, tmp_path / "b", workers=2, progress=False)
    processes = run_sweep(spec, tmp_path / "p", workers=2, backend="processes", progress=False)
    rows_a, rows_b = _rows(one.folder), _rows(two.folder)
    assert rows_a == rows_b == _rows(processes.folder)
    assert [row["run_index"] for row in rows_a] == [0, 1, 2, 3]
    assert sorted(p.name for p in one.folder.glob("part-*")) == [
        "part-00000.parquet",
        "part-00001.parquet",
    ]
    assert {row["mode"] for row in rows_a} == {"kinematic"}
    summary = json.loads((one.folder / "summary.json").read_text())
    assert summary["runs"] == 4 and (one.folder / "summary.png").stat().st_size > 1000
    # negative control: another seed changes the rows
    other = _spec_file(tmp_path, KINEMATIC_SPEC.format(seed=4, chunk=3), "other.toml")
    rows_c = _rows(run_sweep(other, tmp_path / "c", workers=2, progress=False).folder)
    assert [r["scenario_hash"] for r in rows_c] != [r["scenario_hash"] for r in rows_a]
    assert [r["final_state"] for r in rows_c] != [r["final_state"] for r in rows_a]


def test_mujoco_rows_agree_with_single_run_json(tmp_path, capsys):
    spec = _spec_file(
        tmp_path,
        'name = "mj"\nbase = "paper-fig4"\nduration_s = 1.5\nchunk_size = 2\n'
        '[axes]\n"control.avoidance" = [true, false]\n"robot.offset" = [0.05, 0.06]\n',
    )
    report = run_sweep(spec, tmp_path / "out", workers=2, progress=False)
    rows = _rows(report.folder)
    assert len(rows) == 4
    for row in (rows[0], rows[3]):
        scenario = tmp_path / f"{row['scenario']}.toml"
        scenario.write_text(row["scenario_toml"])
        metrics = tmp_path / f"{row['scenario']}.json"
        status = main(["run", str(scenario), "--json", str(metrics), "-q", "--exit-zero"])
        assert status == 0
        expected = json.loads(metrics.read_text())
        for key, value in expected.items():
            if key == "scenario":
                assert row["scenario"] == value
                continue
            assert row[key] == value, key
        assert row["exit_status"] == (0 if row["outcome"] == "ok" else row["exit_status"])
    capsys.readouterr()


@pytest.mark.parametrize(("backend", "workers"), [("threads", "1"), ("processes", "2")])
def test_sigint_leaves_complete_parts_and_resume_has_no_duplicate_or_missing_row(
    tmp_path, backend, workers
):
    # 60 runs: enough that the interrupt lands mid-sweep however fast the runs are
    text = KINEMATIC_SPEC.format(seed=11, chunk=1).replace("samples = 2", "samples = 30")
    total = 60
    spec = _spec_file(tmp_path, text)
    output = tmp_path / "out"
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "patrolnav_mj",
            "sweep",
            str(spec),
            "-o",
            str(output),
            "-q",
            "--workers",
            workers,
            "--backend",
            backend,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list(output.glob("part-*.parquet"))) < 2:
        if process.poll() is not None:
            break
        time.sleep(0.05)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 130, err
    assert err.strip().count("\n") == 0 and "interrupted" in err
    parts = sorted(output.glob("part-*.parquet"))
    assert 2 <= len(parts) < total
    assert not [p for p in output.iterdir() if p.name.startswith(".")]  # no temporary left
    import pyarrow.parquet as pq

    for part in parts:  # every part complete and readable
        assert pq.read_table(part).num_rows == 1
    # without --resume the folder is refused (nothing written)
    assert main(["sweep", str(spec), "-o", str(output), "-q"]) == 2
    resumed = run_sweep(spec, output, resume=True, progress=False)
    assert resumed.skipped == len(parts) and resumed.ran == total - len(parts)
    rows = _rows(output)
    assert [row["run_index"] for row in rows] == list(range(total))
    fresh = _rows(run_sweep(spec, tmp_path / "fresh", progress=False).folder)
    assert rows == fresh


def test_resume_refuses_a_duplicated_or_foreign_part(tmp_path, capsys):
    spec = _spec_file(tmp_path, KINEMATIC_SPEC.format(seed=2, chunk=1))
    output = run_sweep(spec, tmp_path / "out", progress=False).folder
    # a complete sweep resumes to itself
    assert run_sweep(spec, output, resume=True, progress=False).ran == 0
    # negative control: part 0's rows copied over part 3
    shutil.copy(output / "part-00000.parquet", output / "part-00003.parquet")
    assert main(["sweep", str(spec), "-o", str(output), "--resume", "-q"]) == 2
    err = capsys.readouterr().err
    assert "part-00003.parquet" in err and "copied" in err and err.count("\n") == 1
    # a file that is no part of the sweep
    (output / "part-00003.parquet").unlink()
    shutil.copy(output / "part-00000.parquet", output / "part-00000 (copy).parquet")
    assert main(["sweep", str(spec), "-o", str(output), "--resume", "-q"]) == 2
    assert "unexpected file" in capsys.readouterr().err
    # another spec's folder
    (output / "part-00000 (copy).parquet").unlink()
    other = _spec_file(tmp_path, KINEMATIC_SPEC.format(seed=9, chunk=1), "other.toml")
    assert main(["sweep", str(other), "-o", str(output), "--resume", "-q"]) == 2
    assert "another sweep" in capsys.readouterr().err


def test_resume_refuses_parts_of_another_version(tmp_path, capsys, monkeypatch):
    """Results change between versions (e.g. the field's rounding): no mixed dataset."""
    import patrolnav_mj

    spec = _spec_file(tmp_path, KINEMATIC_SPEC.format(seed=2, chunk=1))
    monkeypatch.setattr(patrolnav_mj, "__version__", "0.0.9")
    output = run_sweep(spec, tmp_path / "out", progress=False).folder
    (output / "part-00001.parquet").unlink()
    monkeypatch.undo()
    assert main(["sweep", str(spec), "-o", str(output), "--resume", "-q"]) == 2
    err = capsys.readouterr().err
    assert "written by patrolnav 0.0.9" in err and err.count("\n") == 1
    assert not (output / "part-00001.parquet").exists()  # nothing written
    # control: the same version resumes
    monkeypatch.setattr(patrolnav_mj, "__version__", "0.0.9")
    assert run_sweep(spec, output, resume=True, progress=False).ran > 0


def test_a_folder_of_scenario_files(tmp_path):
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    for k in (1, 2):
        assert (
            main(["scenarios", "--export", f"paper-fig{k}", "-o", str(scenes / f"s{k}.toml")]) == 0
        )
    spec = _spec_file(tmp_path, 'name = "folder"\nscenarios = "scenes"\nduration_s = 1.0\n')
    report = run_sweep(spec, tmp_path / "out", kinematic=True, progress=False)
    rows = _rows(report.folder)
    assert [row["param.source"] for row in rows] == ["s1.toml", "s2.toml"]
    assert [row["scenario"] for row in rows] == ["paper-fig1", "paper-fig2"]


def test_an_invalid_generated_scenario_is_an_invalid_row(tmp_path):
    # an obstacle radius of 0.15 m is thinner than the robot's reach: validation refuses it
    spec = _spec_file(
        tmp_path,
        'name = "thin"\nbase = "paper-fig1"\nduration_s = 1.0\nmode = "kinematic"\n'
        "[obstacles]\ncount = 1\nsemi_major = 0.15\ndistance = 3.0\nbearing_deg = 90.0\n",
    )
    rows = _rows(run_sweep(spec, tmp_path / "out", progress=False).folder)
    assert rows[0]["outcome"] == "invalid" and rows[0]["exit_status"] == 2
    assert "G1" in rows[0]["message"]


# -- the fast MuJoCo rollout ------------------------------------------------------------------


def _nan_controller(monkeypatch):
    """The compiled controller with a NaN ``u_p`` in its data: wheel commands NaN, unstable."""
    from controllers.robots.c_controller import NPARAM_CHAIN
    from patrolnav_mj.mujoco import rollout as rollout_module

    original = rollout_module.native_controller

    def broken(controller):
        compiled = original(controller)
        if compiled is not None:
            compiled.params[NPARAM_CHAIN] = float("nan")
        return compiled

    monkeypatch.setattr(rollout_module, "native_controller", broken)


@pytest.mark.parametrize("case", ["ok", "collision", "stuck", "unstable", "states"])
def test_the_chunked_c_loop_is_the_stepwise_loop(case, monkeypatch, tmp_path):
    """``rollout``'s C loop (long mj_step chunks, snapshots, replays) is the Python loop."""
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warnings to MUJOCO_LOG.TXT here
    from patrolnav_mj.mujoco.c_step import step_library
    from patrolnav_mj.mujoco.rollout import rollout
    from patrolnav_mj.scenarios.families import pocket_family
    from patrolnav_mj.scenarios.files import load_builtin
    from patrolnav_mj.scenarios.validation import validated_problem
    from patrolnav_mj.sweeps.lean_scene import lean_scene

    if step_library() is None:
        pytest.skip("no C compiler: rollout steps in Python")
    fig4 = load_builtin("paper-fig4")
    problem, duration = {
        "ok": (validated_problem(fig4), 5.0),
        "collision": (validated_problem(fig4, avoidance=False), 4.0),
        "stuck": (validated_problem(pocket_family(1, duration_s=8.0)[0]), None),
        "unstable": (validated_problem(fig4), 2.0),
        "states": (validated_problem(fig4), 1.0),
    }[case]
    if case == "unstable":
        _nan_controller(monkeypatch)
    states = case == "states"
    expected = rollout(problem, duration=duration, loop="python", record_states=states)
    # the lean scene (no visual-only geoms, no textures) has the same dynamics
    scene = lean_scene(problem) if case != "ok" else None
    found = rollout(problem, duration=duration, scene=scene, record_states=states)
    assert found.native and expected.native
    assert found.metrics == expected.metrics
    assert np.array_equal(found.positions, expected.positions)
    assert np.array_equal(found.wheel_commands, expected.wheel_commands, equal_nan=True)
    assert found.contacts == expected.contacts
    if states:
        assert np.array_equal(found.qpos, expected.qpos)
        assert np.array_equal(found.qvel, expected.qvel)
    status = {"ok": "ok", "stuck": "stuck", "unstable": "unstable", "states": "ok"}
    if case in status:
        assert expected.metrics.status == status[case]
    if case == "collision":
        assert expected.outcome.name == "collision" and expected.contacts
    if case in ("stuck", "unstable"):
        assert len(expected.t) < round((duration or 8.0) / 0.002)  # stopped early, mid-chunk


def test_a_chunk_that_raises_a_warning_is_replayed(monkeypatch, tmp_path):
    """Negative control of the snapshots: without the rollback, the unstable run differs."""
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warnings to MUJOCO_LOG.TXT here
    from patrolnav_mj.mujoco import c_chunks, c_step
    from patrolnav_mj.mujoco.rollout import rollout
    from patrolnav_mj.scenarios.files import load_builtin
    from patrolnav_mj.scenarios.validation import validated_problem

    if c_step.step_library() is None:
        pytest.skip("no C compiler: rollout steps in Python")
    problem = validated_problem(load_builtin("paper-fig4"))
    _nan_controller(monkeypatch)
    expected = rollout(problem, duration=2.0, loop="python")
    monkeypatch.setattr(c_chunks.Snapshot, "restore", lambda self: None)
    try:
        broken = rollout(problem, duration=2.0)
    except RuntimeError as error:  # the step count no longer matches: caught
        assert "the C step ran" in str(error)
    else:
        assert broken.metrics != expected.metrics


# -- Ray ---------------------------------------------------------------------------------------


def test_the_ray_backend_without_ray_is_one_line(tmp_path, capsys, monkeypatch):
    from patrolnav_mj.sweeps import ray_engine

    monkeypatch.setattr(ray_engine, "ray_available", lambda: False)
    spec = _spec_file(tmp_path, KINEMATIC_SPEC.format(seed=1, chunk=1))
    assert main(["sweep", str(spec), "-o", str(tmp_path / "out"), "--backend", "ray"]) == 2
    assert "pip install 'patrolnav[ray]'" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_ray_gives_the_local_rows(tmp_path):
    ray = pytest.importorskip("ray", reason="Ray is not installed (pip install '.[ray]')")
    spec = _spec_file(tmp_path, KINEMATIC_SPEC.format(seed=7, chunk=2))
    local = _rows(run_sweep(spec, tmp_path / "local", progress=False).folder)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        remote = run_sweep(spec, tmp_path / "ray", backend="ray", progress=False)
    finally:
        ray.shutdown()
    assert _rows(remote.folder) == local


# -- one compiled controller per path ------------------------------------------------------


def test_a_sweep_over_obstacles_compiles_one_controller(tmp_path, monkeypatch):
    """Obstacles, gains and starts are data: a sweep on one path builds one library."""
    from controllers.robots import c_build, c_controller

    built = []
    original = c_build.compile_library

    def counted(source, *args, **kwargs):
        built.append(source)
        return original(source, *args, **kwargs)

    monkeypatch.setattr(c_controller, "compile_library", counted)
    monkeypatch.setattr(c_controller, "_LIBRARIES", {})
    text = (
        'name = "one"\nbase = "paper-fig1"\nduration_s = 1.0\nseed = 4\nsamples = 4\n'
        '[axes]\n"control.u_p" = { uniform = [0.5, 1.5] }\n'
        "[obstacles]\ncount = [1, 2]\nsemi_major = { uniform = [0.4, 0.6] }\n"
        "semi_minor = 0.35\ndistance = { uniform = [2.2, 3.5] }\n"
    )
    if not c_controller.native_enabled():
        pytest.skip("the compiled controller is off (PATROLNAV_NATIVE=0)")
    spec = _spec_file(tmp_path, text)
    report = run_sweep(spec, tmp_path / "out", backend="threads", workers=1, progress=False)
    rows = _rows(report.folder)
    ran = [r for r in rows if r["outcome"] != "invalid"]
    assert len(ran) >= 4
    assert len({r["scenario_hash"] for r in ran}) == len(ran)  # different scenarios
    assert len(built) == 1  # negative control below: another path builds another
    import dataclasses

    from patrolnav_mj.scenarios.files import dump_scenario, load_builtin

    fig1 = load_builtin("paper-fig1")
    ellipse = dataclasses.replace(
        fig1, path=dataclasses.replace(fig1.path, expressions=("x^2/4 + y^2 - 1",))
    )
    (tmp_path / "ellipse.toml").write_text(dump_scenario(ellipse))
    other = text.replace('base = "paper-fig1"', 'base = "ellipse.toml"')
    other_spec = _spec_file(tmp_path, other, "other.toml")
    run_sweep(other_spec, tmp_path / "other", backend="threads", workers=1, progress=False)
    assert len(built) == 2 and built[0] != built[1]


def test_the_old_controller_key_is_refused_in_one_line(tmp_path, capsys):
    from patrolnav_mj.cli import main

    spec = _spec_file(tmp_path, 'name = "old"\nbase = "paper-fig1"\ncontroller = "parametric"\n')
    assert main(["sweep", str(spec), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "controller" in err[0] and "delete the key" in err[0]
    assert not (tmp_path / "out").exists()
