"""The comparison study: every law on one family of scenes, aggregated into a table and a plot.

The family is the paper's four scenarios plus generated scenes: the sliding-trap
family (:func:`patrolnav_mj.scenarios.families.sliding_trap_family`, built to break
switching laws) and seeded random scenes drawn through the sweep machinery
(:data:`RANDOM_SPEC`, expanded by :func:`patrolnav_mj.sweeps.expand.expand`: random
starts and one to four generated obstacles around the paper's circle); the same
scenes for every law. Rates come with Wilson 95 % intervals.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from controllers.scenario.resolved import ResolvedScenario
from controllers.sim.comparison import LawMetrics
from controllers.support.errors import InputError
from patrolnav_mj.compare.laws import LAWS
from patrolnav_mj.compare.runner import MODES, LawResult, run_law
from patrolnav_mj.scenarios.families import sliding_trap_family
from patrolnav_mj.scenarios.files import load_builtin
from patrolnav_mj.scenarios.validation import validated_problem
from patrolnav_mj.support.atomic import atomic_path
from patrolnav_mj.support.progress import progress_bar
from patrolnav_mj.sweeps.expand import expand
from patrolnav_mj.sweeps.spec import parse_spec
from patrolnav_mj.sweeps.summary import wilson

PAPER_SCENES = ("paper-fig1", "paper-fig2", "paper-fig3", "paper-fig4")

RANDOM_SPEC = """
name = "compare-random"
base = "paper-fig1"
seed = 11
samples = {samples}
duration_s = {duration}

[axes]
"start.radius" = {{ uniform = [3.0, 5.0] }}
"start.bearing_deg" = {{ uniform = [0, 360] }}

