"""Issue 23 item 14: a full disk, an unwritable or impossible folder, an empty name.

Each was a raw ``OSError`` traceback with exit 1 (``ulimit -f``: ``File too large``;
``-o /proc/x``: ``FileNotFoundError``/``PermissionError``, the sweep's only after the
whole expansion), or ``sweep -o ""`` writing into the current folder. Now: one line
naming the output, exit 2, nothing half-written, checked before the runs (counted).
Negative controls: the same commands without the limit, and into a good folder.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest

from patrolnav_mj.cli import main
from patrolnav_mj.sweeps import engine
from tests.hardening_helpers import PATROLNAV, snapshot

SPEC = """
name = "io"
base = "paper-fig1"
seed = 1
samples = 4
duration_s = 1.0
mode = "kinematic"
chunk_size = 2

[axes]
"start.bearing_deg" = { uniform = [0, 360] }
"start.radius" = { uniform = [3.0, 4.5] }
"""


def _limited(bytes_: int):
    def apply() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (bytes_, bytes_))

    return apply


def _cli(args: list[str], cwd: Path, limit: int | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [PATROLNAV, *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
        preexec_fn=_limited(limit) if limit is not None else None,
    )


def _one_line(result: subprocess.CompletedProcess, *fragments: str) -> None:
    assert result.returncode == 2, result.stderr
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr, result.stderr
    for fragment in fragments:
        assert fragment in result.stderr, result.stderr


def test_a_full_disk_during_run_csv_is_one_line_and_leaves_nothing(tmp_path, capsys):
    before = snapshot(tmp_path)
    limited = _cli(["run", "paper-fig1", "--kinematic", "--csv", "t.csv", "-q"], tmp_path, 4096)
    _one_line(limited, "t.csv: cannot write it", "nothing was written")
    assert snapshot(tmp_path) == before  # no CSV, no temporary file
    # negative control: without the limit the CSV is written, larger than the limit
    assert (
        _cli(["run", "paper-fig1", "--kinematic", "--csv", "t.csv", "-q"], tmp_path).returncode == 0
    )
    assert (tmp_path / "t.csv").stat().st_size > 4096


def test_a_full_disk_during_a_sweep_is_one_line_and_leaves_no_folder(tmp_path, capsys):
    (tmp_path / "spec.toml").write_text(SPEC)
    before = snapshot(tmp_path)
    limited = _cli(["sweep", "spec.toml", "-o", "out", "-q", "--workers", "1"], tmp_path, 2048)
    _one_line(limited, "part-00000.parquet: cannot write it")
    assert snapshot(tmp_path) == before  # the folder it made is gone again
    done = main(["sweep", str(tmp_path / "spec.toml"), "-o", str(tmp_path / "out"), "-q"])
    assert done == 0  # negative control
    assert len(list((tmp_path / "out").glob("part-*.parquet"))) == 2


@pytest.fixture
def counted_runs(monkeypatch) -> list[object]:
    ran: list[object] = []
    monkeypatch.setattr(engine, "run_one", lambda run, spec: ran.append(run) or {})
    return ran


@pytest.mark.parametrize(
    ("target", "fragment"),
    [
        ("/proc/patrolnav-sweep", "cannot create"),
        ("/proc/self/patrolnav/deeper", "cannot create"),
        ("FILE/sub", "is not a folder"),
        ("", "empty name"),
    ],
)
def test_sweep_into_an_impossible_folder_is_refused_before_any_run(
    tmp_path, capsys, monkeypatch, counted_runs, target, fragment
):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "spec.toml").write_text(SPEC)
    (tmp_path / "FILE").write_text("a file\n")
    before = snapshot(tmp_path)
    assert main(["sweep", "spec.toml", "-o", target, "-q"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fragment in err, err
    assert counted_runs == [] and snapshot(tmp_path) == before
    assert not os.path.exists("/proc/patrolnav-sweep")


def test_sweep_makes_missing_parents_and_removes_them_on_failure(tmp_path, capsys, monkeypatch):
    (tmp_path / "spec.toml").write_text(SPEC)
    monkeypatch.chdir(tmp_path)
    before = snapshot(tmp_path)

    from patrolnav_mj.support.atomic import OutputError
    from patrolnav_mj.sweeps.table import SweepFolder

    def refuse(self, chunk, rows):
        raise OutputError("part: cannot write it: No space left on device")  # as atomic_path

    with monkeypatch.context() as patch:
        patch.setattr(SweepFolder, "write_part", refuse)
        assert main(["sweep", "spec.toml", "-o", "runs/deep/out", "-q"]) == 2
    assert "No space left" in capsys.readouterr().err
    assert snapshot(tmp_path) == before  # runs/ and runs/deep/ made, then removed
    assert main(["sweep", "spec.toml", "-o", "runs/deep/out", "-q"]) == 0  # control
    assert len(list(Path("runs/deep/out").glob("part-*.parquet"))) == 2
    capsys.readouterr()


@pytest.mark.parametrize(
    ("target", "fragment"),
    [("/proc/patrolnav-figures", "cannot create the folder"), ("FILE/sub", "")],
)
def test_figures_into_an_impossible_folder_is_one_line(tmp_path, target, fragment):
    (tmp_path / "FILE").write_text("a file\n")
    before = snapshot(tmp_path)
    result = _cli(["figures", "paper-fig1", "-o", target, "--duration", "1"], tmp_path)
    _one_line(result, fragment)
    assert snapshot(tmp_path) == before


@pytest.mark.slow
def test_figures_negative_control_writes_into_a_new_folder(tmp_path):
    result = _cli(["figures", "paper-fig1", "-o", "figs", "--duration", "1"], tmp_path)
    assert result.returncode == 0, result.stderr
    assert len(list((tmp_path / "figs").glob("*.png"))) == 2


if sys.platform != "linux":  # RLIMIT_FSIZE and /proc
    pytestmark = pytest.mark.skip(reason="Linux only")
