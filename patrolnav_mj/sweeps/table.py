"""The sweep's dataset: one Parquet part file per chunk of runs, written atomically.

A sweep folder holds ``sweep.json`` (the manifest: the sweep, the spec's hash, the
number of runs, the chunk size and the version), ``part-00000.parquet``, ...,
``parts.sha256`` (each part's SHA-256, one ``sha256sum`` line per part) and the lock
``sweep.lock``. Each part holds the rows of one chunk, in run order, and appears only
complete: it is written to a temporary name beside it, hashed, recorded, and renamed
(:func:`patrolnav_mj.support.atomic.atomic_path`), so an interrupt at any moment
leaves whole, recorded parts only. Resuming reads each part there whole and checks it
against its record (a flipped bit, a copied, stale or foreign part is refused, naming
it; ``--repair`` reruns it), without expanding a run; reading the dataset
(:func:`read_rows`) checks the same. A sweep holds the folder's lock
(``fcntl.flock``) while it runs: a second sweep there is refused at once.

The row schema is fixed (:func:`schema`) so that every part agrees: the run's
identity (``run_index``, ``scenario``, ``scenario_hash``, ``version``, ...), its
parameters (``param.<key>``), the outcome and every field of
:class:`controllers.sim.metrics.Metrics` as ``patrolnav run --json`` writes it.

This module holds the folder (:class:`SweepFolder`) and reads the dataset; the schema
is :mod:`patrolnav_mj.sweeps.table_schema`'s and the checksum records
:mod:`patrolnav_mj.sweeps.part_records`' (both re-exported here).
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import re
import shutil
import stat
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from controllers.support.errors import InputError
from controllers.support.regular_files import file_sha256
from patrolnav_mj.sweeps.expand import Plan
from patrolnav_mj.sweeps.part_records import (
    CHECKSUMS,
    RECORD_BYTES,
    append_record,
    read_records,
    read_small,
)
from patrolnav_mj.sweeps.table_schema import (
    IDENTITY_COLUMNS,
    SCENARIO_COLUMN,
    columns,
    metric_columns,
    param_kind,
    schema,
    version,
)

__all__ = [
    "CHECKSUMS",
    "FORMAT",
    "IDENTITY_COLUMNS",
    "LOCK",
    "MANIFEST",
    "MAX_MANIFEST_BYTES",
    "PART_PATTERN",
    "RECORD_BYTES",
    "SCENARIO_COLUMN",
    "FolderBusyError",
    "SweepFolder",
    "columns",
    "metric_columns",
    "param_kind",
    "part_name",
    "read_records",
    "read_rows",
    "read_small",
    "schema",
    "version",
]


MANIFEST = "sweep.json"
LOCK = "sweep.lock"
"""The lock file (``fcntl.flock``) held by the sweep writing the folder."""
PART_PATTERN = re.compile(r"part-(\d{5,})\.parquet")
FORMAT = 2
"""2: the manifest records the version, and each part its SHA-256 in ``parts.sha256``."""


def part_name(chunk: int) -> str:
    """The file name of chunk ``chunk``'s part."""
    return f"part-{chunk:05d}.parquet"


MAX_MANIFEST_BYTES = 65_536
"""Largest ``sweep.json`` read (it holds a few keys)."""


class FolderBusyError(InputError):
    """Another sweep holds the folder's lock."""


