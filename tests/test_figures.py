"""Paper-quality figures: formats, the monotonicity check, the MuJoCo curve, the axes.

The monotonicity check is tested both ways: on the four paper scenarios it no
longer raises the false alarm the old ``1e-12`` cut-off raised (shown here), and a
made-up rise of ``V`` (a 1 cm step away from the path) is still flagged, while a
perturbation at the integrator's precision is not.
"""

from __future__ import annotations

import xml.etree.ElementTree as ElementTree

import numpy as np
import pytest
from matplotlib.colors import to_hex
from PIL import Image

from controllers.fields.switching_law import Out
from patrolnav_mj.cli import main
from patrolnav_mj.figures.overview import CAPTIONS, overview_plot
from patrolnav_mj.figures.plots import (
    PHYSICAL_FILL,
    FigureOptions,
    Run,
    barrier_lyapunov_plot,
    check_run,
    kinematic_run,
    lyapunov,
    monotone_check,
    mujoco_run,
    save,
    trajectory_plot,
)

PAPER = ("paper-fig1", "paper-fig2", "paper-fig3", "paper-fig4")


@pytest.mark.parametrize("fmt", ["png", "pdf", "svg"])
def test_each_format_is_written_and_readable(tmp_path, capsys, fmt):
    argv = ["figures", "paper-fig2", "-o", str(tmp_path), "--duration", "3", "--format", fmt]
    assert main([*argv, "--dpi", "120"]) == 0
    written = sorted(p.name for p in tmp_path.iterdir())
    assert written == [f"paper-fig2-beta-V.{fmt}", f"paper-fig2-trajectory.{fmt}"]
    out = capsys.readouterr().out
    assert "V decreases monotonically" in out
    for path in tmp_path.iterdir():
        data = path.read_bytes()
        if fmt == "png":
            with Image.open(path) as image:
                image.load()
                assert image.size[0] > 600 and image.size[1] > 400
                assert round(image.info["dpi"][0]) == 120
                assert np.asarray(image).std() > 10  # a picture, not a blank
        elif fmt == "pdf":
            assert data.startswith(b"%PDF-") and data.rstrip().endswith(b"%%EOF")
            assert b"/Type /Page" in data
        else:
            root = ElementTree.fromstring(data)
            assert root.tag.endswith("svg")
            assert len(root.findall(".//{http://www.w3.org/2000/svg}path")) > 20


