"""Sweeps over moving obstacles (issue 26): obstacle speed and count as axes, the closest approach.

``[obstacles] speed`` moves each generated obstacle at constant velocity (towards the
origin unless ``heading_deg`` says otherwise); a sweep with moving obstacles has three
more columns, the closest approach to any moving ``W_i``, when and to which; a static
sweep's rows keep their columns.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

import patrolnav_mj as pn
from controllers.support.errors import InputError
from patrolnav_mj.scenarios.files import parse_scenario
from patrolnav_mj.sweeps.expand import expand
from patrolnav_mj.sweeps.spec import load_spec
from patrolnav_mj.sweeps.sweep import run_sweep
from patrolnav_mj.sweeps.table import read_rows
from patrolnav_mj.sweeps.table_schema import MOVING_COLUMNS, columns

BASE = """name = "moving-base"
duration_s = 6.0
[path]
expressions = ["x^2 + y^2 - 4"]
[start]
x = 2.6
y = 0.0
[control]
speed = 1.0
safety_buffer = 0.08
[robot]
offset = 0.15
"""

SPEC = """name = "moving-sweep"
base = "base.toml"
mode = "kinematic"
seed = 4
[obstacles]
count = [1, 2]
speed = [0.0, 0.2]
semi_major = 0.3
semi_minor = 0.2
distance = {{ uniform = [3.2, 3.6] }}
space = "physical"
{extra}
"""


def _spec(folder: Path, extra: str = "") -> Path:
    (folder / "base.toml").write_text(BASE)
    path = folder / "spec.toml"
    path.write_text(SPEC.format(extra=extra))
    return path


def test_speed_moves_each_generated_obstacle_towards_the_origin(tmp_path: Path) -> None:
    plan = expand(load_spec(_spec(tmp_path)))
    speeds = set()
    for index in range(plan.total):
        run = plan.run(index)
        assert run.scenario is not None, run.error
        speed = run.params["obstacles.speed"]
        speeds.add(speed)
        assert len(run.scenario.obstacles) == run.params["obstacles.count"]
        for obstacle in run.scenario.obstacles:
            if speed == 0.0:
                assert obstacle.motion is None
                continue
            assert obstacle.motion is not None and obstacle.motion.kind == "linear"
            assert obstacle.center is not None and obstacle.motion.velocity is not None
            cx, cy = obstacle.center
            vx, vy = obstacle.motion.velocity
            assert math.hypot(vx, vy) == pytest.approx(speed, abs=1e-6)
            # towards the origin: the velocity is -speed times the unit centre
            norm = math.hypot(cx, cy)
            assert (vx, vy) == pytest.approx((-speed * cx / norm, -speed * cy / norm), abs=1e-6)
    assert speeds == {0.0, 0.2}


def test_heading_deg_sets_the_direction(tmp_path: Path) -> None:
    plan = expand(load_spec(_spec(tmp_path, "heading_deg = 90.0")))
    run = next(plan.run(i) for i in range(plan.total) if plan.run(i).params["obstacles.speed"])
    assert run.scenario is not None
    motion = run.scenario.obstacles[0].motion
    assert motion is not None and motion.velocity == pytest.approx((0.0, 0.2), abs=1e-6)


def test_the_rows_hold_the_closest_approach_of_each_run(tmp_path: Path) -> None:
    """Each row's closest approach is the one ``run --kinematic`` of its own scenario file
    reports (a second run of the row's ``scenario_toml``); null where nothing moves."""
    report = run_sweep(_spec(tmp_path), tmp_path / "out", workers=1, progress=False)
    rows = read_rows(report.folder).to_pylist()
    assert len(rows) == 4
    for row in rows:
        if row["param.obstacles.speed"] == 0.0:
            assert row["closest_approach_m"] is None and row["closest_approach_obstacle"] is None
            continue
        scenario = parse_scenario(row["scenario_toml"])
        approaches = pn.kinematic(scenario).metrics.to_dict()["closest_approach"]
        assert isinstance(approaches, list) and approaches
        nearest = min(approaches, key=lambda a: float(a["distance_m"]))
        assert row["closest_approach_m"] == nearest["distance_m"]
        assert row["closest_approach_t"] == nearest["t_s"]
        assert row["closest_approach_obstacle"] == nearest["obstacle"]
        assert row["closest_approach_m"] > 0.0  # outside every W_i(t)


def test_a_static_sweep_has_no_moving_columns(tmp_path: Path) -> None:
    moving = expand(load_spec(_spec(tmp_path)))
    static_spec = _spec(tmp_path)
    static_spec.write_text(SPEC.format(extra="").replace("speed = [0.0, 0.2]\n", ""))
    static = expand(load_spec(static_spec))
    names = [name for name, _ in MOVING_COLUMNS]
    assert all(name in [c for c, _ in columns(moving)] for name in names)
    assert not any(name in [c for c, _ in columns(static)] for name in names)


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("speed = -0.1", "obstacles.speed: must be in [0, 100] m/s"),
        ("speed = { uniform = [-1.0, 0.5] }", "obstacles.speed must stay in [0, 100] m/s"),
        ("speed = { normal = [0.3, 0.1] }", "obstacles.speed must stay >= 0"),
    ],
)
def test_a_bad_speed_is_one_line_naming_the_key(tmp_path: Path, line: str, message: str) -> None:
    path = _spec(tmp_path)
    path.write_text(SPEC.format(extra="").replace("speed = [0.0, 0.2]", line))
    with pytest.raises(InputError, match=message.replace("[", r"\[").replace("]", r"\]")):
        load_spec(path)
