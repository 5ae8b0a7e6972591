"""Atomic output files: write to a temporary file in the target folder, rename when complete.

An interrupted or failed write leaves the previous file (or none), never a
partial one: ``os.replace`` is atomic on POSIX within one file system.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from controllers.errors import InputError


def check_writable(path: str | os.PathLike[str]) -> Path:
    """Fail early (before any work) if ``path`` cannot be created: one-line ``InputError``."""
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    if target.exists() and target.is_dir():
        raise InputError(f"{target}: is a directory, expected a file name")
    if not folder.exists():
        raise InputError(f"{target}: folder {folder} does not exist")
    if not folder.is_dir():
        raise InputError(f"{target}: {folder} is not a folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(f"{target}: folder {folder} is not writable")
    return target


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success rename it to ``path``.

    On any exception (including ``KeyboardInterrupt``) the temporary file is removed
    and ``path`` is left untouched.
    """
    target = check_writable(path)
    handle, temporary = tempfile.mkstemp(
        prefix=f".{target.name}.", suffix=".tmp" + target.suffix, dir=target.parent or "."
    )
    os.close(handle)
    temporary_path = Path(temporary)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(temporary_path, 0o666 & ~umask)  # mkstemp makes 0600; a plain file gets 0666 - umask
    try:
        yield temporary_path
        os.replace(temporary_path, target)
    finally:
        with contextlib.suppress(FileNotFoundError):
            temporary_path.unlink()


def write_csv_atomic(
    path: str | os.PathLike[str], header: list[str], columns: list, *, chunk: int = 20000
) -> None:
    """Write equal-length numeric ``columns`` as CSV (``%.9g``), streamed in chunks, atomically."""
    import numpy as np

    data = np.column_stack([np.asarray(c, dtype=float) for c in columns])
    with atomic_path(path) as temporary, temporary.open("w", encoding="utf-8") as handle:
        handle.write(",".join(header) + "\n")
        for start in range(0, len(data), chunk):
            np.savetxt(handle, data[start : start + chunk], fmt="%.9g", delimiter=",")


def write_text_atomic(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``path`` atomically (UTF-8)."""
    with atomic_path(path) as temporary:
        temporary.write_text(text, encoding="utf-8")
