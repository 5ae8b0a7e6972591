"""The pytest plugin takes a fleet file and names the pair that touched (docs/fleet.md).

A user's test file, run by pytest in a fresh process, marks a test with a fleet scenario
(``[[robots]]``) and uses the ``patrolnav`` fixture's ``fleet``. The head-on pair passes;
the negative control, the same file with ``avoidance = false``, fails both tests with the
plugin's message naming the pair and the time of the first robot-robot contact.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tests.fleet_scenes import HEAD_ON

USER_TESTS = """
import pytest


@pytest.mark.patrolnav_scenario("fleet.toml", duration=12.0, require_path=False)
def test_my_fleet_never_touches(patrolnav_run):
    assert len(patrolnav_run.names) == 2


def test_with_the_fixture(patrolnav):
    result = patrolnav.fleet("fleet.toml", duration=12.0)
    patrolnav.assert_safe(result, require_path=False)
"""


def _run(tmp_path: Path, text: str) -> subprocess.CompletedProcess[str]:
    (tmp_path / "fleet.toml").write_text(text)
    test_file = tmp_path / "test_my_fleet.py"
    test_file.write_text(USER_TESTS)
    return subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(test_file)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
    )


@pytest.mark.slow
def test_the_plugin_runs_a_fleet(tmp_path: Path) -> None:
    process = _run(tmp_path, HEAD_ON)
    assert process.returncode == 0, process.stdout + process.stderr
    assert "2 passed" in process.stdout


def test_the_plugin_names_the_pair_that_touched(tmp_path: Path) -> None:
    process = _run(tmp_path, HEAD_ON.replace("speed = 0.5", "speed = 0.5\navoidance = false"))
    assert process.returncode == 1, process.stdout + process.stderr
    assert "2 failed" in process.stdout
    assert "first robot-robot contact: r" in process.stdout and " at t = " in process.stdout
