"""Helpers of the hardening tests (issue 11)."""

from __future__ import annotations

import hashlib
import os
import stat
import subprocess
import sys
import time
from pathlib import Path

PATROLNAV = str(Path(sys.executable).with_name("patrolnav"))


def run_measured(args: list[str], folder: Path, text: str | None, target: str = "s.toml") -> dict:
    """``patrolnav ARGS`` in ``folder`` (``text`` written to ``target`` first).

    Returns the exit status, stdout, stderr, the CPU seconds of the process and its
    children (``wait4``: independent of the machine's load), the wall seconds, and
    whether the folder is unchanged (:func:`snapshot`). Budgets at their defaults.
    """
    if text is not None:
        (folder / target).write_text(text)
    before = snapshot(folder)
    start = time.monotonic()
    process = subprocess.Popen(
        [PATROLNAV, *args],
        cwd=folder,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PATROLNAV_CHECK_BUDGET_S": ""},
    )
    stdout, stderr = process.stdout.read(), process.stderr.read()
    _, status, usage = os.wait4(process.pid, 0)
    process.returncode = os.waitstatus_to_exitcode(status)
    process.stdout.close()
    process.stderr.close()
    return {
        "status": process.returncode,
        "stdout": stdout,
        "stderr": stderr,
        "cpu": usage.ru_utime + usage.ru_stime,
        "wall": time.monotonic() - start,
        "unchanged": snapshot(folder) == before,
    }


def snapshot(folder: Path) -> dict:
    """Every entry under ``folder``: kind, inode, size and content hash (links not followed)."""
    entries = {}
    for root, dirs, files in os.walk(folder):
        for name in dirs + files:
            path = Path(root) / name
            info = os.lstat(path)
            content = None
            if stat.S_ISREG(info.st_mode):
                content = hashlib.sha256(path.read_bytes()).hexdigest()
            elif stat.S_ISLNK(info.st_mode):
                content = os.readlink(path)
            entries[str(path.relative_to(folder))] = (
                stat.S_IFMT(info.st_mode),
                info.st_ino,
                info.st_size,
                content,
            )
    return entries
