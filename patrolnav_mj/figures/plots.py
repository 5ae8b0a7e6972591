"""Figures in the spirit of the paper's Figs. 1-7 (matplotlib, Agg backend; PNG, PDF or SVG).

* ``<scenario>-trajectory.<fmt>`` (Figs. 1-4): the path ``V`` (dashed, on top), the
  C-space obstacles ``W_i`` and inside each the physical obstacle (``W_i`` shrunk by
  the robot's reach ``R + l + margin``), the set Lambda of eq. (16)
  (``phi = dbeta/dx . g <= 0``, shaded), the trajectory from ``x0`` with its sliding
  arcs, and with ``--mujoco`` the robot's controlled point. Metres on both axes
  (1 path unit = 1 m).
* ``<scenario>-beta-V.<fmt>`` (Figs. 5-7): ``beta = sum 1/w_i`` and
  ``V = p^2 / 100`` along the run. Left: the whole run on a linear time axis; right:
  the first instants (up to reaching the path) on a log time axis, where the
  kinematic model's fast start lives. ``V`` on a log axis clipped at
  :attr:`MonotoneCheck.floor` (the integrator's precision on ``p``); the
  monotonicity of ``V`` is judged with that precision (:func:`monotone_check`).
  With ``--mujoco`` the MuJoCo run's curves are drawn beside the kinematic ones.

Time: the kinematic model's time unit is read as 1 s, as the MuJoCo robot's.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from controllers.fields.switching_law import Out
from controllers.scenario.resolved import ResolvedScenario
from controllers.sim.filippov import SLIDING
from controllers.support.errors import InputError
from patrolnav_mj.figures.moving_traces import draw_traces
from patrolnav_mj.figures.runs import (
    LYAPUNOV_SCALE,
    Curves,
    MonotoneCheck,
    Run,
    check_run,
    curves,
    kinematic_run,
    lyapunov,
    monotone_check,
    mujoco_run,
    robot_sentence,
)
from patrolnav_mj.support.atomic import atomic_path

__all__ = [
    "LYAPUNOV_SCALE",
    "Curves",
    "FigureOptions",
    "MonotoneCheck",
    "Run",
    "barrier_lyapunov_figure",
    "barrier_lyapunov_plot",
    "check_run",
    "curves",
    "draw_scene",
    "kinematic_run",
    "lyapunov",
    "monotone_check",
    "mujoco_run",
    "pyplot",
    "robot_sentence",
    "save",
    "trajectory_figure",
    "trajectory_plot",
]

FORMATS = ("png", "pdf", "svg")
"""File formats of ``patrolnav figures --format``."""

DEFAULT_DPI = 200
DPI_RANGE = (50, 1200)

KINEMATIC = "#1f4e9c"
MUJOCO = "#2ca02c"
BETA = "#c0392b"
CSPACE_FILL = "#f5d9a8"
CSPACE_EDGE = "#c98a2c"
PHYSICAL_FILL = "#d9694f"
LAMBDA_FILL = "#d8e6f5"
SLIDING_COLOUR = "#f0a020"


@dataclass(frozen=True)
class FigureOptions:
    """How figures are written.

    Attributes:
      format: ``"png"``, ``"pdf"`` or ``"svg"``.
      dpi: raster resolution (PNG; the raster parts of PDF and SVG), 50..1200.
    """

    format: str = "png"
    dpi: int = DEFAULT_DPI

    def __post_init__(self) -> None:
        if self.format not in FORMATS:
            raise InputError(
                f"--format: unknown format {self.format!r} (choose from {', '.join(FORMATS)})"
            )
        low, high = DPI_RANGE
        if (
            isinstance(self.dpi, bool)
            or not isinstance(self.dpi, int)
            or not low <= self.dpi <= high
        ):
            raise InputError(f"--dpi must be an integer in [{low}, {high}], got {self.dpi}")


def pyplot() -> Any:
    """matplotlib.pyplot on the Agg backend (no display)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(figure: Any, path: str | Path, options: FigureOptions) -> Path:
    """Write ``figure`` to ``path`` (atomically) in ``options.format`` and close it."""
    plt = pyplot()
    target = Path(path)
    try:
        with atomic_path(target) as temporary:
            figure.savefig(temporary, format=options.format, dpi=options.dpi, bbox_inches="tight")
    finally:
        plt.close(figure)
    return target


