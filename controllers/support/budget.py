"""Budgets for the symbolic and certified checks: stop with one line instead of running on.

Loops we control count their **steps** (:class:`Deadline`: a budget of checks, so
the verdict is a function of the input). Algorithm 1 runs in sympy, whose work is
mostly big-integer arithmetic in C: a count of Python calls does not see it (the
refused input of ``tests/test_hardening_budget.py`` made fewer than 6 million calls
in 237 CPU seconds), so :mod:`controllers.algebra.algebra_work` counts the
coefficient words its Groebner arithmetic produces, and that count decides.
:data:`ALGORITHM1_SECONDS` stays behind it as a **backstop** in CPU seconds for work
the count does not see (sympy's root finding, expansion), far above what any input
within the count needs (the degree-60 circle: 3 s quiet, up to 8 s with the 2 cores
loaded; backstop 120 s), so the load does not decide a verdict. The report's
factoring is display only: over its CPU budget the report shows the expressions
expanded, and its verdict does not change.

sympy's Groebner code cannot be interrupted reliably from inside the process
(signal handlers only run in the main thread, which may not be the one
computing; a thread cannot be killed). So :func:`run_with_time_limit` runs the
computation in a forked child process with ``RLIMIT_CPU`` set: the kernel ends
it when its CPU budget is spent (``SIGXCPU``, then ``SIGKILL``), and the parent
kills it too after ``WALL_FACTOR`` times the budget of wall-clock time (a
starved machine). The work really stops. The result comes back pickled through
a pipe; the fork costs a few milliseconds. Where ``os.fork`` does not exist the
computation runs in process, without a limit.

Loops we control check a :class:`Deadline` (process CPU time) between steps.

``PATROLNAV_CHECK_BUDGET_S`` scales every budget of this module (a number of
seconds for Algorithm 1; the others follow in proportion), for slow machines.
"""

from __future__ import annotations

import contextlib
import math
import os
import pickle
import select
import signal
import time
import warnings
from collections.abc import Callable
from typing import Any

from controllers.support.errors import InputError

ALGORITHM1_SECONDS = 120.0
"""CPU seconds after which Algorithm 1's child is killed: a backstop only.

Algorithm 1's verdict is its work count
(:data:`controllers.algebra.algebra_work.ALGORITHM1_WORK`). The largest accepted
inputs of the tests, ``(x^2 + y^2)^30 - 1`` and the 3-D circle, take about 3 s and
1 s of CPU time here on a quiet machine, and the first up to 8 s with both cores
loaded; the inputs the count refuses are refused within about 3 CPU seconds.
"""

CERTIFY_STEPS = 1000
"""Checked steps of the path checks and the Assumption 1 certificates of one scenario
(each a whole sampling or bounding pass, itself bounded by its own box or interval
count; the heaviest accepted scenes take 12)."""

WALL_FACTOR = 3.0
"""The child is killed after this many times its CPU budget of wall-clock time."""

_ENVIRONMENT = "PATROLNAV_CHECK_BUDGET_S"


class TooHardError(InputError):
    """The input is too hard to check within the budget (exit status 2, one line)."""


def scaled(seconds: float) -> float:
    """``seconds`` (or steps) scaled by ``PATROLNAV_CHECK_BUDGET_S`` (relative to Algorithm 1's)."""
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
    """A budget of steps, checked between the steps of loops we control (work, not time)."""

    def __init__(self, steps: float, what: str) -> None:
        self.steps = int(scaled(steps))
        self.what = what
        self.done = 0

    def check(self, detail: str = "") -> None:
        """Count one step; raise :class:`TooHardError` when the budget is spent."""
        self.done += 1
        if self.done > self.steps:
            tail = f" ({detail})" if detail else ""
            raise TooHardError(f"too hard to check within {self.steps} steps: {self.what}{tail}")


def too_hard_message(seconds: float, what: str, detail: str = "") -> str:
    """``"too hard to check within N s: what (detail)"`` (N: CPU seconds)."""
    tail = f" ({detail})" if detail else ""
    return f"too hard to check within {seconds:g} s: {what}{tail}"


def run_with_time_limit(
    function: Callable[..., Any], args: tuple, seconds: float, what: str
) -> Any:
    """``function(*args)`` in a forked child limited to ``seconds`` (scaled) of CPU time.

    The limit is rounded up to whole seconds (``RLIMIT_CPU``'s unit), at least 1.

    Exceptions raised by ``function`` are re-raised here (when they pickle; else
    a ``RuntimeError`` with their text).

    Raises:
      TooHardError: the budget was spent; the message names ``what``.
    """
    limit = float(max(1, math.ceil(scaled(seconds))))  # RLIMIT_CPU counts whole seconds
    if not hasattr(os, "fork"):
        return function(*args)
    read_end, write_end = os.pipe()
    with warnings.catch_warnings():  # Python >= 3.12 warns on fork with threads
        warnings.simplefilter("ignore", DeprecationWarning)
        pid = os.fork()
    if pid == 0:  # the child: compute, send, leave without running any cleanup
        _child(function, args, limit, read_end, write_end)
    os.close(write_end)
    chunks = []
    end = time.monotonic() + WALL_FACTOR * limit + 1.0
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
        status = _reap(pid, kill=not finished)
    killed = os.WIFSIGNALED(status) and os.WTERMSIG(status) in (signal.SIGXCPU, signal.SIGKILL)
    if not finished or killed:  # a killed child's data may be cut short
        raise TooHardError(too_hard_message(limit, what))
    if not chunks:
        raise RuntimeError(f"{what}: the worker process ended without a result ({status})")
    kind, value = pickle.loads(b"".join(chunks))
    if kind == "ok":
        return value
    if kind == "error":
        raise value
    raise RuntimeError(f"{what}: {value}")


def _child(function: Callable[..., Any], args: tuple, limit: float, read_end: int, write_end: int):  # noqa: ANN202
    status = 0
    try:
        os.close(read_end)
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
        for number in (signal.SIGTERM, signal.SIGHUP, signal.SIGXCPU):
            signal.signal(number, signal.SIG_DFL)
        with contextlib.suppress(ImportError, ValueError, OSError):
            import resource

            resource.setrlimit(resource.RLIMIT_CORE, (0, 0))  # SIGXCPU would dump core
            soft = int(limit)
            resource.setrlimit(resource.RLIMIT_CPU, (soft, soft + 1))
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


def _reap(pid: int, *, kill: bool) -> int:
    """Wait for the child (killing it first when asked); its wait status."""
    if kill:
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)
    try:
        return os.waitpid(pid, 0)[1]
    except ChildProcessError:
        return 0
