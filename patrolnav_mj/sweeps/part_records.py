"""The sweep folder's checksum records (``parts.sha256``) and its bounded small reads.

:func:`read_small` reads a small regular file of the folder (the manifest, the
records) without following a link or reading past its limit; :func:`read_records`
reads ``parts.sha256`` (``sha256sum``'s format, the last line of a part winning, a
torn line skipped) and :func:`append_record` appends a part's line. Used by
:mod:`patrolnav_mj.sweeps.table`.
"""

from __future__ import annotations

import os
import re
import stat
from pathlib import Path

from controllers.support.errors import InputError
from controllers.support.regular_files import UnreadableFileError, read_regular

CHECKSUMS = "parts.sha256"
"""One ``SHA-256  part-NNNNN.parquet`` line per written part (``sha256sum``'s format)."""


def read_small(path: Path, limit: int) -> bytes | None:
    """The bytes of the regular file ``path`` if it has at most ``limit``; ``None`` if absent.

    Never follows a link, never opens a FIFO or a device, never reads more than
    ``limit + 1`` bytes (:func:`~controllers.support.regular_files.read_regular`).

    Raises:
      InputError: not a regular file, or larger than ``limit`` (one line naming it).
    """
    try:
        return read_regular(path, limit)
    except FileNotFoundError:
        return None
    except UnreadableFileError as error:
        reason = str(error)
        if reason.startswith("larger than"):
            reason += ": not written by patrolnav"
        raise InputError(f"{path}: {reason}") from None


RECORD_BYTES = 96
"""Largest line of ``parts.sha256`` (64 hex digits, two spaces, a part's name)."""

_RECORD = re.compile(r"([0-9a-f]{64})  (part-\d{5,}\.parquet)")


def read_records(folder: Path, chunks: int) -> dict[str, str]:
    """``parts.sha256`` of ``folder``: part name -> SHA-256 (hex); ``{}`` when there is none.

    One line per written part, ``sha256sum``'s format (``sha256sum -c parts.sha256``
    checks the folder); the last line of a part wins (a rerun part is appended again);
    a torn line (a write cut by ``kill -9``) matches nothing and is skipped.
    """
    data = read_small(folder / CHECKSUMS, RECORD_BYTES * (2 * chunks + 64))
    records: dict[str, str] = {}
    for line in (data or b"").decode("ascii", errors="replace").splitlines():
        match = _RECORD.fullmatch(line)
        if match is not None:
            records[match.group(2)] = match.group(1)
    return records


def append_record(folder: Path, name: str, digest: str) -> None:
    """Append ``digest  name`` to ``parts.sha256`` (after a newline if the last line is torn)."""
    line = f"{digest}  {name}\n".encode("ascii")
    handle = os.open(
        folder / CHECKSUMS,
        os.O_RDWR | os.O_APPEND | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC,
        0o644,
    )
    try:
        info = os.fstat(handle)
        if not stat.S_ISREG(info.st_mode):
            raise InputError(f"{folder / CHECKSUMS}: not a regular file")
        if info.st_size and os.pread(handle, 1, info.st_size - 1) != b"\n":
            line = b"\n" + line
        os.write(handle, line)
    finally:
        os.close(handle)
