"""The Python API, the pytest plugin, exports and the CLI points of the API issue."""

from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import patrolnav_mj as pn
from controllers.support.errors import InputError
from patrolnav_mj.cli import main
from patrolnav_mj.scenarios.files import dump_scenario, load_builtin

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()


def _readme_block(after: str, language: str, index: int = 0) -> str:
    start = README.index(after)
    for _ in range(index + 1):
        start = README.index(f"```{language}", start) + len(f"```{language}")
    return README[start : README.index("```", start)]


def _scenario_text() -> str:
    return _readme_block("## Scenario files", "toml")


# -- every load form -------------------------------------------------------------------


def test_every_scenario_form_gives_the_same_scenario(tmp_path):
    builtin = load_builtin("paper-fig2")
    text = dump_scenario(builtin)
    path = tmp_path / "fig2.toml"
    path.write_text(text)
    import tomllib

    forms = ["paper-fig2", str(path), path, text, tomllib.loads(text), builtin]
    for form in forms:
        assert pn.scenario(form) == builtin, type(form)
    problem = pn.validate(path)
    assert pn.scenario(problem) == builtin and pn.validate(problem) is problem
    with pytest.raises(InputError, match="a scenario is a name, a path"):
        pn.scenario(42)
    with pytest.raises(InputError, match="unknown scenario 'paper-fig9'"):
        pn.scenario("paper-fig9")


def test_load_takes_the_same_forms_and_renders_with_the_fast_preset(tmp_path):
    path = tmp_path / "fig2.toml"
    path.write_text(dump_scenario(load_builtin("paper-fig2")))
    environments = [pn.load(form) for form in ("paper-fig2", path, pn.validate("paper-fig2"))]
    for environment in environments:
        assert environment.reset().observation["position"].shape == (2,)
    model = environments[0].physics.model
    assert model.vis.quality.shadowsize == 0 and model.vis.quality.offsamples == 0
    default = pn.load("paper-fig2", render_preset="default").physics.model
    assert default.vis.quality.shadowsize > 0  # negative control: MuJoCo's own visuals
    with pytest.raises(InputError, match="unknown render preset"):
        pn.load("paper-fig2", render_preset="fancy")


def test_rollout_arrays_and_shapes():
    result = pn.rollout("paper-fig4", duration=1.0)
    count = len(result.t)
    assert count == 501 and result.t[1] == pytest.approx(0.002)
    assert result.positions.shape == (count, 2) and result.pose.shape == (count, 3)
    assert result.wheel_commands.shape == (count, 2) and result.sigma.shape == (count,)
    # the axle is l behind the controlled point (an independent computation)
    offset = result.problem.scenario.robot.offset
    back = result.positions - offset * np.column_stack(
        [np.cos(result.headings), np.sin(result.headings)]
    )
    np.testing.assert_allclose(result.pose[:, :2], back, atol=1e-12)
    w = np.min([o.w(result.positions) for o in result.problem.obstacles], axis=0)
    np.testing.assert_array_equal(result.min_w, w)
    assert result.outcome.name == "path not reached"  # 1 s is too short


# -- assert_safe and the pytest plugin -------------------------------------------------


def test_assert_safe_fails_readably_on_a_collision_and_passes_a_safe_run():
    text = _scenario_text()
    safe = pn.rollout(text)
    pn.assert_safe(safe)
    colliding = pn.rollout(text, rule="rule14")
    with pytest.raises(AssertionError) as caught:
        pn.assert_safe(colliding)
    message = str(caught.value)
    assert "scenario 'ellipse-patrol' (mujoco) is not safe: collision at t = " in message
    assert "first contact: t = " in message and "chassis - obstacle_W1" in message
    assert "min clearance: -" in message and "entered W_i: W1 at t = " in message
    kinematic = pn.kinematic(text, rule="rule14")
    with pytest.raises(AssertionError, match="entered the C-space obstacle W1"):
        pn.assert_safe(kinematic)