def plot_bounds(
    problem: ResolvedScenario, runs: Sequence[Run], pad_fraction: float = 0.06
) -> tuple[float, float, float, float]:
    """An equal-aspect-friendly box ``(x0, x1, y0, y1)`` (m) around what the figure shows.

    The path's samples, every C-space obstacle and every run's trajectory, with a margin.
    """
    points = [run.positions for run in runs]
    points += [o.boundary(64) for o in problem.obstacles]
    if problem.path_samples is not None and len(problem.path_samples):
        points.append(np.asarray(problem.path_samples))
    stacked = np.vstack(points)
    low, high = stacked.min(axis=0), stacked.max(axis=0)
    pad = pad_fraction * float(np.max(high - low)) + 0.1
    return low[0] - pad, high[0] + pad, low[1] - pad, high[1] + pad


def draw_scene(
    ax: Any,
    problem: ResolvedScenario,
    runs: Sequence[Run],
    *,
    legend: bool = True,
    label_size: float = 8,
) -> None:
    """The trajectory panel (Figs. 1-4) on the axes ``ax``.

    Lambda shaded, the C-space ellipses with the physical obstacles inside, the runs
    (the first is the kinematic one: its sliding arcs are marked), the start, and the
    path dashed on top of everything so the patrol does not hide it.
    """
    x0, x1, y0, y1 = plot_bounds(problem, runs)
    grid_x, grid_y = np.meshgrid(np.linspace(x0, x1, 400), np.linspace(y0, y1, 400))
    points = np.stack([grid_x.ravel(), grid_y.ravel()], axis=1)
    values = problem.field.batch(points)
    if problem.field.has_switching:
        phi = values[:, Out.PHI].reshape(grid_x.shape)
        ax.contourf(grid_x, grid_y, phi, levels=[-np.inf, 0.0], colors=[LAMBDA_FILL], zorder=0)
        ax.contour(grid_x, grid_y, phi, levels=[0.0], colors=["#9bb8d8"], linewidths=0.6)
        ax.fill(
            [],
            [],
            color=LAMBDA_FILL,
            label=r"$\Lambda$: $\partial\beta/\partial x\cdot g \leq 0$ (16)",
        )
    for index, (cspace, physical) in enumerate(
        zip(problem.obstacles, problem.physical_obstacles, strict=True)
    ):
        outline = cspace.boundary(256)
        label = r"C-space obstacle $\mathcal{W}_i$" if index == 0 else None
        ax.fill(*outline.T, facecolor=CSPACE_FILL, edgecolor=CSPACE_EDGE, linewidth=0.8,
                zorder=2, label=label)  # fmt: skip
        body = physical.boundary(256)
        ax.fill(*body.T, color=PHYSICAL_FILL, zorder=2.5,
                label="physical obstacle" if index == 0 else None)  # fmt: skip
        ax.annotate(cspace.name, cspace.center, ha="center", va="center", fontsize=label_size,
                    color="white", fontweight="bold", zorder=3)  # fmt: skip
    if problem.moving and runs:  # the obstacles' traces over the run (their pose at t = 0 above)
        draw_traces(ax, problem, max(float(run.t[-1]) for run in runs), CSPACE_EDGE)
    styles = ((KINEMATIC, 1.4, "-"), (MUJOCO, 1.2, "-"), ("#9467bd", 1.0, "-"))
    for run, (colour, width, style) in zip(runs, styles, strict=False):
        ax.plot(*run.positions.T, color=colour, lw=width, ls=style, zorder=4, label=run.label)
        if run.modes is not None and np.any(run.modes == SLIDING):
            sliding = np.where(run.modes == SLIDING, 1.0, np.nan)
            ax.plot(run.positions[:, 0] * sliding, run.positions[:, 1] * sliding,
                    color=SLIDING_COLOUR, lw=3.0, zorder=4.5,
                    label="sliding on the switching curve")  # fmt: skip
    p = values[:, Out.P].reshape(grid_x.shape)
    ax.contour(grid_x, grid_y, p, levels=[0.0], colors=["white"], linewidths=2.6, zorder=5)
    ax.contour(grid_x, grid_y, p, levels=[0.0], colors=["black"], linewidths=1.2,
               linestyles="--", zorder=5.5)  # fmt: skip
    ax.plot([], [], "k--", lw=1.2, label=r"path $\mathcal{V}$: $p = 0$")
    start = runs[0].positions[0]
    ax.plot(*start, "o", color=KINEMATIC, ms=6, zorder=6, label=r"start $x_0$")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.3)
    if legend:
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, framealpha=0.95)


def trajectory_plot(problem: ResolvedScenario, runs: Sequence[Run], *, title: str) -> Any:
    """The trajectory figure (Figs. 1-4) as a matplotlib ``Figure``."""
    plt = pyplot()
    figure, ax = plt.subplots(figsize=(9.5, 7.0))
    draw_scene(ax, problem, runs)
    ax.set_title(title)
    return figure


