"""Outputs never clobber: what an output may be is checked before any work (issue 11, point 4).

Each case gives ``run`` (or ``render``, ``figures``, ``scenarios``) a hostile output
target and asserts: exit status 2, exactly one line on stderr naming the problem, no
traceback, no simulation started, a time bound, and the folder unchanged (a snapshot of
every entry: kind, size, content, inode). Negative controls: a new name and an existing
regular file are written.
"""

from __future__ import annotations

import importlib
import os
import stat
import subprocess
import time
from pathlib import Path

import pytest

from patrolnav_mj.cli import main
from patrolnav_mj.scenarios.files import dump_scenario, load_builtin
from patrolnav_mj.support import atomic
from tests.hardening_helpers import snapshot

TIME_BOUND_S = 10.0


@pytest.fixture
def scene(tmp_path, monkeypatch):
    """A folder with a scenario file, and a trap that fails if a simulation starts."""
    scenario = tmp_path / "scene.toml"
    scenario.write_text(dump_scenario(load_builtin("paper-fig1")))
    (tmp_path / "old.json").write_text("old\n")
    monkeypatch.chdir(tmp_path)
    import controllers.sim.kinematic

    def forbidden(*args, **kwargs):
        raise AssertionError("the simulation started")

    monkeypatch.setattr(controllers.sim.kinematic, "run_kinematic", forbidden)
    return tmp_path


def _make_char_device(path: Path) -> None:
    try:
        os.mknod(path, stat.S_IFCHR | 0o666, os.makedev(1, 3))  # a copy of /dev/null
    except (PermissionError, OSError):
        pytest.skip("cannot create a device node here (needs root)")


def _make_fifo(path: Path) -> None:
    os.mkfifo(path)


def _make_directory(path: Path) -> None:
    path.mkdir()


def _make_symlink(path: Path) -> None:
    path.symlink_to("old.json")


def _make_dangling_symlink(path: Path) -> None:
    path.symlink_to("/nonexistent/target.json")


def _make_hard_link_to_input(path: Path) -> None:
    os.link(path.parent / "scene.toml", path)


def _make_immutable(path: Path) -> None:
    path.write_text("immutable\n")
    if subprocess.run(["chattr", "+i", str(path)], capture_output=True).returncode != 0:
        pytest.skip("chattr +i is not available here")


LONG = "a" * 300 + ".json"

# (label, how to prepare the target or None, the --json value, fragment of the one line)
HOSTILE = [
    ("character device", _make_char_device, "dev.json", "is a character device"),
    ("fifo", _make_fifo, "pipe.json", "is a FIFO"),
    ("directory", _make_directory, "folder.json", "is a directory"),
    ("trailing slash", None, "newfolder/", "names a folder"),
    ("the input scenario", None, "scene.toml", "is an input of this run"),
    ("a hard link to the input", _make_hard_link_to_input, "alias.json", "input of this run"),
    ("symlink to a regular file", _make_symlink, "link.json", "is a symbolic link"),
    ("dangling symlink", _make_dangling_symlink, "dangling.json", "is a symbolic link"),
    ("empty name", None, "", "an empty output file name"),
    ("blank name", None, "  ", "an empty output file name"),
    ("300-character component", None, LONG, "name component is 305 bytes"),
    ("missing folder", None, "nowhere/out.json", "does not exist"),
    ("control characters", _make_fifo, "pipe\x1b[31m.json", r"pipe\x1b[31m.json: is a FIFO"),
    ("immutable file", _make_immutable, "frozen.json", "immutable"),
]


@pytest.mark.parametrize(
    ("label", "prepare", "target", "fragment"), HOSTILE, ids=[case[0] for case in HOSTILE]
)
def test_hostile_output_is_refused_before_any_work(scene, capsys, label, prepare, target, fragment):
    if prepare is not None:
        prepare(scene / target)
    before = snapshot(scene)
    try:
        start = time.monotonic()
        status = main(["run", "scene.toml", "--kinematic", "--json", target])
        elapsed = time.monotonic() - start
        err = capsys.readouterr().err
        assert status == 2, err
        assert err.count("\n") == 1 and err.startswith("patrolnav: error: --json"), err
        assert fragment in err and "Traceback" not in err, err
        assert elapsed < TIME_BOUND_S
        assert snapshot(scene) == before  # nothing created, replaced or removed
    finally:
        if label == "immutable file":
            subprocess.run(["chattr", "-i", str(scene / target)], check=False)


def test_two_options_naming_one_file_are_refused(scene, capsys):
    before = snapshot(scene)
    status = main(["run", "scene.toml", "--kinematic", "--json", "out", "--csv", "./out"])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and "name the same file" in err, err
    assert snapshot(scene) == before


