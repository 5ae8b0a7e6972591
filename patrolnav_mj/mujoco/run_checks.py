"""What stops a MuJoCo run early: an unstable simulation or a robot that does not move.

Checked every ``WARNING_CHECK_EVERY`` physics steps by the rollout loop; a run
that stops records why (``status`` ``"unstable"`` or ``"stuck"``, docs/exit-status.md).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np

from controllers.robots.c_layout import LOG_POSITION
from patrolnav_mj.support.progress import progress_bar as shared_progress_bar

if TYPE_CHECKING:
    from tqdm import tqdm

STUCK_TIME_S = 3.0
STUCK_DISTANCE = 0.02
"""A run is stuck when the controlled point moves less than this (m) in ``STUCK_TIME_S``."""

WARNING_CHECK_EVERY = 50
"""Physics steps between two checks."""


def instability(model: mujoco.MjModel, data: mujoco.MjData) -> str:
    """A message when MuJoCo raised a warning or the state is not finite, else ``""``."""
    counts = data.warning.number
    if counts.any():
        index = int(np.flatnonzero(counts)[0])
        return f"MuJoCo warning {mujoco.mjtWarning(index).name} (x{counts[index]})"
    if not (np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()):
        return "non-finite state"
    return ""


def stuck_message(log: np.ndarray, k: int, window: int, dt: float) -> str:
    """Why the run is stuck at step ``k`` (the point moved < ``STUCK_DISTANCE``), or ``""``.

    Args:
      log: the rollout log ``(K, >=2)``; columns 0-1 are the controlled point (m).
      k: the current step.
      window: steps in ``STUCK_TIME_S``.
      dt: the physics time step (s).
    """
    if k < window:
        return ""
    moved = float(np.hypot(*(log[k, LOG_POSITION] - log[k - window, LOG_POSITION])))
    if moved >= STUCK_DISTANCE:
        return ""
    return (
        f"t = {k * dt:.3f} s: the controlled point moved {moved:.3g} m in "
        f"the last {STUCK_TIME_S:g} s (at {log[k, 0]:.3f}, {log[k, 1]:.3f})"
    )


def progress_bar(steps: int, dt: float, *, enabled: bool) -> tqdm | None:
    """A bar over the physics steps on stderr (``None`` when disabled)."""
    return shared_progress_bar(
        steps, unit="step", label=f"simulating {steps * dt:g} s", enabled=enabled, leave=False
    )
