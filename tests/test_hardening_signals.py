"""Signals during ``patrolnav render`` (issue 11, point 4).

A real ``patrolnav render`` is started in a process group of its own (as a shell
starts a foreground job), and signalled once its temporary output exists (the
video is being written): SIGTERM and SIGHUP to the process, SIGINT to the whole
group (a terminal's Ctrl-C: ffmpeg gets it too unless it runs in its own session).
Each case asserts the exit status (143, 129, 130), exactly one line on stderr with
no traceback, the old output intact, no temporary file left, every ffmpeg it
started gone, and a time bound. The negative control: the same render, not
interrupted, replaces the old file (so "the old file is intact" can fail), and a
signal really arrived while the temporary file existed.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from patrolnav_mj.video import gl
from tests.hardening_helpers import snapshot

HAVE_GL = gl.probe(os.environ.get("MUJOCO_GL", "egl")) or gl.probe("osmesa")
pytestmark = pytest.mark.skipif(not HAVE_GL, reason="no OpenGL backend")

OLD = b"the previous video, complete"
RENDER = ["render", "paper-fig1", "-o", "video.mp4", "--width", "320", "--height", "240"]
RENDER += ["--fps", "30", "--duration", "8", "-q"]  # about 2 s of rendering after the rollout
RUN = ["run", "paper-fig4", "--duration", "3600", "-q", "--csv", "t.csv", "--json", "m.json"]


def _children(pid: int) -> set[int]:
    """Processes whose parent is ``pid`` (from /proc)."""
    found = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                found.add(int(entry.name))
    return found


def _descendants(pid: int) -> set[int]:
    found, frontier = set(), {pid}
    while frontier:
        children = set().union(*(_children(p) for p in frontier)) - found
        found |= children
        frontier = children
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _start(folder: Path, extra: tuple[str, ...] = ()) -> subprocess.Popen:
    (folder / "video.mp4").write_bytes(OLD)
    return subprocess.Popen(
        [sys.executable, "-m", "patrolnav_mj", *RENDER, *extra],
        cwd=folder,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,  # its own process group, as a shell's foreground job
    )


def _wait_for_temporary(
    folder: Path, process: subprocess.Popen, encoders_expected: int = 1, limit: float = 60
) -> set[int]:
    """Wait until the hidden temporary video exists and ffmpeg runs; every descendant."""
    deadline = time.monotonic() + limit
    while time.monotonic() < deadline:
        temporaries = [p for p in folder.iterdir() if p.name.startswith(".video.mp4.")]
        descendants = _descendants(process.pid)
        encoders = {pid for pid in descendants if "ffmpeg" in _command_line(pid)}
        if temporaries and len(encoders) >= encoders_expected:
            time.sleep(0.2)  # a few frames into the video
            return _descendants(process.pid)
        if process.poll() is not None:
            break
        time.sleep(0.02)
    process.kill()
    _out, err = process.communicate()
    pytest.fail(f"the render never started writing: {err.decode()[-500:]}")


def _command_line(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace")
    except OSError:
        return ""


CASES = [
    ("SIGTERM to the process", signal.SIGTERM, False, 143, "SIGTERM", 1),
    ("SIGHUP to the process", signal.SIGHUP, False, 129, "SIGHUP", 1),
    ("Ctrl-C to the process group", signal.SIGINT, True, 130, "SIGINT", 1),
    ("Ctrl-C to the group, 2 workers", signal.SIGINT, True, 130, "SIGINT", 2),
    ("SIGTERM, 2 workers", signal.SIGTERM, False, 143, "SIGTERM", 2),
]


@pytest.mark.parametrize(
    ("label", "signum", "group", "status", "name", "workers"), CASES, ids=[c[0] for c in CASES]
)
def test_a_signal_during_render_stops_cleanly(
    tmp_path, label, signum, group, status, name, workers
):
    longer = ("--duration", "16") if workers > 1 else ()  # time for the worker to start
    process = _start(tmp_path, ("--workers", str(workers), *longer))
    encoders = _wait_for_temporary(tmp_path, process, encoders_expected=workers)
    if group:
        os.killpg(process.pid, signum)  # what a terminal does on Ctrl-C
    else:
        os.kill(process.pid, signum)
    start = time.monotonic()
    _out, err = process.communicate(timeout=30)
    assert time.monotonic() - start < 30
    text = err.decode()
    assert process.returncode == status, text
    assert text.count("\n") == 1 and "Traceback" not in text, text
    assert f"interrupted ({name})" in text, text
    assert (tmp_path / "video.mp4").read_bytes() == OLD  # the old output, intact
    assert sorted(p.name for p in tmp_path.iterdir()) == ["video.mp4"]  # no temporary left
    deadline = time.monotonic() + 5
    while any(_alive(pid) for pid in encoders) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(_alive(pid) for pid in encoders), "a child outlived patrolnav"


def test_negative_control_an_uninterrupted_render_replaces_the_file(tmp_path):
    process = _start(tmp_path)
    _wait_for_temporary(tmp_path, process)  # the same moment the other cases signal at
    _out, err = process.communicate(timeout=60)
    assert process.returncode not in (129, 130, 143) and "Traceback" not in err.decode()
    assert (tmp_path / "video.mp4").read_bytes()[4:8] == b"ftyp", err.decode()  # a new mp4
    assert sorted(p.name for p in tmp_path.iterdir()) == ["video.mp4"]


def test_sigterm_during_a_csv_run_leaves_no_temporary(tmp_path):
    """Not only render: any command stopped by SIGTERM removes its temporaries."""
    before = snapshot(tmp_path)
    process = subprocess.Popen(
        [sys.executable, "-m", "patrolnav_mj", *RUN],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    time.sleep(3.0)  # in the rollout (an hour of simulated time)
    assert process.poll() is None, process.communicate()[1].decode()
    process.send_signal(signal.SIGTERM)
    _out, err = process.communicate(timeout=30)
    text = err.decode()
    assert process.returncode == 143 and text.count("\n") == 1, text
    assert "Traceback" not in text
    assert snapshot(tmp_path) == before
