"""Issue 23 item 9: after ``kill -9`` of a sweep, none of its processes survives.

The sweep runs on the processes backend in a session of its own; its descendants (the
forkserver, the resource tracker, the workers) are read from ``/proc`` while it runs,
with their start times (so a recycled pid is not mistaken for a survivor). After
``SIGKILL`` of the parent alone, every one of them must be gone (or a zombie, which
runs nothing) within the bound. Negative control: the descendants were there, and alive,
just before the kill.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

SPEC = """
name = "long"
base = "paper-fig1"
seed = 3
samples = 400
duration_s = 2.0
mode = "kinematic"
chunk_size = 1

[axes]
"start.bearing_deg" = { uniform = [0, 360] }
"start.radius" = { uniform = [3.0, 4.5] }
"""

SURVIVAL_BOUND_S = 10.0
"""How long the processes may take to go (the watchdogs react within a second)."""


def _stat(pid: int) -> tuple[int, str, int] | None:
    """``(ppid, state, start time in ticks)`` of ``pid``, or ``None`` when it is gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = text[text.rindex(")") + 2 :].split()
    return int(fields[1]), fields[0], int(fields[19])


def _descendants(root: int) -> dict[int, int]:
    """Every process below ``root``: pid -> start time."""
    children: dict[int, list[int]] = {}
    starts: dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit() and (info := _stat(int(entry))) is not None:
            children.setdefault(info[0], []).append(int(entry))
            starts[int(entry)] = info[2]
    found: dict[int, int] = {}
    stack = [root]
    while stack:
        for child in children.get(stack.pop(), []):
            found[child] = starts[child]
            stack.append(child)
    return found


def _alive(pid: int, start: int) -> bool:
    info = _stat(pid)
    return info is not None and info[2] == start and info[1] != "Z"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_kill_9_of_a_process_sweep_leaves_no_process(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    output = tmp_path / "out"
    argv = [sys.executable, "-m", "patrolnav_mj", "sweep", str(spec), "-o", str(output)]
    process = subprocess.Popen(
        [*argv, "-q", "--backend", "processes", "--workers", "2"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and len(list(output.glob("part-*.parquet"))) < 2:
            assert process.poll() is None, "the sweep ended before it could be killed"
            time.sleep(0.05)
        found = _descendants(process.pid)
        # negative control: the forkserver, the resource tracker and 2 workers run now
        assert len(found) >= 3 and all(_alive(p, s) for p, s in found.items()), found
        process.kill()
        process.wait(timeout=30)
        deadline = time.monotonic() + SURVIVAL_BOUND_S
        while time.monotonic() < deadline and any(_alive(p, s) for p, s in found.items()):
            time.sleep(0.05)
        survivors = {p: Path(f"/proc/{p}/cmdline").read_bytes()[:80] for p, s in found.items()
                     if _alive(p, s)}  # fmt: skip
        assert not survivors, survivors
    finally:  # only the processes this test started, by their recorded pid and start
        if process.poll() is None:
            found = _descendants(process.pid)
            process.kill()
        for pid, start in locals().get("found", {}).items():
            if _alive(pid, start):
                os.kill(pid, signal.SIGKILL)


@pytest.mark.parametrize("backend", ["processes", "threads"])
def test_ctrl_c_of_a_sweep_of_many_chunks_ends_it(tmp_path, backend):
    """2 000 chunks: Ctrl-C while the engine waits ends the sweep (exit 130, one line).

    Found while measuring: with every chunk submitted at once, the interrupt could land
    inside ``concurrent.futures.wait`` while it held some futures' locks, and the sweep
    hung for good (a MuJoCo sweep of 10 000 chunks: 3 of 5 tries; py-bt: the main thread
    in ``wait``, the pool's thread blocked in ``set_result``). This kinematic sweep did not
    hang with the old engine either in 4 tries: it guards the behaviour rather than
    reproducing the race. Now the engine notes the signal while it waits, and keeps at
    most 2 x workers tasks submitted (the MuJoCo sweep: 0 hangs in 4 tries).
    """
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC.replace("samples = 400", "samples = 2000").replace("2.0", "0.2"))
    output = tmp_path / "out"
    argv = [sys.executable, "-m", "patrolnav_mj", "sweep", str(spec), "-o", str(output)]
    process = subprocess.Popen(
        [*argv, "-q", "--backend", backend, "--workers", "2"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and len(list(output.glob("part-*.parquet"))) < 3:
            assert process.poll() is None, process.stderr.read() if process.stderr else ""
            time.sleep(0.05)
        process.send_signal(signal.SIGINT)
        _, err = process.communicate(timeout=60)  # hung before: TimeoutExpired
        assert process.returncode == 130, err
        assert err.strip().count("\n") == 0 and "interrupted" in err, err
        parts = list(output.glob("part-*.parquet"))
        assert 3 <= len(parts) < 2000
    finally:
        if process.poll() is None:
            process.kill()
