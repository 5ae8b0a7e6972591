"""Issue 23 item 10: junk in the compiled-controller cache is ignored and rebuilt.

Planted where the cache looks for a library and its manifest: a manifest nested 100 000
deep (was ``RecursionError``), a manifest or a library that is a directory (was
``IsADirectoryError``), a FIFO manifest (hung), a manifest linked to ``/dev/zero`` (read
2.8 GB, then ``MemoryError``), an oversized manifest, a FIFO library. Each case runs in
a child process with a memory limit and a timeout (a hang or an unbounded read fails the
test instead of the machine: 1 GiB of address space, 30 s); the library must come back
rebuilt in the cache, loadable (its answer, 42, what the C source returns) and recorded
with its SHA-256 (hashed here independently).
Negative control: an intact cache entry is reused, not rebuilt (same inode).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from controllers.robots import c_build

pytestmark = pytest.mark.skipif(c_build.compiler() is None, reason="no C compiler")

SOURCE = "int patrol_answer(void) { return 42; }\n"

CHILD = textwrap.dedent(
    """
    import ctypes, json, resource, sys
    resource.setrlimit(resource.RLIMIT_AS, (1 << 30, 1 << 30))  # 1 GiB: no unbounded read
    from controllers.robots import c_build
    library = c_build.compile_library(sys.argv[1])
    answer = ctypes.CDLL(str(library)).patrol_answer() if library else None
    print(json.dumps({"library": str(library), "answer": answer}))
    """
)


def _folder(home: Path) -> Path:
    return home / "patrolnav" / "native"


def _names() -> tuple[str, str]:
    import hashlib

    digest = hashlib.sha256(SOURCE.encode()).hexdigest()[:24]
    return f"patrol_{digest}.so", f"patrol_{digest}.json"


def _build(home: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", CHILD, SOURCE],
        env={**os.environ, "XDG_CACHE_HOME": str(home)},
        capture_output=True,
        text=True,
        timeout=30,  # a build takes about 1 s: a hang fails here
        cwd=Path(__file__).resolve().parents[1],
    )


def _nested(path: Path) -> None:
    path.write_text("[" * 100_000 + "]" * 100_000)


def _directory(path: Path) -> None:
    path.mkdir()
    (path / "inside").write_text("kept out of the way\n")


def _fifo(path: Path) -> None:
    os.mkfifo(path)


def _dev_zero(path: Path) -> None:
    path.symlink_to("/dev/zero")


def _oversized(path: Path) -> None:
    path.write_text(json.dumps({"source_sha256": "0" * 64, "pad": "x" * 5_000_000}))


CASES = [
    ("nested manifest", "manifest", _nested),
    ("manifest is a directory", "manifest", _directory),
    ("library is a directory", "library", _directory),
    ("FIFO manifest", "manifest", _fifo),
    ("manifest linked to /dev/zero", "manifest", _dev_zero),
    ("oversized manifest", "manifest", _oversized),
    ("FIFO library", "library", _fifo),
]


@pytest.mark.parametrize(("label", "which", "plant"), CASES, ids=[c[0] for c in CASES])
def test_junk_in_the_cache_is_ignored_and_rebuilt(tmp_path, label, which, plant):
    home = tmp_path / "cache"
    first = _build(home)  # a good entry first, so the junk replaces a real one
    assert first.returncode == 0, first.stderr
    library_name, manifest_name = _names()
    folder = _folder(home)
    target = folder / (manifest_name if which == "manifest" else library_name)
    target.unlink()
    plant(target)
    result = _build(home)
    assert result.returncode == 0, result.stderr
    found = json.loads(result.stdout)
    assert found["answer"] == 42, found
    assert Path(found["library"]).parent == folder  # rebuilt in the cache, junk replaced
    record = json.loads((folder / manifest_name).read_text())
    import hashlib

    assert (
        record["library_sha256"] == hashlib.sha256((folder / library_name).read_bytes()).hexdigest()
    )


def test_negative_control_an_intact_entry_is_reused(tmp_path):
    home = tmp_path / "cache"
    assert _build(home).returncode == 0
    library = _folder(home) / _names()[0]
    before = os.stat(library).st_ino, os.stat(library).st_mtime_ns
    again = _build(home)
    assert json.loads(again.stdout)["answer"] == 42
    assert (os.stat(library).st_ino, os.stat(library).st_mtime_ns) == before
