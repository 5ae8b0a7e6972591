"""Scenario files (TOML): parse into :class:`~controllers.scenario.config.Scenario`, and write back.

Reading is strict and happens once, at the edge: unknown keys (with a
did-you-mean), wrong types and non-finite numbers are one-line errors that
name the file, the key and the value. Writing produces a canonical file that
reads back to an equal config (``patrolnav scenarios --export NAME``).

Format (every section and key optional except ``name`` and ``path``; every key's type,
unit, range and default: the README's key table, printed by
``python -m controllers.scenario.schema`` from :mod:`controllers.scenario.schema`)::

    name = "my-patrol"
    description = "one line shown by 'patrolnav scenarios'"
    duration_s = 20.0

    [path]
    expressions = ["x^2/4 + y^2 - 1"]   # p_1 .. p_s; V = V(p)
    variables = ["x", "y"]
    # or: waypoints = [[3, 0], [0, 2], [-3, 0], [0, -2]]   # a smooth closed curve through them
    # or: radius_fourier = [2.0, 0.3, 0.0]                 # r(theta) = a0 + a1 cos + b1 sin ...
    # center = [0.0, 0.0]               # of the radial map (waypoints / radius_fourier only)

    [[obstacles]]                       # the paper's quadratic form (C-space)
    name = "W1"
    w = "0.5*(x-3.5)^2 + 0.25*y^2 - 1"

    [[obstacles]]                       # or centre / semi-axes / angle
    name = "crate"
    center = [-2.0, 2.0]
    semi_axes = [0.6, 0.3]
    angle_deg = 30.0
    space = "physical"                  # grown by the robot's footprint

    [start]                             # the controlled point and the heading
    x = 5.0
    y = 0.0
    theta_deg = 90.0

    [control]
    u_p = 1.0                           # or: speed = 1.0 (m/s, exactly, on any path)
    delta = 1.0                         # or a polynomial, "1 + 0.1*x^2"
    avoidance = true
    # speed_limit = 2.0                 # kinematic: orbit-preserving scaling
    # control_rate_hz = 100.0           # MuJoCo: default every physics step

    [robot]                             # metres, rad/s
    wheel_radius = 0.04
    track_width = 0.2
    footprint_radius = 0.12
    offset = 0.06
    max_wheel_speed = 50.0
    margin = 0.02
    # mjcf = "my_robot.xml"             # your own robot (relative to this file): the four sizes
                                        # above are read from it (docs/robots.md)

    [render]
    width = 640
    height = 480
    fps = 30
    camera = "overview"
"""

from __future__ import annotations

import difflib
import importlib.resources
import os
import stat
import tomllib
from dataclasses import replace
from pathlib import Path
from typing import Any

from controllers.geometry.closed_curves import MAX_HARMONICS, MAX_WAYPOINTS
from controllers.scenario.config import FleetRobotConfig, ObstacleConfig, Scenario
from controllers.scenario.schema import ALTERNATIVES
from patrolnav_mj.scenarios.document_checks import (
    SAFE_NAME,
    SECTIONS,
    ScenarioFileError,
    ValueChecker,
    check_safe_name,
    check_text,
)
from patrolnav_mj.scenarios.scenario_writing import dump_scenario

__all__ = [
    "MAX_DEPTH",
    "MAX_FILE_BYTES",
    "MAX_OBSTACLES",
    "MAX_PATH_LISTS",
    "SAFE_NAME",
    "ScenarioFileError",
    "builtin_names",
    "check_depth",
    "check_safe_name",
    "check_text",
    "dump_scenario",
    "load_builtin",
    "load_scenario",
    "loads_toml",
    "parse_scenario",
    "read_bounded",
    "scenario_from_document",
]

MAX_FILE_BYTES = 1_000_000
MAX_ROBOTS = 32
"""Most robots of a fleet (``[[robots]]``)."""

MAX_OBSTACLES = 64
MAX_PATH_LISTS = {"waypoints": MAX_WAYPOINTS, "radius_fourier": 2 * MAX_HARMONICS + 1}
"""Longest ``[path] waypoints`` and ``radius_fourier`` lists (refused before type checking)."""

_PATH_FORMS = ALTERNATIVES["path"]
"""The keys of ``[path]`` that each give the whole path: at most one (the schema's)."""


def builtin_names() -> list[str]:
    """Names of the built-in scenarios (the TOML files in ``patrolnav_mj.scenarios.builtin``)."""
    folder = importlib.resources.files("patrolnav_mj.scenarios.builtin")
    return sorted(p.name[: -len(".toml")] for p in folder.iterdir() if p.name.endswith(".toml"))