[obstacles]
count = {{ integers = [1, 4] }}
semi_major = {{ uniform = [0.4, 0.8] }}
semi_minor = {{ uniform = [0.35, 0.6] }}
distance = {{ uniform = [2.0, 3.5] }}
angle_deg = {{ uniform = [0, 180] }}
"""
"""The sweep spec of the random part of the family (``samples`` and ``duration`` filled in)."""


def family(
    *,
    generated: int = 24,
    random_count: int = 12,
    duration_s: float = 20.0,
    paper: Sequence[str] = PAPER_SCENES,
) -> list[ResolvedScenario]:
    """The paper's four scenarios, ``generated`` sliding-trap scenes, ``random_count`` random ones.

    The sliding-trap scenes are taken evenly from the 48 of the family; the random
    scenes are the first ``random_count`` runs of :data:`RANDOM_SPEC` that validation
    accepts (deterministic).
    """
    scenes = []
    for name in paper:
        scene = dataclasses.replace(load_builtin(name), duration_s=duration_s)
        scenes.append(validated_problem(scene, source=name))
    traps = sliding_trap_family(duration_s=duration_s)
    if generated:
        step = max(1, len(traps) // generated)
        for scene in traps[::step][:generated]:
            scenes.append(validated_problem(scene))
    if random_count:
        spec = parse_spec(
            RANDOM_SPEC.format(samples=2 * random_count, duration=duration_s),
            source="compare-random",
        )
        added = 0
        for run in expand(spec).runs:
            if added >= random_count:
                break
            if run.scenario is None:
                continue
            try:
                scenes.append(validated_problem(run.scenario))
            except InputError:
                continue  # e.g. a start inside the safety buffer: skipped, deterministically
            added += 1
    return scenes


def run_study(
    scenes: Sequence[ResolvedScenario],
    *,
    laws: Sequence[str] = LAWS,
    modes: Sequence[str] = MODES,
    progress: bool = True,
) -> list[LawResult]:
    """Every law on every scene in every mode (a progress bar on stderr)."""
    jobs = [(scene, law, mode) for mode in modes for scene in scenes for law in laws]
    bar = progress_bar(len(jobs), unit="run", label="compare", enabled=progress)
    results = []
    try:
        for scene, law, mode in jobs:
            results.append(run_law(scene, law, mode=mode))
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return results


def _median(values: list[float | None]) -> float | None:
    kept = [v for v in values if v is not None and math.isfinite(v)]
    return float(np.median(kept)) if kept else None


def summarise(metrics: Sequence[LawMetrics]) -> list[dict[str, Any]]:
    """One row per ``(mode, law)``: rates with intervals and medians of the measures."""
    rows = []
    keys = sorted(
        {(m.mode, m.law) for m in metrics}, key=lambda k: (MODES.index(k[0]), LAWS.index(k[1]))
    )
    for mode, law in keys:
        group = [m for m in metrics if m.mode == mode and m.law == law]
        n = len(group)
        successes = sum(m.success for m in group)
        stuck = sum(m.stuck for m in group)
        entered = sum(m.entries > 0 for m in group)
        low, high = wilson(successes, n)
        rows.append(
            {
                "mode": mode,
                "law": law,
                "runs": n,
                "success_rate": successes / n,
                "success_ci": [low, high],
                "entry_rate": entered / n,
                "entries": sum(m.entries for m in group),
                "contact_runs": sum(bool(m.contacts) for m in group) if mode == "mujoco" else None,
                "deadlock_rate": stuck / n,
                "not_completed": sum(m.failure is not None for m in group),
                "min_clearance_m": min(
                    (m.min_clearance_m for m in group if m.min_clearance_m is not None),
                    default=None,
                ),
                "median_clearance_m": _median([m.min_clearance_m for m in group]),
                "time_to_path_s": _median([m.time_to_path_s for m in group]),
                "path_error_rms_m": _median([m.path_error_rms_m for m in group]),
                "path_error_max_m": _median([m.path_error_max_m for m in group]),
                "speed_error": _median([m.speed_error for m in group]),
                "control_effort": _median([m.control_effort for m in group]),
                "step_time_us": _median([m.step_time_us for m in group]),
            }
        )
    return rows


def _fmt(value: Any, digits: int = 3) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


def markdown(rows: Sequence[dict[str, Any]]) -> str:
    """The summary as a Markdown table."""
    header = (
        "| mode | law | runs | success (95 % CI) | inside a W_i | deadlock | min clearance (m) "
        "| time to path (s) | RMS / max path error (m) | speed error | effort (m^2/s) "
        "| step (us) | not completed |"
    )
    lines = [header, "|" + "---|" * 13]
    for row in rows:
        low, high = row["success_ci"]
        lines.append(
            f"| {row['mode']} | {row['law']} | {row['runs']} "
            f"| {row['success_rate']:.0%} ({low:.0%}-{high:.0%}) | {row['entry_rate']:.0%} "
            f"| {row['deadlock_rate']:.0%} | {_fmt(row['min_clearance_m'])} "
            f"| {_fmt(row['time_to_path_s'])} "
            f"| {_fmt(row['path_error_rms_m'])} / {_fmt(row['path_error_max_m'])} "
            f"| {_fmt(row['speed_error'])} | {_fmt(row['control_effort'])} "
            f"| {_fmt(row['step_time_us'])} | {row['not_completed']} |"
        )
    return "\n".join(lines)


TRACE_STYLES = ("-", (0, (5, 2)), (0, (1, 1.5)), (0, (6, 2, 1, 2)), (0, (3, 1, 1, 1, 1, 1)))
"""Each law's line style in the trajectory panel, in the order the laws are drawn."""

TRACE_WIDTHS = (4.0, 2.6, 2.0, 1.6, 1.3)
"""Each law's line width: the first drawn is widest, so a trace drawn later over the same
orbit (``paper-rule14`` on ``paper`` where the robust rule changes nothing) leaves it
visible on both sides."""


def same_orbit(a: np.ndarray, b: np.ndarray, tolerance_m: float = 1e-3) -> bool:
    """Whether two runs' positions ``(K, 2)`` trace the same orbit within ``tolerance_m``."""
    return a.shape == b.shape and bool(np.max(np.abs(a - b), initial=0.0) <= tolerance_m)


def draw_trajectories(
    ax: Any, results: Sequence[LawResult], scene: ResolvedScenario, mode: str
) -> list[Any]:
    """Each law's controlled point on ``scene`` in ``mode``: distinct styles, wide to narrow.

    A trace that coincides with one drawn before it (:func:`same_orbit`) says so in its
    label. Returns the lines drawn, in order.
    """
    lines: list[Any] = []
    drawn: list[tuple[str, np.ndarray]] = []
    for result in results:
        m = result.metrics
        if m.scenario != scene.scenario.name or m.mode != mode:
            continue
        k = len(drawn) % len(TRACE_STYLES)
        tag = "ok" if m.success else ("stuck" if m.stuck else "failed")
        positions = result.run.positions
        twins = [law for law, other in drawn if same_orbit(positions, other)]
        label = f"{m.law} ({tag}" + (f"; the same orbit as {twins[0]})" if twins else ")")
        (line,) = ax.plot(*positions.T, lw=TRACE_WIDTHS[k], ls=TRACE_STYLES[k], label=label,
                          zorder=2 + 0.1 * len(drawn), solid_capstyle="butt")  # fmt: skip
        lines.append(line)
        drawn.append((m.law, positions))
    return lines


