"""Choosing an offscreen OpenGL backend for MuJoCo before ``mujoco`` is imported.

MuJoCo reads ``MUJOCO_GL`` once, when the ``mujoco`` package is imported.
:func:`select_backend` respects a backend the user chose; otherwise it probes
EGL (Mesa's EGL works on CPU-only machines through llvmpipe), then OSMesa,
each in a short subprocess, and sets ``MUJOCO_GL`` (and
``PYOPENGL_PLATFORM``) to the first that can create a context.

The Python API cannot afford a probe on import; :func:`default_backend` is its
cheap choice, made when :mod:`patrolnav_mj.api` is imported (before anything of
the API imports ``mujoco``): on a machine without a display it picks the first
backend whose library is installed, so a rollout followed by a render works
headless in one process.
"""

from __future__ import annotations

import ctypes.util
import os
import subprocess
import sys

from controllers.support.errors import InputError

BACKENDS = ("egl", "osmesa")
LIBRARIES = {"egl": "EGL", "osmesa": "OSMesa"}
"""The shared library each backend loads (``ctypes.util.find_library`` names)."""
DISPLAY_VARIABLES = ("DISPLAY", "WAYLAND_DISPLAY")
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


def default_backend() -> str | None:
    """Choose ``MUJOCO_GL`` cheaply (no probe) before ``mujoco`` is imported; return it.

    Kept as it is when ``MUJOCO_GL`` is set, when ``mujoco`` is already imported
    (it read the variable then; changing it now would only mislead
    :func:`select_backend`) or when there is a display (MuJoCo's default, GLFW,
    works there). Otherwise the first of :data:`BACKENDS` whose library is
    installed is set, with ``PYOPENGL_PLATFORM`` unless that is set. ``None``: no
    backend chosen (rendering will then say what to install).
    """
    chosen = os.environ.get("MUJOCO_GL")
    if chosen or "mujoco" in sys.modules:
        return chosen or None
    if any(os.environ.get(name) for name in DISPLAY_VARIABLES):
        return None
    for backend in BACKENDS:
        if ctypes.util.find_library(LIBRARIES[backend]):
            os.environ["MUJOCO_GL"] = backend
            os.environ.setdefault("PYOPENGL_PLATFORM", backend)
            return backend
    return None
