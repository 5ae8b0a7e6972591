"""The one scenario schema (issue 24, item 3): every key written once, everything derived.

The README's key table, the range checks of ``validate``, the exclusive forms and the
sweep axes all come from the field metadata of :mod:`controllers.scenario.config`;
these tests compare each with the schema and show that a drift is caught.
"""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import pytest

from controllers.geometry.motions import KINDS, MOTION_KEYS
from controllers.scenario import config
from controllers.scenario.schema import (
    ALTERNATIVES,
    SCHEMA,
    Key,
    axis_keys,
    key_of,
    markdown_table,
    range_problems,
    rows,
)
from controllers.support.errors import InputError
from patrolnav_mj.scenarios.files import parse_scenario
from patrolnav_mj.scenarios.render_settings import CAMERA_CHOICES, FPS_RANGE, SIZE_RANGE
from patrolnav_mj.sweeps.spec_types import AXIS_KEYS

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = (
    config.Scenario,
    config.PathConfig,
    config.ObstacleConfig,
    config.MotionConfig,
    config.StartConfig,
    config.FleetRobotConfig,
    config.FleetConfig,
    config.ControlConfig,
    config.RobotConfig,
    config.RenderConfig,
)
SECTIONS = {"path", "obstacles", "start", "control", "robot", "render", "robots", "fleet"}


def readme_table(text: str) -> str:
    """The generated block of the README (between its two markers)."""
    match = re.search(
        r"<!-- schema table: begin -->\n(.*?)\n<!-- schema table: end -->", text, re.S
    )
    assert match, "the README has no schema table"
    return match.group(1)


def undocumented(config_type: type) -> list[str]:
    """Fields of ``config_type`` that are keys of a file but have no schema entry."""
    return [
        f.name
        for f in dataclasses.fields(config_type)
        if SCHEMA not in f.metadata and f.name not in SECTIONS
    ]


def test_the_readme_table_is_the_schema() -> None:
    table = readme_table((ROOT / "README.md").read_text())
    assert table == markdown_table(), "paste `python -m controllers.scenario.schema` into it"


def test_a_drifted_readme_table_is_caught() -> None:
    text = (ROOT / "README.md").read_text()
    drifted = text.replace("| `control.u_p` | number |", "| `control.u_p` | integer |")
    assert drifted != text and readme_table(drifted) != markdown_table()


def test_every_key_of_a_file_has_its_schema_entry() -> None:
    for config_type in CONFIGS:
        assert undocumented(config_type) == [], config_type.__name__
    documented = {row.name for row in rows()}
    assert len(documented) == len(rows())  # one row per key
    assert "control.safety_buffer" in documented and "obstacles[].motion.kind" in documented


def test_a_key_without_a_schema_entry_is_caught() -> None:
    @dataclasses.dataclass(frozen=True)
    class Drifted:
        documented: float = dataclasses.field(default=1.0, metadata={SCHEMA: Key("help")})
        forgotten: float = 2.0

    assert undocumented(Drifted) == ["forgotten"]


def _range_keys() -> list[tuple[type, str, Key]]:
    found = []
    for config_type in (
        config.Scenario,
        config.StartConfig,
        config.ControlConfig,
        config.RobotConfig,
    ):
        for item in dataclasses.fields(config_type):
            spec = item.metadata.get(SCHEMA)
            ranged = spec is not None and (spec.low is not None or spec.high is not None)
            if ranged and not spec.checked_by:
                found.append((config_type, item.name, spec))
    return found


def _instance(config_type: type) -> object:
    return config_type(name="x") if config_type is config.Scenario else config_type()