@pytest.mark.parametrize(
    ("options", "fragment"),
    [
        (["--format", "gif"], "unknown format 'gif'"),
        (["--dpi", "0"], "--dpi must be an integer in [50, 1200]"),
        (["--dpi", "5000"], "--dpi must be an integer in [50, 1200]"),
        (["--dpi", "high"], "invalid int value"),
    ],
)
def test_bad_figure_options_fail_before_any_work(tmp_path, capsys, options, fragment):
    target = tmp_path / "out"
    assert main(["figures", "paper-fig2", "-o", str(target), *options]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fragment in err, err
    assert not target.exists()


def old_verdict(problem, run):
    """The check before issue 14: strictly decreasing wherever ``|p| > 1e-12``."""
    p = problem.field.batch(run.positions)[:, Out.P]
    resolved = np.abs(p) > 1e-12
    return bool(np.all(np.diff(lyapunov(p)[resolved]) < 0))


def test_no_false_alarm_on_the_paper_scenarios(paper_problems, paper_runs):
    for name in PAPER:
        problem, run = paper_problems[name], kinematic_run(paper_runs[name])
        check = check_run(problem, run)
        assert check.monotone, (name, check.sentence())
        assert check.worst_excess <= 0
        assert 1e-21 < check.floor < 1e-17  # (2e-9)^2 / 100 on the unit circle
        assert not old_verdict(problem, run), name  # the old cut-off raised the alarm


def test_a_made_up_rise_of_V_is_flagged(paper_problems, paper_runs):
    problem = paper_problems["paper-fig2"]
    run = kinematic_run(paper_runs["paper-fig2"])
    k = int(np.searchsorted(run.t, 5.0))  # on the path by then
    moved = run.positions.copy()
    moved[k:] *= 1.01  # 1 cm away from the unit circle: p rises by about 0.02
    check = check_run(problem, Run("made up", run.t, moved))
    assert not check.monotone
    assert check.first_violation_s == pytest.approx(run.t[k])
    assert "NOT monotone" in check.sentence()
    # control: a wobble at the integrator's precision (1e-12 m) is not a rise
    wobble = run.positions + 1e-12 * np.sin(np.arange(len(run.t)))[:, None]
    assert check_run(problem, Run("wobble", run.t, wobble)).monotone


def test_the_tolerance_is_the_integrators():
    t = np.linspace(0, 1, 5)
    positions = np.column_stack([np.ones(5), np.zeros(5)])
    grad = np.tile([2.0, 0.0], (5, 1))
    p = np.array([1e-3, 1e-4, 1e-5, 1.01e-5, 1e-6])  # one rise of 1e-7 in p
    loose = monotone_check(t, positions, p, grad, rtol=1e-6, atol=1e-8)
    tight = monotone_check(t, positions, p, grad, rtol=1e-10, atol=1e-12)
    assert loose.monotone and not tight.monotone  # the verdict follows the tolerances
    assert tight.first_violation_s == pytest.approx(0.75)


def test_beta_V_draws_the_mujoco_curve_and_linear_time(paper_problems, paper_runs, mujoco_runs):
    problem = paper_problems["paper-fig2"]
    kinematic = kinematic_run(paper_runs["paper-fig2"])
    robot = mujoco_run(mujoco_runs["paper-fig2"])
    labels = lambda figure: {line.get_label() for ax in figure.axes for line in ax.get_lines()}  # noqa: E731
    with_robot, check = barrier_lyapunov_plot(problem, [kinematic, robot], title="t")
    alone, _ = barrier_lyapunov_plot(problem, [kinematic], title="t")
    assert robot.label in labels(with_robot) and robot.label not in labels(alone)
    beta_all, beta_start, v_all, _ = with_robot.axes[:4]
    assert beta_all.get_xscale() == "linear" and v_all.get_xscale() == "linear"
    assert beta_start.get_xscale() == "log"  # the first instants
    assert v_all.get_yscale() == "log" and v_all.get_ylim()[0] == pytest.approx(check.floor / 3)
    assert v_all.get_xlim() == pytest.approx((0.0, 20.0))
    clipped = [
        line.get_ydata() for line in v_all.get_lines() if line.get_label() == kinematic.label
    ]
    assert np.min(clipped[0]) >= check.floor  # nothing of the round-off below the floor
    import matplotlib.pyplot as plt

    plt.close(with_robot)
    plt.close(alone)


def test_trajectory_draws_physical_obstacles_in_metres_and_the_path_on_top(
    paper_problems, paper_runs
):
    import matplotlib.pyplot as plt

    problem = paper_problems["paper-fig3"]
    figure = trajectory_plot(problem, [kinematic_run(paper_runs["paper-fig3"])], title="t")
    ax = figure.axes[0]
    assert ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"
    labels = [p.get_label() for p in ax.patches]
    assert labels.count("physical obstacle") == 1
    physical = [p for p in ax.patches if to_hex(p.get_facecolor()) == PHYSICAL_FILL]
    assert len(physical) == len(problem.obstacles) == 3
    # each lies inside its C-space ellipse W_i, at least the robot's reach from its edge
    robot = problem.scenario.robot
    reach = robot.reach + robot.margin
    for patch, cspace in zip(physical, problem.obstacles, strict=True):
        assert np.all(cspace.distance(patch.get_xy()) <= -reach * (1 - 1e-3))
    trajectory = next(line for line in ax.get_lines() if line.get_label().startswith("kinematic"))
    path_layers = [c.get_zorder() for c in ax.collections if c.get_zorder() >= 5]
    assert path_layers and min(path_layers) > trajectory.get_zorder()  # dashes over the patrol
    plt.close(figure)


def test_overview_figure_of_the_four_paper_scenarios(paper_problems, paper_runs, tmp_path):
    entries = [(n, paper_problems[n], kinematic_run(paper_runs[n])) for n in PAPER]
    figure = overview_plot(entries)
    assert len(figure.axes) == 12
    assert [ax.get_title() for ax in figure.axes[:4]] == [CAPTIONS[n] for n in PAPER]
    path = save(figure, tmp_path / "overview.png", FigureOptions(dpi=60))
    with Image.open(path) as image:
        assert image.size[0] > 800
