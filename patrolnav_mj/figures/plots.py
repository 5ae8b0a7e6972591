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
from controllers.sim.filippov import SLIDING, IntegratorOptions
from controllers.support.errors import InputError
from patrolnav_mj.support.atomic import atomic_path

LYAPUNOV_SCALE = 100.0
"""Fig. 6 plots ``V = p^2 / 100``."""

FORMATS = ("png", "pdf", "svg")
"""File formats of ``patrolnav figures --format``."""

DEFAULT_DPI = 200
DPI_RANGE = (50, 1200)

GLOBAL_ERROR_FACTOR = 10.0
"""The integrator's global error on the state, in units of its local tolerance
``rtol |x| + atol``: an adaptive method's error accumulates over the steps."""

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


@dataclass(frozen=True)
class Run:
    """One trajectory to draw: times ``(K,)`` (s) and the controlled point ``(K, 2)`` (m).

    Attributes:
      label: its name in the legends.
      t: times (s; the kinematic model's time units read as seconds).
      positions: the controlled point.
      modes: the kinematic modes ``(K,)`` (``SLIDING`` marks the sliding arcs) or ``None``.
      reached_at: when the path was reached (s), or ``None``.
    """

    label: str
    t: np.ndarray
    positions: np.ndarray
    modes: np.ndarray | None = None
    reached_at: float | None = None


@dataclass(frozen=True)
class MonotoneCheck:
    """Whether ``V`` decreases along a run, up to the integrator's precision on ``p``.

    Attributes:
      monotone: no step increases ``V`` by more than the precision allows.
      precision_p: the precision ``delta_p`` on ``p`` at each sample ``(K,)``.
      floor: ``V`` below this is the integrator's precision, not dynamics (the figures
        clip there): ``(delta_p on the path)^2 / 100``.
      worst_excess: the largest increase beyond the allowance (``<= 0`` when monotone).
      first_violation_s: the time of the first such increase, or ``None``.
    """

    monotone: bool
    precision_p: np.ndarray
    floor: float
    worst_excess: float
    first_violation_s: float | None

    def sentence(self) -> str:
        """The verdict in words, with the tolerance it used."""
        on_path = float(np.sqrt(self.floor * LYAPUNOV_SCALE))
        if self.monotone:
            return (
                f"V decreases monotonically (within the integrator's precision on p, "
                f"{on_path:.1g} on the path)"
            )
        return (
            f"V is NOT monotone: it rises by {self.worst_excess:.2g} beyond the integrator's "
            f"precision at t = {self.first_violation_s:.4g} s"
        )


def robot_sentence(curve: Curves) -> str:
    """What ``V`` does along a MuJoCo run, in words (the robot's own verdict).

    A sampled robot is not held to the integrator's precision: the sentence says
    whether ``V`` ever rises from one logged step to the next, by how much at most and
    when, beside where it starts and ends.
    """
    rises = np.diff(curve.V)
    start, end = float(curve.V[0]), float(curve.V[-1])
    if len(rises) == 0 or float(rises.max()) <= 0:
        return f"{curve.run.label}: V decreases monotonically ({start:.3g} to {end:.3g})"
    worst = int(np.argmax(rises))
    return (
        f"{curve.run.label}: V falls from {start:.3g} to {end:.3g}, not monotonically: "
        f"it rises by up to {float(rises[worst]):.2g} (t = {float(curve.t[worst + 1]):.3g} s)"
    )


def lyapunov(p: np.ndarray) -> np.ndarray:
    """``V = p^2 / 100`` (Fig. 6) of ``p`` values ``(K,)``."""
    return np.asarray(p, dtype=float) ** 2 / LYAPUNOV_SCALE


def monotone_check(
    t: np.ndarray,
    positions: np.ndarray,
    p: np.ndarray,
    grad_p: np.ndarray,
    *,
    rtol: float = IntegratorOptions.rtol,
    atol: float = IntegratorOptions.atol,
) -> MonotoneCheck:
    """Judge whether ``V = p^2/100`` decreases along a run, to the integrator's precision.

    The integrator keeps each state to about ``rtol |x| + atol`` per step and
    ``GLOBAL_ERROR_FACTOR`` times that over the run; through ``|grad p|`` that is a
    precision ``delta_p = |grad p| * GLOBAL_ERROR_FACTOR * (rtol |x| + atol)`` on ``p``.
    A step from ``k`` to ``k + 1`` is an increase of ``V`` only if it exceeds what
    errors of ``delta_p`` at both ends can produce:
    ``((|p_k| + dp_k)^2 - p_k^2 + (|p_k1| + dp_k1)^2 - p_k1^2) / 100``.

    Args:
      t: sample times ``(K,)`` (s).
      positions: the states ``(K, 2)`` (m).
      p: ``p`` at the samples ``(K,)``.
      grad_p: ``dp/dx`` at the samples ``(K, 2)``.
      rtol: the integrator's relative tolerance.
      atol: its absolute tolerance (m).
    """
    p = np.asarray(p, dtype=float)
    size = np.linalg.norm(positions, axis=1)
    precision = np.linalg.norm(grad_p, axis=1) * GLOBAL_ERROR_FACTOR * (rtol * size + atol)
    value = lyapunov(p)
    slack = ((np.abs(p) + precision) ** 2 - p**2) / LYAPUNOV_SCALE
    allowance = slack[:-1] + slack[1:]
    excess = np.diff(value) - allowance
    bad = np.flatnonzero(excess > 0)
    on_path = float(np.median(precision[-max(1, len(precision) // 10) :]))
    return MonotoneCheck(
        monotone=len(bad) == 0,
        precision_p=precision,
        floor=max(on_path**2 / LYAPUNOV_SCALE, 1e-300),
        worst_excess=float(excess.max()) if len(excess) else 0.0,
        first_violation_s=float(t[bad[0] + 1]) if len(bad) else None,
    )


def check_run(problem: ResolvedScenario, run: Run) -> MonotoneCheck:
    """:func:`monotone_check` of a run of ``problem`` with the default integrator tolerances."""
    values = problem.field.batch(run.positions)
    grad = np.column_stack([values[:, Out.DP_X], values[:, Out.DP_Y]])
    return monotone_check(run.t, run.positions, values[:, Out.P], grad)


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


@dataclass(frozen=True)
class Curves:
    """``beta`` and ``V`` along one run, ready to plot (times ``t > 0`` only)."""

    run: Run
    t: np.ndarray
    beta: np.ndarray
    V: np.ndarray


def curves(problem: ResolvedScenario, run: Run) -> Curves:
    """``beta`` (``sum 1/w_i``; 0 without obstacles) and ``V`` of a run, for ``t > 0``."""
    values = problem.field.batch(run.positions)
    keep = run.t > 0
    return Curves(run, run.t[keep], values[keep, Out.BETA], lyapunov(values[keep, Out.P]))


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


def kinematic_run(result: Any) -> Run:
    """The :class:`Run` of a :class:`~controllers.sim.kinematic.KinematicRun`."""
    trajectory = result.trajectory
    metrics = result.metrics
    return Run(
        "kinematic closed loop (17)",
        trajectory.t,
        trajectory.positions,
        trajectory.modes,
        metrics.time_to_path_s if metrics.reached_path else None,
    )


def mujoco_run(result: Any) -> Run:
    """The :class:`Run` of a MuJoCo ``RolloutResult`` (the robot's controlled point)."""
    metrics = result.metrics
    return Run(
        "MuJoCo robot (controlled point)",
        result.t,
        result.positions,
        None,
        metrics.time_to_path_s if metrics.reached_path else None,
    )