@pytest.mark.parametrize(
    "argv",
    [
        ["render", "scene.toml", "-o", "pipe.mp4"],
        ["scenarios", "--export", "paper-fig1", "-o", "pipe.mp4"],
    ],
    ids=["render", "scenarios-export"],
)
def test_other_commands_refuse_a_fifo(scene, capsys, monkeypatch, argv):
    render_module = importlib.import_module("patrolnav_mj.video.render")

    monkeypatch.setattr(render_module, "render_video", lambda *a, **k: 1 / 0)
    os.mkfifo(scene / "pipe.mp4")
    before = snapshot(scene)
    start = time.monotonic()
    status = main(argv)
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and "is a FIFO" in err, err
    assert time.monotonic() - start < TIME_BOUND_S
    assert snapshot(scene) == before


def test_render_refuses_its_own_scenario_file_as_output(scene, capsys):
    """The scenario read by the command is remembered: no output may replace it."""
    before = snapshot(scene)
    status = main(["render", "scene.toml", "-o", "scene.toml"])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and "is an input of this run" in err, err
    assert snapshot(scene) == before


def test_render_refuses_an_empty_output_name(scene, capsys):
    before = snapshot(scene)
    status = main(["render", "scene.toml", "-o", ""])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1, err
    assert snapshot(scene) == before


def test_a_target_replaced_while_simulating_is_refused_at_the_rename(tmp_path, capsys):
    """The check runs again just before the rename: a FIFO planted meanwhile survives."""
    target = tmp_path / "late.json"
    with (
        pytest.raises(atomic.InputError, match="is a FIFO"),
        atomic.atomic_path(target) as temporary,
    ):
        temporary.write_text("new\n")
        os.mkfifo(target)  # appears while the output is produced
    assert stat.S_ISFIFO(os.lstat(target).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["late.json"]  # no temporary left


def test_temporary_names_stay_short_for_long_targets(tmp_path):
    target = tmp_path / ("b" * 250 + ".json")  # legal name; its temporary must be legal too
    atomic.write_text_atomic(target, "ok\n")
    assert target.read_text() == "ok\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == [target.name]


# -- negative controls: what is allowed is written ---------------------------------------


@pytest.fixture
def real_run(tmp_path, monkeypatch):
    scenario = tmp_path / "scene.toml"
    scenario.write_text(dump_scenario(load_builtin("paper-fig1")))
    (tmp_path / "old.json").write_text("old\n")
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.mark.parametrize("target", ["new.json", "old.json"], ids=["new name", "regular file"])
def test_a_new_name_or_a_regular_file_is_written(real_run, capsys, target):
    status = main(["run", "scene.toml", "--kinematic", "--duration", "2", "--json", target, "-q"])
    err = capsys.readouterr().err
    assert status != 2 and "Traceback" not in err, err  # a completed run (its outcome aside)
    assert (real_run / target).read_text().startswith("{")
    assert stat.S_ISREG(os.lstat(real_run / target).st_mode)
    assert sorted(p.name for p in real_run.iterdir()) == sorted({"scene.toml", "old.json", target})


def test_a_symlinked_folder_is_fine(real_run, capsys):
    (real_run / "real").mkdir()
    (real_run / "via").symlink_to("real")
    status = main(["scenarios", "--export", "paper-fig1", "-o", "via/out.toml"])
    assert status == 0, capsys.readouterr().err
    assert (real_run / "real" / "out.toml").read_text().startswith('name = "paper-fig1"')


# -- names used in file names ------------------------------------------------------------

UNSAFE_NAMES = [
    ("parent traversal", "../../x"),
    ("absolute", "/tmp/x"),
    ("hidden", ".hidden"),
    ("slash", "a/b"),
    ("space", "a b"),
    ("double dot", "a..b"),
    ("leading dash", "-rf"),
    ("non-ascii", "caf\u00e9"),
]


@pytest.mark.parametrize(("label", "name"), UNSAFE_NAMES, ids=[n[0] for n in UNSAFE_NAMES])
@pytest.mark.parametrize("command", ["render", "figures", "run"])
def test_unsafe_scenario_names_are_refused_at_load(
    tmp_path, capsys, monkeypatch, command, label, name
):
    text = dump_scenario(load_builtin("paper-fig1")).replace(
        'name = "paper-fig1"', f'name = "{name}"'
    )
    scenario = tmp_path / "scene.toml"
    scenario.write_text(text)
    out = tmp_path / "out"
    out.mkdir()
    monkeypatch.chdir(out)
    before = snapshot(tmp_path)
    argv = {
        "render": ["render", str(scenario), "-q"],
        "figures": ["figures", str(scenario), "-o", str(out)],
        "run": ["run", str(scenario), "--kinematic"],
    }[command]
    start = time.monotonic()
    status = main(argv)
    err = capsys.readouterr().err
    assert time.monotonic() - start < TIME_BOUND_S
    assert status == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "is not allowed" in err and "output file names" in err, err
    assert snapshot(tmp_path) == before


def test_safe_names_are_accepted():
    from patrolnav_mj.scenarios.files import check_safe_name

    for name in ("paper-fig4", "a", "A.b_c-1", "v2.0"):
        check_safe_name(name)  # negative control: no error