class SweepFolder:
    """The output folder of one sweep: manifest, part files and their checksums, the lock.

    Args:
      folder: the folder (created by :meth:`lock` when it does not exist).
      plan: the sweep (only its spec, run count and columns are used: nothing is expanded).
    """

    def __init__(self, folder: Path, plan: Plan) -> None:
        self.folder = folder
        self.plan = plan
        self.created = False
        self._top = folder
        self._lock: int | None = None
        self.manifest = {
            "format": FORMAT,
            "sweep": plan.spec.name,
            "spec_sha256": plan.spec.digest,
            "seed": plan.spec.seed,
            "runs": plan.total,
            "chunk_size": plan.spec.chunk_size,
            "variant": plan.spec.variant,
            "version": version(),
        }

    # -- before any work ------------------------------------------------------------------

    @staticmethod
    def check_location(folder: Path, *, resume: bool) -> list[Path]:
        """The folder's entries (temporary files and the lock left out); nothing written.

        Refused (one line): an empty name, a link, a file, a parent that is not a folder or
        cannot be written (missing parents are made with the folder), and a non-empty
        folder without ``resume``.
        """
        shown = str(folder)
        if not shown.strip():
            raise InputError(f"-o {shown!r}: name the sweep's folder (an empty name is refused)")
        if folder.is_symlink():
            raise InputError(f"{shown}: is a symbolic link; name the folder itself")
        if not folder.exists():
            parent = _existing_ancestor(folder)
            try:
                info = os.stat(parent)
            except OSError as error:
                raise InputError(f"{shown}: folder {parent}: {error.strerror}") from None
            if not stat.S_ISDIR(info.st_mode):
                raise InputError(f"{shown}: {parent} is not a folder")
            if not os.access(parent, os.W_OK | os.X_OK):
                raise InputError(f"{shown}: folder {parent} is not writable")
            return []
        if not folder.is_dir():
            raise InputError(f"{shown}: not a folder")
        try:
            entries = [p for p in folder.iterdir() if not _ignored(p.name)]
        except OSError as error:
            raise InputError(f"{shown}: cannot list it: {error.strerror}") from None
        if entries and not resume:
            raise InputError(
                f"{shown}: not empty (it holds {len(entries)} entries); pass --resume to "
                "continue the sweep there, or name a new folder"
            )
        return entries

    @contextlib.contextmanager
    def locked(self) -> Iterator[None]:
        """Hold the folder's lock (made with the folder and its parents if need be).

        ``fcntl.flock`` on ``sweep.lock``, non-blocking: a second sweep on the folder
        (another spec, or the same one) is refused at once, before it reads or writes
        anything there. The folders this call made are removed again when the block fails
        before any part was written (nothing half-written is left).

        Raises:
          FolderBusyError: another sweep holds the lock.
          InputError: the folder cannot be created or locked (one line, the OS's reason).
        """
        folder = self.folder
        if not folder.exists():
            top = folder
            while not top.parent.exists() and top.parent != top:
                top = top.parent
            try:
                folder.mkdir(parents=True)
                self.created = True
                self._top = top
            except FileExistsError:
                pass
            except OSError as error:  # /proc, a read-only file system, a race
                if top.exists():
                    shutil.rmtree(top, ignore_errors=True)
                raise InputError(f"{folder}: cannot create the folder: {error.strerror}") from None
        try:
            handle = os.open(
                folder / LOCK, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644
            )
        except OSError as error:
            self._remove_if_created()
            raise InputError(f"{folder}: cannot lock it: {error.strerror}") from None
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(handle)
            raise FolderBusyError(
                f"{folder}: another patrolnav sweep is writing this folder (it holds "
                f"{LOCK}); wait for it to end, or name another folder"
            ) from None
        self._lock = handle
        written = False
        try:
            yield
            written = True
        except BaseException:
            written = any(PART_PATTERN.fullmatch(p.name) for p in _listing(folder))
            raise
        finally:
            self._lock = None
            if not written:
                self._remove_if_created()
            os.close(handle)

    def _remove_if_created(self) -> None:
        if self.created:
            shutil.rmtree(self._top, ignore_errors=True)  # the folder and the parents made
            self.created = False

    def check(self, *, resume: bool, repair: bool = False) -> tuple[list[int], list[Path]]:
        """The chunks already done and the damaged parts to rerun (one-line errors).

        Without ``resume`` the folder must not exist, or be empty. With it, the folder may
        hold this sweep's manifest (the same spec, mode and version) and parts; each part
        is read whole and must hash to its line of ``parts.sha256``. A part that does not
        (a flipped bit, a copied, stale or foreign file, or one never recorded) is refused
        by name; with ``repair`` it is returned to be removed and rerun. Nothing is
        expanded and nothing is written.
        """
        entries = self.check_location(self.folder, resume=resume)
        if not entries:
            return [], []
        folder = self.folder
        shown = str(folder)
        try:
            data = read_small(folder / MANIFEST, MAX_MANIFEST_BYTES)
            found = json.loads(data) if data is not None else None
        except (InputError, ValueError, RecursionError):
            found = None
        if not isinstance(found, dict):
            raise InputError(f"{shown}: no readable {MANIFEST}: not a sweep folder")
        if found.get("format") != FORMAT:
            raise InputError(
                f"{shown}: {MANIFEST} is of format {found.get('format')!r} (an older patrolnav; "
                f"this one writes format {FORMAT}): name a new folder"
            )
        for key, value in self.manifest.items():
            theirs = found.get(key)
            if theirs == value:
                continue
            if key == "version":
                raise InputError(
                    f"{shown}: written by patrolnav {theirs}, this is {value}: the dataset "
                    "would mix the results of two versions; resume with that version, or "
                    "name a new folder"
                )
            raise InputError(
                f"{shown}: {MANIFEST} is of another sweep ({key} = {theirs!r}, this spec "
                f"gives {value!r}); resume with the same spec, or name a new folder"
            )
        chunks = self.plan.chunk_count
        records = read_records(folder, chunks)
        done: list[int] = []
        damaged: list[Path] = []
        for path in sorted(entries):
            if path.name in (MANIFEST, CHECKSUMS, LOCK) or path.name.startswith("summary."):
                continue
            match = PART_PATTERN.fullmatch(path.name)
            if match is None:
                raise InputError(f"{path}: not a part of this sweep (unexpected file)")
            chunk = int(match.group(1))
            if chunk >= chunks or path.name != part_name(chunk):
                raise InputError(f"{path}: no chunk {chunk} in this sweep ({chunks} chunks)")
            problem = self._part_problem(path, records.get(path.name))
            if problem is None:
                done.append(chunk)
            elif repair:
                damaged.append(path)
            else:
                raise InputError(f"{path}: {problem}; --resume --repair reruns its chunk")
        return done, damaged

    @staticmethod
    def _part_problem(path: Path, recorded: str | None) -> str | None:
        """Why the part at ``path`` is not the one recorded (``None``: it is)."""
        if not stat.S_ISREG(os.lstat(path).st_mode):
            return "not a regular file"
        if recorded is None:
            return (
                f"not recorded in {CHECKSUMS}: a copied, stale or foreign part file, "
                "not written by this sweep"
            )
        try:
            digest = file_sha256(path)
        except OSError as error:
            return f"unreadable ({error.strerror})"
        if digest != recorded:
            return (
                f"damaged, copied or foreign part file: its SHA-256 {digest[:16]}... is not "
                f"the {recorded[:16]}... recorded in {CHECKSUMS}"
            )
        return None

    # -- writing --------------------------------------------------------------------------

    def prepare(self, damaged: Iterable[Path] = ()) -> None:
        """Write the manifest (atomically) unless it is there; remove the ``damaged`` parts."""
        from patrolnav_mj.support.atomic import write_text_atomic

        target = self.folder / MANIFEST
        if not target.exists():
            write_text_atomic(target, json.dumps(self.manifest, indent=2) + "\n")
        for path in damaged:
            with contextlib.suppress(FileNotFoundError):
                path.unlink()

    def write_part(self, chunk: int, rows: list[dict[str, Any]]) -> Path:
        """Write chunk ``chunk``'s rows (in run order) as one part file, atomically.

        The part is written to a temporary name, hashed, its SHA-256 appended to
        ``parts.sha256``, then renamed: a part is never there without its record (a record
        without its part, after ``kill -9``, only means that chunk runs again).
        """
        import pyarrow as pa
        import pyarrow.parquet as pq

        from patrolnav_mj.support.atomic import atomic_path

        rows = sorted(rows, key=lambda row: row["run_index"])
        table = pa.Table.from_pylist(rows, schema=schema(self.plan))
        target = self.folder / part_name(chunk)
        with atomic_path(target) as temporary:
            pq.write_table(table, temporary)
            append_record(self.folder, target.name, file_sha256(temporary))
        return target


