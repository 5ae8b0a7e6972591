"""Issue 23, item 2: output folders a user names with ``-o`` are created with their parents.

The README's ``patrolnav sweep obstacles.toml -o runs/obstacles`` failed with "folder
runs does not exist". Each command with ``-o`` now creates the missing folders, and a
refused command removes again the ones it created (nothing is left behind).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from patrolnav_mj.cli import main
from patrolnav_mj.cli.commands import output_folder
from patrolnav_mj.video import gl

HAVE_GL = gl.probe(os.environ.get("MUJOCO_GL", "egl")) or gl.probe("osmesa")

TINY_SWEEP = """\
name = "tiny"
base = "paper-fig1"
seed = 7
samples = 1
duration_s = 1.0

[axes]
"control.rule" = ["robust", "rule14"]
"""


def _tree(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def test_export_and_scenario_export_create_the_named_folders(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["export", "paper-fig1", "-o", "models/out/fig1.xml"]) == 0
    assert main(["export", "paper-fig1", "-o", "flat.xml"]) == 0  # the reference, no folder
    assert Path("models/out/fig1.xml").read_bytes() == Path("flat.xml").read_bytes()
    assert main(["scenarios", "--export", "paper-fig2", "-o", "a/b/c/fig2.toml"]) == 0
    capsys.readouterr()
    assert main(["scenarios", "--export", "paper-fig2"]) == 0
    assert Path("a/b/c/fig2.toml").read_text() == capsys.readouterr().out


def test_a_refused_command_leaves_no_folder_behind(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    before = _tree(tmp_path)
    for argv in (
        ["export", "no-such-scenario", "-o", "new/deep/x.xml"],
        ["render", "no-such-scenario", "-o", "new/deep/x.mp4"],
        ["render", "paper-fig1", "-o", "new/deep/x.avi"],  # refused: not an .mp4
        ["render", "paper-fig1", "-o", "new/deep/x.mp4", "--duration", "-1"],
        ["scenarios", "--export", "no-such", "-o", "new/deep/x.toml"],
    ):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("patrolnav: "), (argv, err)
        assert _tree(tmp_path) == before, argv
    # a folder that was there before is kept even when the command fails
    Path("kept").mkdir()
    assert main(["export", "no-such-scenario", "-o", "kept/new/x.xml"]) == 2
    assert _tree(tmp_path) == ["kept"]


def test_a_file_in_the_way_is_one_line(tmp_path, capsys):
    blocker = tmp_path / "plain"
    blocker.write_text("x")
    assert main(["export", "paper-fig1", "-o", str(blocker / "sub" / "x.xml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot create folder" in err and "Not a directory" in err
    assert blocker.read_text() == "x"


def test_output_folder_creates_and_undoes_exactly_what_was_missing(tmp_path):
    (tmp_path / "there").mkdir()
    target = tmp_path / "there" / "a" / "b"
    with output_folder(target):
        assert target.is_dir()
    assert target.is_dir()  # kept after success
    other = tmp_path / "there" / "c" / "d"
    with pytest.raises(KeyboardInterrupt), output_folder(other):
        raise KeyboardInterrupt
    assert not (tmp_path / "there" / "c").exists() and (tmp_path / "there").is_dir()
    with output_folder(None), output_folder(""):  # nothing named: nothing created
        pass
    assert _tree(tmp_path) == ["there", "there/a", "there/a/b"]


@pytest.mark.skipif(not HAVE_GL, reason="no EGL or OSMesa here")
def test_render_creates_the_video_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = ["render", "paper-fig1", "-o", "videos/new/v.mp4", "--duration", "0.4"]
    argv += ["--width", "160", "--height", "120", "--fps", "5", "-q", "--exit-zero"]
    assert main(argv) == 0
    assert Path("videos/new/v.mp4").stat().st_size > 500


def test_the_readme_sweep_command_with_a_new_parent_folder(tmp_path):
    """``patrolnav sweep SPEC -o runs/NAME`` as the README writes it (a tiny kinematic spec)."""
    (tmp_path / "tiny.toml").write_text(TINY_SWEEP)
    command = [sys.executable, "-m", "patrolnav_mj", "sweep", "tiny.toml", "-o", "runs/tiny"]
    done = subprocess.run(
        [*command, "--kinematic", "-q"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "runs" / "tiny" / "summary.json").is_file()
    refused = subprocess.run(
        [*command[:4], "missing.toml", "-o", "other/tiny", "--kinematic", "-q"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert refused.returncode == 2 and refused.stderr.count("\n") == 1, refused.stderr
    assert not (tmp_path / "other").exists()
