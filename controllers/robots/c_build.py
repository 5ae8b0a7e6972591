"""The private cache of compiled controllers (:mod:`controllers.robots.c_controller`).

A compiled controller is native code loaded into the process with ``ctypes``:
whoever can write the cache can run code as the user. So:

* the cache is ``$XDG_CACHE_HOME/patrolnav/native`` (default
  ``~/.cache/patrolnav/native``), created with mode 0700. Before anything is
  loaded from it, the folder and its two parents are checked: each must be a
  real directory (not a link) owned by the user, and not writable by group or
  others (a parent may be so only with the sticky bit, as ``/tmp``). A folder
  failing a check is not used at all;
* when that folder is not usable, a fresh private ``tempfile.mkdtemp()``
  folder serves for this process (removed at exit), never a predictable
  shared path;
* each library ``patrol_<sha256 of the C source>.so`` has a manifest
  ``patrol_<...>.json`` written atomically after the build, recording the
  SHA-256 of the library file. A library is loaded only when it is a regular
  file owned by the user, not writable by others, and its bytes hash to what
  the manifest says; anything else is rebuilt, not loaded;
* anything unexpected where a library or a manifest should be (a directory, a FIFO, a
  device, a link, a manifest over 4 kB or nested too deeply) is ignored and replaced by
  the rebuild: reads are bounded, never follow links and never open special files
  (``lstat`` + ``S_ISREG``, ``O_NOFOLLOW | O_NONBLOCK``).
"""

from __future__ import annotations

import atexit
import contextlib
import hashlib
import json
import os
import shutil
import stat
import subprocess
import tempfile
from pathlib import Path

from controllers.support.regular_files import (
    READ_FLAGS,
    UnreadableFileError,
    file_sha256,
    read_regular,
)

_FALLBACK: list[Path] = []
"""The private temporary folder of this process, once made."""


def compiler() -> str | None:
    """The C compiler to use (``$CC``, ``cc``, ``gcc`` or ``clang``), or ``None``."""
    for candidate in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if candidate and shutil.which(candidate):
            return shutil.which(candidate)
    return None


def private_folder_problem(folder: Path, *, sticky_ok: bool = False) -> str | None:
    """Why ``folder`` may not hold code to load (``None``: it may).

    It must be a directory (not a symbolic link) owned by the effective user and not
    writable by group or others (``sticky_ok``: unless the sticky bit is set).
    """
    try:
        info = os.lstat(folder)
    except OSError as error:
        return f"{folder}: {error.strerror}"
    if stat.S_ISLNK(info.st_mode):
        return f"{folder}: is a symbolic link"
    if not stat.S_ISDIR(info.st_mode):
        return f"{folder}: not a directory"
    if info.st_uid != os.geteuid():
        return f"{folder}: owned by uid {info.st_uid}, not by this user ({os.geteuid()})"
    if info.st_mode & 0o022 and not (sticky_ok and info.st_mode & stat.S_ISVTX):
        return f"{folder}: writable by group or others (mode {stat.S_IMODE(info.st_mode):04o})"
    return None


def _user_folder() -> Path | None:
    """``$XDG_CACHE_HOME/patrolnav/native`` if it is (or can be made) private, else ``None``."""
    base = os.environ.get("XDG_CACHE_HOME") or ""
    if not os.path.isabs(base):  # the XDG rule: a relative value is ignored
        try:
            base = str(Path.home() / ".cache")
        except (RuntimeError, KeyError):
            return None
    base_path = Path(base)
    top = base_path / "patrolnav"
    folder = top / "native"
    try:
        base_path.mkdir(mode=0o700, parents=True, exist_ok=True)
        for level in (top, folder):
            with contextlib.suppress(FileExistsError):
                level.mkdir(mode=0o700)
    except OSError:
        return None
    try:
        base_info = os.stat(base_path)
    except OSError:
        return None
    base_unsafe = base_info.st_mode & 0o022 and not base_info.st_mode & stat.S_ISVTX
    if base_unsafe or any(private_folder_problem(level) for level in (top, folder)):
        return None
    try:
        os.chmod(folder, 0o700)  # ours and not writable by others: make it private to read too
    except OSError:
        return None
    if not os.access(folder, os.W_OK | os.X_OK):
        return None
    return folder


def _temporary_folder() -> Path:
    if not _FALLBACK:
        folder = Path(tempfile.mkdtemp(prefix="patrolnav-native-"))  # fresh, 0700, ours
        atexit.register(shutil.rmtree, folder, True)
        _FALLBACK.append(folder)
    return _FALLBACK[0]


def cache_folder() -> Path:
    """The folder compiled controllers are cached in (see the module docstring)."""
    return _user_folder() or _temporary_folder()


MAX_MANIFEST_BYTES = 4096
"""Largest manifest read (it holds two hex digests): a bigger one is junk, rebuilt."""

MAX_LIBRARY_BYTES = 64 * 2**20
"""Largest library hashed (a compiled controller is about 100 kB)."""


def _regular_bytes(path: Path, limit: int) -> bytes | None:
    """The bytes of ``path`` if it is a regular file (not a link) of at most ``limit``.

    ``None`` for anything else: absent, a directory, a FIFO, a device, a socket, a link
    (to ``/dev/zero`` or anywhere), or too large (:func:`read_regular`).
    """
    try:
        return read_regular(path, limit)
    except (OSError, UnreadableFileError):
        return None


