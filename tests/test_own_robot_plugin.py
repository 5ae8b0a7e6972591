"""The pytest plugin takes a user's own robot (issue 25, item 3).

A user's test file, run by pytest in a fresh process, uses the marker and the
``patrolnav`` fixture on a scenario whose ``[robot] mjcf`` names a robot written
independently of ours (``tests/robots/backwards.xml``). Under the robust rule both
tests pass; the negative control, the same file under rule (14) alone, fails both
with the plugin's readable message (the robot's own geom touches W1).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

ROBOTS = Path(__file__).resolve().parent / "robots"

SCENE = """
name = "own-robot"
duration_s = 20.0
[path]
expressions = ["x^2/4 + y^2 - 1"]
[[obstacles]]
name = "W1"
w = "0.5*(x-3.5)^2 + 0.25*y^2 - 1"
[[obstacles]]
name = "crate"
center = [-0.5, 2.4]
semi_axes = [0.6, 0.3]
angle_deg = 30.0
space = "physical"
[start]
x = 5.0
y = 0.0
theta_deg = 180.0
[control]
rule = "{rule}"
[robot]
mjcf = "backwards.xml"
"""

USER_TESTS = """
import pytest


@pytest.mark.patrolnav_scenario("scene.toml")
def test_my_robot_never_touches_anything(patrolnav_run):
    assert patrolnav_run.metrics.reached_path


def test_with_the_fixture(patrolnav):
    result = patrolnav.rollout("scene.toml", duration=8.0)
    patrolnav.assert_safe(result, require_path=False)
"""


def _run_user_suite(tmp_path: Path, rule: str) -> subprocess.CompletedProcess[str]:
    shutil.copy(ROBOTS / "backwards.xml", tmp_path / "backwards.xml")
    (tmp_path / "scene.toml").write_text(SCENE.format(rule=rule))
    test_file = tmp_path / "test_my_robot.py"
    test_file.write_text(USER_TESTS)
    return subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(test_file)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_the_plugin_runs_an_own_robot_scene(tmp_path):
    process = _run_user_suite(tmp_path, "robust")
    assert process.returncode == 0, process.stdout + process.stderr
    assert "2 passed" in process.stdout


def test_the_plugin_fails_readably_when_the_own_robot_touches(tmp_path):
    """Negative control: rule (14) alone drives this robot into W1."""
    process = _run_user_suite(tmp_path, "paper")
    assert process.returncode == 1, process.stdout + process.stderr
    assert "2 failed" in process.stdout
    assert "is not safe: collision at t = " in process.stdout and "obstacle_W1" in process.stdout
