"""MuJoCo integration of patrolnav: scenes, rollouts, the dm_control environment, videos, CLI.

The Python API (:mod:`patrolnav_mj.api`), importable from here:

* :func:`scenario`, :func:`validate`: a scenario from a built-in name, a TOML path,
  TOML text or a dict; every check of ``patrolnav validate``;
* :func:`rollout`, :func:`kinematic`: a MuJoCo or a kinematic run (numpy arrays and
  the metrics); reentrant (threads give their serial results);
* :func:`fleet`: a fleet's run (``[[robots]]``: every robot in one rollout, ``docs/fleet.md``);
* :func:`render`: a video to a file, or its frames for ``mediapy.show_video``;
* :func:`load`: the dm_control environment;
* :func:`export_mjcf`: the scenario's complete MJCF;
* :func:`shield`: the safety shield for any policy's wheel commands (``docs/learning.md``);
* :func:`assert_safe`: a readable failure for a user's test suite (and the pytest
  plugin :mod:`patrolnav_mj.pytest_plugin`).

Importing this package does not import MuJoCo (the functions do, on first use).
It points mediapy at imageio-ffmpeg's ffmpeg when there is none on ``PATH``
(:func:`patrolnav_mj.video.media.use_bundled_ffmpeg`), so ``mediapy.write_video`` and
``show_video`` work out of the box.
"""

from __future__ import annotations

from typing import Any

from patrolnav_mj.video.media import use_bundled_ffmpeg

__version__ = "0.4.1"

__all__ = [
    "assert_safe",
    "export_mjcf",
    "fleet",
    "kinematic",
    "load",
    "render",
    "rollout",
    "scenario",
    "shield",
    "validate",
]

use_bundled_ffmpeg()


def __getattr__(name: str) -> Any:
    """The API functions, imported on first use (so importing the package stays light)."""
    if name in __all__:
        from patrolnav_mj import api

        return getattr(api, name)
    raise AttributeError(f"module 'patrolnav_mj' has no attribute {name!r}")