def _library_sha256(library: Path) -> str | None:
    """SHA-256 of the regular file ``library`` (not a link, at most ``MAX_LIBRARY_BYTES``)."""
    try:
        handle = os.open(library, READ_FLAGS)
    except OSError:
        return None
    try:
        info = os.fstat(handle)
        if not stat.S_ISREG(info.st_mode) or info.st_size > MAX_LIBRARY_BYTES:
            return None
        digest = hashlib.sha256()
        size = 0
        while block := os.read(handle, 1 << 20):
            size += len(block)
            if size > MAX_LIBRARY_BYTES:
                return None
            digest.update(block)
        return digest.hexdigest()
    except OSError:
        return None
    finally:
        os.close(handle)


def _manifest_path(library: Path) -> Path:
    return library.with_suffix(".json")


def read_manifest(library: Path) -> dict[str, object] | None:
    """The manifest of ``library``, or ``None`` if it is missing or junk.

    Junk: not a regular file (a directory, a FIFO, a device, a link), larger than
    ``MAX_MANIFEST_BYTES``, not UTF-8 JSON, nested too deeply for the parser, not an
    object. Never blocks, never reads more than the limit.
    """
    data = _regular_bytes(_manifest_path(library), MAX_MANIFEST_BYTES)
    if data is None:
        return None
    try:
        record = json.loads(data.decode("utf-8"))
    except (ValueError, RecursionError):
        return None
    return record if isinstance(record, dict) else None


def verified(library: Path, source_digest: str) -> bool:
    """Whether ``library`` may be loaded: ours, private, and hashing to its manifest's record."""
    try:
        info = os.lstat(library)
    except OSError:
        return False
    if not stat.S_ISREG(info.st_mode) or info.st_uid != os.geteuid():
        return False
    if info.st_mode & 0o022:
        return False
    record = read_manifest(library)
    if record is None or record.get("source_sha256") != source_digest:
        return False
    digest = _library_sha256(library)
    return digest is not None and record.get("library_sha256") == digest


def _clear(path: Path) -> bool:
    """Make room for a regular file at ``path``: remove junk there; whether there is room.

    A regular file stays (``os.replace`` replaces it atomically); a link, a FIFO, a
    device or a socket is unlinked (never followed), a directory removed with its
    contents (the cache folder is private, so nothing there is anyone else's).
    """
    try:
        info = os.lstat(path)
    except FileNotFoundError:
        return True
    except OSError:
        return False
    try:
        if stat.S_ISDIR(info.st_mode):
            shutil.rmtree(path)
        elif not stat.S_ISREG(info.st_mode):
            os.unlink(path)
    except OSError:
        return False
    return True


def _write_manifest(library: Path, source_digest: str) -> None:
    record = {"source_sha256": source_digest, "library_sha256": file_sha256(library)}
    manifest = _manifest_path(library)
    handle, temporary = tempfile.mkstemp(prefix=".manifest.", dir=library.parent)
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as stream:
            json.dump(record, stream)
        if _clear(manifest):
            os.replace(temporary, manifest)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)


def compile_library(
    source: str,
    folder: Path | None = None,
    include: Path | None = None,
    build_key: str = "",
) -> Path | None:
    """Compile ``source`` to a shared library (cached); ``None`` when no compiler works.

    A cached library is returned only when :func:`verified`; otherwise it is rebuilt.
    ``include``: a header folder for ``-I``; ``build_key``: what else the build depends on
    (the MuJoCo version whose headers it includes). The cache key is the source's digest,
    with the include folder and ``build_key`` folded in when given.
    """
    cc = compiler()
    if cc is None:
        return None
    keyed = source
    if include is not None or build_key:
        keyed = f"{source}\0{include}\0{build_key}"
    source_digest = hashlib.sha256(keyed.encode()).hexdigest()
    folder = folder or cache_folder()
    library = folder / f"patrol_{source_digest[:24]}.so"
    if verified(library, source_digest):
        return library
    with tempfile.TemporaryDirectory(dir=folder) as work:
        c_file = Path(work) / "patrol.c"
        c_file.write_text(source)
        built = Path(work) / "patrol.so"
        command = [cc, "-O2", "-ffp-contract=off", "-fPIC", "-shared", "-o", str(built),
                   str(c_file), "-lm"]  # fmt: skip
        if include is not None:
            command[1:1] = ["-I", str(include)]
        try:
            subprocess.run(command, check=True, capture_output=True, timeout=120)
        except (OSError, subprocess.SubprocessError):
            return None
        os.chmod(built, 0o700)
        try:
            if not _clear(library):
                raise OSError(f"{library}: cannot be replaced")
            os.replace(built, library)  # atomic: concurrent builders agree
        except OSError:  # junk that will not go: build where nothing is in the way
            if folder in _FALLBACK:
                return None
            return compile_library(source, _temporary_folder(), include, build_key)
    try:
        _write_manifest(library, source_digest)
    except OSError:
        return None
    return library if verified(library, source_digest) else None
