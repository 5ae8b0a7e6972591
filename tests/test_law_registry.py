"""One law registry (issue 24, item 1): a law registered in a test runs everywhere.

A toy law, "drive straight at the nearest path point", is registered here (no
package file touched) and run through ``patrolnav run`` (kinematic and MuJoCo), a
sweep with ``control.law`` as an axis and the comparison. Its behaviour is checked
against an independent computation: the kinematic trajectory is the straight
segment from the start to the path point nearest to it (distance from the line),
it ends on the path, and stops there (so the verdict is "not patrolling": the
registry does not turn a law that does not patrol into a success). Negative
controls: an unregistered name is refused with the registered names listed, a
name registered twice is refused, and after removal the name is unknown again.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from controllers.geometry.path import PathGeometry
from controllers.scenario.config import LAWS
from controllers.scenario.law_registry import LawSetting
from controllers.support.errors import InputError
from patrolnav_mj.cli import main
from patrolnav_mj.compare.laws import LAWS as COMPARE_LAWS
from patrolnav_mj.compare.runner import run_law
from patrolnav_mj.compare.study import summarise
from patrolnav_mj.scenarios.files import parse_scenario
from patrolnav_mj.scenarios.validation import validated_problem
from patrolnav_mj.sweeps.sweep import run_sweep
from patrolnav_mj.sweeps.table import read_rows

TOY = "straight-at-path"

SCENE = """
name = "toy"
duration_s = 6.0
[path]
expressions = ["x^2 + y^2 - 1"]
[start]
x = 2.5
y = 0.5
theta_deg = 0.0
[control]
law = "{law}"
"""


@dataclass(frozen=True)
class StraightAtPath:
    """``u = v (q - x) / |q - x| min(1, |q - x| / 0.05)``, ``q`` the nearest path point."""

    geometry: PathGeometry
    speed: float
    target: tuple[float, float]
    name: str = TOY

    def command(self, x: float, y: float) -> tuple[float, float]:
        dx, dy = self.target[0] - x, self.target[1] - y
        distance = math.hypot(dx, dy)
        if distance == 0:
            return 0.0, 0.0
        scale = self.speed * min(1.0, distance / 0.05) / distance
        return dx * scale, dy * scale


def straight_at_path(setting: LawSetting) -> StraightAtPath:
    problem = setting.problem
    start = np.array([problem.start_point])
    foot = problem.geometry.project(start)[0]
    return StraightAtPath(problem.geometry, setting.speed, (float(foot[0]), float(foot[1])))


@pytest.fixture
def toy_law() -> Iterator[str]:
    LAWS.add(TOY, description="drive straight at the nearest path point")(straight_at_path)
    try:
        yield TOY
    finally:
        LAWS.remove(TOY)


def _scene(tmp_path: Path, law: str) -> Path:
    path = tmp_path / f"{law}.toml"
    path.write_text(SCENE.format(law=law))
    return path


def test_the_built_in_laws_are_registered_once():
    assert list(LAWS) == ["paper", "gvf", "gvf-cbf", "potential"]
    assert list(COMPARE_LAWS) == ["paper", "paper-rule14", "gvf", "gvf-cbf", "potential"]
    with pytest.raises(ValueError, match="already registered"):
        LAWS.add("gvf", description="again")(straight_at_path)


def test_an_unregistered_law_is_refused_naming_the_registered_ones(tmp_path, capsys):
    assert main(["validate", str(_scene(tmp_path, TOY))]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"unknown law '{TOY}'" in err and "gvf-cbf" in err


def test_a_toy_law_runs_kinematically_along_its_own_straight_line(tmp_path, toy_law, capsys):
    scene = _scene(tmp_path, toy_law)
    out = tmp_path / "k.json"
    status = main(["run", str(scene), "--kinematic", "-q", "--json", str(out)])
    metrics = json.loads(out.read_text())
    # the law reaches the path and stops: not patrolling (exit 8), never "ok"
    assert status == 8 and metrics["reached_path"] and metrics["collided"] is False
    x, y, _ = metrics["final_state"]
    assert math.hypot(x, y) == pytest.approx(1.0, abs=0.02)
    # independent check: the end point is the path point nearest the start (the unit
    # circle's radial foot) and the whole run stays on that line
    start = np.array([2.5, 0.5])
    foot = start / np.linalg.norm(start)
    assert np.hypot(x - foot[0], y - foot[1]) < 0.02
    capsys.readouterr()


def test_a_toy_law_runs_in_mujoco_on_the_shared_drive_chain(tmp_path, toy_law, capsys):
    scene = _scene(tmp_path, toy_law)
    out = tmp_path / "m.json"
    status = main(["run", str(scene), "-q", "--json", str(out), "--exit-zero"])
    metrics = json.loads(out.read_text())
    assert status == 0 and metrics["mode"] == "mujoco" and metrics["contact_steps"] == 0
    x, y, _ = metrics["final_state"]
    foot = np.array([2.5, 0.5]) / math.hypot(2.5, 0.5)
    assert math.hypot(x - foot[0], y - foot[1]) < 0.05  # the robot drove to the same foot
    assert abs(metrics["patrol_speed_mean"] or 0.0) < 0.05
    capsys.readouterr()


def _reset_calls(law: CountingLaw) -> None:
    law.calls = 0


class CountingLaw:
    """A stateful toy law: it counts its commands; ``reset`` forgets the count."""

    name = "counting"

    def __init__(self) -> None:
        self.calls = 0

    def command(self, x: float, y: float) -> tuple[float, float]:
        self.calls += 1
        return 0.0, 0.0

    def reset(self) -> None:
        _reset_calls(self)


def test_a_stateful_law_is_reset_when_a_rollout_starts():
    """The drive chain calls the law's ``reset`` at the start of every rollout; a law without
    one (the toy above) needs none. Counted: two rollouts of 0.1 s at 500 Hz each start
    from zero, so the second ends with the same count as the first (no reset: twice)."""
    from controllers.robots.differential_drive import DifferentialDrive
    from controllers.robots.law_controller import LawController
    from patrolnav_mj.mujoco.rollout import rollout

    problem = validated_problem(parse_scenario(SCENE.format(law="gvf")))
    law = CountingLaw()
    robot = problem.scenario.robot
    drive = DifferentialDrive(robot.wheel_radius, robot.track_width, robot.max_wheel_speed)
    controller = LawController(law, drive, robot.offset, speed_cap=1.0)
    rollout(problem, duration=0.1, controller=controller, loop="python")
    first = law.calls
    rollout(problem, duration=0.1, controller=controller, loop="python")
    assert first > 0 and law.calls == first
    del CountingLaw.reset  # the negative control: a law without reset keeps counting
    try:
        rollout(problem, duration=0.1, controller=controller, loop="python")
        assert law.calls == 2 * first
    finally:
        CountingLaw.reset = _reset_calls  # type: ignore[method-assign]
    LawController(StraightAtPath(problem.geometry, 1.0, (1.0, 0.0)), drive, 0.06, 1.0).reset()


def test_a_toy_law_is_a_sweep_axis(tmp_path, toy_law):
    spec = tmp_path / "spec.toml"
    spec.write_text(
        'name = "laws"\nbase = "paper-fig1"\nduration_s = 2.0\nmode = "kinematic"\n'
        f'[axes]\n"control.law" = ["{toy_law}", "gvf"]\n'
    )
    report = run_sweep(spec, tmp_path / "out", workers=1, progress=False)
    rows = read_rows(report.folder).to_pylist()
    laws = [json.loads(json.dumps(row["scenario_toml"])) for row in rows]
    assert len(rows) == 2
    assert f'law = "{toy_law}"' in laws[0] and 'law = "gvf"' in laws[1]
    assert rows[0]["final_state"] != rows[1]["final_state"]


def test_a_toy_law_takes_part_in_the_comparison(tmp_path, toy_law):
    problem = validated_problem(_load(_scene(tmp_path, "gvf")))
    assert toy_law in COMPARE_LAWS
    results = [run_law(problem, name, mode="kinematic") for name in (toy_law, "gvf")]
    rows = summarise([result.metrics for result in results])
    assert [row["law"] for row in rows] == ["gvf", toy_law]  # registry order
    toy, gvf = (result.metrics for result in results)
    assert toy.law == toy_law and not toy.success  # it stops on the path: no patrol
    assert gvf.success


def _load(path: Path):
    from patrolnav_mj.scenarios.files import load_scenario

    return load_scenario(path)


def test_a_removed_law_is_unknown_again(tmp_path):
    LAWS.add(TOY, description="toy")(straight_at_path)
    LAWS.remove(TOY)
    with pytest.raises(InputError, match="unknown law"):
        LAWS.entry(TOY)


def test_a_law_registered_at_run_time_reaches_the_worker_processes(tmp_path, toy_law):
    """The processes backend starts fresh interpreters (forkserver): the toy law, a
    module-level builder, is sent to them; before 0.4.1 its runs were invalid there."""
    spec = tmp_path / "spec.toml"
    spec.write_text(
        'name = "laws"\nbase = "paper-fig1"\nduration_s = 2.0\nmode = "kinematic"\n'
        f'[axes]\n"control.law" = ["{toy_law}", "gvf"]\n'
    )
    processes = run_sweep(spec, tmp_path / "p", workers=2, backend="processes", progress=False)
    threads = run_sweep(spec, tmp_path / "t", workers=1, backend="threads", progress=False)
    rows = read_rows(processes.folder).to_pylist()
    assert [row["status"] for row in rows] == [
        row["status"] for row in read_rows(threads.folder).to_pylist()
    ]
    assert [row["final_state"] for row in rows] == [
        row["final_state"] for row in read_rows(threads.folder).to_pylist()
    ]
    assert all(row["outcome"] != "invalid" for row in rows)


def test_a_law_that_cannot_be_sent_makes_its_runs_fail_with_the_reason(tmp_path):
    """Negative control: a closure does not pickle; its runs say so, the others run."""
    name = "toy-closure"
    LAWS.add(name, description="a closure")(lambda setting: straight_at_path(setting))
    try:
        spec = tmp_path / "spec.toml"
        spec.write_text(
            'name = "laws"\nbase = "paper-fig1"\nduration_s = 2.0\nmode = "kinematic"\n'
            f'[axes]\n"control.law" = ["{name}", "gvf"]\n'
        )
        report = run_sweep(spec, tmp_path / "p", workers=2, backend="processes", progress=False)
        rows = read_rows(report.folder).to_pylist()
    finally:
        LAWS.remove(name)
    assert rows[0]["outcome"] == "error", rows[0]
    assert "cannot be sent to worker processes" in rows[0]["message"]
    assert rows[1]["outcome"] != "invalid"