def plot(
    results: Sequence[LawResult],
    scene: ResolvedScenario,
    rows: Sequence[dict[str, Any]],
    path: Path,
) -> None:
    """Write :func:`comparison_figure` to ``path`` (atomically; the format from its suffix)."""
    import matplotlib.pyplot as plt

    figure = comparison_figure(results, scene, rows)
    with atomic_path(path) as temporary:
        figure.savefig(
            temporary, dpi=130, format=path.suffix.lstrip(".") or "png", bbox_inches="tight"
        )
    plt.close(figure)


def comparison_figure(
    results: Sequence[LawResult], scene: ResolvedScenario, rows: Sequence[dict[str, Any]]
) -> Any:
    """The figure: each law's trajectory on ``scene`` (MuJoCo if run) and the rates.

    The trajectory panel's legend sits under the panel (it covers no obstacle); the
    laws' traces have distinct styles and widths (:func:`draw_trajectories`).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, (left, right) = plt.subplots(1, 2, figsize=(12, 6.4))
    modes = {r.metrics.mode for r in results}
    mode = "mujoco" if "mujoco" in modes else "kinematic"
    samples = scene.path_samples if scene.path_samples is not None else np.empty((0, 2))
    order = np.argsort(np.arctan2(samples[:, 1], samples[:, 0]))
    ring = samples[order]
    left.plot(*np.vstack([ring, ring[:1]]).T, "k--", lw=1, label="path", zorder=3)
    for obstacle in scene.obstacles:
        left.fill(*obstacle.boundary(200).T, color="0.8", zorder=1)
    left.plot([], [], color="0.8", lw=6, label="C-space obstacles $W_i$")
    draw_trajectories(left, results, scene, mode)
    left.plot(*scene.start_point, "ko", ms=5, label="start", zorder=4)
    left.set_aspect("equal")
    left.set_xlabel("x (m)")
    left.set_ylabel("y (m)")
    left.set_title(f"{scene.scenario.name}, {mode}: the controlled point")
    left.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2)
    laws = [row["law"] for row in rows if row["mode"] == mode]
    x = np.arange(len(laws))
    for offset, key, label in (
        (-0.27, "success_rate", "success"),
        (0.0, "entry_rate", "inside a $W_i$"),
        (0.27, "deadlock_rate", "deadlock"),
    ):
        values = [row[key] for row in rows if row["mode"] == mode]
        right.bar(x + offset, values, width=0.26, label=label)
    for k, row in enumerate(row for row in rows if row["mode"] == mode):
        low, high = row["success_ci"]
        right.plot([k - 0.27, k - 0.27], [low, high], color="k", lw=1)
    right.set_xticks(x, laws, rotation=15)
    right.set_ylim(0, 1.05)
    right.set_ylabel(f"fraction of {rows[0]['runs']} scenes")
    right.set_title(f"{mode}: rates (bars: 95 % Wilson interval of success)")
    right.legend(fontsize=8)
    figure.tight_layout()
    return figure


def write_outputs(
    results: Sequence[LawResult], scenes: Sequence[ResolvedScenario], folder: Path
) -> tuple[str, list[dict[str, Any]]]:
    """Write ``compare.json``, ``compare.md`` and ``compare.png`` into ``folder`` (atomically)."""
    folder.mkdir(parents=True, exist_ok=True)
    metrics = [r.metrics for r in results]
    rows = summarise(metrics)
    table = markdown(rows)
    with atomic_path(folder / "compare.json") as temporary:
        temporary.write_text(
            json.dumps({"summary": rows, "runs": [m.to_json() for m in metrics]}, indent=1)
        )
    with atomic_path(folder / "compare.md") as temporary:
        temporary.write_text(table + "\n")
    showcase = next((s for s in scenes if s.scenario.name == "paper-fig4"), scenes[0])
    plot(results, showcase, rows, folder / "compare.png")
    return table, rows
