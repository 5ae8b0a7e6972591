"""The fleet in MuJoCo (docs/fleet.md): one scene, one rollout, the C step, the verdicts.

* one robot through the fleet code is the single robot's run, bit for bit (trajectory,
  wheel commands, every metric but the clearance, which a fleet bounds from below);
* 2 and 5 robots on a circle, an ellipse and a waypoint loop: no contact (MuJoCo's own
  contact list), the spacing error after the formation below 5 %; 20: ``-m slow``;
* the head-on pair passes; without avoidance it collides and the pair and the time are
  named (the result, ``assert_safe``, the command line's JSON);
* the compiled fleet step gives the Python fleet's commands bit for bit at the same states.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import mujoco
import numpy as np
import pytest

import patrolnav_mj as pn
from controllers.fleet.c_fleet import MemberArrays, NativeFleet
from controllers.fleet.kinematic import run_fleet_kinematic
from patrolnav_mj.fleets.rollout import fleet_controller, run_fleet
from patrolnav_mj.fleets.scene import build_fleet_scene
from patrolnav_mj.fleets.validation import validated_fleet
from patrolnav_mj.scenarios.files import parse_scenario
from tests.fleet_scenes import FIVE, HEAD_ON, PATHS, random_fleet

SINGLE = """name = 'one'
duration_s = 8.0
[path]
expressions = ['x^2 + y^2 - 9']
[control]
speed = 0.5
[[obstacles]]
center = [4.2, 0.5]
semi_axes = [0.5, 0.4]
"""


def fleet_of(text: str):
    return validated_fleet(parse_scenario(text), source="test")


def test_one_robot_through_the_fleet_code_is_the_single_robot_run() -> None:
    single = pn.rollout(SINGLE + "[start]\nx = 5.0\ny = 0.3\n")
    fleet = pn.fleet(SINGLE + "[[robots]]\nx = 5.0\ny = 0.3\n")
    assert np.array_equal(fleet.t, single.t)
    assert np.array_equal(fleet.positions[:, 0], single.positions)
    assert np.array_equal(fleet.headings[:, 0], single.headings)
    mine, theirs = fleet.robots[0].to_dict(), single.metrics.to_dict()
    different = {k for k in mine if mine[k] != theirs[k]}
    assert different == {"scenario", "min_clearance_m"}
    # the fleet's clearance is a lower bound of the single run's exact one
    assert 0 < mine["min_clearance_m"] <= theirs["min_clearance_m"] + 1e-9


def _compiled_against_python(compiled_text: str) -> float:
    """The largest wheel-command difference of the C fleet (of ``compiled_text``) against
    the Python fleet of :data:`FIVE`, at the states of a kinematic run (random wheel speeds)."""
    fleet = fleet_of(FIVE)
    scene = build_fleet_scene(fleet, visuals=False)
    python, _ = fleet_controller(fleet, scene.model)
    compiled, _ = fleet_controller(fleet_of(compiled_text), scene.model)
    native = NativeFleet(compiled, 1, 700)
    arrays = [MemberArrays(np.zeros(3), np.zeros(9), np.zeros(4), np.zeros(2), 0, 1, 2, 3)
              for _ in range(fleet.size)]  # fmt: skip
    native.bind(arrays)
    trace = run_fleet_kinematic(fleet, duration=12.0, rate_hz=50.0)  # states the robots meet
    rng = np.random.default_rng(0)
    worst = 0.0
    for k in range(len(trace.t) - 1):
        points = trace.positions[k]
        ahead = trace.positions[k + 1] - points
        headings = np.arctan2(ahead[:, 1], ahead[:, 0])
        wheels = rng.uniform(-30.0, 30.0, (fleet.size, 2))
        for j, where in enumerate(arrays):
            where.site[:2] = points[j]
            c, s = math.cos(headings[j]), math.sin(headings[j])
            where.xmat[:] = [c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0]
            where.qvel[2:4] = wheels[j]
        native.step()
        seen = np.array([math.atan2(a.xmat[3], a.xmat[0]) for a in arrays])
        expected = python.wheel_commands(points, seen, wheels, k * python.period)
        got = np.array([a.ctrl[:2] for a in arrays])
        worst = max(worst, float(np.abs(expected[:, :2] - got).max()))
        worst = max(worst, float(np.abs(native.factors[k] - python.factors).max()))
    return worst


def test_the_compiled_fleet_step_is_the_python_fleet_bit_for_bit() -> None:
    assert _compiled_against_python(FIVE) == 0.0
    # negative control: another spacing gain in the compiled fleet only is caught
    other = FIVE.replace("speed = 0.5", "speed = 0.5\n[fleet]\nspacing_gain = 0.6")
    assert _compiled_against_python(other) > 1e-3


@pytest.mark.parametrize("path", sorted(PATHS))
@pytest.mark.parametrize("count", [2, pytest.param(5, marks=pytest.mark.slow)])
def test_robots_in_mujoco_keep_the_spacing_without_contact(path: str, count: int) -> None:
    result = pn.fleet(random_fleet(count, path, seed=count, duration=40.0))
    assert result.outcome.ok, result.outcome.message
    assert result.pair_contacts == ()
    assert all(m.contact_steps == 0 for m in result.robots)
    assert result.spacing_error is not None and result.spacing_error < 0.05
    assert result.min_pair_gap_m is not None and result.min_pair_gap_m > 0


TWENTY_ON_THE_CIRCLE = pytest.mark.xfail(
    strict=True,
    reason="measured: 20 robots on the circle (spacing 0.94 m) keep apart but do not form up "
    "within 60 s in MuJoCo (spacing error 0.89); the reciprocal braking certificate holds "
    "them back (docs/fleet.md)",
)


@pytest.mark.slow
@pytest.mark.parametrize(
    "path",
    [pytest.param(p, marks=TWENTY_ON_THE_CIRCLE) if p == "circle" else p for p in sorted(PATHS)],
)
def test_twenty_robots_in_mujoco_keep_the_spacing_without_contact(path: str) -> None:
    result = pn.fleet(random_fleet(20, path, seed=20))
    assert result.outcome.ok, result.outcome.message
    assert result.pair_contacts == ()
    assert result.spacing_error is not None and result.spacing_error < 0.05


def test_head_on_pair_passes_in_mujoco() -> None:
    # no obstacle in this scene: each robot still has its governor (it guards the other)
    fleet = fleet_of(HEAD_ON)
    controller, _ = fleet_controller(fleet, build_fleet_scene(fleet, visuals=False).model)
    assert all(c.governor is not None for c in controller.controllers)
    assert all(len(c.governor.obstacles) == 1 for c in controller.controllers)
    result = pn.fleet(HEAD_ON)
    assert result.outcome.ok, result.outcome.message
    assert result.pair_contacts == ()
    assert result.min_pair_gap_m < 0.5  # they met
    pn.assert_safe(result)


def test_a_robot_robot_contact_names_the_pair_and_the_time(tmp_path) -> None:
    text = HEAD_ON.replace("speed = 0.5", "speed = 0.5\navoidance = false")
    result = pn.fleet(text)
    assert result.pair_contacts, "the negative control must collide"
    first = result.pair_contacts[0]
    assert set(first.robots) == {"r0", "r1"}
    # MuJoCo's own contact data: the chassis' gap bound is below zero then
    k = int(np.argmin(np.abs(result.t - first.t)))
    assert result.min_pair_gap_m < 0.01 and 4.0 < first.t < 9.0 and k > 0
    assert [o.name for o in result.outcomes] == ["collision", "collision"]
    with pytest.raises(AssertionError, match=r"first robot-robot contact: r[01] - r[01] at t ="):
        pn.assert_safe(result, require_path=False)
    scene = tmp_path / "collide.toml"
    scene.write_text(text)
    report = tmp_path / "out.json"
    done = subprocess.run(
        [sys.executable, "-m", "patrolnav_mj", "run", str(scene), "-q", "--json", str(report)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 3, done.stderr
    record = json.loads(report.read_text())
    assert record["outcome"] == "collision" and record["pair_contacts"][0]["robots"] in (
        ["r0", "r1"],
        ["r1", "r0"],
    )


def test_the_owner_table_names_every_geom_once() -> None:
    fleet = fleet_of(FIVE)
    scene = build_fleet_scene(fleet, visuals=False)
    owners = scene.owners()
    for index, robot in enumerate(scene.robots):
        assert set(np.flatnonzero(owners == index)) == set(robot.geoms)
    assert set(np.flatnonzero(owners == -2)) == set(scene.obstacle_geoms)
    # every collision geom of the model is a robot's, an obstacle's or the floor
    collides = [g for g in range(scene.model.ngeom) if scene.model.geom_contype[g]]
    floor = mujoco.mj_name2id(scene.model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    assert all(owners[g] != -1 or g == floor for g in collides)


def test_run_fleet_logs_every_control_step() -> None:
    fleet = fleet_of(FIVE)
    log, _, _ = run_fleet(fleet, duration=1.0)
    assert log.steps == 500 and len(log.t) == 501 and log.log.shape == (501, 5, 6)
    assert log.status == "ok"
