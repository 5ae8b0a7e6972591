"""Worker processes die with the sweep: ``kill -9`` of the parent leaves no process behind.

A process pool's workers block on their task queue, and the forkserver that forks them
waits for requests: neither notices that the sweep was killed, so each (about 120 MB)
would live on. Two mechanisms end them:

* :func:`die_with_parent`: Linux's ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` (through
  ``ctypes``): the kernel kills the process when its parent dies. The forkserver runs
  it at start (it is preloaded with :mod:`patrolnav_mj.sweeps.lifeline_preload`), each
  worker in its initializer (its parent is the forkserver);
* :func:`watch_parent`: a daemon thread in each worker that waits on a ``pidfd`` of the
  sweep's process (``os.pidfd_open``: no pid reuse, no polling) and ends the worker when
  it exits; where ``pidfd_open`` is missing, it polls ``os.getppid`` and the pid every
  0.2 s. It covers a forkserver started before the sweep (without the preload).

With the forkserver and the workers gone, the resource tracker reads the end of its pipe
and exits on its own.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import os
import select
import signal
import sys
import threading

PR_SET_PDEATHSIG = 1
"""``prctl`` option: the signal this process gets when its parent thread exits."""

POLL_S = 0.2
"""The fallback watchdog's period (s), where ``pidfd_open`` is not available."""


def die_with_parent() -> bool:
    """Ask the kernel for ``SIGKILL`` when the parent dies (Linux); whether it was set.

    If the parent is already gone (reparented to init before the call), exit now.
    """
    if not sys.platform.startswith("linux"):
        return False
    parent = os.getppid()
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        if libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0:
            return False
    except (OSError, AttributeError):
        return False
    if os.getppid() != parent or parent == 1:
        os._exit(1)  # the parent died before the request: nothing left to work for
    return True


def _end() -> None:
    os.kill(os.getpid(), signal.SIGKILL)


def watch_parent(pid: int) -> threading.Thread:
    """A daemon thread that kills this process as soon as process ``pid`` exits."""

    def wait_pidfd(handle: int) -> None:
        with contextlib.suppress(OSError, ValueError):
            select.select([handle], [], [])
        _end()

    def poll() -> None:
        parent = os.getppid()
        while True:
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                _end()
            except PermissionError:
                pass
            if os.getppid() != parent:
                _end()
            threading.Event().wait(POLL_S)

    target: tuple = (poll, ())
    opener = getattr(os, "pidfd_open", None)
    if opener is not None:
        try:
            target = (wait_pidfd, (opener(pid),))
        except ProcessLookupError:
            _end()  # already gone
        except OSError:
            pass  # no pidfd in this kernel: poll
    thread = threading.Thread(target=target[0], args=target[1], name="sweep-lifeline", daemon=True)
    thread.start()
    return thread
