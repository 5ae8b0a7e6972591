"""Scenarios written back as canonical TOML, which reads back to an equal config.

:func:`dump_scenario` writes every section's set keys in a fixed order, leaving out
what reading fills in again (a ``[robot]`` with ``mjcf``: the sizes read from it) and
the keys a given form supersedes (``waypoints`` or ``radius_fourier`` for the
expressions, ``speed`` for ``u_p``). Used by ``patrolnav scenarios --export`` and the
sweeps; re-exported by :mod:`patrolnav_mj.scenarios.files`.
"""

from __future__ import annotations

import dataclasses
import json
from typing import Any

from controllers.scenario.config import ControlConfig, PathConfig, RobotConfig, Scenario


def dump_scenario(scenario: Scenario) -> str:
    """Canonical TOML for a scenario; :func:`parse_scenario` reads it back to an equal config."""
    lines = [f"name = {_toml(scenario.name)}"]
    if scenario.description:
        lines.append(f"description = {_toml(scenario.description)}")
    lines.append(f"duration_s = {_toml(scenario.duration_s)}")
    for section in ("path", "start", "control", "robot", "render"):
        lines += ["", f"[{section}]", *_table_lines(getattr(scenario, section))]
    for obstacle in scenario.obstacles:
        lines += ["", "[[obstacles]]", *_table_lines(obstacle)]
    return "\n".join(lines) + "\n"


def _table_lines(config: Any) -> list[str]:
    lines = []
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if value is None:
            continue  # TOML has no null: an absent key is the default None
        if isinstance(config, RobotConfig) and config.mjcf is not None and f.name in _INFERRED:
            continue  # read from the MJCF again
        if f.name in _SUPERSEDED.get(type(config), ()) and _superseded(config):
            continue  # the form that replaces it is written instead (it keeps its default)
        lines.append(f"{f.name} = {_toml(value)}")
    return lines


_INFERRED = ("wheel_radius", "track_width", "footprint_radius", "max_wheel_speed")
"""``[robot]`` keys read from ``mjcf`` when it is given (``patrolnav_mj.robots.config``)."""

_SUPERSEDED: dict[type, tuple[str, ...]] = {
    PathConfig: ("expressions",),
    ControlConfig: ("u_p",),
}
"""Keys not written when the form that excludes them is given (waypoints, speed)."""


def _superseded(config: Any) -> bool:
    if isinstance(config, PathConfig):
        return config.star_shaped
    if isinstance(config, ControlConfig):
        return config.speed is not None
    return False


def _toml(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # a valid TOML basic string
    if isinstance(value, tuple | list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        # an obstacle's motion: an inline table of the keys it sets
        set_keys = [
            f"{f.name} = {_toml(getattr(value, f.name))}"
            for f in dataclasses.fields(value)
            if getattr(value, f.name) is not None
        ]
        return "{ " + ", ".join(set_keys) + " }"
    raise TypeError(f"cannot write {value!r} to TOML")
