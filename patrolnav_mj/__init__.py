"""MuJoCo integration of patrolnav: scenes, rollouts, the dm_control environment, videos, CLI.

``patrolnav_mj.load(scenario)`` returns a ``dm_control.rl.control.Environment``
(see :mod:`patrolnav_mj.env`). Importing this package does not import MuJoCo;
``load`` does, on first use.
"""

from __future__ import annotations

from typing import Any

__all__ = ["load"]


def __getattr__(name: str) -> Any:
    if name == "load":
        from patrolnav_mj.env import load

        return load
    raise AttributeError(f"module 'patrolnav_mj' has no attribute {name!r}")
