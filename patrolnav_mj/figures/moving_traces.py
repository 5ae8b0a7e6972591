"""Figures of scenes with moving obstacles: their traces, and ``beta(x(t), t)`` along a run.

:func:`draw_traces` adds to the trajectory panel, for each moving obstacle, the path its
centre runs over the run (dotted) and its C-space outline at a few times (fainter the
earlier, labelled with the time); :func:`moving_beta` is ``beta = sum 1 / w_i(x(t), t)``
along a run (the static ``beta`` of the field at ``t = 0`` would be wrong there).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from controllers.scenario.resolved import ResolvedScenario
from controllers.sim.moving_metrics import moving_w_values

TRACE_SAMPLES = 400
"""Points of each centre's trace."""

GHOSTS = 4
"""Outlines drawn per moving obstacle (evenly spaced over the run, the last at its end)."""


def draw_traces(ax: Any, problem: ResolvedScenario, duration: float, colour: str) -> None:
    """Each moving obstacle's centre trace and its outline at ``GHOSTS`` times (module doc)."""
    times = np.linspace(0.0, duration, TRACE_SAMPLES)
    first = True
    for moving in problem.motions:
        if not moving.moves:
            continue
        centres = np.array([moving.motion.center_at(float(t)) for t in times])
        label = "moving obstacle: centre's trace, outlines at t" if first else None
        ax.plot(*centres.T, ls=":", lw=1.2, color=colour, zorder=2.6, label=label)
        first = False
        for k in range(1, GHOSTS + 1):
            t = duration * k / GHOSTS
            outline = moving.at(t).boundary(128)
            ax.plot(*outline.T, lw=0.8, color=colour, alpha=0.25 + 0.75 * k / GHOSTS, zorder=2.6)
            ax.annotate(f"{t:.3g} s", moving.motion.center_at(t), fontsize=6, color=colour,
                        ha="center", va="center", zorder=3)  # fmt: skip


def moving_beta(problem: ResolvedScenario, t: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """``sum_i 1 / w_i(x(t), t)`` along a run (``0`` without obstacles)."""
    if not problem.motions or not problem.field.avoidance:
        return np.zeros(len(t))
    return np.sum(1.0 / moving_w_values(problem.motions, t, positions), axis=0)
