"""Issue 23, items 5 and 15: the Python API's accessors and its argument checks.

Every bad argument raises the one documented ``InputError`` (a ``ValueError``) with
a message naming the function's argument (never a command-line flag), before any
work; good values of the same kinds pass (the negative controls).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

import patrolnav_mj as pn
from controllers.sim.outcome import outcome
from controllers.support.errors import InputError
from patrolnav_mj import api
from patrolnav_mj.cli import main

CIRCLE = {"name": "circle", "path": {"expressions": ["x^2 + y^2 - 1"]}, "start": {"x": 2.0}}


# -- item 15: every bad argument, one exception, named ---------------------------------------

BAD = [
    ("rollout", {"duration": -1}, "rollout(duration=-1.0): duration must be in (0, 3600]"),
    ("rollout", {"duration": 0}, "rollout(duration=0.0): duration must be in (0, 3600]"),
    ("rollout", {"duration": "0.5"}, "rollout(duration='0.5'): duration must be a number"),
    ("rollout", {"duration": True}, "rollout(duration=True): duration must be a number"),
    ("rollout", {"duration": math.nan}, "rollout(duration=nan): duration must be in"),
    ("rollout", {"duration": 1e308}, "rollout(duration=1e+308): duration must be in"),
    ("rollout", {"duration": math.inf}, "rollout(duration=inf)"),
    ("rollout", {"record_states": 1}, "rollout(record_states=1): record_states must be True"),
    ("kinematic", {"duration": -5}, "kinematic(duration=-5.0): duration must be in"),
    ("kinematic", {"model": "car"}, "kinematic(model='car'): model must be"),
    ("render", {"duration": 1e6}, "render(duration=1000000.0): duration must be in"),
    ("render", {"camera": "drone"}, "render(camera='drone'): camera: unknown camera 'drone'"),
    ("render", {"width": 641}, "render(width=641): width must be even"),
    ("render", {"height": 8}, "render(height=8): height must be an integer in [16, 4096]"),
    ("render", {"fps": 0}, "render(fps=0): fps must be an integer in [1, 120]"),
    ("render", {"inset": "no"}, "render(inset='no'): inset must be True or False"),
    ("validate", {"avoidance": 0}, "validate(avoidance=0): avoidance must be True or False"),
]


@pytest.mark.parametrize(("function", "options", "message"), BAD)
def test_bad_arguments_are_named_before_any_work(function, options, message, monkeypatch):
    import patrolnav_mj.mujoco.rollout as simulator

    monkeypatch.setattr(simulator, "rollout", lambda *a, **k: pytest.fail("simulated"))
    start = time.monotonic()
    with pytest.raises(InputError) as caught:
        getattr(pn, function)("paper-fig1", **options)
    text = str(caught.value)
    assert text.startswith(message), text
    assert "\n" not in text and "--" not in text  # one line, no command-line flag
    assert time.monotonic() - start < 5


def test_good_values_of_the_same_kinds_pass():
    """Negative controls: an int, a numpy float and a tiny float are durations."""
    for duration in (1, np.float64(0.25), 0.01):
        result = pn.rollout("paper-fig1", duration=duration)
        assert result.t[-1] == pytest.approx(float(duration), abs=1e-9)
    run = pn.kinematic(CIRCLE, duration=np.float32(0.5), model="unicycle")
    assert run.t[-1] == pytest.approx(0.5)


def test_render_refuses_frames_beyond_the_memory_bound_before_simulating(monkeypatch):
    import patrolnav_mj.mujoco.rollout as simulator

    start = time.monotonic()
    monkeypatch.setattr(simulator, "rollout", lambda *a, **k: pytest.fail("simulated"))
    with pytest.raises(InputError, match=r"render\(duration=3000, fps=30, 640x480\): 90000 fra"):
        pn.render("paper-fig1", duration=3000)  # 77.2 GiB of frames
    assert time.monotonic() - start < 5
    monkeypatch.undo()
    # the bound is exact: 10 frames of 160x120 fit a 10-frame limit, 11 do not
    monkeypatch.setattr(api, "MAX_FRAME_BYTES", 10 * 160 * 120 * 3)
    with pytest.raises(InputError, match=r"11 frames would hold"):
        pn.render("paper-fig1", duration=1.0, fps=11, width=160, height=120)
    result = pn.rollout("paper-fig1", duration=1.0, record_states=True)
    frames = pn.render(result, fps=10, width=160, height=120)
    assert frames.nbytes == api.MAX_FRAME_BYTES
    with pytest.raises(InputError, match=r"11 frames would hold"):
        pn.render(result, fps=11, width=160, height=120)  # a recorded run: counted too
    with pytest.raises(InputError, match=r"render\(duration=...\): a rollout has its own"):
        pn.render(result, duration=0.5)
    with pytest.raises(InputError, match=r"render\(source\): .*record_states=True"):
        pn.render(pn.rollout("paper-fig1", duration=0.1))


def test_assert_safe_and_validate_refuse_what_they_cannot_read():
    for value in (None, "paper-fig1", 3):
        with pytest.raises(InputError, match=r"assert_safe\(result=.*\): expected a Rollout"):
            pn.assert_safe(value)
    with pytest.raises(InputError, match=r"assert_safe\(require_path='no'\)"):
        pn.assert_safe(pn.kinematic(CIRCLE, duration=5.0).metrics, require_path="no")
    with pytest.raises(InputError, match=r"keys must be strings, got 1 \(int\) at the top level"):
        pn.validate({1: 2})
    with pytest.raises(InputError, match=r"got 3 \(int\) at path"):
        pn.validate({"name": "x", "path": {3: 1}})
    deep: dict = {"name": "deep"}
    for _ in range(100):
        deep = {"x": deep}
    with pytest.raises(InputError, match=r"nested more than 32 levels"):
        pn.validate(deep)
    assert pn.validate(CIRCLE).scenario.name == "circle"  # negative control


# -- item 5: one set of accessors, JSON text, -q ----------------------------------------------


def test_a_kinematic_run_has_the_accessors_of_a_mujoco_result():
    run = pn.kinematic(CIRCLE, duration=5.0)
    assert run.positions is run.trajectory.positions and run.t is run.trajectory.t
    assert run.headings is run.trajectory.headings
    assert run.positions.shape == (len(run.t), 2)
    assert run.outcome == outcome(run.metrics) and run.outcome.ok
    result = pn.rollout("paper-fig1", duration=0.5)
    for name in ("t", "positions", "headings", "outcome", "metrics"):
        assert hasattr(result, name) and hasattr(run, name)
    # negative control: an unsafe run's verdict comes through the same accessor
    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    section = readme[readme.index("## Scenario files") :]
    start = section.index("```toml") + len("```toml")
    example = section[start : section.index("```", start)]  # collides under the paper's rule
    trapped = pn.kinematic(example, rule="rule14")
    assert trapped.outcome.name == outcome(trapped.metrics).name == "entered W_i"
    assert trapped.outcome.exit_status == 4


def test_metrics_give_a_dict_and_json_text_and_the_old_name_warns(tmp_path):
    metrics = pn.kinematic(CIRCLE, duration=5.0).metrics
    document = metrics.to_dict()
    assert isinstance(document, dict) and document["scenario"] == "circle"
    text = metrics.to_json_text()
    assert isinstance(text, str) and json.loads(text) == document
    with pytest.warns(DeprecationWarning, match=r"to_dict\(\).*to_json_text\(\)"):
        old = metrics.to_json()
    assert old == document
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        metrics.to_dict(), metrics.to_json_text()  # no warning for the new names
    # what `run --json` writes is that text (an independent run of the same scenario)
    scene = tmp_path / "circle.toml"
    scene.write_text('name = "circle"\nduration_s = 5.0\n[path]\nexpressions = ["x^2 + y^2 - 1"]\n'
                     "[start]\nx = 2.0\ny = 0.0\n")  # fmt: skip
    assert main(["run", str(scene), "--kinematic", "--json", str(tmp_path / "m.json"), "-q"]) == 0
    written = json.loads((tmp_path / "m.json").read_text())
    assert written == json.loads(pn.kinematic(scene).metrics.to_json_text())


def test_run_quiet_prints_only_a_failure(tmp_path):
    command = [sys.executable, "-m", "patrolnav_mj", "run", "paper-fig1", "--kinematic"]

    def run(*extra):
        return subprocess.run(
            [*command, *extra], capture_output=True, text=True, timeout=120, check=False
        )

    quiet, loud = run("-q"), run()
    assert quiet.returncode == loud.returncode == 0
    assert quiet.stdout == "" and quiet.stderr == ""
    assert "scenario paper-fig1 (kinematic)" in loud.stdout  # negative control
    failed = run("-q", "--duration", "0.5")  # too short to reach the path: exit 7
    assert failed.returncode == 7 and failed.stdout == ""
    assert failed.stderr.count("\n") == 1 and "path not reached" in failed.stderr


# -- item 15: the pytest marker checks its arguments ------------------------------------------

USER_SUITE = """
import pytest


