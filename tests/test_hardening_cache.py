"""The compiled-controller cache is private (issue 11, point 5).

A library is planted where the cache would look for it; its constructor writes a
marker file when it is loaded. Each hostile case (a folder with the wrong mode or
owner, a symlinked folder, a library whose hash does not match the manifest, the old
predictable temporary folder) must end with the marker absent: the planted library is
never loaded. Negative control: the same plant in a private folder with a matching
manifest *is* loaded (so the marker test can fail), and a cache that is private keeps
and reuses its libraries.
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import os
import shutil
import stat
import subprocess
import tempfile
import time
from pathlib import Path

import pytest

from controllers.robots import c_build as native_cache

pytestmark = pytest.mark.skipif(native_cache.compiler() is None, reason="no C compiler")

SOURCE = "int patrol_answer(void) { return 42; }\n"
"""What the cache is asked for."""

DIGEST = hashlib.sha256(SOURCE.encode()).hexdigest()
LIBRARY_NAME = f"patrol_{DIGEST[:24]}.so"


def _planted_source(marker: Path) -> str:
    return (
        "#include <stdio.h>\n"
        "__attribute__((constructor)) static void planted(void) {\n"
        f'  FILE *f = fopen("{marker}", "w"); if (f) {{ fputs("owned", f); fclose(f); }}\n'
        "}\n"
        "int patrol_answer(void) { return 666; }\n"
    )


@pytest.fixture(scope="module")
def planted_library(tmp_path_factory):
    """A shared library that writes a marker when loaded, and the marker's path."""
    folder = tmp_path_factory.mktemp("plant")
    marker = folder / "marker"
    c_file = folder / "planted.c"
    c_file.write_text(_planted_source(marker))
    library = folder / "planted.so"
    subprocess.run(
        [native_cache.compiler(), "-shared", "-fPIC", "-o", str(library), str(c_file)],
        check=True,
        capture_output=True,
    )
    return library, marker


def plant(folder: Path, library: Path, *, manifest_hash: str | None) -> Path:
    """Copy the planted library to where the cache looks for SOURCE, with a manifest."""
    folder.mkdir(parents=True, exist_ok=True)
    target = folder / LIBRARY_NAME
    shutil.copyfile(library, target)
    os.chmod(target, 0o700)
    record = {"source_sha256": DIGEST, "library_sha256": manifest_hash}
    (folder / LIBRARY_NAME).with_suffix(".json").write_text(json.dumps(record))
    return target


def load_answer(path: Path) -> int:
    return ctypes.CDLL(str(path)).patrol_answer()


@pytest.fixture
def cache_home(tmp_path, monkeypatch):
    """XDG_CACHE_HOME in a fresh folder; the process's temporary fallback forgotten."""
    home = tmp_path / "cache"
    home.mkdir(mode=0o700)
    monkeypatch.setenv("XDG_CACHE_HOME", str(home))
    monkeypatch.setattr(native_cache, "_FALLBACK", [])
    return home


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _wrong_mode(home: Path, library: Path) -> None:
    folder = home / "patrolnav" / "native"
    plant(folder, library, manifest_hash=_sha(library))
    os.chmod(folder, 0o777)


def _group_writable(home: Path, library: Path) -> None:
    folder = home / "patrolnav" / "native"
    plant(folder, library, manifest_hash=_sha(library))
    os.chmod(folder, 0o770)


def _wrong_owner(home: Path, library: Path) -> None:
    if os.geteuid() != 0:
        pytest.skip("changing a folder's owner needs root")
    folder = home / "patrolnav" / "native"
    plant(folder, library, manifest_hash=_sha(library))
    os.chmod(folder, 0o700)
    os.chown(folder, 12345, 12345)


def _parent_world_writable(home: Path, library: Path) -> None:
    folder = home / "patrolnav" / "native"
    plant(folder, library, manifest_hash=_sha(library))
    os.chmod(folder, 0o700)
    os.chmod(home / "patrolnav", 0o777)  # anyone could swap 'native' for their own


def _symlinked_folder(home: Path, library: Path) -> None:
    elsewhere = home.parent / "elsewhere"
    plant(elsewhere, library, manifest_hash=_sha(library))
    os.chmod(elsewhere, 0o700)
    (home / "patrolnav").mkdir(mode=0o700)
    (home / "patrolnav" / "native").symlink_to(elsewhere)


def _wrong_hash(home: Path, library: Path) -> None:
    folder = home / "patrolnav" / "native"
    plant(folder, library, manifest_hash="0" * 64)  # not what the file hashes to
    os.chmod(folder, 0o700)


def _no_manifest(home: Path, library: Path) -> None:
    folder = home / "patrolnav" / "native"
    target = plant(folder, library, manifest_hash=None)
    target.with_suffix(".json").unlink()
    os.chmod(folder, 0o700)


def _library_writable_by_others(home: Path, library: Path) -> None:
    folder = home / "patrolnav" / "native"
    target = plant(folder, library, manifest_hash=_sha(library))
    os.chmod(folder, 0o700)
    os.chmod(target, 0o777)


