"""Issue 23 items 11 and 12: parts verified whole by their SHA-256; one sweep per folder.

Independent computations: each part's SHA-256 by ``hashlib`` here against the folder's
``parts.sha256``; the repaired rows against the rows written before the damage.
Negative controls: an intact folder resumes (exit 0, nothing rerun); a free lock is taken.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from controllers.support.errors import InputError
from patrolnav_mj.cli import main
from patrolnav_mj.sweeps.sweep import run_sweep
from patrolnav_mj.sweeps.table import CHECKSUMS, LOCK, read_rows
from tests.hardening_helpers import snapshot

SPEC = """
name = "integrity"
base = "paper-fig1"
seed = {seed}
samples = 6
duration_s = 1.0
mode = "kinematic"
chunk_size = 2

[axes]
"start.bearing_deg" = {{ uniform = [0, 360] }}
"start.radius" = {{ uniform = [3.0, 4.5] }}
"""


@pytest.fixture
def swept(tmp_path: Path) -> tuple[Path, Path, list[dict]]:
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC.format(seed=5))
    folder = run_sweep(spec, tmp_path / "out", progress=False).folder
    return spec, folder, read_rows(folder).to_pylist()


def _records(folder: Path) -> dict[str, str]:
    lines = (folder / CHECKSUMS).read_text().splitlines()
    return {name: digest for digest, name in (line.split("  ") for line in lines)}


def test_every_part_is_recorded_with_its_sha256(swept):
    _, folder, rows = swept
    parts = sorted(p.name for p in folder.glob("part-*.parquet"))
    assert parts == ["part-00000.parquet", "part-00001.parquet", "part-00002.parquet"]
    expected = {name: hashlib.sha256((folder / name).read_bytes()).hexdigest() for name in parts}
    assert _records(folder) == expected and len(rows) == 6


def _flip_bit(path: Path, offset: int) -> None:
    data = bytearray(path.read_bytes())
    data[offset] ^= 0x04
    path.write_bytes(bytes(data))


def test_a_flipped_bit_is_refused_by_name_and_repair_reruns_it(swept, capsys):
    spec, folder, rows = swept
    # negative control: the intact folder resumes, nothing rerun, exit 0
    assert main(["sweep", str(spec), "-o", str(folder), "--resume", "-q"]) == 0
    capsys.readouterr()
    damaged = folder / "part-00001.parquet"
    _flip_bit(damaged, len(damaged.read_bytes()) // 3)  # inside the column data
    before = snapshot(folder)
    begin = time.process_time()
    assert main(["sweep", str(spec), "-o", str(folder), "--resume", "-q"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert "part-00001.parquet" in err and "SHA-256" in err and "--repair" in err, err
    assert "part-00000" not in err and "part-00002" not in err
    assert snapshot(folder) == before  # nothing written, the damaged part kept for a look
    assert time.process_time() - begin < 5  # refused before any run (a few file reads)
    with pytest.raises(InputError, match=r"part-00001\.parquet"):
        read_rows(folder)  # reading checks the same
    repaired = run_sweep(spec, folder, resume=True, repair=True, progress=False)
    assert repaired.ran == 2 and repaired.skipped == 4  # chunk 1 (runs 2-3) only
    assert read_rows(folder).to_pylist() == rows
    assert (
        _records(folder)["part-00001.parquet"] == hashlib.sha256(damaged.read_bytes()).hexdigest()
    )


def test_a_part_without_a_record_is_refused(swept, capsys):
    spec, folder, _ = swept
    (folder / "part-00002.parquet").unlink()
    other = folder.parent / "other.toml"
    other.write_text(SPEC.format(seed=9))
    foreign = run_sweep(other, folder.parent / "foreign", progress=False).folder
    (foreign / "part-00002.parquet").rename(folder / "part-00002.parquet")
    before = snapshot(folder)
    assert main(["sweep", str(spec), "-o", str(folder), "--resume", "-q"]) == 2
    err = capsys.readouterr().err
    assert "part-00002.parquet" in err and err.count("\n") == 1, err
    assert snapshot(folder) == before


def test_repair_needs_resume(swept, capsys):
    spec, folder, _ = swept
    assert main(["sweep", str(spec), "-o", str(folder.parent / "new"), "--repair", "-q"]) == 2
    assert "--resume" in capsys.readouterr().err
    assert not (folder.parent / "new").exists()


def test_a_folder_locked_by_another_sweep_is_refused_at_once(swept, capsys, monkeypatch):
    spec, folder, _ = swept
    from patrolnav_mj.sweeps import engine

    ran = []
    monkeypatch.setattr(engine, "run_one", lambda run, spec: ran.append(run) or {})
    (folder / "part-00002.parquet").unlink()  # one chunk left to do
    handle = os.open(folder / LOCK, os.O_RDWR)
    fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)  # as the running sweep holds it
    try:
        before = snapshot(folder)
        assert main(["sweep", str(spec), "-o", str(folder), "--resume", "-q"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "another patrolnav sweep" in err, err
        assert snapshot(folder) == before and ran == []
    finally:
        os.close(handle)
    # negative control: the lock released, the same command resumes the missing chunk
    monkeypatch.undo()
    assert run_sweep(spec, folder, resume=True, progress=False).ran == 2


def test_two_sweeps_with_different_specs_on_one_new_folder(tmp_path):
    """Started together: one writes the folder, the other ends with one line, exit 2."""
    specs = []
    for seed in (1, 2):
        path = tmp_path / f"spec{seed}.toml"
        path.write_text(SPEC.format(seed=seed).replace("samples = 6", "samples = 20"))
        specs.append(path)
    output = tmp_path / "out"
    processes = [
        subprocess.Popen(
            [sys.executable, "-m", "patrolnav_mj", "sweep", str(s), "-o", str(output), "-q"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for s in specs
    ]
    results = [(p.wait(timeout=300), p.communicate()[1]) for p in processes]
    statuses = sorted(status for status, _ in results)
    assert statuses == [0, 2], results
    winner = next(i for i, (status, _) in enumerate(results) if status == 0)
    (loser_err,) = [err for status, err in results if status == 2]
    assert loser_err.count("\n") == 1 and "Traceback" not in loser_err, loser_err
    assert "another patrolnav sweep" in loser_err or "not empty" in loser_err, loser_err
    rows = read_rows(output).to_pylist()
    assert len(rows) == 20 and {row["seed"] for row in rows} == {winner + 1}
