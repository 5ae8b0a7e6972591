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
  the manifest says; anything else is rebuilt, not loaded.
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


def file_sha256(path: Path) -> str:
    """SHA-256 (hex) of the bytes of ``path``."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _manifest_path(library: Path) -> Path:
    return library.with_suffix(".json")


def verified(library: Path, source_digest: str) -> bool:
    """Whether ``library`` may be loaded: ours, private, and hashing to its manifest's record."""
    try:
        info = os.lstat(library)
        if not stat.S_ISREG(info.st_mode) or info.st_uid != os.geteuid():
            return False
        if info.st_mode & 0o022:
            return False
        record = json.loads(_manifest_path(library).read_text(encoding="utf-8"))
        return (
            isinstance(record, dict)
            and record.get("source_sha256") == source_digest
            and record.get("library_sha256") == file_sha256(library)
        )
    except (OSError, ValueError):
        return False


def _write_manifest(library: Path, source_digest: str) -> None:
    record = {"source_sha256": source_digest, "library_sha256": file_sha256(library)}
    manifest = _manifest_path(library)
    handle, temporary = tempfile.mkstemp(prefix=".manifest.", dir=library.parent)
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as stream:
            json.dump(record, stream)
        os.replace(temporary, manifest)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)


def compile_library(
    source: str, folder: Path | None = None, include: Path | None = None
) -> Path | None:
    """Compile ``source`` to a shared library (cached); ``None`` when no compiler works.

    A cached library is returned only when :func:`verified`; otherwise it is rebuilt.
    ``include``: a header folder for ``-I`` (the source must name it, e.g. in a comment,
    since the cache is keyed by the source alone).
    """
    cc = compiler()
    if cc is None:
        return None
    source_digest = hashlib.sha256(source.encode()).hexdigest()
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
        os.replace(built, library)  # atomic: concurrent builders agree
    _write_manifest(library, source_digest)
    return library if verified(library, source_digest) else None
