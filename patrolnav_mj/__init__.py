"""MuJoCo integration of patrolnav: scenes, rollouts, the dm_control environment, videos, CLI.

The Python API (:mod:`patrolnav_mj.api`), importable from here:

* :func:`scenario`, :func:`validate`: a scenario from a built-in name, a TOML path,
  TOML text or a dict; every check of ``patrolnav validate``;
* :func:`rollout`, :func:`kinematic`: a MuJoCo or a kinematic run (numpy arrays and
  the metrics); reentrant (threads give their serial results);
* :func:`render`: a video to a file, or its frames for ``mediapy.show_video``;
* :func:`load`: the dm_control environment;
* :func:`export_mjcf`: the scenario's complete MJCF;
* :func:`assert_safe`: a readable failure for a user's test suite (and the pytest
  plugin :mod:`patrolnav_mj.pytest_plugin`).

Importing this package does not import MuJoCo (the functions do, on first use).
It points mediapy at imageio-ffmpeg's ffmpeg when there is none on ``PATH``
(:func:`patrolnav_mj.media.use_bundled_ffmpeg`), so ``mediapy.write_video`` and
``show_video`` work out of the box.
"""

from __future__ import annotations

import sys
import types
from typing import Any

from patrolnav_mj.media import use_bundled_ffmpeg

__version__ = "0.1.0"

__all__ = [
    "assert_safe",
    "export_mjcf",
    "kinematic",
    "load",
    "render",
    "rollout",
    "scenario",
    "validate",
]

use_bundled_ffmpeg()


class _Package(types.ModuleType):
    """The package module: the API functions win over the submodules of the same name.

    ``patrolnav_mj.rollout`` and ``patrolnav_mj.render`` are both submodules and API
    functions; importing a submodule sets it as an attribute of the package, which
    would hide the function. Import from the submodules explicitly instead
    (``from patrolnav_mj.rollout import RolloutResult``).
    """

    def __getattr__(self, name: str) -> Any:
        if name in __all__:
            from patrolnav_mj import api

            return getattr(api, name)
        raise AttributeError(f"module 'patrolnav_mj' has no attribute {name!r}")

    def __getattribute__(self, name: str) -> Any:
        if name in _API_NAMES:
            from patrolnav_mj import api

            return getattr(api, name)
        return super().__getattribute__(name)


_API_NAMES = frozenset(__all__)
sys.modules[__name__].__class__ = _Package