def _ignored(name: str) -> bool:
    """An atomic write's temporary file (``.NAME.<hex>.tmp...``) or the lock: never a part."""
    return name == LOCK or (name.startswith(".") and ".tmp" in name)


def _existing_ancestor(folder: Path) -> Path:
    """The nearest ancestor of ``folder`` that exists (or is a link): where it will be made."""
    parent = folder.parent if str(folder.parent) else Path(".")
    while not os.path.lexists(parent) and parent.parent != parent:
        parent = parent.parent
    return parent


def _listing(folder: Path) -> list[Path]:
    try:
        return list(folder.iterdir())
    except OSError:
        return []


def read_rows(folder: str | os.PathLike[str], *, verify: bool = True) -> Any:
    """Every row of a sweep folder as one ``pyarrow.Table``, in run order.

    Args:
      folder: the sweep's folder.
      verify: check each part whole against its SHA-256 in ``parts.sha256`` (read once:
        the bytes hashed are the bytes parsed).

    Raises:
      InputError: a part that does not hash to its record (named), a run index that
        appears twice (a duplicated part file), or no part at all.
    """
    import pyarrow as pa
    import pyarrow.compute as pc
    import pyarrow.parquet as pq

    root = Path(folder)
    parts = sorted(p for p in root.iterdir() if PART_PATTERN.fullmatch(p.name) is not None)
    if not parts:
        raise InputError(f"{folder}: no part files")
    records = read_records(root, len(parts)) if verify else {}
    tables = []
    for part in parts:
        data = part.read_bytes()
        if verify:
            digest = hashlib.sha256(data).hexdigest()
            if records.get(part.name) != digest:
                raise InputError(
                    f"{part}: its SHA-256 is not the one recorded in {CHECKSUMS} (damaged, "
                    "copied or foreign); 'patrolnav sweep SPEC -o DIR --resume --repair' "
                    "reruns its chunk"
                )
        tables.append(pq.read_table(pa.BufferReader(data)))
    table = pa.concat_tables(tables)
    indices = table.column("run_index")
    if len(pc.unique(indices)) != len(indices):
        raise InputError(f"{folder}: some run appears twice (a duplicated part file)")
    return table.sort_by("run_index")
