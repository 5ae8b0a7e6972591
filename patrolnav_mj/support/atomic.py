"""Output files: checked before any work, written to a temporary file, renamed when complete.

An interrupted or failed write leaves the previous file (or none), never a
partial one: ``os.replace`` is atomic on POSIX within one file system.

What an output may be (:func:`check_output_target`, called before any work and
again just before the rename): a new name in a writable folder, or an existing
*regular* file that may be replaced. Refused, each with a one-line
``InputError``: an empty name, a name component longer than the file system
allows, a directory, a character or block device, a FIFO, a socket, a
symbolic link (outputs are never written through links: name the file
itself), an immutable, append-only or read-only file, and any input of the
run (the scenario file read by :func:`protect_input`, or the ``inputs``
given).
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import secrets
import stat
import struct
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path

from controllers.support.errors import InputError

MAX_PATH_BYTES = 4095
"""Longest accepted output path (Linux PATH_MAX, less the terminating NUL)."""

STORAGE_ERRNOS = frozenset(
    code
    for code in (
        errno.ENOSPC,
        errno.EFBIG,
        getattr(errno, "EDQUOT", None),
        errno.EIO,
        errno.EROFS,
    )
    if code is not None
)
"""The errors of a write that the storage refused (a full disk, ``ulimit -f``, a quota,
a device error, a read-only file system): an :class:`OutputError`, not a traceback."""


class OutputError(InputError):
    """An output could not be written (one line naming it; exit status 2, as bad input).

    The temporary file is removed and the previous output (or none) is left.
    """


_PROTECTED: set[tuple[int, int]] = set()
"""``(st_dev, st_ino)`` of the input files read by this process: never an output."""

_CREATE_FLAGS = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC

_FS_IOC_GETFLAGS = 0x80086601
_FS_IMMUTABLE_FL = 0x00000010
_FS_APPEND_FL = 0x00000020

_KINDS = (
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISFIFO, "a FIFO"),
    (stat.S_ISSOCK, "a socket"),
)


def protect_input(identity: str | os.PathLike[str] | os.stat_result) -> None:
    """Remember an input file (a path or its ``stat``) so that no output may replace it."""
    try:
        info = identity if isinstance(identity, os.stat_result) else os.stat(identity)
    except OSError:
        return
    _PROTECTED.add((info.st_dev, info.st_ino))


def show_path(path: str | os.PathLike[str]) -> str:
    """``path`` for a one-line message: control and non-printable characters escaped."""
    text = os.fspath(path)
    if isinstance(text, bytes):
        text = os.fsdecode(text)
    if text.isprintable():
        return text
    return repr(text)[1:-1]


def _name_max(folder: Path) -> int:
    for candidate in (folder, Path(".")):
        try:
            return int(os.pathconf(candidate, "PC_NAME_MAX"))
        except (OSError, ValueError):
            continue
    return 255


def _inode_flags(target: Path) -> int:
    """Linux inode flags (``chattr``) of a regular file; 0 where they cannot be read."""
    try:
        handle = os.open(target, os.O_RDONLY | os.O_NONBLOCK | os.O_NOFOLLOW | os.O_CLOEXEC)
    except OSError:
        return 0
    try:
        raw = fcntl.ioctl(handle, _FS_IOC_GETFLAGS, struct.pack("l", 0))
        return struct.unpack("l", raw)[0]
    except OSError:
        return 0
    finally:
        os.close(handle)


def _same_file(info: os.stat_result, inputs: Iterable[str | os.PathLike[str]]) -> bool:
    identity = (info.st_dev, info.st_ino)
    if identity in _PROTECTED:
        return True
    for item in inputs:
        if item is None:
            continue
        try:
            other = os.stat(item)
        except (OSError, ValueError):
            continue
        if (other.st_dev, other.st_ino) == identity:
            return True
    return False


def check_output_target(
    path: str | os.PathLike[str], *, inputs: Iterable[str | os.PathLike[str]] = ()
) -> Path:
    """Fail early (before any work) unless ``path`` may be written: one-line ``InputError``.

    Returns the target as a ``Path``. See the module docstring for what is refused.
    """
    text = os.fspath(path)
    if isinstance(text, bytes):
        text = os.fsdecode(text)
    shown = show_path(text)
    if not text.strip():
        raise InputError(f"{shown!r}: an empty output file name")
    if "\x00" in text:
        raise InputError(f"{shown}: a file name cannot contain a NUL character")
    if text.endswith(os.sep):
        raise InputError(f"{shown}: names a folder, expected a file name")
    if len(os.fsencode(text)) > MAX_PATH_BYTES:
        raise InputError(f"{shown[:60]}...: path too long (> {MAX_PATH_BYTES} bytes)")
    target = Path(text)
    folder = target.parent if str(target.parent) else Path(".")
    limit = _name_max(folder)
    for part in target.parts:
        size = len(os.fsencode(part))
        if size > limit:
            raise InputError(
                f"{shown[:60]}...: a name component is {size} bytes long "
                f"(the file system allows {limit})"
            )
    try:
        folder_info = os.stat(folder)
    except FileNotFoundError:
        raise InputError(f"{shown}: folder {show_path(folder)} does not exist") from None
    except NotADirectoryError:
        raise InputError(f"{shown}: {show_path(folder)} is not a folder") from None
    except OSError as error:
        raise InputError(f"{shown}: folder {show_path(folder)}: {error.strerror}") from None
    if not stat.S_ISDIR(folder_info.st_mode):
        raise InputError(f"{shown}: {show_path(folder)} is not a folder")
    try:
        info: os.stat_result | None = os.lstat(target)
    except FileNotFoundError:
        info = None
    except OSError as error:
        raise InputError(f"{shown}: {error.strerror}") from None
    if info is not None:
        _check_existing(target, info, folder_info, shown, inputs)
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(f"{shown}: folder {show_path(folder)} is not writable")
    return target


def _check_existing(
    target: Path,
    info: os.stat_result,
    folder_info: os.stat_result,
    shown: str,
    inputs: Iterable[str | os.PathLike[str]],
) -> None:
    mode = info.st_mode
    if stat.S_ISLNK(mode):
        raise InputError(
            f"{shown}: is a symbolic link; outputs are not written through links "
            "(name the file itself, or remove the link)"
        )
    if stat.S_ISDIR(mode):
        raise InputError(f"{shown}: is a directory, expected a file name")
    for test, kind in _KINDS:
        if test(mode):
            raise InputError(f"{shown}: is {kind}; outputs go only to regular files or new names")
    if not stat.S_ISREG(mode):
        raise InputError(f"{shown}: not a regular file; outputs go only to regular files")
    if _same_file(info, inputs):
        raise InputError(f"{shown}: is an input of this run; choose another output name")
    flags = _inode_flags(target)
    if flags & _FS_IMMUTABLE_FL:
        raise InputError(f"{shown}: the file is immutable (chattr +i); it cannot be replaced")
    if flags & _FS_APPEND_FL:
        raise InputError(f"{shown}: the file is append-only (chattr +a); it cannot be replaced")
    if not os.access(target, os.W_OK):
        raise InputError(f"{shown}: the file is not writable (read-only or immutable)")
    euid = os.geteuid()
    if (
        folder_info.st_mode & stat.S_ISVTX
        and euid != 0
        and euid not in (info.st_uid, folder_info.st_uid)
    ):
        raise InputError(
            f"{shown}: belongs to another user in a sticky folder; it cannot be replaced"
        )


check_writable = check_output_target
"""The former name of :func:`check_output_target`."""


def check_output_targets(
    outputs: Mapping[str, str | os.PathLike[str] | None],
    *,
    inputs: Iterable[str | os.PathLike[str]] = (),
) -> None:
    """:func:`check_output_target` on each given output (``None``: not asked for); distinct.

    ``outputs`` maps an option name (``"--json"``) to its value, so that two options
    naming the same file are refused too.
    """
    inputs = list(inputs)
    seen: dict[str, str] = {}
    for option, value in outputs.items():
        if value is None:
            continue
        try:
            target = check_output_target(value, inputs=inputs)
        except InputError as error:
            raise InputError(f"{option} {error}") from None
        key = os.path.realpath(target)
        if key in seen:
            raise InputError(f"{option} and {seen[key]} name the same file {show_path(target)}")
        seen[key] = option


def _temporary_name_parts(target: Path) -> tuple[str, str]:
    """Prefix and suffix of the temporary file: bounded, whatever the target's length."""
    suffix = target.suffix if len(target.suffix) <= 16 else ""
    return f".{target.name[:64]}.", ".tmp" + suffix


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success rename it to ``path``.

    The target is checked before (:func:`check_output_target`) and again just before
    the rename (it may have changed while the output was produced). On any exception
    (including ``KeyboardInterrupt`` and the interrupts of :mod:`patrolnav_mj.support.signals`)
    the temporary file is removed and ``path`` is left untouched; a write the storage
    refuses (``STORAGE_ERRNOS``: a full disk, ``ulimit -f``) becomes a one-line
    :class:`OutputError`. The temporary name
    is known before the file is created, so a signal arriving at any moment, even
    while the file is being created, cannot leave it behind.
    """
    target = check_output_target(path)
    prefix, suffix = _temporary_name_parts(target)
    folder = target.parent
    umask = os.umask(0)
    os.umask(umask)
    temporary: Path | None = None
    try:
        for _attempt in range(100):
            temporary = folder / f"{prefix}{secrets.token_hex(6)}{suffix}"
            try:
                handle = os.open(temporary, _CREATE_FLAGS, 0o600)
            except FileExistsError:
                temporary = None  # someone else's file: never removed by us
                continue
            except OSError as error:
                temporary = None
                raise InputError(
                    f"{show_path(target)}: cannot create a file: {error.strerror}"
                ) from None
            break
        else:
            raise InputError(f"{show_path(target)}: cannot find a free temporary name")
        try:
            os.fchmod(handle, 0o666 & ~umask)  # as a plain new file: 0666 less the umask
        finally:
            os.close(handle)
        try:
            yield temporary
        except OSError as error:
            if error.errno not in STORAGE_ERRNOS:
                raise
            raise OutputError(
                f"{show_path(target)}: cannot write it: {error.strerror or error} "
                "(the disk is full, or a quota or file-size limit is reached); "
                "nothing was written"
            ) from None
        check_output_target(target)  # what is there now, just before replacing it
        try:
            os.replace(temporary, target)
        except OSError as error:
            if error.errno in (errno.EPERM, errno.EACCES, errno.EISDIR, errno.EROFS):
                raise InputError(
                    f"{show_path(target)}: cannot replace it: {error.strerror}"
                ) from None
            raise
    finally:
        if temporary is not None:
            with contextlib.suppress(FileNotFoundError):
                temporary.unlink()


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
