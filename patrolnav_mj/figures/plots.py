"""Figures in the spirit of the paper's Figs. 1-7 (matplotlib, Agg backend, PNG).

* ``<scenario>-trajectory.png`` (Figs. 1-4): the path ``V``, the obstacles
  ``W_i`` (filled), the set Lambda of eq. (16) (``phi = dbeta/dx . g <= 0``,
  shaded), the trajectory from ``x0``, sliding arcs and crossings marked.
* ``<scenario>-beta-V.png`` (Figs. 5-7): ``beta`` and ``V = (sum p_i^2) / 100``
  along the run against time (log time axis: the first phase lasts
  milliseconds of the paper's time).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from controllers.scenario.resolved import ResolvedScenario
from controllers.sim.filippov import SLIDING
from patrolnav_mj.support.atomic import atomic_path

LYAPUNOV_SCALE = 100.0
"""Fig. 6 plots ``V = p^2 / 100``."""

ROUNDOFF_P = 1e-12
"""Below this ``|p|`` the evaluation of ``p`` in doubles is roundoff, not dynamics."""


def _pyplot():  # noqa: ANN202
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_bounds(
    problem: ResolvedScenario, positions: np.ndarray
) -> tuple[float, float, float, float]:
    """An equal-aspect box around the trajectory, the obstacles and the path."""
    points = [positions]
    points += [o.boundary(64) for o in problem.obstacles]
    low = np.min([p.min(axis=0) for p in points], axis=0)
    high = np.max([p.max(axis=0) for p in points], axis=0)
    low = np.minimum(low, -1.2)
    high = np.maximum(high, 1.2)
    pad = 0.08 * float(np.max(high - low))
    return low[0] - pad, high[0] + pad, low[1] - pad, high[1] + pad


def trajectory_figure(
    problem: ResolvedScenario,
    t: np.ndarray,
    positions: np.ndarray,
    modes: np.ndarray | None,
    path: str | Path,
    *,
    title: str,
    extra: Sequence[tuple[str, np.ndarray]] = (),
) -> Path:
    """Write the trajectory plot (Figs. 1-4) to ``path`` (atomically)."""
    plt = _pyplot()
    x0, x1, y0, y1 = plot_bounds(problem, positions)
    fig, ax = plt.subplots(figsize=(7.5, 7.5), dpi=110)
    grid_x, grid_y = np.meshgrid(np.linspace(x0, x1, 400), np.linspace(y0, y1, 400))
    points = np.stack([grid_x.ravel(), grid_y.ravel()], axis=1)
    values = problem.field.batch(points)
    if problem.field.has_switching:
        phi = values[:, 4].reshape(grid_x.shape)
        ax.contourf(grid_x, grid_y, phi, levels=[-np.inf, 0.0], colors=["#d8e6f5"], zorder=0)
        ax.contour(grid_x, grid_y, phi, levels=[0.0], colors=["#9bb8d8"], linewidths=0.6)
        ax.fill(
            [],
            [],
            color="#d8e6f5",
            label=r"$\Lambda$: $\partial\beta/\partial x\cdot g \leq 0$ (16)",
        )
    p = values[:, 8].reshape(grid_x.shape)
    ax.contour(grid_x, grid_y, p, levels=[0.0], colors=["black"], linewidths=1.6, linestyles="--")
    ax.plot([], [], "k--", lw=1.6, label=r"path $\mathcal{V}$: $p = 0$")
    for index, obstacle in enumerate(problem.obstacles):
        outline = obstacle.boundary(256)
        ax.fill(
            outline[:, 0],
            outline[:, 1],
            color="#e07b6a",
            alpha=0.85,
            zorder=2,
            label=r"obstacles $\mathcal{W}_i$" if index == 0 else None,
        )
        ax.annotate(obstacle.name, obstacle.center, ha="center", va="center", fontsize=8, zorder=3)
    ax.plot(positions[:, 0], positions[:, 1], color="#1f4e9c", lw=1.4, zorder=4, label="trajectory")
    if modes is not None and np.any(modes == SLIDING):
        sliding = np.where(modes == SLIDING, 1.0, np.nan)
        ax.plot(
            positions[:, 0] * sliding,
            positions[:, 1] * sliding,
            color="#f0a020",
            lw=3.0,
            zorder=5,
            label="sliding on the switching curve",
        )
    for (label, other), color in zip(extra, ("#2ca02c", "#9467bd", "#8c564b"), strict=False):
        ax.plot(other[:, 0], other[:, 1], color=color, lw=1.2, ls="--", zorder=6, label=label)
    ax.plot(*positions[0], "o", color="#1f4e9c", ms=7, zorder=6, label=r"start $x_0$")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("X (path units)")
    ax.set_ylabel("Y (path units)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=8, framealpha=0.9)
    with atomic_path(path) as temporary:
        fig.savefig(temporary, bbox_inches="tight")
    plt.close(fig)
    return Path(path)


def barrier_lyapunov_figure(
    problem: ResolvedScenario, t: np.ndarray, positions: np.ndarray, path: str | Path, *, title: str
) -> Path:
    """Write ``beta`` and ``V = p^2/100`` along the run (Figs. 5-7) to ``path`` (atomically)."""
    plt = _pyplot()
    values = problem.field.batch(positions)
    beta = (
        np.array([sum(1 / o.w(q) for o in problem.obstacles) for q in positions])
        if (problem.obstacles)
        else np.zeros(len(t))
    )
    lyapunov = values[:, 8] ** 2 / LYAPUNOV_SCALE
    keep = t > 0
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6.5), dpi=110, sharex=True)
    top.plot(t[keep], beta[keep], color="#c0392b")
    top.set_ylabel(r"$\beta = \sum_i 1/w_i$")
    top.set_title(title)
    top.grid(alpha=0.3, which="both")
    bottom.plot(t[keep], lyapunov[keep], color="#1f4e9c")
    bottom.set_yscale("log")
    bottom.set_ylabel(r"$V = p^2/100$ (log)")
    bottom.set_xlabel("time (paper units, log scale)")
    bottom.set_xscale("log")
    bottom.grid(alpha=0.3, which="both")
    resolved = np.abs(values[:, 8]) > ROUNDOFF_P
    monotone = bool(np.all(np.diff(lyapunov[resolved]) < 0))
    verdict = "V decreases monotonically" if monotone else "V is not monotone"
    bottom.text(
        0.02,
        0.06,
        f"{verdict} (while |p| > {ROUNDOFF_P:g}; below, p is float roundoff)",
        transform=bottom.transAxes,
        fontsize=9,
    )
    with atomic_path(path) as temporary:
        fig.savefig(temporary, bbox_inches="tight")
    plt.close(fig)
    return Path(path)