def trajectory_figure(
    problem: ResolvedScenario,
    runs: Sequence[Run],
    path: str | Path,
    *,
    title: str,
    options: FigureOptions = FigureOptions(),
) -> Path:
    """Write the trajectory figure (Figs. 1-4) to ``path`` (atomically)."""
    return save(trajectory_plot(problem, runs, title=title), path, options)


def draw_beta(ax: Any, series: Sequence[Curves], *, log_time: bool = False) -> None:
    """``beta`` against time on ``ax``."""
    for curve, colour in zip(series, (BETA, MUJOCO), strict=False):
        ax.plot(curve.t, curve.beta, color=colour, lw=1.3, label=curve.run.label)
    ax.set_ylabel(r"$\beta = \sum_i 1/w_i$")
    ax.grid(alpha=0.3, which="both")
    if log_time:
        ax.set_xscale("log")


def draw_lyapunov(
    ax: Any, series: Sequence[Curves], floor: float, *, log_time: bool = False
) -> None:
    """``V`` against time on ``ax``, log axis clipped at ``floor``."""
    for curve, colour in zip(series, (KINEMATIC, MUJOCO), strict=False):
        ax.plot(curve.t, np.maximum(curve.V, floor), color=colour, lw=1.3, label=curve.run.label)
    ax.axhline(floor, color="grey", lw=0.8, ls=":")
    ax.set_yscale("log")
    top = max(float(np.max(c.V)) for c in series)
    ax.set_ylim(floor / 3, top * 10)
    ax.set_ylabel(r"$V = p^2/100$")
    ax.grid(alpha=0.3, which="both")
    if log_time:
        ax.set_xscale("log")


def first_instants_end(runs: Sequence[Run]) -> float:
    """Where the 'first instants' panel ends (s): when the kinematic run reaches the path."""
    reached = runs[0].reached_at
    end = float(runs[0].t[-1])
    return min(end, max(1e-3, 1.5 * reached)) if reached else min(end, 2.0)


def barrier_lyapunov_plot(
    problem: ResolvedScenario, runs: Sequence[Run], *, title: str
) -> tuple[Any, MonotoneCheck]:
    """The beta/V figure (Figs. 5-7) as a ``Figure``, and the kinematic run's check.

    ``runs[0]`` is the kinematic run (judged to the integrator's precision); any other
    (the MuJoCo robot) is drawn beside it with its own verdict
    (:func:`robot_sentence`). The verdicts are written under the panels, one line per
    run, so they cover no curve.
    """
    plt = pyplot()
    check = check_run(problem, runs[0])
    series = [curves(problem, run) for run in runs]
    figure, axes = plt.subplots(
        2, 2, figsize=(11.5, 6.8), sharex="col", gridspec_kw={"width_ratios": [1.6, 1.0]}
    )
    (beta_all, beta_start), (v_all, v_start) = axes
    draw_beta(beta_all, series)
    draw_lyapunov(v_all, series, check.floor)
    end = first_instants_end(runs)
    first = [Curves(c.run, c.t[c.t <= end], c.beta[c.t <= end], c.V[c.t <= end]) for c in series]
    first = [c for c in first if len(c.t)]
    draw_beta(beta_start, first, log_time=True)
    draw_lyapunov(v_start, first, check.floor, log_time=True)
    beta_all.set_title("the whole run (linear time)", fontsize=10)
    beta_start.set_title(f"the first instants, up to {end:.3g} s (log time)", fontsize=10)
    v_all.set_xlabel("time t (s)")
    v_start.set_xlabel("time t (s, log scale)")
    v_all.set_xlim(0, float(max(run.t[-1] for run in runs)))
    # the verdicts under the panels, one line per run: they cover no curve
    lines = [f"{series[0].run.label}: {check.sentence()}"]
    lines += [robot_sentence(curve) for curve in series[1:]]
    lines.append(f"V is clipped at {check.floor:.1g} (dotted line)")
    beta_all.legend(loc="upper right", fontsize=8)
    v_start.legend(loc="lower left", fontsize=8)
    figure.suptitle(title)
    below = 0.028 * len(lines) + 0.01  # the figure's fraction the text takes
    figure.tight_layout(rect=(0.0, below, 1.0, 1.0))
    figure.text(0.01, 0.008, "\n".join(lines), fontsize=8.5, ha="left", va="bottom",
                linespacing=1.4)  # fmt: skip
    return figure, check


def barrier_lyapunov_figure(
    problem: ResolvedScenario,
    runs: Sequence[Run],
    path: str | Path,
    *,
    title: str,
    options: FigureOptions = FigureOptions(),
) -> tuple[Path, MonotoneCheck]:
    """Write the beta/V figure (Figs. 5-7) to ``path`` (atomically); also the check."""
    figure, check = barrier_lyapunov_plot(problem, runs, title=title)
    return save(figure, path, options), check