@pytest.mark.parametrize(("config_type", "name", "spec"), _range_keys(), ids=lambda v: str(v)[:30])
def test_each_range_is_checked_at_its_ends(config_type: type, name: str, spec: Key) -> None:
    """Inside the range (at a closed end, just inside an open one): no problem; just outside
    each end: one problem naming the key. The values are computed from the bounds here."""
    base = _instance(config_type)
    assert list(range_problems(base, "")) == []  # the defaults are in range
    inside, outside = [], []
    for end, is_open, step in ((spec.low, spec.low_open, -1.0), (spec.high, spec.high_open, 1.0)):
        if end is None:
            continue
        nudge = max(abs(end), 1.0) * 1e-9
        inside.append(end - step * nudge if is_open else end)
        if not (spec.magnitude and step < 0 and end == 0 and not is_open):  # |v| >= 0 always
            outside.append(end if is_open else end + step * nudge)
        if spec.magnitude and end > 0:
            outside.append(-(end + nudge))
    outside.append(math.inf)
    for value in inside:
        if spec.magnitude and value == 0 and spec.low_open:
            continue
        assert list(range_problems(dataclasses.replace(base, **{name: value}), "")) == [], value
    for value in outside:
        problems = list(range_problems(dataclasses.replace(base, **{name: value}), "k."))
        assert len(problems) == 1 and problems[0].startswith(f"k.{name}: "), (value, problems)


@pytest.mark.parametrize(
    ("section", "text", "message"),
    [
        ("", "duration_s = 4000.0\n", "duration_s: must be in (0, 3600], got 4000.0"),
        ("[control]", "speed = -2000.0", "control.speed: must satisfy 0 < |speed| <= 1000, got"),
        ("[control]", "speed_limit = 0.0", "control.speed_limit: must be > 0, got 0.0"),
        ("[start]", "x = 2e4", "start.x: must satisfy |x| <= 10000, got 20000.0"),
        ("[robot]", "margin = 1.5", "robot.margin: must be in [0, 1], got 1.5"),
        (
            "[robot]",
            "max_wheel_speed = 2000.0",
            "robot.max_wheel_speed: out of range, got 2000.0 (the MuJoCo model is simulated for "
            "1 to 1000 rad/s)",
        ),
    ],
)
def test_validate_refuses_with_the_schema_message(section: str, text: str, message: str) -> None:
    from patrolnav_mj.scenarios.validation import validated_problem

    document = 'name = "s"\n[path]\nexpressions = ["x^2 + y^2 - 4"]\n'
    document = (text + document) if not section else document + f"{section}\n{text}\n"
    with pytest.raises(InputError) as caught:
        validated_problem(parse_scenario(document))
    assert message in str(caught.value)


def test_the_derived_constants_are_the_schema() -> None:
    render = config.RenderConfig
    assert SIZE_RANGE == (key_of(render, "width").low, key_of(render, "width").high) == (16, 4096)
    assert FPS_RANGE == (1, 120)
    assert CAMERA_CHOICES == ("overview", "chase", "follow")
    assert key_of(config.RobotConfig, "offset").bounds == (0.01, 1.0)
    assert key_of(config.MotionConfig, "kind").choices == KINDS == tuple(MOTION_KEYS)


def test_the_sweep_axes_are_the_schema_axes() -> None:
    scenario_axes = {
        k: v for k, v in AXIS_KEYS.items() if k not in ("start.radius", "start.bearing_deg")
    }
    assert scenario_axes == axis_keys()
    named = {row.name for row in rows()}
    assert set(scenario_axes) <= named
    assert axis_keys()["control.rule"] == "rule" and "render.width" not in axis_keys()


def test_the_exclusive_forms_are_the_schema_alternatives() -> None:
    text = 'name = "s"\n[path]\nexpressions = ["x^2 + y^2 - 4"]\n'
    text += "waypoints = [[1, 0], [0, 1], [-1, 0], [0, -1]]\n"
    with pytest.raises(InputError, match="give one of " + ", ".join(ALTERNATIVES["path"])):
        parse_scenario(text)
    both = (
        'name = "s"\n[path]\nexpressions = ["x^2 + y^2 - 4"]\n[control]\nu_p = 2.0\nspeed = 1.0\n'
    )
    with pytest.raises(InputError, match=r"give u_p .* or speed"):
        parse_scenario(both)
