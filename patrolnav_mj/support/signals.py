"""SIGINT, SIGTERM and SIGHUP: one way to stop, whatever the signal.

While :func:`handled` is active (``patrolnav``'s ``main``), each of the three
signals raises an exception in the main thread: ``KeyboardInterrupt`` for
SIGINT, :class:`Interrupted` (a ``KeyboardInterrupt`` too) for SIGTERM and
SIGHUP. So every ``finally`` and ``except BaseException`` that cleans up after
Ctrl-C (temporary files removed, encoders and workers ended) does the same for
the others; the command line then prints one line and exits ``128 + signal``
(130, 143, 129). Only the first signal raises: later ones, which arrive while
that cleanup runs, are noted and otherwise ignored, so the cleanup is not cut
short.

Child processes (ffmpeg, render workers) are started by :func:`start_child`
in a session of their own: a Ctrl-C typed at the terminal reaches the whole
foreground process group, and a child in that group would die first and turn
the interrupt into an encoder error. Here only patrolnav gets the signal, and
ends its children itself (:func:`end_children`, and each owner's cleanup).
"""

from __future__ import annotations

import contextlib
import signal
import subprocess
import threading
import weakref
from collections.abc import Iterator, Mapping
from types import FrameType
from typing import IO, Any, Literal, overload

HANDLED = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
"""The signals that stop a command cleanly."""


class Interrupted(KeyboardInterrupt):
    """A stop request by a signal other than SIGINT (SIGTERM, SIGHUP)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


_received: list[int] = []
"""Signals received while :func:`handled` was active (the first one raised)."""

Child = subprocess.Popen[str] | subprocess.Popen[bytes]
"""A child process (its pipes carry ``str`` with ``text=True``, else ``bytes``)."""

Stream = int | IO[Any] | None
"""A child's ``stdin``, ``stdout`` or ``stderr``: a file, ``PIPE``/``DEVNULL``, or ``None``."""

_children: weakref.WeakSet[Child] = weakref.WeakSet()


_deferring: list[bool] = []
"""Non-empty while :func:`deferred` is active: a signal is noted, not raised."""


def _handler(signum: int, frame: FrameType | None) -> None:
    _received.append(signum)
    if len(_received) > 1:
        return  # already stopping: let the cleanup finish
    if _deferring:
        return  # raised by check() at the next safe point
    raise interrupt_for(signum)


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """Within the block, a signal is only noted; :func:`check` raises it at a safe point.

    For loops that wait on thread or process pools: an exception raised by a signal
    handler can land inside ``concurrent.futures.wait`` while it holds the futures' locks
    (acquired one by one), and the pool's thread then blocks on them forever. Outside
    :func:`handled` (the Python API), SIGINT is noted the same way while the block runs
    (in the main thread only).
    """
    replaced = None
    if (
        threading.current_thread() is threading.main_thread()
        and signal.getsignal(signal.SIGINT) is signal.default_int_handler
    ):
        _received.clear()
        _deferring_raised.clear()
        replaced = signal.signal(signal.SIGINT, _handler)
    _deferring.append(True)
    try:
        yield
    finally:
        _deferring.pop()
        if replaced is not None:
            signal.signal(signal.SIGINT, replaced)
    check()


def check() -> None:
    """Raise the interrupt of a signal noted by :func:`deferred` (a safe point), if any."""
    if _received and _received[0] != 0 and not _deferring_raised:
        _deferring_raised.append(True)
        raise interrupt_for(_received[0])


_deferring_raised: list[bool] = []
"""Whether :func:`check` has raised the noted signal (it is raised once)."""


def interrupt_for(signum: int) -> KeyboardInterrupt:
    """The exception that stands for ``signum``."""
    return KeyboardInterrupt() if signum == signal.SIGINT else Interrupted(signum)


def received() -> int | None:
    """The first signal received while :func:`handled` is active, or ``None``."""
    return _received[0] if _received else None


@contextlib.contextmanager
def handled() -> Iterator[None]:
    """Install the handlers of ``HANDLED`` (main thread only); restore the previous ones."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _received.clear()
    _deferring_raised.clear()
    previous = {signum: signal.getsignal(signum) for signum in HANDLED}
    for signum in HANDLED:
        signal.signal(signum, _handler)
    try:
        yield
    finally:
        _received.append(0)  # from now on a signal is only noted (see _handler)
        _deferring_raised.clear()
        end_children()
        for signum, handler in previous.items():
            signal.signal(signum, handler if handler is not None else signal.SIG_DFL)
        _received.clear()


def signal_number(error: BaseException) -> int:
    """The signal an interrupt stands for (SIGINT for a plain ``KeyboardInterrupt``)."""
    return getattr(error, "signum", signal.SIGINT)


def exit_status(error: BaseException) -> int:
    """``128 + signal``: 130 for SIGINT, 143 for SIGTERM, 129 for SIGHUP."""
    return 128 + signal_number(error)


def message(error: BaseException) -> str:
    """The one line printed when a command is stopped by ``error``."""
    name = signal.Signals(signal_number(error)).name
    return f"patrolnav: interrupted ({name}); no partial output was kept"


def translate(error: BaseException) -> BaseException:
    """``error`` of a child or a pipe, or the interrupt it follows if a signal came first."""
    first = received()
    if first:
        return interrupt_for(first)
    return error


@overload
def start_child(
    argv: list[str],
    *,
    stdin: Stream = None,
    stdout: Stream = None,
    stderr: Stream = None,
    env: Mapping[str, str] | None = None,
    text: Literal[True],
) -> subprocess.Popen[str]: ...


@overload
def start_child(
    argv: list[str],
    *,
    stdin: Stream = None,
    stdout: Stream = None,
    stderr: Stream = None,
    env: Mapping[str, str] | None = None,
    text: Literal[False] | None = None,
) -> subprocess.Popen[bytes]: ...


def start_child(
    argv: list[str],
    *,
    stdin: Stream = None,
    stdout: Stream = None,
    stderr: Stream = None,
    env: Mapping[str, str] | None = None,
    text: bool | None = None,
) -> Child:
    """``subprocess.Popen`` in a new session, ended by :func:`end_children` if still running.

    The keywords are ``Popen``'s (``text=True``: the pipes carry ``str``, else ``bytes``).
    """
    process = subprocess.Popen(
        argv,
        start_new_session=True,
        stdin=stdin,
        stdout=stdout,
        stderr=stderr,
        env=env,
        text=text,
    )
    _children.add(process)
    return process


def stop_child(process: Child, *, grace: float = 5.0) -> None:
    """End ``process``: SIGTERM, then SIGKILL after ``grace`` seconds; reap it."""
    if process.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            process.terminate()
        try:
            process.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError):
                process.kill()
            process.wait()
    _children.discard(process)


def end_children() -> None:
    """End every child started by :func:`start_child` that is still running."""
    for process in list(_children):
        stop_child(process, grace=2.0)
