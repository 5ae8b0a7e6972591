"""The physics floor of a sweep: its scenes' ``mj_step`` loop with nothing else per step.

What a sweep cannot go below is MuJoCo stepping the same scenes through the same
motions. :func:`replay` steps a scene with the wheel commands a rollout logged
(``RolloutResult.wheel_commands``, ``(K, 2)`` rad/s), set by a control callback
of two stores per step (:data:`_SOURCE`: no controller, no contact scan, no
clearance, no log, no checks), in one ``mj_step(model, data, nstep)`` call
without the GIL. The commands are the ``ctrl`` values the rollout stepped with
(the log's row ``k`` is written after the controller set ``ctrl`` for step
``k``), so the replay is the rollout's own trajectory bit for bit (tested:
``tests/test_sweep_floor.py``), with the same contacts and the same solver work:
a floor of the same scenes, not of an idle robot.

:func:`bare` is the plainer floor of ``bench/rollout.py``: constant wheel commands,
no callback at all (a robot driving straight, other contacts, other solver work).

The callback finds its run through a thread-local pointer (set by
:func:`replay` in the thread that steps), so replays in threads run in parallel;
it is MuJoCo's process-wide control callback while a replay runs, so nothing else
may step with a control callback meanwhile (the benchmark runs the floor alone).
"""

from __future__ import annotations

import contextlib
import ctypes
import threading
from collections.abc import Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor

import mujoco
import numpy as np

from controllers.robots.c_build import compile_library

_SOURCE = r"""
/* patrolnav sweep floor: replay logged wheel commands, two stores per step */
struct replay { double *ctrl; const double *commands; long left, right, steps, k; };
static __thread struct replay *current = 0;

void replay_set(struct replay *r) { current = r; }

void replay_callback(const void *model, void *data) {
  (void)model; (void)data;
  struct replay *r = current;
  if (r == 0) return;
  if (r->k < r->steps) {
    r->ctrl[r->left] = r->commands[2 * r->k];
    r->ctrl[r->right] = r->commands[2 * r->k + 1];
  }
  r->k++;
}
"""


class _Replay(ctypes.Structure):
    _fields_ = [
        ("ctrl", ctypes.c_void_p),
        ("commands", ctypes.c_void_p),
        ("left", ctypes.c_long),
        ("right", ctypes.c_long),
        ("steps", ctypes.c_long),
        ("k", ctypes.c_long),
    ]


_LOCK = threading.Lock()
_LIBRARY: list[ctypes.CDLL | None] = []


def _library() -> ctypes.CDLL | None:
    """The compiled replay callback (built once, in the private cache), or ``None``."""
    with _LOCK:
        if not _LIBRARY:
            path = compile_library(_SOURCE)
            library = None if path is None else ctypes.CDLL(str(path))
            if library is not None:
                library.replay_set.argtypes = [ctypes.c_void_p]
                library.replay_set.restype = None
            _LIBRARY.append(library)
        return _LIBRARY[0]


def available() -> bool:
    """Whether the replay callback compiled (a C compiler is needed)."""
    return _library() is not None


def replay(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    commands: np.ndarray,
    left: int,
    right: int,
) -> int:
    """Step ``data`` ``len(commands)`` times, setting ``ctrl[left], ctrl[right]`` from ``commands``.

    Args:
      model: the scene's model.
      data: its data at the run's initial state (stepped in place).
      commands: ``(K, 2)`` wheel commands (rad/s), row ``k`` applied at step ``k``.
      left: the left wheel actuator's index in ``ctrl``.
      right: the right wheel actuator's index in ``ctrl``.

    Returns the number of steps ``K``. The caller installs :func:`installed` around it.
    """
    library = _library()
    if library is None:
        raise RuntimeError("the floor's replay callback needs a C compiler")
    table = np.ascontiguousarray(commands, dtype=np.float64)
    if table.ndim != 2 or table.shape[1] != 2:
        raise ValueError(f"commands must be (K, 2), got {table.shape}")
    steps = len(table)
    state = _Replay(data.ctrl.ctypes.data, table.ctypes.data, left, right, steps, 0)
    library.replay_set(ctypes.addressof(state))
    try:
        mujoco.mj_step(model, data, nstep=steps)
    finally:
        library.replay_set(None)
    if state.k != steps:
        raise RuntimeError(f"the replay callback ran {state.k} times for {steps} steps")
    return steps


@contextlib.contextmanager
def installed() -> Iterator[None]:
    """The replay callback as MuJoCo's control callback inside the ``with`` (then the previous)."""
    library = _library()
    if library is None:
        raise RuntimeError("the floor's replay callback needs a C compiler")
    previous = mujoco.get_mjcb_control()
    mujoco.set_mjcb_control(library.replay_callback)
    try:
        yield
    finally:
        mujoco.set_mjcb_control(previous)


def replay_all(
    scenes: Sequence[tuple[mujoco.MjModel, mujoco.MjData, np.ndarray, int, int]],
    workers: int,
) -> int:
    """Replay every ``(model, data, commands, left, right)`` on ``workers`` threads; the steps.

    The ``MjData`` are stepped in place (make them at the runs' initial states first).
    """
    with installed(), ThreadPoolExecutor(workers) as pool:
        return sum(pool.map(lambda item: replay(*item), scenes))


def bare(model: mujoco.MjModel, data: mujoco.MjData, steps: int) -> int:
    """``mj_step(model, data, nstep=steps)`` with no control callback (``ctrl`` as it is)."""
    previous = mujoco.get_mjcb_control()
    if previous is not None:
        raise RuntimeError("bare() steps without a control callback; one is installed")
    mujoco.mj_step(model, data, nstep=steps)
    return steps
