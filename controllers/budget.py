"""Budgets for the symbolic and certified checks: stop with one line instead of running on.

sympy's Groebner code cannot be interrupted from inside the process (a signal
handler only runs between bytecodes of the main thread and sympy's inner loops
may run for minutes in one call; a thread cannot be killed). So
:func:`run_with_time_limit` runs the computation in a forked child process and
kills it (``SIGKILL``) when its wall-clock limit is spent: the work really stops.
The result comes back pickled through a pipe; the fork costs a few
milliseconds. Where ``os.fork`` does not exist the computation runs in process,
without a limit.

``PATROLNAV_CHECK_BUDGET_S`` scales every time limit of this module (a number of
seconds for Algorithm 1; the others follow in proportion), for slow machines.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import select
import signal
import time
import warnings
from collections.abc import Callable
from typing import Any

from controllers.errors import InputError

ALGORITHM1_SECONDS = 5.0
"""Wall-clock limit of Algorithm 1 (Groebner bases, syzygies, singular set, D_V)."""

CERTIFY_SECONDS = 5.0
"""Wall-clock limit of the numeric certificates of a path (sampling, Assumption 1)."""

_ENVIRONMENT = "PATROLNAV_CHECK_BUDGET_S"


class TooHardError(InputError):
    """The input is too hard to check within the budget (exit status 2, one line)."""


def scaled(seconds: float) -> float:
    """``seconds`` scaled by ``PATROLNAV_CHECK_BUDGET_S`` (relative to Algorithm 1's limit)."""
    text = os.environ.get(_ENVIRONMENT)
    if not text:
        return seconds
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"{_ENVIRONMENT}: expected a number of seconds, got {text!r}") from None
    if not 0 < value <= 3600:
        raise InputError(f"{_ENVIRONMENT}: must be in (0, 3600] seconds, got {text!r}")
    return seconds * value / ALGORITHM1_SECONDS


class Deadline:
    """A wall-clock deadline, checked between the steps of loops we control."""

    def __init__(self, seconds: float, what: str) -> None:
        self.seconds = scaled(seconds)
        self.what = what
        self._end = time.monotonic() + self.seconds

    def check(self, detail: str = "") -> None:
        """Raise :class:`TooHardError` when the deadline has passed."""
        if time.monotonic() > self._end:
            raise TooHardError(too_hard_message(self.seconds, self.what, detail))


def too_hard_message(seconds: float, what: str, detail: str = "") -> str:
    """``"... too hard to check within N s: what (detail)"``."""
    tail = f" ({detail})" if detail else ""
    return f"too hard to check within {seconds:g} s: {what}{tail}"


def run_with_time_limit(
    function: Callable[..., Any], args: tuple, seconds: float, what: str
) -> Any:
    """``function(*args)`` in a forked child, killed after ``seconds`` (scaled).

    Exceptions raised by ``function`` are re-raised here (when they pickle; else
    a ``RuntimeError`` with their text).

    Raises:
      TooHardError: the limit was spent; the message names ``what``.
    """
    limit = scaled(seconds)
    if not hasattr(os, "fork"):
        return function(*args)
    read_end, write_end = os.pipe()
    with warnings.catch_warnings():  # Python >= 3.12 warns on fork with threads
        warnings.simplefilter("ignore", DeprecationWarning)
        pid = os.fork()
    if pid == 0:  # the child: compute, send, leave without running any cleanup
        status = 0
        try:
            os.close(read_end)
            signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
            try:
                outcome = ("ok", function(*args))
            except BaseException as error:
                outcome = ("error", error)
            try:
                data = pickle.dumps(outcome, protocol=pickle.HIGHEST_PROTOCOL)
            except Exception as error:
                data = pickle.dumps(("unpicklable", f"{type(error).__name__}: {error}"))
            view = memoryview(data)
            while view:
                written = os.write(write_end, view)
                view = view[written:]
            os.close(write_end)
        except BaseException:
            status = 1
        finally:
            os._exit(status)
    os.close(write_end)
    chunks = []
    end = time.monotonic() + limit
    finished = False
    try:
        while True:
            left = end - time.monotonic()
            if left <= 0:
                break
            ready, _, _ = select.select([read_end], [], [], left)
            if not ready:
                break
            chunk = os.read(read_end, 1 << 20)
            if not chunk:
                finished = True
                break
            chunks.append(chunk)
    finally:
        os.close(read_end)
        if not finished:
            _kill(pid)
        else:
            os.waitpid(pid, 0)
    if not finished:
        raise TooHardError(too_hard_message(limit, what))
    if not chunks:
        raise RuntimeError(f"{what}: the worker process ended without a result")
    kind, value = pickle.loads(b"".join(chunks))
    if kind == "ok":
        return value
    if kind == "error":
        raise value
    raise RuntimeError(f"{what}: {value}")


def _kill(pid: int) -> None:
    with contextlib.suppress(ProcessLookupError):
        os.kill(pid, signal.SIGKILL)
    with contextlib.suppress(ChildProcessError):
        os.waitpid(pid, 0)