def load_builtin(name: str) -> Scenario:
    """A built-in scenario by name."""
    if name not in builtin_names():
        close = difflib.get_close_matches(name, builtin_names(), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ScenarioFileError(
            f"unknown scenario {name!r}{hint}; built-in: {', '.join(builtin_names())}"
        )
    resource = importlib.resources.files("patrolnav_mj.scenarios.builtin") / f"{name}.toml"
    return parse_scenario(resource.read_text(encoding="utf-8"), source=f"<built-in {name}>")


def load_scenario(name_or_path: str) -> Scenario:
    """A built-in name, or the path of a TOML scenario file."""
    if name_or_path in builtin_names():
        return load_builtin(name_or_path)
    path = Path(name_or_path)
    if path.suffix != ".toml" and not path.exists():
        return load_builtin(name_or_path)  # raises with the list of names
    data = read_bounded(path, MAX_FILE_BYTES)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise ScenarioFileError(f"{_shown(path)}: not UTF-8 text (byte {error.start})") from None
    return parse_scenario(text, source=_shown(path), folder=path.resolve().parent)


def read_bounded(path: Path, limit: int) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` (one-line errors otherwise).

    The file is opened without blocking (a FIFO with no writer would wait forever) and
    checked on the open descriptor: a FIFO, a device (``/dev/zero``), a socket or a
    directory is refused; at most ``limit + 1`` bytes are read, whatever ``stat`` says.
    The file is remembered as an input: no output of the run may replace it.
    """
    from patrolnav_mj.support.atomic import protect_input

    shown = _shown(path)
    try:
        handle = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError as error:
        raise ScenarioFileError(f"{shown}: cannot read: {error.strerror}") from None
    try:
        info = os.fstat(handle)
        if not stat.S_ISREG(info.st_mode):
            raise ScenarioFileError(f"{shown}: not a regular file ({_kind(info.st_mode)})")
        if info.st_size > limit:
            raise ScenarioFileError(f"{shown}: file too large ({info.st_size} bytes > {limit})")
        os.set_blocking(handle, True)
        chunks: list[bytes] = []
        remaining = limit + 1
        while remaining > 0:
            chunk = os.read(handle, min(remaining, 1 << 16))
            if not chunk:
                break
            chunks.append(chunk)
            remaining -= len(chunk)
    except OSError as error:
        raise ScenarioFileError(f"{shown}: cannot read: {error.strerror}") from None
    finally:
        os.close(handle)
    data = b"".join(chunks)
    if len(data) > limit:
        raise ScenarioFileError(f"{shown}: file too large (more than {limit} bytes)")
    protect_input(info)
    return data


def _kind(mode: int) -> str:
    for test, kind in (
        (stat.S_ISDIR, "a directory"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return kind
    return "not a plain file"


def _shown(path: object) -> str:
    text = str(path)
    return text if text.isprintable() else repr(text)[1:-1]


def parse_scenario(
    text: str, *, source: str = "<scenario>", folder: Path | None = None
) -> Scenario:
    """Parse and type-check scenario TOML text.

    The semantic checks are in :mod:`patrolnav_mj.scenarios.validation`. ``folder``: where
    a relative ``[robot] mjcf`` is (the scenario file's folder; default the working one).

    A UTF-8 byte order mark at the start of the text is ignored.
    """
    text = text.removeprefix("\ufeff")
    return scenario_from_document(loads_toml(text, source), source=source, folder=folder)


MAX_DEPTH = 32
"""Deepest nesting of tables and arrays accepted (a scenario needs 3: a table, a list of
points, a point)."""


def loads_toml(text: str, source: str) -> dict[str, Any]:
    """``tomllib.loads``, with one-line errors naming ``source`` (also for deep nesting).

    tomllib recurses once per level of nesting: 20 000 nested arrays exhaust the stack,
    which is refused here as invalid TOML rather than raised.
    """
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ScenarioFileError(f"{source}: invalid TOML: {error}") from None
    except RecursionError:
        raise ScenarioFileError(
            f"{source}: invalid TOML: nested too deeply (at most {MAX_DEPTH} levels)"
        ) from None
    except ValueError as error:  # an integer beyond Python's digit limit
        raise ScenarioFileError(f"{source}: invalid TOML: {' '.join(str(error).split())}") from None


def check_depth(document: Any, source: str, limit: int = MAX_DEPTH) -> None:
    """Refuse tables and arrays nested more than ``limit`` deep, naming the key (iterative)."""
    stack: list[tuple[Any, str, int]] = [(document, "", 0)]
    while stack:
        value, key, depth = stack.pop()
        if depth > limit:
            raise ScenarioFileError(
                f"{source}: {key or 'document'}: nested more than {limit} levels deep"
            )
        if isinstance(value, dict):
            for name, item in value.items():
                stack.append((item, f"{key}.{name}" if key else str(name), depth + 1))
        elif isinstance(value, list | tuple):
            for index, item in enumerate(value):
                stack.append((item, f"{key}[{index}]", depth + 1))


def scenario_from_document(
    document: dict[str, Any], *, source: str = "<scenario>", folder: Path | None = None
) -> Scenario:
    """Type-check a scenario given as the dict a TOML file reads as (same keys, same checks)."""
    if not isinstance(document, dict):
        raise ScenarioFileError(
            f"{source}: a scenario is a table (dict), got {type(document).__name__}"
        )
    check_depth(document, source)
    context = ValueChecker(source)
    allowed = {"name", "description", "duration_s", "obstacles", "robots", *SECTIONS}
    context.reject_unknown(document, allowed, "")
    if "name" not in document:
        raise ScenarioFileError(f"{source}: missing key 'name'")
    if "path" not in document:
        raise ScenarioFileError(f"{source}: missing section [path]")
    values: dict[str, Any] = {
        "name": context.value(document, "name", str, ""),
    }
    if not values["name"].strip() or len(values["name"]) > 80:
        raise ScenarioFileError(f"{source}: name: must be 1 to 80 characters")
    check_safe_name(values["name"], f"{source}: name")
    if "description" in document:
        values["description"] = context.value(document, "description", str, "")
    if "duration_s" in document:
        values["duration_s"] = context.value(document, "duration_s", float, "")
    for section, config_type in SECTIONS.items():
        if section in document:
            table = document[section]
            if not isinstance(table, dict):
                raise ScenarioFileError(f"{source}: {section}: expected a [{section}] table")
            _check_exclusive(table, section, source)
            values[section] = context.dataclass(config_type, table, section)
            if section == "robot" and values[section].mjcf is not None:
                from patrolnav_mj.robots.config import configured

                values[section] = configured(  # the sizes from the user's MJCF
                    values[section], folder=folder, given=set(table), where=f"{source}: robot"
                )
    if "obstacles" in document:
        items = document["obstacles"]
        if not isinstance(items, list) or not all(isinstance(i, dict) for i in items):
            raise ScenarioFileError(f"{source}: obstacles: expected [[obstacles]] tables")
        if len(items) > MAX_OBSTACLES:
            raise ScenarioFileError(
                f"{source}: obstacles: too many ({len(items)} > {MAX_OBSTACLES})"
            )
        obstacles = []
        for index, item in enumerate(items):
            where = f"obstacles[{index}]"
            if "name" not in item:
                item = {**item, "name": f"W{index + 1}"}
            obstacles.append(context.dataclass(ObstacleConfig, item, where))
        values["obstacles"] = tuple(obstacles)
    if "robots" in document:
        values["robots"] = _fleet_robots(document, context, source, folder)
    return Scenario(**values)


def _fleet_robots(
    document: dict[str, Any], context: ValueChecker, source: str, folder: Path | None
) -> tuple[FleetRobotConfig, ...]:
    """The ``[[robots]]`` tables (a fleet, ``docs/fleet.md``), type-checked and named."""
    items = document["robots"]
    if not isinstance(items, list) or not items or not all(isinstance(i, dict) for i in items):
        raise ScenarioFileError(f"{source}: robots: expected one or more [[robots]] tables")
    if len(items) > MAX_ROBOTS:
        raise ScenarioFileError(f"{source}: robots: too many ({len(items)} > {MAX_ROBOTS})")
    if "start" in document:
        raise ScenarioFileError(
            f"{source}: start: a fleet gives each robot its start in [[robots]] (remove [start])"
        )
    robots = []
    for index, item in enumerate(items):
        where = f"robots[{index}]"
        if isinstance(item.get("path"), dict):
            _check_exclusive(item["path"], "path", source, f"{where}.path")
        robot = context.dataclass(FleetRobotConfig, item, where)
        name = robot.name if robot.name is not None else f"r{index}"
        check_safe_name(name, f"{source}: {where}.name")
        if robot.robot is not None and robot.robot.mjcf is not None:
            from patrolnav_mj.robots.config import configured

            given = set(item["robot"])
            own = configured(robot.robot, folder=folder, given=given, where=f"{source}: {where}")
            robot = replace(robot, robot=own)
        robots.append(replace(robot, name=name))
    names = [r.name for r in robots]
    for index, name in enumerate(names):
        if name in names[:index]:
            raise ScenarioFileError(f"{source}: robots[{index}].name: {name!r} is used twice")
    return tuple(robots)


def _check_exclusive(
    table: dict[str, Any], section: str, source: str, where: str | None = None
) -> None:
    """Keys of one section that exclude each other, and list sizes, before type checking.

    ``where``: the table's key when it is not the section's own (``robots[0].path``).
    """
    where = where or section
    if section == "path":
        given = [key for key in _PATH_FORMS if key in table]
        if len(given) > 1:
            raise ScenarioFileError(
                f"{source}: {where}: give one of {', '.join(_PATH_FORMS)} "
                f"(got {' and '.join(given)})"
            )
        for key, limit in MAX_PATH_LISTS.items():
            if isinstance(table.get(key), list) and len(table[key]) > limit:
                raise ScenarioFileError(
                    f"{source}: {where}.{key}: too many ({len(table[key])} > {limit})"
                )
    if section == "control" and all(form in table for form in ALTERNATIVES["control"]):
        raise ScenarioFileError(
            f"{source}: control: give u_p (the paper's gain) or speed (m/s), not both"
        )