HOSTILE = [
    ("folder mode 0777", _wrong_mode),
    ("folder group-writable", _group_writable),
    ("folder owned by another uid", _wrong_owner),
    ("parent world-writable", _parent_world_writable),
    ("folder is a symlink", _symlinked_folder),
    ("library hash does not match", _wrong_hash),
    ("library without a manifest", _no_manifest),
    ("library writable by others", _library_writable_by_others),
]


@pytest.mark.parametrize(("label", "prepare"), HOSTILE, ids=[c[0] for c in HOSTILE])
def test_a_planted_library_is_never_loaded(cache_home, planted_library, label, prepare):
    library, marker = planted_library
    marker.unlink(missing_ok=True)
    prepare(cache_home, library)
    start = time.monotonic()
    built = native_cache.compile_library(SOURCE)
    assert time.monotonic() - start < 60
    assert built is not None
    assert _sha(built) != _sha(library)  # rebuilt (or built elsewhere), not the plant
    assert load_answer(built) == 42
    assert not marker.exists(), "the planted library ran"
    folder = built.parent
    info = os.lstat(folder)
    assert stat.S_ISDIR(info.st_mode) and info.st_uid == os.geteuid()
    assert stat.S_IMODE(info.st_mode) == 0o700


def test_negative_control_a_matching_plant_in_a_private_folder_is_loaded(
    cache_home, planted_library
):
    """The marker does detect a load: with the manifest matching, the plant is used."""
    library, marker = planted_library
    marker.unlink(missing_ok=True)
    folder = cache_home / "patrolnav" / "native"
    target = plant(folder, library, manifest_hash=_sha(library))
    os.chmod(folder, 0o700)
    built = native_cache.compile_library(SOURCE)
    assert built == target
    assert load_answer(built) == 666 and marker.read_text() == "owned"


def test_the_cache_is_private_and_reused(cache_home):
    first = native_cache.compile_library(SOURCE)
    assert first == cache_home / "patrolnav" / "native" / LIBRARY_NAME
    assert stat.S_IMODE(os.stat(first.parent).st_mode) == 0o700
    assert stat.S_IMODE(os.stat(first.parent.parent).st_mode) == 0o700
    record = json.loads(first.with_suffix(".json").read_text())
    assert record == {"source_sha256": DIGEST, "library_sha256": _sha(first)}
    before = os.stat(first).st_mtime_ns, os.stat(first).st_ino
    second = native_cache.compile_library(SOURCE)
    assert second == first and (os.stat(second).st_mtime_ns, os.stat(second).st_ino) == before


def test_unusable_cache_home_falls_back_to_a_fresh_private_folder(
    tmp_path, monkeypatch, planted_library
):
    """Not the old predictable /tmp/patrolnav-native-<uid>, even when one is planted there."""
    library, marker = planted_library
    marker.unlink(missing_ok=True)
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("x")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))
    monkeypatch.setattr(native_cache, "_FALLBACK", [])
    predictable = Path(tempfile.gettempdir()) / f"patrolnav-native-{os.getuid()}"
    planted_here = not predictable.exists()
    if planted_here:
        plant(predictable, library, manifest_hash=_sha(library))
    try:
        built = native_cache.compile_library(SOURCE)
        assert built is not None and built.parent != predictable
        assert built.parent.name.startswith("patrolnav-native-") and built.parent.name != (
            predictable.name
        )
        info = os.stat(built.parent)
        assert stat.S_IMODE(info.st_mode) == 0o700 and info.st_uid == os.geteuid()
        assert load_answer(built) == 42 and not marker.exists()
        monkeypatch.setattr(native_cache, "_FALLBACK", [])
        assert native_cache.cache_folder() != built.parent  # fresh per process, not reused
    finally:
        if planted_here:
            shutil.rmtree(predictable, ignore_errors=True)


def test_the_real_controller_rejects_a_planted_library(
    cache_home, planted_library, paper_problems, monkeypatch
):
    """End to end: a plant under the key of paper-fig1's controller source is not loaded."""
    from controllers.robots import c_controller as native
    from patrolnav_mj.mujoco.controller_setup import python_controller

    library, marker = planted_library
    marker.unlink(missing_ok=True)
    controller = python_controller(paper_problems["paper-fig1"])
    source = native.controller_source(controller)
    name = f"patrol_{hashlib.sha256(source.encode()).hexdigest()[:24]}.so"
    folder = cache_home / "patrolnav" / "native"
    folder.mkdir(parents=True, mode=0o700)
    shutil.copyfile(library, folder / name)
    (folder / name).with_suffix(".json").write_text(
        json.dumps({"source_sha256": "forged", "library_sha256": "0" * 64})
    )
    monkeypatch.setattr(native, "_LIBRARIES", {})  # no memo
    monkeypatch.setenv("PATROLNAV_NATIVE", "1")
    compiled = native.native_controller(controller)
    assert compiled is not None
    assert compiled.library._name == str(folder / name)  # the cache looked there
    assert not marker.exists(), "the planted library ran"
    assert _sha(folder / name) != _sha(library)  # rebuilt in place of the plant
    record = json.loads((folder / name).with_suffix(".json").read_text())
    assert record["library_sha256"] == _sha(folder / name)
