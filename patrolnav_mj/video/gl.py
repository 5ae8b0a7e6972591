"""Choosing an offscreen OpenGL backend for MuJoCo before ``mujoco`` is imported.

MuJoCo reads ``MUJOCO_GL`` once, when the ``mujoco`` package is imported.
:func:`select_backend` respects a backend the user chose; otherwise it probes
EGL (Mesa's EGL works on CPU-only machines through llvmpipe), then OSMesa,
each in a short subprocess, and sets ``MUJOCO_GL`` (and
``PYOPENGL_PLATFORM``) to the first that can create a context.
"""

from __future__ import annotations

import os
import subprocess
import sys

from controllers.support.errors import InputError

BACKENDS = ("egl", "osmesa")
_PROBE = "import mujoco; c = mujoco.GLContext(16, 16); c.make_current(); c.free()"
INSTALL_HINT = (
    "install Mesa's EGL (Debian/Ubuntu: apt install libegl1 libgl1-mesa-dri) "
    "or OSMesa (apt install libosmesa6), or set MUJOCO_GL to a working backend"
)


class RenderError(InputError):
    """No OpenGL context could be created (one line, exit status 2)."""


def probe(backend: str, timeout: float = 60.0) -> bool:
    """Whether a MuJoCo GL context can be made with ``backend`` (in a subprocess)."""
    environment = dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend)
    try:
        process = subprocess.run(
            [sys.executable, "-c", _PROBE],
            env=environment,
            capture_output=True,
            timeout=timeout,
            check=False,
        )
    except (OSError, subprocess.TimeoutExpired):
        return False
    return process.returncode == 0


def select_backend() -> str:
    """Set ``MUJOCO_GL`` for offscreen rendering and return it.

    Raises:
      RenderError: neither EGL nor OSMesa works here (the message says what to install).
    """
    chosen = os.environ.get("MUJOCO_GL")
    if chosen:
        return chosen
    for backend in BACKENDS:
        if probe(backend):
            os.environ["MUJOCO_GL"] = backend
            os.environ.setdefault("PYOPENGL_PLATFORM", backend)
            return backend
    raise RenderError(
        f"no offscreen OpenGL backend works (tried {', '.join(BACKENDS)}): {INSTALL_HINT}"
    )
