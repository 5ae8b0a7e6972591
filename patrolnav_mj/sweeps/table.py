"""The sweep's dataset: one Parquet part file per chunk of runs, written atomically.

A sweep folder holds ``sweep.json`` (the manifest: the sweep, the spec's hash,
the number of runs and the chunk size) and ``part-00000.parquet``, ... Each part
holds the rows of one chunk, in run order, and appears only complete: it is
written to a temporary name beside it and renamed
(:func:`patrolnav_mj.support.atomic.atomic_path`), so an interrupt at any moment
leaves whole parts only. Resuming reads the parts already there, checks that
each holds exactly its chunk's runs with the expected scenario hashes (a copied,
stale or foreign part is refused, naming it), and skips those chunks.

The row schema is fixed (:func:`schema`) so that every part agrees: the run's
identity (``run_index``, ``scenario``, ``scenario_hash``, ``version``, ...), its
parameters (``param.<key>``), the outcome and every field of
:class:`controllers.sim.metrics.Metrics` as ``patrolnav run --json`` writes it.
"""

from __future__ import annotations

import json
import os
import re
import types
import typing
from collections.abc import Iterable
from dataclasses import fields
from pathlib import Path
from typing import Any

from controllers.sim.metrics import Metrics
from controllers.support.errors import InputError
from patrolnav_mj.sweeps.expand import Plan
from patrolnav_mj.sweeps.spec import AXIS_KEYS

MANIFEST = "sweep.json"
PART_PATTERN = re.compile(r"part-(\d{5,})\.parquet")
FORMAT = 1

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
        if item.name in ("scenario",):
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
    kinds = {"bool": "bool", "rule": "string", "law": "string"}
    return kinds.get(AXIS_KEYS.get(key, "number"), "float64")


def columns(plan: Plan) -> list[tuple[str, str]]:
    """Every column of the sweep's rows, in order."""
    params = [(f"param.{key}", param_kind(key)) for key in plan.param_keys]
    return [*IDENTITY_COLUMNS, *params, *metric_columns(), SCENARIO_COLUMN]


def schema(plan: Plan) -> Any:
    """The ``pyarrow.Schema`` of the sweep's rows."""
    import pyarrow as pa

    return pa.schema([(name, _arrow_type(kind)) for name, kind in columns(plan)])


def part_name(chunk: int) -> str:
    """The file name of chunk ``chunk``'s part."""
    return f"part-{chunk:05d}.parquet"