@pytest.mark.patrolnav_scenario("paper-fig1", bogus=1)
def test_unknown(patrolnav_run):
    pass


@pytest.mark.patrolnav_scenario("paper-fig1", duration=-5, kinematic=True)
def test_negative_duration(patrolnav_run):
    pass


@pytest.mark.patrolnav_scenario("paper-fig1", kinematic="yes")
def test_kinematic_not_a_bool(patrolnav_run):
    pass


@pytest.mark.patrolnav_scenario("paper-fig1", model="unicycle")
def test_model_without_kinematic(patrolnav_run):
    pass


@pytest.mark.patrolnav_scenario("paper-fig1", "paper-fig2")
def test_two_scenarios(patrolnav_run):
    pass


@pytest.mark.patrolnav_scenario("paper-fig1", duration=8.0, kinematic=True, model="unicycle")
def test_good(patrolnav_run):
    assert patrolnav_run.metrics.reached_path
"""


def test_the_marker_names_its_bad_arguments(tmp_path):
    (tmp_path / "test_user.py").write_text(USER_SUITE)
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "test_user.py"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    out = done.stdout
    assert done.returncode == 1 and "1 passed, 5 errors" in out, out[-3000:]
    assert "unknown argument 'bogus' (allowed: duration, require_path" in out
    assert (
        "patrolnav_scenario('paper-fig1', duration=-5, kinematic=True): "
        "kinematic(duration=-5.0): duration must be in (0, 3600]"
    ) in out
    assert "kinematic must be True or False, got 'yes'" in out
    assert "model chooses the kinematic model: add kinematic=True" in out
    assert "takes one scenario" in out and "got 2 positional arguments" in out
    assert "TypeError" not in out and "path not reached" not in out
