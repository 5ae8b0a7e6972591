"""Issue 23, item 3 (figures): the verdicts and legends cover no data and say what they judge.

``figures --mujoco`` wrote the kinematic verdict alone in a box over the MuJoCo V curve;
the comparison figure's legend covered two obstacles and the ``paper`` trace hid under
``paper-rule14`` (the same orbit where the robust rule changes nothing).
"""

from __future__ import annotations

import numpy as np

import patrolnav_mj as pn
from controllers.sim.comparison import failed_law_metrics
from controllers.sim.law_runs import SampledRun
from patrolnav_mj.compare.runner import LawResult
from patrolnav_mj.compare.study import comparison_figure, summarise
from patrolnav_mj.figures.plots import (
    Curves,
    Run,
    barrier_lyapunov_plot,
    kinematic_run,
    pyplot,
    robot_sentence,
)


def _overlaps(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def test_robot_sentence_reports_the_largest_rise_of_v():
    t = np.linspace(0.1, 1.0, 10)
    falling = np.linspace(1.0, 0.1, 10)
    run = Run("robot", t, np.zeros((10, 2)))
    assert robot_sentence(Curves(run, t, t, falling)) == (
        "robot: V decreases monotonically (1 to 0.1)"
    )
    bumpy = falling.copy()
    bumpy[6] += 0.25  # rises by 0.25 - 0.1 = 0.15 at t[6]
    expected = float(np.max(np.diff(bumpy)))
    text = robot_sentence(Curves(run, t, t, bumpy))
    assert (
        f"rises by up to {expected:.2g} (t = {t[6]:.3g} s)" in text and "not monotonically" in text
    )


def test_the_beta_v_figure_states_both_verdicts_outside_the_panels():
    problem = pn.validate("paper-fig1")
    kinematic = kinematic_run(pn.kinematic(problem, duration=6.0))
    # a stand-in for the robot: the kinematic orbit, 2 cm off the path at the end (V rises)
    positions = kinematic.positions.copy()
    positions[-40:] *= 1.02
    robot = Run("MuJoCo robot (controlled point)", kinematic.t, positions)
    figure, check = barrier_lyapunov_plot(problem, [kinematic, robot], title="t")
    try:
        figure.canvas.draw()
        renderer = figure.canvas.get_renderer()
        texts = [text for text in figure.texts if "V " in text.get_text()]
        assert len(texts) == 1
        words = texts[0].get_text().splitlines()
        assert words[0] == f"kinematic closed loop (17): {check.sentence()}"
        assert words[1].startswith("MuJoCo robot (controlled point): V falls from")
        assert "not monotonically" in words[1]
        box = texts[0].get_window_extent(renderer)
        for axes in figure.axes:  # the text covers no panel (so no curve)
            assert not _overlaps(box, axes.get_window_extent(renderer))
            assert not any("V decreases" in t.get_text() for t in axes.texts)
    finally:
        pyplot().close(figure)


def _law(name: str, positions: np.ndarray) -> LawResult:
    t = np.linspace(0.0, 1.0, len(positions))
    run = SampledRun(name, t, positions, np.zeros_like(positions), None)
    return LawResult(run, failed_law_metrics(name, "paper-fig4", "kinematic", "test"))


def test_the_comparison_legend_covers_no_obstacle_and_coinciding_traces_both_show():
    scene = pn.validate("paper-fig4")
    orbit = np.column_stack([np.linspace(5.0, 1.0, 50), np.linspace(0.0, 2.5, 50)])
    other = orbit + np.array([0.0, -0.4])
    results = [_law("paper", orbit), _law("paper-rule14", orbit.copy()), _law("gvf", other)]
    rows = summarise([r.metrics for r in results])
    figure = comparison_figure(results, scene, rows)
    try:
        figure.canvas.draw()
        renderer = figure.canvas.get_renderer()
        left = figure.axes[0]
        lines = {line.get_label(): line for line in left.get_lines()}
        paper = lines["paper (failed)"]
        twin = lines["paper-rule14 (failed; the same orbit as paper)"]
        assert "gvf (failed)" in lines  # a different orbit: no such note
        assert paper.get_linewidth() > twin.get_linewidth()  # the first stays visible
        assert paper.get_linestyle() != twin.get_linestyle() and twin.get_zorder() > 2
        legend = left.get_legend().get_window_extent(renderer)
        assert not _overlaps(legend, left.get_window_extent(renderer))  # under the panel
        for patch in left.patches:  # the obstacles
            assert not _overlaps(legend, patch.get_window_extent(renderer))
    finally:
        pyplot().close(figure)
