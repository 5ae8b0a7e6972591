"""The scenario schema: each key's type, unit, range, default and help, written once.

Every key of a scenario file is a field of a config dataclass
(:mod:`controllers.scenario.config`); its :class:`Key` sits in the field's metadata
(``field(default=..., metadata=key("help", unit="m", low=0, ...))``). From it derive:

* the type checks of a file (the field types: :mod:`patrolnav_mj.scenarios.document_checks`);
* the range checks (:func:`range_problems`, called by ``validate``), one message form;
* the exclusive forms (:data:`ALTERNATIVES`, tagged by the key that selects the form);
* the sweep axes (:func:`axis_keys`: the keys whose :attr:`Key.axis` names a kind);
* the README's key table (:func:`markdown_table`; ``python -m controllers.scenario.schema``
  prints it and ``tests/test_schema.py`` compares it with the README).

Units: as each key says (m, s, Hz, rad/s, degrees in files).
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import typing
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

SCHEMA = "patrolnav.schema"
"""The metadata entry of a config field that holds its :class:`Key`."""


@dataclass(frozen=True)
class Key:
    """What one scenario key means and accepts.

    Attributes:
      help: one line: what the key sets (with the paper's equation where it has one).
      unit: the unit of the value in a file (``""``: none).
      low, high: the accepted range (``None``: unbounded at that end).
      low_open, high_open: the end is excluded.
      magnitude: the range bounds ``|value|`` (a signed key).
      choices: the accepted words of a text key (empty: any text the checks allow).
      axis: the kind of sweep axis the key may be (``"number"``, ``"bool"``, ``"rule"``,
        ``"law"``, ``"mjcf"``); ``""``: not a sweep axis.
      reason: why the range, appended to a refusal (``{low}``, ``{high}``, ``{unit}``
        are filled in).
      checked_by: where the range is enforced when not by :func:`range_problems`
        (documentation only; ``""``: by :func:`range_problems`).
    """

    help: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    magnitude: bool = False
    choices: tuple[str, ...] = ()
    axis: str = ""
    reason: str = ""
    checked_by: str = ""

    @property
    def bounds(self) -> tuple[float, float]:
        """``(low, high)`` of a key bounded at both ends (``ValueError`` otherwise)."""
        if self.low is None or self.high is None:
            raise ValueError("the key is not bounded at both ends")
        return self.low, self.high

    def range_text(self, name: str) -> str:
        """The range in words, as the table and the refusals print it (``""``: unbounded)."""
        if self.low is None and self.high is None:
            return ""
        shown = f"|{name}|" if self.magnitude else name
        if self.magnitude and (self.low is None or (self.low == 0 and not self.low_open)):
            return f"{shown} <= {self.high:g}" if self.high is not None else ""
        if self.magnitude:
            less = "<" if self.low_open else "<="
            return f"{self.low:g} {less} {shown} <= {self.high:g}"
        if self.high is None:
            return f"> {self.low:g}" if self.low_open else f">= {self.low:g}"
        if self.low is None:
            return f"< {self.high:g}" if self.high_open else f"<= {self.high:g}"
        left = "(" if self.low_open else "["
        right = ")" if self.high_open else "]"
        return f"{left}{self.low:g}, {self.high:g}{right}"

    def problem(self, name: str, value: float) -> str | None:
        """What is wrong with ``value`` for the key ``name``, as the message tail, or ``None``."""
        x = abs(value) if self.magnitude else value
        ok = math.isfinite(x)
        if ok and self.low is not None:
            ok = x > self.low if self.low_open else x >= self.low
        if ok and self.high is not None:
            ok = x < self.high if self.high_open else x <= self.high
        if ok:
            return None
        if self.reason:
            why = self.reason.format(low=self.low, high=self.high, unit=self.unit)
            return f"out of range, got {value} ({why})"
        text = self.range_text(name)
        verb = "must satisfy" if self.magnitude else "must be in" if text[0] in "([" else "must be"
        return f"{verb} {text}, got {value}"


def key(help: str, unit: str = "", within: str = "", **details: Any) -> dict[str, Key]:
    """The ``metadata`` of a config field: ``field(default=..., metadata=key("..."))``.

    ``within``: the range as written in the table, ``"(0, 3600]"``, ``"[0, 1]"``, ``"> 0"``
    (with ``magnitude=True`` it bounds ``|value|``); the other :class:`Key` fields by name.
    """
    if within:
        details.update(_interval(within))
    return {SCHEMA: Key(help, unit, **details)}


def _interval(text: str) -> dict[str, Any]:
    if text.startswith((">", "<")):
        strict = not text[1:].startswith("=")
        value = float(text.lstrip("<>= "))
        if text[0] == ">":
            return {"low": value, "low_open": strict}
        return {"high": value, "high_open": strict}
    low, high = (float(part) for part in text[1:-1].split(","))
    return {"low": low, "high": high, "low_open": text[0] == "(", "high_open": text[-1] == ")"}


ALTERNATIVES: dict[str, tuple[str, ...]] = {
    "path": ("expressions", "waypoints", "radius_fourier"),
    "control": ("u_p", "speed"),
    "obstacles": ("w", "center"),
}
"""The exclusive forms of a section, each tagged by the key that selects it: a file gives
at most one (``expressions`` keeps its default when another form is given; an obstacle
needs one: ``w``, or ``center`` with ``semi_axes``). A motion's form is its ``kind``
(:data:`controllers.geometry.motions.MOTION_KEYS`)."""


@dataclass(frozen=True)
class KeyRow:
    """One row of the key table: the dotted key, its type, default and :class:`Key`."""

    name: str
    type_text: str
    default: str
    spec: Key


def key_of(config_type: type, name: str) -> Key:
    """The :class:`Key` of field ``name`` of a config dataclass (``KeyError``: none)."""
    for item in dataclasses.fields(config_type):
        if item.name == name:
            return typing.cast(Key, item.metadata[SCHEMA])
    raise KeyError(name)


def keys(config_type: type) -> Iterator[tuple[str, Key, Any]]:
    """``(name, Key, default)`` of every schema field of a config dataclass, in order."""
    for item in dataclasses.fields(config_type):
        spec = item.metadata.get(SCHEMA)
        if spec is None:
            continue
        default: Any = item.default
        if default is dataclasses.MISSING:
            default = dataclasses.MISSING
        yield item.name, spec, default


def range_problems(config: Any, prefix: str) -> Iterator[str]:
    """``"prefix.key: message"`` for each numeric value of ``config`` out of its range."""
    for name, spec, _ in keys(type(config)):
        if spec.checked_by or (spec.low is None and spec.high is None):
            continue
        value = getattr(config, name)
        if isinstance(value, bool) or not isinstance(value, int | float):
            continue  # None (not given) or a text form (a polynomial delta)
        message = spec.problem(name, float(value))
        if message is not None:
            yield f"{prefix}{name}: {message}"


def _sections() -> list[tuple[str, type]]:
    from controllers.scenario import config

    return [
        ("", config.Scenario),
        ("path.", config.PathConfig),
        ("obstacles[].", config.ObstacleConfig),
        ("obstacles[].motion.", config.MotionConfig),
        ("start.", config.StartConfig),
        ("control.", config.ControlConfig),
        ("robot.", config.RobotConfig),
        ("render.", config.RenderConfig),
        ("robots[].", config.FleetRobotConfig),
        ("fleet.", config.FleetConfig),
    ]


_TYPE_WORDS = {
    "str": "text",
    "float": "number",
    "int": "integer",
    "bool": "bool",
    "tuple[str, ...]": "list of text",
    "tuple[float, ...]": "list of numbers",
    "tuple[float, float]": "[x, y]",
    "tuple[tuple[float, float], ...]": "list of [x, y]",
    "float | str": "number or text",
    "MotionConfig": "table",
    "PathConfig": "table",
    "RobotConfig": "table",
}


def _type_text(annotation: Any) -> str:
    text = str(annotation).replace("typing.", "").replace("controllers.scenario.config.", "")
    text = text.replace("<class '", "").replace("'>", "").replace(" | None", "")
    return _TYPE_WORDS.get(text, text)


def _default_text(default: Any) -> str:
    if default is dataclasses.MISSING:
        return "required"
    if default is None:
        return "-"
    return "`" + json.dumps(list(default) if isinstance(default, tuple) else default) + "`"


def rows() -> list[KeyRow]:
    """Every key of a scenario file, in the order of the format (sections as in a file)."""
    result: list[KeyRow] = []
    for prefix, config_type in _sections():
        hints = typing.get_type_hints(config_type)
        for name, spec, default in keys(config_type):
            result.append(
                KeyRow(prefix + name, _type_text(hints[name]), _default_text(default), spec)
            )
    return result


def axis_keys() -> dict[str, str]:
    """The scenario keys a sweep axis may vary, and their kinds (``Key.axis``)."""
    return {row.name: row.spec.axis for row in rows() if row.spec.axis}


def markdown_table() -> str:
    """The README's key table (one row per key: type, unit, range, default, help)."""
    lines = ["| key | type | unit | range | default | what it sets |", "|---|---|---|---|---|---|"]
    for row in rows():
        spec = row.spec
        short = row.name.rsplit(".", 1)[-1]
        accepted = " or ".join(f"`{c}`" for c in spec.choices) or spec.range_text(short)
        cells = (
            f"`{row.name}`",
            row.type_text.replace("|", "\\|"),
            spec.unit,
            accepted.replace("|", "\\|"),
            row.default,
            spec.help.replace("|", "\\|"),
        )
        lines.append("| " + " | ".join(cells) + " |")
    forms = "; ".join(
        f"`[{section}]`: one of " + ", ".join(f"`{tag}`" for tag in tags)
        for section, tags in ALTERNATIVES.items()
    )
    from controllers.geometry.motions import MOTION_KEYS, MOTION_OPTIONAL_KEYS

    kinds = "; ".join(
        f"`{kind}`: " + ", ".join(f"`{k}`" for k in (*needed, *MOTION_OPTIONAL_KEYS.get(kind, ())))
        for kind, needed in MOTION_KEYS.items()
    )
    lines += ["", f"Exclusive forms: {forms}. A `motion` gives the keys of its `kind`: {kinds}."]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.stdout.write(markdown_table() + "\n")