class SweepFolder:
    """The output folder of one sweep: manifest, part files, resume checks.

    Args:
      folder: the folder (created by :meth:`prepare` when it does not exist).
      plan: the expanded sweep.
    """

    def __init__(self, folder: Path, plan: Plan) -> None:
        self.folder = folder
        self.plan = plan
        self.manifest = {
            "format": FORMAT,
            "sweep": plan.spec.name,
            "spec_sha256": plan.spec.digest,
            "seed": plan.spec.seed,
            "runs": len(plan.runs),
            "chunk_size": plan.spec.chunk_size,
            "variant": plan.spec.variant,
        }

    def check(self, *, resume: bool) -> list[int]:
        """Check the folder before any work; the chunks already done (one-line errors).

        Without ``resume`` the folder must not exist, or be empty. With it, the folder
        may hold this sweep's manifest and parts (each checked, see the module docstring).
        Nothing is written.
        """
        entries = self.check_location(resume=resume)
        if not entries:
            return []
        folder = self.folder
        shown = str(folder)
        manifest_path = folder / MANIFEST
        try:
            found = json.loads(manifest_path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            raise InputError(f"{shown}: no readable {MANIFEST}: not a sweep folder") from None
        for key, value in self.manifest.items():
            if not isinstance(found, dict) or found.get(key) != value:
                theirs = found.get(key) if isinstance(found, dict) else None
                raise InputError(
                    f"{shown}: {MANIFEST} is of another sweep ({key} = {theirs!r}, this spec "
                    f"gives {value!r}); resume with the same spec, or name a new folder"
                )
        done = []
        chunks = self.plan.chunks()
        for path in sorted(entries):
            if path.name == MANIFEST or path.name.startswith("summary."):
                continue
            match = PART_PATTERN.fullmatch(path.name)
            if match is None:
                raise InputError(f"{path}: not a part of this sweep (unexpected file)")
            chunk = int(match.group(1))
            if chunk >= len(chunks) or path.name != part_name(chunk):
                raise InputError(f"{path}: no chunk {chunk} in this sweep ({len(chunks)} chunks)")
            self._check_part(path, chunks[chunk])
            done.append(chunk)
        return done

    def check_location(self, *, resume: bool) -> list[Path]:
        """The folder's entries (temporary files left out), after the checks without the plan.

        Refused: a link, a file, a missing parent, and a non-empty folder without ``resume``.
        """
        folder = self.folder
        shown = str(folder)
        if folder.is_symlink():
            raise InputError(f"{shown}: is a symbolic link; name the folder itself")
        if not folder.exists():
            if str(folder.parent) and not folder.parent.is_dir():
                raise InputError(f"{shown}: folder {folder.parent} does not exist")
            return []
        if not folder.is_dir():
            raise InputError(f"{shown}: not a folder")
        entries = [p for p in folder.iterdir() if not _temporary(p.name)]
        if entries and not resume:
            raise InputError(
                f"{shown}: not empty (it holds {len(entries)} entries); pass --resume to "
                "continue the sweep there, or name a new folder"
            )
        return entries

    def _check_part(self, path: Path, runs: Iterable[Any]) -> None:
        import pyarrow.parquet as pq

        from patrolnav_mj import __version__

        expected = [(run.index, run.scenario_hash) for run in runs]
        try:
            table = pq.read_table(path, columns=["run_index", "scenario_hash", "version"])
        except Exception as error:  # pyarrow raises several kinds for a broken file
            raise InputError(f"{path}: unreadable part file ({type(error).__name__})") from None
        versions = set(table.column("version").to_pylist())
        if versions - {__version__}:
            other = ", ".join(sorted(str(v) for v in versions - {__version__}))
            raise InputError(
                f"{path}: written by patrolnav {other}, this is {__version__}: the dataset would "
                "mix the results of two versions; resume with that version, or name a new folder"
            )
        found = list(
            zip(
                table.column("run_index").to_pylist(),
                table.column("scenario_hash").to_pylist(),
                strict=True,
            )
        )
        if found != expected:
            indices = [index for index, _ in found]
            duplicates = len(indices) - len(set(indices))
            low, high = expected[0][0], expected[-1][0]
            what = f"{duplicates} duplicate rows, " if duplicates else ""
            raise InputError(
                f"{path}: holds {what}runs {min(indices, default=-1)}-{max(indices, default=-1)} "
                f"({len(found)} rows) where chunk expects runs {low}-{high} with their scenario "
                "hashes: a copied, stale or foreign part file; remove it to rerun that chunk"
            )

    def prepare(self) -> None:
        """Create the folder and write the manifest (atomically)."""
        from patrolnav_mj.support.atomic import write_text_atomic

        self.folder.mkdir(parents=True, exist_ok=True)
        target = self.folder / MANIFEST
        if not target.exists():
            write_text_atomic(target, json.dumps(self.manifest, indent=2) + "\n")

    def write_part(self, chunk: int, rows: list[dict[str, Any]]) -> Path:
        """Write chunk ``chunk``'s rows (in run order) as one part file, atomically."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        from patrolnav_mj.support.atomic import atomic_path

        rows = sorted(rows, key=lambda row: row["run_index"])
        table = pa.Table.from_pylist(rows, schema=schema(self.plan))
        target = self.folder / part_name(chunk)
        with atomic_path(target) as temporary:
            pq.write_table(table, temporary)
        return target


def _temporary(name: str) -> bool:
    """An atomic write's temporary file (``.NAME.<hex>.tmp...``), never a part."""
    return name.startswith(".") and ".tmp" in name


def read_rows(folder: str | os.PathLike[str]) -> Any:
    """Every row of a sweep folder as one ``pyarrow.Table``, in run order.

    Raises:
      InputError: a run index that appears twice (a duplicated part file).
    """
    import pyarrow as pa
    import pyarrow.compute as pc
    import pyarrow.parquet as pq

    parts = sorted(p for p in Path(folder).iterdir() if PART_PATTERN.fullmatch(p.name) is not None)
    if not parts:
        raise InputError(f"{folder}: no part files")
    table = pa.concat_tables([pq.read_table(p) for p in parts])
    indices = table.column("run_index")
    if len(pc.unique(indices)) != len(indices):
        raise InputError(f"{folder}: some run appears twice (a duplicated part file)")
    return table.sort_by("run_index")