def _user_suite(tmp_path, scenario_text):
    test_file = tmp_path / "test_my_robot.py"
    test_file.write_text(_readme_block("**In your own test suite.**", "python"))
    (tmp_path / "my_scene.toml").write_text(scenario_text)
    return subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(test_file)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_the_readme_user_test_file_passes(tmp_path):
    process = _user_suite(tmp_path, _scenario_text())
    assert process.returncode == 0, process.stdout + process.stderr
    assert "2 passed" in process.stdout


def test_the_readme_user_test_file_fails_readably_on_an_unsafe_scene(tmp_path):
    """Negative control: the same file on the README scene under the paper's rule."""
    unsafe = _scenario_text().replace('rule = "robust"', 'rule = "rule14"')
    assert 'rule = "rule14"' in unsafe
    process = _user_suite(tmp_path, unsafe)
    assert process.returncode == 1
    assert "2 failed" in process.stdout
    assert "is not safe: collision at t = " in process.stdout
    assert "entered the C-space obstacle W1" in process.stdout


def test_the_readme_python_example_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code = _readme_block("## Python", "python")
    exec(compile(code, "README.md", "exec"), {"__name__": "readme"})  # our own README
    assert (tmp_path / "paper-fig4.xml").exists()


# -- export, CSV, mediapy ---------------------------------------------------------------


def test_the_exported_mjcf_loads_and_steps_like_the_rollout(tmp_path):
    import mujoco

    from patrolnav_mj.mujoco.rollout import rollout
    from patrolnav_mj.mujoco.scene import _scene_model, build_scene

    target = tmp_path / "scene.xml"
    assert main(["export", "paper-fig4", "-o", str(target)]) == 0
    problem = pn.validate("paper-fig4")
    model = mujoco.MjModel.from_xml_path(str(target))
    built = build_scene(problem)
    assert model.ngeom == built.model.ngeom and model.nmesh == built.model.nmesh
    exported = _scene_model(model, problem, built.physical)
    reference = rollout(problem, duration=0.2)
    replay = rollout(problem, duration=0.2, scene=exported)
    assert len(reference.t) == 101
    # the XML prints numbers to 6-9 digits (static obstacle meshes, geom bounds): the
    # robot's first 100 steps agree to round-off, and the robot's own model exactly
    np.testing.assert_allclose(replay.positions, reference.positions, rtol=0, atol=1e-12)
    np.testing.assert_allclose(replay.wheel_commands, reference.wheel_commands, atol=1e-9)
    robot = [i for i in range(model.nbody) if model.body_jntnum[i] or model.body_parentid[i]]
    np.testing.assert_array_equal(model.body_mass[robot], built.model.body_mass[robot])
    assert main(["export", "paper-fig4", "-o", str(tmp_path)]) == 2  # a directory: refused


