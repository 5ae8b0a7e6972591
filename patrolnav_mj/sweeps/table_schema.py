"""The sweep's row schema: the columns every part file holds, and their Arrow types.

Fixed so that every part agrees (:func:`schema`): the run's identity
(:data:`IDENTITY_COLUMNS`: ``run_index``, ``scenario``, ``scenario_hash``, ``version``,
...), its parameters (``param.<key>``, :func:`param_kind`), every field of
:class:`controllers.sim.metrics.Metrics` as ``patrolnav run --json`` writes it
(:func:`metric_columns`) and the run's canonical scenario file. Used by
:mod:`patrolnav_mj.sweeps.table`.
"""

from __future__ import annotations

import types
import typing
from dataclasses import fields
from typing import Any

from controllers.sim.metrics import Metrics
from patrolnav_mj.sweeps.expand import Plan
from patrolnav_mj.sweeps.spec import AXIS_KEYS


def version() -> str:
    """The package version (recorded in the manifest and in every row)."""
    from patrolnav_mj import __version__

    return __version__


IDENTITY_COLUMNS = (
    ("run_index", "int64"),
    ("sweep", "string"),
    ("seed", "int64"),
    ("scenario", "string"),
    ("scenario_hash", "string"),
    ("version", "string"),
    ("outcome", "string"),
    ("exit_status", "int64"),
)
"""The columns that say which run a row is and how it ended."""

MOVING_COLUMNS = (
    ("closest_approach_m", "float64"),
    ("closest_approach_t", "float64"),
    ("closest_approach_obstacle", "string"),
)
"""A sweep with moving obstacles: the controlled point's closest approach to any moving
``W_i`` (m, C-space), when (s) and to which (null in a run without a moving obstacle). A
sweep without any has no such columns (its rows are those of 0.4.1)."""

SCENARIO_COLUMN = ("scenario_toml", "string")
"""The run's canonical scenario file (``patrolnav run`` reads it back)."""


def _arrow_type(kind: str) -> Any:
    import pyarrow as pa

    return {
        "int64": pa.int64(),
        "float64": pa.float64(),
        "string": pa.string(),
        "bool": pa.bool_(),
        "floats": pa.list_(pa.float64()),
        "strings": pa.list_(pa.string()),
    }[kind]


def metric_columns() -> list[tuple[str, str]]:
    """``(name, kind)`` of each :class:`Metrics` field (lists for the tuple fields)."""
    hints = typing.get_type_hints(Metrics)
    columns = []
    for item in fields(Metrics):
        if item.name in ("scenario", "closest_approach"):  # the approach: not a column (yet)
            continue
        columns.append((item.name, _kind_of(hints[item.name])))
    return columns


def _kind_of(hint: Any) -> str:
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        concrete = [a for a in typing.get_args(hint) if a is not type(None)]
        return _kind_of(concrete[0])
    if origin is tuple:
        args = [a for a in typing.get_args(hint) if a is not Ellipsis]
        return "strings" if args and args[0] is str else "floats"
    return {bool: "bool", int: "int64", float: "float64", str: "string"}.get(hint, "string")


def param_kind(key: str) -> str:
    """The column kind of a parameter key (``control.u_p`` -> float64, ...)."""
    if key == "source":
        return "string"
    if key in ("obstacles.count", "obstacles.count_placed"):
        return "int64"
    if key.startswith("obstacles."):
        return "float64"
    kinds = {"bool": "bool", "rule": "string", "law": "string", "mjcf": "string"}
    return kinds.get(AXIS_KEYS.get(key, "number"), "float64")


def columns(plan: Plan) -> list[tuple[str, str]]:
    """Every column of the sweep's rows, in order."""
    params = [(f"param.{key}", param_kind(key)) for key in plan.param_keys]
    moving = list(MOVING_COLUMNS) if plan_moves(plan) else []
    return [*IDENTITY_COLUMNS, *params, *metric_columns(), *moving, SCENARIO_COLUMN]


def plan_moves(plan: Plan) -> bool:
    """Whether a run of the plan may have a moving obstacle.

    The base's, a given run's, or a generated one with a ``speed``.
    """
    scenarios = [plan.base] if plan.base is not None else []
    scenarios += [run.scenario for run in plan.fixed if run.scenario is not None]
    if any(o.motion is not None for s in scenarios for o in s.obstacles if s is not None):
        return True
    generator = plan.spec.obstacles
    return generator is not None and "speed" in generator.values


def schema(plan: Plan) -> Any:
    """The ``pyarrow.Schema`` of the sweep's rows."""
    import pyarrow as pa

    return pa.schema([(name, _arrow_type(kind)) for name, kind in columns(plan)])
