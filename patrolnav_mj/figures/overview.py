"""The four paper scenarios side by side, as the paper shows them (the README's picture).

One column per scenario (Figs. 1-4): the trajectory of the closed loop (17) with
the C-space and physical obstacles, the set Lambda of (16) and the sliding arcs;
below it ``beta`` against a log time axis (the avoidance happens in the first
instants) and ``V`` against a linear one (its exponential decay is a straight
line), clipped at the integrator's precision, with the monotonicity verdict.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from controllers.scenario.resolved import ResolvedScenario
from patrolnav_mj.figures.plots import (
    BETA,
    KINEMATIC,
    FigureOptions,
    Run,
    check_run,
    curves,
    draw_scene,
    kinematic_run,
    pyplot,
    save,
)

CAPTIONS = {
    "paper-fig1": "Fig. 1: no obstacle",
    "paper-fig2": "Fig. 2: one obstacle W1",
    "paper-fig3": "Fig. 3: obstacles W1-W3",
    "paper-fig4": "Fig. 4: seven obstacles",
}


def overview_plot(entries: Sequence[tuple[str, ResolvedScenario, Run]]) -> Any:
    """The side-by-side figure of ``(name, problem, kinematic run)`` entries."""
    plt = pyplot()
    columns = len(entries)
    figure, axes = plt.subplots(
        3,
        columns,
        figsize=(4.1 * columns, 9.6),
        gridspec_kw={"height_ratios": [2.4, 1.0, 1.0]},
        squeeze=False,
    )
    for column, (name, problem, run) in enumerate(entries):
        scene, beta_ax, v_ax = axes[:, column]
        draw_scene(scene, problem, [run], legend=False, label_size=6.5)
        scene.set_title(CAPTIONS.get(name, name), fontsize=11)
        check = check_run(problem, run)
        curve = curves(problem, run)
        if problem.obstacles:
            beta_ax.plot(curve.t, curve.beta, color=BETA, lw=1.2)
        else:
            beta_ax.text(0.5, 0.5, r"no obstacle: $\beta = 0$", ha="center", va="center",
                         transform=beta_ax.transAxes, fontsize=9)  # fmt: skip
        beta_ax.set_xscale("log")
        beta_ax.set_xlim(float(curve.t[0]), float(curve.t[-1]))
        beta_ax.set_xlabel("time t (s, log scale)", fontsize=8)
        beta_ax.grid(alpha=0.3, which="both")
        v_ax.plot(curve.t, np.maximum(curve.V, check.floor), color=KINEMATIC, lw=1.2)
        v_ax.axhline(check.floor, color="grey", lw=0.8, ls=":")
        v_ax.set_yscale("log")
        v_ax.set_ylim(check.floor / 3, float(np.max(curve.V)) * 10)
        v_ax.set_xlim(0, float(run.t[-1]))
        v_ax.set_xlabel("time t (s)", fontsize=8)
        v_ax.grid(alpha=0.3, which="both")
        verdict = "V decreasing" if check.monotone else "V NOT monotone"
        v_ax.text(0.97, 0.92, verdict, transform=v_ax.transAxes, ha="right", va="top",
                  fontsize=8, color="#1a7f37" if check.monotone else "#b00020")  # fmt: skip
        for ax in (scene, beta_ax, v_ax):
            ax.tick_params(labelsize=7)
        scene.xaxis.label.set_size(8)
        scene.yaxis.label.set_size(8)
        if column == 0:
            beta_ax.set_ylabel(r"$\beta = \sum_i 1/w_i$", fontsize=9)
            v_ax.set_ylabel(r"$V = p^2/100$", fontsize=9)
    handles, labels = [], []
    for ax in axes[0]:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            if label not in labels:
                handles.append(handle)
                labels.append(label)
    figure.legend(handles, labels, loc="lower center", ncol=min(4, len(labels)), fontsize=9,
                  frameon=False, bbox_to_anchor=(0.5, -0.005))  # fmt: skip
    figure.suptitle(
        "Possieri & Sassano, Sec. V: the closed loop (17) from x0 = (5, 0), "
        "delta = 1, u_p = 1 (V clipped at the integrator's precision, dotted)",
        fontsize=11,
    )
    figure.tight_layout(rect=(0, 0.05, 1, 0.97))
    return figure


def paper_overview(
    path: str | Path,
    names: Sequence[str] = tuple(CAPTIONS),
    options: FigureOptions | None = None,
) -> Path:
    """Simulate the paper scenarios (kinematic) and write the side-by-side figure.

    ``options``: format and resolution (default: PNG at 110 dpi, about 1800 px wide).
    """
    from controllers.sim.kinematic import run_kinematic
    from patrolnav_mj.scenarios.files import load_builtin
    from patrolnav_mj.scenarios.validation import validated_problem

    entries = []
    for name in names:
        problem = validated_problem(load_builtin(name), source=name)
        entries.append((name, problem, kinematic_run(run_kinematic(problem))))
    return save(overview_plot(entries), path, options or FigureOptions(dpi=110))
