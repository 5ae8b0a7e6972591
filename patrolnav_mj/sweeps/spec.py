"""Sweep specifications (TOML): a base scenario and axes, or a folder of scenario files.

Parsed once, at the edge, into a frozen :class:`SweepSpec`; every problem is one
:class:`SweepSpecError` line naming the file and the key (the command line prints
it and exits 2 before anything is written). The format, with every key: ``docs/sweeps.md``
(a base scenario with ``[axes]``, grids, distributions, ``[obstacles]``; or a folder of
scenario files, one run each).

This module reads and checks the file; the limits, the keys and the values it makes
(:class:`SweepSpec`, ...) are :mod:`patrolnav_mj.sweeps.spec_types`' (re-exported here).
"""

from __future__ import annotations

import difflib
import json
import math
import os
from pathlib import Path
from typing import Any

from controllers.scenario.config import LAWS
from patrolnav_mj.robots.wheels import FORWARDS
from patrolnav_mj.sweeps.spec_types import (
    AXIS_KEYS,
    DISTRIBUTIONS,
    MAX_DEPTH,
    MAX_GRID_VALUES,
    MAX_MAGNITUDE,
    MAX_OBSTACLE_SPEED,
    MAX_OBSTACLES,
    MAX_RUNS,
    MAX_SPEC_BYTES,
    MODEL_HINTS,
    MODELS,
    MODES,
    OBSTACLE_KEYS,
    OBSTACLE_OPTIONS,
    RULES,
    SEMI_AXIS_RANGE,
    TOP_KEYS,
    AxisValue,
    Distribution,
    ModelFile,
    ObstacleAxes,
    SweepSpec,
    SweepSpecError,
)

__all__ = [
    "AXIS_KEYS",
    "DISTRIBUTIONS",
    "MAX_DEPTH",
    "MAX_GRID_VALUES",
    "MAX_MAGNITUDE",
    "MAX_OBSTACLES",
    "MAX_RUNS",
    "MAX_SPEC_BYTES",
    "MODELS",
    "MODES",
    "OBSTACLE_KEYS",
    "OBSTACLE_OPTIONS",
    "RULES",
    "SEMI_AXIS_RANGE",
    "TOP_KEYS",
    "AxisValue",
    "Distribution",
    "ObstacleAxes",
    "SweepSpec",
    "SweepSpecError",
    "load_spec",
    "parse_spec",
]


def load_spec(path: str | os.PathLike[str]) -> SweepSpec:
    """Read and check a sweep specification file (one-line :class:`SweepSpecError`)."""
    from patrolnav_mj.scenarios.files import ScenarioFileError, read_bounded

    shown = os.fspath(path)
    try:
        data = read_bounded(Path(path), MAX_SPEC_BYTES)
    except ScenarioFileError as error:
        raise SweepSpecError(str(error)) from None
    try:
        text = data.decode("utf-8").removeprefix("\ufeff")
    except UnicodeDecodeError as error:
        raise SweepSpecError(f"{shown}: not UTF-8 text (byte {error.start})") from None
    return parse_spec(text, source=shown, folder=Path(path).resolve().parent)


def parse_spec(text: str, *, source: str = "<sweep>", folder: Path | None = None) -> SweepSpec:
    """Parse and check sweep TOML text; relative paths are read from ``folder``."""
    from patrolnav_mj.scenarios.files import ScenarioFileError, check_depth, loads_toml

    try:
        document = loads_toml(text, source)
        check_depth(document, source, MAX_DEPTH)
    except ScenarioFileError as error:
        raise SweepSpecError(str(error)) from None
    return _Reader(source).spec(document, folder or Path.cwd(), text)


