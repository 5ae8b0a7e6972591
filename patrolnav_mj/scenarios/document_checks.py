"""A scenario document's values checked against the config dataclasses, with one-line errors.

:class:`ValueChecker` type-checks the tables of a TOML document (or a dict) against
the field types of :data:`SECTIONS`' dataclasses and :class:`ObstacleConfig`: unknown
keys (with a did-you-mean), wrong types, non-finite or too large numbers and control
characters (:func:`check_text`) are :class:`ScenarioFileError` naming the source, the
key and the value; :func:`check_safe_name` refuses a name unsafe in a file name. Used
by :func:`patrolnav_mj.scenarios.files.scenario_from_document` (which re-exports
these names).
"""

from __future__ import annotations

import dataclasses
import difflib
import json
import math
import re
import types
import typing
import unicodedata
from typing import Any

from controllers.scenario.config import (
    ControlConfig,
    FleetConfig,
    FleetRobotConfig,
    MotionConfig,
    ObstacleConfig,
    PathConfig,
    RenderConfig,
    RobotConfig,
    StartConfig,
)
from controllers.support.errors import InputError


class ScenarioFileError(InputError):
    """A scenario file was rejected; the message names the file, the key and the value."""


SAFE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")
"""What a scenario ``name`` may be: it names output files (``render``, ``figures``)."""

_LINE_BREAKS = {"\t", "\n", "\r"}
"""The only control characters a string value may hold (multi-line expressions)."""

_NAME_KEYS = re.compile(r"(name|description|obstacles\[\d+\]\.name)")
"""Keys printed on one line: no control character at all."""

SECTIONS: dict[str, type] = {
    "path": PathConfig,
    "start": StartConfig,
    "control": ControlConfig,
    "robot": RobotConfig,
    "render": RenderConfig,
    "fleet": FleetConfig,
}


_FIELD_TYPES: dict[type, dict[str, Any]] = {
    config_type: typing.get_type_hints(config_type)
    for config_type in (*SECTIONS.values(), ObstacleConfig, MotionConfig, FleetRobotConfig)
}
"""Field types of every config dataclass, resolved once at import (not while reading a file)."""

MAX_INTEGER = 2**63 - 1
"""Largest magnitude of an integer value (a wider one cannot be a count or a size)."""


def check_safe_name(name: str, where: str = "name") -> None:
    """Refuse a scenario name that is not safe in a file name (``SAFE_NAME``, no ``..``)."""
    if not SAFE_NAME.fullmatch(name) or ".." in name:
        raise ScenarioFileError(
            f"{where}: {_show(name)} is not allowed: a name is used in output file names, so "
            "it may only use ASCII letters, digits, '.', '_' and '-', must start with a "
            "letter or digit and may not contain '..'"
        )


def check_text(raw: str, key: str, *, one_line: bool) -> None:
    """Refuse control characters (ANSI escapes, bidi overrides, line separators) in ``raw``.

    ``one_line``: tabs and line breaks are refused too (names and descriptions).
    """
    for position, char in enumerate(raw, start=1):
        category = unicodedata.category(char)
        if category in ("Cc", "Cf", "Cs", "Co", "Zl", "Zp") and (
            one_line or char not in _LINE_BREAKS
        ):
            label = unicodedata.name(char, "control character")
            raise ScenarioFileError(
                f"{key}: character U+{ord(char):04X} ({label}) at position {position} "
                "is not allowed"
            )