def test_csv_has_every_channel_consistent_with_the_result(tmp_path):
    target = tmp_path / "run.csv"
    text = _scenario_text().replace('rule = "robust"', 'rule = "rule14"')
    scene = tmp_path / "scene.toml"
    scene.write_text(text)
    assert main(["run", str(scene), "-q", "--duration", "2", "--csv", str(target)]) == 3
    with target.open() as handle:
        rows = list(csv.reader(handle))
    header = rows[0]
    assert header == [
        "t", "x", "y", "theta", "axle_x", "axle_y", "sigma", "wheel_left", "wheel_right",
        "min_w", "inside_w", "contact",
    ]  # fmt: skip
    data = np.array(rows[1:], dtype=float)
    result = pn.rollout(text, duration=2.0)
    np.testing.assert_allclose(data[:, 1:3], result.positions, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(data[:, 9], result.min_w, rtol=1e-8)
    assert data[:, 11].sum() == len({round(c[0] / 0.002) for c in result.contacts}) > 0
    assert np.array_equal(data[:, 10] == 1, result.min_w < 0)
    kinematic = tmp_path / "kin.csv"
    assert main(["run", "paper-fig4", "--kinematic", "--csv", str(kinematic)]) == 0
    assert kinematic.read_text().splitlines()[0] == "t,x,y,theta,mode,ux,uy,min_w,inside_w"


def test_mediapy_writes_a_video_in_a_fresh_process_without_ffmpeg_on_path(tmp_path):
    empty = tmp_path / "bin"
    empty.mkdir()
    code = (
        "import patrolnav_mj, mediapy, numpy as np\n"
        f"mediapy.write_video({str(tmp_path / 'v.mp4')!r}, "
        "np.zeros((4, 16, 16, 3), np.uint8), fps=4)\n"
    )
    environment = {**os.environ, "PATH": str(empty)}
    process = subprocess.run(
        [sys.executable, "-c", code], env=environment, capture_output=True, text=True, timeout=120
    )
    assert process.returncode == 0, process.stderr
    assert (tmp_path / "v.mp4").stat().st_size > 0
    # negative control: without importing patrolnav_mj mediapy finds no ffmpeg
    bare = code.replace("import patrolnav_mj, ", "import ")
    process = subprocess.run(
        [sys.executable, "-c", bare], env=environment, capture_output=True, text=True, timeout=120
    )
    assert process.returncode != 0 and "ffmpeg" in process.stderr


# -- the CLI points ---------------------------------------------------------------------


def test_version(capsys):
    with pytest.raises(SystemExit) as caught:
        main(["--version"])
    assert caught.value.code == 0 and capsys.readouterr().out == f"patrolnav {pn.__version__}\n"


def test_one_error_prefix(capsys):
    assert main(["run", "--bogus", "paper-fig1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("patrolnav: error: unrecognized arguments: --bogus")
    assert err.count("patrolnav") == 2  # the prefix and "see patrolnav run --help"


def test_model_needs_kinematic(capsys):
    assert main(["run", "paper-fig1", "--model", "unicycle"]) == 2
    assert "use it with --kinematic" in capsys.readouterr().err


def test_summary_wraps_the_heading_and_says_seconds(capsys):
    assert main(["run", "paper-fig4", "--kinematic", "--model", "unicycle"]) == 0
    out = capsys.readouterr().out
    theta = float(out.split("theta = ")[1].split(" rad")[0])
    assert -math.pi <= theta <= math.pi
    assert main(["run", "paper-fig3", "--duration", "12"]) == 0  # -q prints no metrics
    out = capsys.readouterr().out
    assert "sliding entered" in out and " s)" in out and "time units" not in out


def test_synth_says_the_path_is_empty(capsys):
    assert main(["synth", "x^2 + y^2 + 1"]) == 0
    assert "EMPTY" in capsys.readouterr().out
    assert main(["synth", "x^2 + y^2 - 1"]) == 0  # negative control
    assert "EMPTY" not in capsys.readouterr().out
    assert main(["synth", "x^2 + y^2 + 1", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["path_empty"] is True


def test_validate_prints_the_angle_as_written(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(_scenario_text())
    assert main(["validate", str(path)]) == 0
    out = capsys.readouterr().out
    assert "angle 30.0 deg" in out and "-150.0" not in out


def test_render_to_frames_and_to_a_file(tmp_path):
    result = pn.rollout("paper-fig1", duration=1.0, record_states=True)
    frames = pn.render(result, width=160, height=120, fps=10)
    assert frames.shape == (10, 120, 160, 3) and frames.dtype == np.uint8
    assert frames.std() > 5  # a picture, not a blank
    written = pn.render("paper-fig1", tmp_path / "v.mp4", duration=1.0, width=160, height=120)
    assert written == tmp_path / "v.mp4" and written.stat().st_size > 1000
    with pytest.raises(InputError, match=r"\.mp4"):
        pn.render(result, tmp_path / "v.avi")


def test_load_applies_the_avoidance_override():
    """``pn.load(name, avoidance=False)`` is the negative control, not silently the default."""
    plain = pn.load("paper-fig2")
    control = pn.load("paper-fig2", avoidance=False)
    observation = plain.reset().observation
    blind = control.reset().observation
    assert observation["beta"][0] > 0  # the barrier near W1
    assert plain.task.problem.field.avoidance and not control.task.problem.field.avoidance
    assert blind["p"][0] == observation["p"][0]