class _Reader:
    def __init__(self, source: str) -> None:
        self.source = source
        self.folder = Path.cwd()

    def fail(self, key: str, message: str) -> SweepSpecError:
        return SweepSpecError(f"{self.source}: {key}: {message}")

    def unknown(
        self, table: dict[str, Any], allowed: set[str] | dict[str, Any], where: str
    ) -> None:
        for key in table:
            if key not in allowed:
                close = difflib.get_close_matches(key, sorted(allowed), n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                raise self.fail(f"{where}{key}", f"unknown key{hint}")

    def integer(self, raw: Any, key: str, low: int, high: int) -> int:
        if isinstance(raw, bool) or not isinstance(raw, int):
            raise self.fail(key, f"expected an integer, got {_show(raw)}")
        if not low <= raw <= high:
            raise self.fail(key, f"must be in [{low}, {high}], got {raw}")
        return raw

    def number(self, raw: Any, key: str) -> float:
        if isinstance(raw, bool) or not isinstance(raw, int | float):
            raise self.fail(key, f"expected a number, got {_show(raw)}")
        if isinstance(raw, float) and not math.isfinite(raw):
            raise self.fail(key, f"expected a finite number, got {_show(raw)}")
        if not -MAX_MAGNITUDE <= raw <= MAX_MAGNITUDE:  # exact for any int, no float overflow
            raise self.fail(key, f"must be within +-{MAX_MAGNITUDE:g}, got {_show(raw)}")
        return float(raw)

    def string(self, raw: Any, key: str, choices: tuple[str, ...] | None = None) -> str:
        if not isinstance(raw, str):
            raise self.fail(key, f"expected a string, got {_show(raw)}")
        if choices is not None and raw not in choices:
            raise self.fail(key, f"expected one of {', '.join(choices)}, got {_show(raw)}")
        if not raw.isprintable() or len(raw) > 4000:
            raise self.fail(key, "must be printable text of at most 4000 characters")
        return raw

    def model_file(self, raw: Any, key: str) -> ModelFile:
        """A ``robot.mjcf`` value: ``"file.xml"`` or ``{ file = "file.xml", <hints> }``."""
        hints: list[tuple[str, str | tuple[str, ...]]] = []
        if isinstance(raw, dict):
            unknown = sorted(set(raw) - {"file", *MODEL_HINTS})
            if unknown:
                raise self.fail(
                    key,
                    f"unknown key {unknown[0]!r} in a model table (file, {', '.join(MODEL_HINTS)})",
                )
            if "file" not in raw:
                raise self.fail(key, 'a model table needs file = "robot.xml"')
            for name in MODEL_HINTS:
                if name not in raw:
                    continue
                value = raw[name]
                if name in ("left_wheels", "right_wheels"):
                    if isinstance(value, str):
                        value = [value]
                    if not isinstance(value, list) or not 1 <= len(value) <= 4:
                        raise self.fail(key, f"{name}: expected 1 to 4 joint or actuator names")
                    hints.append((name, tuple(self.string(v, f"{key}.{name}") for v in value)))
                elif name == "forward":
                    hints.append((name, self.string(value, f"{key}.forward", tuple(FORWARDS))))
                else:
                    hints.append((name, self.string(value, f"{key}.{name}")))
            raw = raw["file"]
        path = self.folder / self.string(raw, key)
        if not path.is_file():
            raise self.fail(key, f"no robot model file {_show(raw)} (relative to the spec)")
        return ModelFile(str(path.resolve()), tuple(hints))

    def scalar(self, raw: Any, kind: str, key: str) -> float | int | str | bool:
        if kind == "bool":
            if not isinstance(raw, bool):
                raise self.fail(key, f"expected true or false, got {_show(raw)}")
            return raw
        if kind == "rule":
            return self.string(raw, key, RULES)
        if kind == "law":
            return self.string(raw, key, tuple(LAWS))
        if kind == "mjcf":
            return self.model_file(raw, key)
        if kind == "count":
            return self.integer(raw, key, 0, MAX_OBSTACLES)
        value = self.number(raw, key)
        if kind == "speed" and not 0 <= value <= MAX_OBSTACLE_SPEED:
            raise self.fail(key, f"must be in [0, {MAX_OBSTACLE_SPEED:g}] m/s, got {_show(raw)}")
        if kind == "positive" and not value > 0:
            raise self.fail(key, f"must be > 0, got {_show(raw)}")
        if kind == "positive" and not SEMI_AXIS_RANGE[0] <= value <= SEMI_AXIS_RANGE[1]:
            low, high = SEMI_AXIS_RANGE
            raise self.fail(key, f"must be in [{low:g}, {high:g}] m, got {_show(raw)}")
        return value

    def axis(self, raw: Any, kind: str, key: str) -> AxisValue:
        if isinstance(raw, list):
            if not raw:
                raise self.fail(key, "a grid axis needs at least one value")
            if len(raw) > MAX_GRID_VALUES:
                raise self.fail(key, f"at most {MAX_GRID_VALUES} grid values")
            return tuple(self.scalar(v, kind, f"{key}[{i}]") for i, v in enumerate(raw))
        if isinstance(raw, dict) and not (kind == "mjcf" and "file" in raw):
            return self.distribution(raw, kind, key)
        return self.scalar(raw, kind, key)

    def distribution(self, raw: dict[str, Any], kind: str, key: str) -> Distribution:
        if len(raw) != 1:
            raise self.fail(
                key, f"a distribution is one of {', '.join(DISTRIBUTIONS)} (got {sorted(raw)})"
            )
        ((name, values),) = raw.items()
        if name not in DISTRIBUTIONS:
            close = difflib.get_close_matches(name, DISTRIBUTIONS, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise self.fail(f"{key}.{name}", f"unknown distribution{hint}")
        where = f"{key}.{name}"
        if not isinstance(values, list):
            raise self.fail(where, f"expected a list, got {_show(values)}")
        if name == "choice":
            if not values:
                raise self.fail(where, "needs at least one value")
            return Distribution(
                name, tuple(self.scalar(v, kind, f"{where}[{i}]") for i, v in enumerate(values))
            )
        if kind in ("bool", "rule", "law"):
            raise self.fail(where, f"{key} takes grid values or choice, not {name}")
        if len(values) != 2:
            raise self.fail(where, f"expected 2 values, got {len(values)}")
        low: float
        high: float
        if name == "integers" or kind == "count":
            if name != "integers":
                raise self.fail(where, f"{key} takes integers or choice, not {name}")
            low, high = (
                self.integer(v, f"{where}[{i}]", -(10**9), 10**9) for i, v in enumerate(values)
            )
            if kind == "count" and not (low >= 0 and high <= MAX_OBSTACLES):
                raise self.fail(where, f"counts must be in [0, {MAX_OBSTACLES}]")
        else:
            low, high = (self.number(v, f"{where}[{i}]") for i, v in enumerate(values))
        if name == "normal":
            if not high > 0:
                raise self.fail(where, f"the standard deviation must be > 0, got {_show(high)}")
            if kind == "positive":
                raise self.fail(where, f"{key} must stay > 0: use uniform or loguniform")
        elif not low <= high:
            raise self.fail(where, f"expected low <= high, got [{low}, {high}]")
        if name == "loguniform" and not low > 0:
            raise self.fail(where, f"loguniform needs low > 0, got {low}")
        if kind == "speed" and name != "normal" and not 0 <= low <= high <= MAX_OBSTACLE_SPEED:
            raise self.fail(where, f"{key} must stay in [0, {MAX_OBSTACLE_SPEED:g}] m/s")
        if kind == "speed" and name == "normal":
            raise self.fail(where, f"{key} must stay >= 0: use uniform or loguniform")
        if kind == "positive" and name in ("uniform", "integers") and not low > 0:
            raise self.fail(where, f"{key} must stay > 0, got low = {low}")
        if kind == "positive" and not (SEMI_AXIS_RANGE[0] <= low and high <= SEMI_AXIS_RANGE[1]):
            first, last = SEMI_AXIS_RANGE
            raise self.fail(where, f"{key} must stay in [{first:g}, {last:g}] m")
        return Distribution(name, (low, high))

    def spec(self, document: dict[str, Any], folder: Path, text: str) -> SweepSpec:
        self.folder = folder
        self.unknown(document, TOP_KEYS, "")
        if "name" not in document:
            raise SweepSpecError(f"{self.source}: missing key 'name'")
        name = self.string(document["name"], "name")
        from patrolnav_mj.scenarios.files import ScenarioFileError, check_safe_name

        if not 1 <= len(name) <= 60:
            raise self.fail("name", "must be 1 to 60 characters")
        try:
            check_safe_name(name, f"{self.source}: name")
        except ScenarioFileError as error:
            raise SweepSpecError(str(error)) from None
        has_base, has_folder = "base" in document, "scenarios" in document
        if has_base == has_folder:
            raise SweepSpecError(
                f"{self.source}: give either 'base' (a scenario and axes) or 'scenarios' "
                "(a folder of scenario files)"
            )
        base = self.string(document["base"], "base") if has_base else None
        scenarios = None
        if has_folder:
            raw = self.string(document["scenarios"], "scenarios")
            scenarios = (folder / raw).resolve()
            if not scenarios.is_dir():
                raise self.fail("scenarios", f"{raw!r} is not a folder")
            for key in ("axes", "obstacles", "samples"):
                if key in document:
                    raise self.fail(key, "a folder of scenario files takes no axes")
        if base is not None and (base.endswith(".toml") or os.sep in base):
            base = str((folder / base).resolve())
        values: dict[str, Any] = {}
        if "seed" in document:
            values["seed"] = self.integer(document["seed"], "seed", 0, 2**63 - 1)
        if "samples" in document:
            values["samples"] = self.integer(document["samples"], "samples", 1, MAX_RUNS)
        if "duration_s" in document:
            duration = self.number(document["duration_s"], "duration_s")
            if not 0 < duration <= 3600:
                raise self.fail("duration_s", f"must be in (0, 3600], got {duration:g}")
            values["duration_s"] = duration
        if "mode" in document:
            values["mode"] = self.string(document["mode"], "mode", MODES)
        if "model" in document:
            values["model"] = self.string(document["model"], "model", MODELS)
        if "controller" in document:
            raise self.fail(
                "controller",
                "no longer a choice: every run compiles one controller per path, with the "
                "obstacles and gains as data (delete the key)",
            )
        if "chunk_size" in document:
            values["chunk_size"] = self.integer(document["chunk_size"], "chunk_size", 1, 100_000)
        if "description" in document:
            values["description"] = self.string(document["description"], "description")
        axes: dict[str, AxisValue] = {}
        if "axes" in document:
            table = document["axes"]
            if not isinstance(table, dict):
                raise self.fail("axes", "expected an [axes] table")
            self.unknown(table, AXIS_KEYS, "axes.")
            for key, raw in table.items():
                axes[key] = self.axis(raw, AXIS_KEYS[key], f"axes.{key}")
            polar = {"start.radius", "start.bearing_deg"} & set(axes)
            if polar and len(polar) != 2:
                missing = ({"start.radius", "start.bearing_deg"} - polar).pop()
                raise self.fail(f"axes.{missing}", "start.radius and start.bearing_deg go together")
            if polar and {"start.x", "start.y"} & set(axes):
                raise self.fail("axes.start.radius", "give start.x/start.y or the polar start")
            read_from_model = {
                f"robot.{key}"
                for key in ("wheel_radius", "track_width", "footprint_radius", "max_wheel_speed")
            }
            if "robot.mjcf" in axes and read_from_model & set(axes):
                clash = sorted(read_from_model & set(axes))[0]
                raise self.fail(f"axes.{clash}", "read from robot.mjcf; do not vary it as well")
        obstacles = None
        if "obstacles" in document:
            obstacles = self.obstacle_axes(document["obstacles"])
        spec = SweepSpec(
            name=name,
            source=self.source,
            folder=folder,
            base=base,
            scenarios=scenarios,
            axes=axes,
            obstacles=obstacles,
            text=text,
            **values,
        )
        runs = spec.grid_size * spec.samples
        if runs > MAX_RUNS:
            raise SweepSpecError(
                f"{self.source}: the sweep expands to {runs} runs (at most {MAX_RUNS})"
            )
        return spec

    def obstacle_axes(self, table: Any) -> ObstacleAxes:
        if not isinstance(table, dict):
            raise self.fail("obstacles", "expected an [obstacles] table")
        self.unknown(table, set(OBSTACLE_KEYS) | OBSTACLE_OPTIONS, "obstacles.")
        values = {
            key: self.axis(table[key], kind, f"obstacles.{key}")
            for key, kind in OBSTACLE_KEYS.items()
            if key in table
        }
        missing = [key for key in ("count", "semi_major", "distance") if key not in values]
        if missing:
            raise self.fail(f"obstacles.{missing[0]}", "missing key")
        options: dict[str, Any] = {}
        if "space" in table:
            options["space"] = self.string(
                table["space"], "obstacles.space", ("cspace", "physical")
            )
        if "keep_base" in table:
            if not isinstance(table["keep_base"], bool):
                raise self.fail("obstacles.keep_base", "expected true or false")
            options["keep_base"] = table["keep_base"]
        if "path_clearance" in table:
            clearance = self.number(table["path_clearance"], "obstacles.path_clearance")
            if not clearance >= 0:
                raise self.fail("obstacles.path_clearance", "must be >= 0")
            options["path_clearance"] = clearance
        if "attempts" in table:
            options["attempts"] = self.integer(table["attempts"], "obstacles.attempts", 1, 100_000)
        return ObstacleAxes(values=values, **options)


def _show(raw: Any) -> str:
    try:
        text = json.dumps(raw) if not isinstance(raw, float) else repr(raw)
    except (TypeError, ValueError, RecursionError):
        text = type(raw).__name__
    return text if len(text) <= 40 else text[:37] + "..."