class ValueChecker:
    """Type checking of TOML values against dataclass field types, with located messages."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, key: str, message: str) -> typing.NoReturn:
        """Raise the one-line error for ``key``."""
        raise ScenarioFileError(f"{self.source}: {key}: {message}")

    def reject_unknown(self, table: dict, allowed: set[str], prefix: str) -> None:
        """Refuse a key of ``table`` not in ``allowed`` (with a did-you-mean)."""
        for key in table:
            if key not in allowed:
                close = difflib.get_close_matches(key, sorted(allowed), n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                where = f"{prefix}.{key}" if prefix else key
                self.fail(where, f"unknown key{hint}")

    def dataclass(self, config_type: type, table: dict, prefix: str) -> Any:
        """``config_type`` built from ``table``, every value checked against its field type."""
        fields = {f.name: f for f in dataclasses.fields(config_type)}
        self.reject_unknown(table, set(fields), prefix)
        hints = _FIELD_TYPES[config_type]
        values = {
            name: self.value(table, name, hints[name], prefix) for name in fields if name in table
        }
        missing = [
            name
            for name, f in fields.items()
            if name not in table
            and f.default is dataclasses.MISSING
            and f.default_factory is dataclasses.MISSING
        ]
        if missing:
            self.fail(f"{prefix}.{missing[0]}", "missing key")
        return config_type(**values)

    def value(self, table: dict, name: str, expected: Any, prefix: str) -> Any:
        """``table[name]`` checked against ``expected``."""
        key = f"{prefix}.{name}" if prefix else name
        return self.convert(table[name], expected, key)

    def convert(self, raw: Any, expected: Any, key: str) -> Any:
        """``raw`` checked against (and converted to) the type ``expected``."""
        origin = typing.get_origin(expected)
        if origin in (typing.Union, types.UnionType):
            options = typing.get_args(expected)
            concrete = [o for o in options if o is not type(None)]
            if len(concrete) == 1:
                return self.convert(raw, concrete[0], key)  # Optional[X]: X's own message
            errors = []
            for option in options:
                if option is type(None):
                    continue
                try:
                    return self.convert(raw, option, key)
                except ScenarioFileError as error:
                    errors.append(str(error))
            names = " or ".join(_type_name(o) for o in options if o is not type(None))
            self.fail(key, f"expected {names}, got {_show(raw)}")
        if origin is tuple:
            args = typing.get_args(expected)
            if not isinstance(raw, list):
                self.fail(key, f"expected a list, got {_show(raw)}")
            if len(args) == 2 and args[1] is Ellipsis:
                if not raw:
                    self.fail(key, "expected a non-empty list")
                return tuple(self.convert(v, args[0], f"{key}[{i}]") for i, v in enumerate(raw))
            if len(raw) != len(args):
                self.fail(key, f"expected {len(args)} values, got {len(raw)}")
            return tuple(
                self.convert(v, t, f"{key}[{i}]")
                for i, (v, t) in enumerate(zip(raw, args, strict=True))
            )
        if dataclasses.is_dataclass(expected) and isinstance(expected, type):
            if not isinstance(raw, dict):
                self.fail(key, f"expected a table, got {_show(raw)}")
            return self.dataclass(expected, raw, key)
        if expected is bool:
            if not isinstance(raw, bool):
                self.fail(key, f"expected true or false, got {_show(raw)}")
            return raw
        if expected is float:
            if isinstance(raw, bool) or not isinstance(raw, int | float):
                self.fail(key, f"expected a number, got {_show(raw)}")
            if isinstance(raw, int) and abs(raw) > MAX_INTEGER:  # float(raw) would overflow
                self.fail(key, f"number too large ({len(str(abs(raw)))} digits)")
            if not math.isfinite(raw):
                self.fail(key, f"expected a finite number, got {_show(raw)}")
            return float(raw)
        if expected is int:
            if isinstance(raw, bool) or not isinstance(raw, int):
                self.fail(key, f"expected an integer, got {_show(raw)}")
            if abs(raw) > MAX_INTEGER:
                self.fail(key, f"integer too large ({len(str(abs(raw)))} digits)")
            return raw
        if expected is str:
            if not isinstance(raw, str):
                self.fail(key, f"expected a string, got {_show(raw)}")
            if len(raw) > 4000:
                self.fail(key, "string too long")
            check_text(raw, f"{self.source}: {key}", one_line=bool(_NAME_KEYS.fullmatch(key)))
            return raw
        self.fail(key, f"unsupported type {expected}")


def _type_name(option: Any) -> str:
    return {float: "a number", str: "a string", int: "an integer", bool: "true/false"}.get(
        option, str(option)
    )


def _show(raw: Any) -> str:
    try:
        text = json.dumps(raw) if not isinstance(raw, float) else repr(raw)
    except (TypeError, ValueError, RecursionError):  # not TOML data, or nested too deeply
        text = type(raw).__name__
    return text if len(text) <= 40 else text[:37] + "..."
