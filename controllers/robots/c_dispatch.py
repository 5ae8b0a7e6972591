"""One process-wide MuJoCo control callback that runs each rollout's own controller.

MuJoCo has a single, process-global control callback (``mjcb_control``). To let
any number of rollouts run at once (in threads: ``mj_step`` releases the GIL),
the callback is this small C dispatcher: a table, guarded by a mutex, from an
``MjData`` address to ``(step function, context)``; for the ``MjData`` being
stepped it calls ``step(context)`` (``controllers.robots.c_controller``'s
``patrol_step``, or the rollout's C step of ``patrolnav_mj.mujoco.c_step``, which
calls it), and for any other ``MjData`` it does nothing. The table holds
``DISPATCH_SLOTS`` rollouts at once.

The C is ``csrc/dispatch.c`` (package data). The library is compiled once
(:func:`controllers.robots.c_build.compile_library`, the private cache) and loaded
with ``ctypes``. Installing it as MuJoCo's
callback is the caller's job (:mod:`patrolnav_mj.mujoco.rollout`): this module never
imports mujoco.
"""

from __future__ import annotations

import ctypes
import threading

from controllers.robots.c_build import compile_library
from controllers.robots.c_layout import source_text

DISPATCH_SLOTS = 4096
"""How many rollouts can be registered at the same time."""


def dispatch_source() -> str:
    """The dispatcher's translation unit: ``SLOTS``, then ``csrc/dispatch.c``."""
    return f"#define SLOTS {DISPATCH_SLOTS}\n" + source_text("dispatch.c")


class Dispatcher:
    """The loaded dispatcher library.

    Attributes:
      callback: ``dispatch_callback`` as a C function pointer (for ``mujoco.set_mjcb_control``).
    """

    def __init__(self, library: ctypes.CDLL) -> None:
        self.library = library
        library.dispatch_register.argtypes = [ctypes.c_void_p] * 3
        library.dispatch_register.restype = ctypes.c_int
        library.dispatch_unregister.argtypes = [ctypes.c_void_p]
        library.dispatch_unregister.restype = None
        library.dispatch_registered.restype = ctypes.c_long
        self.callback = library.dispatch_callback

    def register(self, data_address: int, step_address: int, context_address: int) -> None:
        """Run ``step(context)`` whenever MuJoCo's control callback runs for this ``MjData``."""
        if self.library.dispatch_register(data_address, step_address, context_address) != 0:
            raise RuntimeError(f"more than {DISPATCH_SLOTS} rollouts at once")

    def unregister(self, data_address: int) -> None:
        """Forget the ``MjData`` (its controller no longer runs)."""
        self.library.dispatch_unregister(data_address)

    @property
    def registered(self) -> int:
        """How many ``MjData`` have a controller now."""
        return int(self.library.dispatch_registered())


_LOCK = threading.Lock()
_DISPATCHER: list[Dispatcher | None] = []


def dispatcher() -> Dispatcher | None:
    """The process's dispatcher (compiled on first use), or ``None`` without a C compiler."""
    with _LOCK:
        if not _DISPATCHER:
            path = compile_library(dispatch_source())
            _DISPATCHER.append(None if path is None else Dispatcher(ctypes.CDLL(str(path))))
        return _DISPATCHER[0]
