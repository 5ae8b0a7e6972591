"""The robust switching rule keeps the controlled point out of every W_i (docs/safety.md).

Checked against independent computations: the obstacles' own ``w`` and exact
Euclidean distances (``Ellipse.distance``) on the dense output of the kinematic
runs, MuJoCo's contact data for the robot, brute force over directions for the
filter; each with a negative control (the paper's rule, a smaller buffer).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

import patrolnav_mj as pn
from controllers.fields.switching_law import SafetyFilter, filtered
from controllers.geometry.obstacles import Ellipse
from controllers.sim.kinematic import kinematic_outcome_metrics, run_kinematic
from controllers.sim.outcome import outcome
from patrolnav_mj.cli import main
from patrolnav_mj.scenarios.families import pocket_family, sliding_trap_family
from patrolnav_mj.scenarios.files import load_builtin, parse_scenario
from patrolnav_mj.scenarios.validation import validated_problem

FAMILY = sliding_trap_family()
README = Path(__file__).resolve().parent.parent / "README.md"


def readme_scenario_text() -> str:
    """The README's own scenario example (the first toml block of "Scenario files")."""
    text = README.read_text()
    start = text.index("```toml", text.index("## Scenario files")) + len("```toml")
    return text[start : text.index("```", start)]


def _with_rule(scenario, rule):
    return dataclasses.replace(scenario, control=dataclasses.replace(scenario.control, rule=rule))


def _dense_clearance(problem, trajectory, count=20000):
    """``(min_i w_i, min distance to the W_i)`` on a fine grid of the dense output."""
    times = np.linspace(0.0, trajectory.t[-1], count)
    times = np.union1d(times, trajectory.t)
    points = trajectory.state_at(times)[:, :2]
    w = np.min([o.w(points) for o in problem.obstacles], axis=0)
    distance = np.min([o.distance(points) for o in problem.obstacles], axis=0)
    return float(w.min()), float(distance.min())


# -- the filter and the buffer, against brute force -------------------------------------


def _turned(u, gradient, allowed):
    """The first version of the filter (for the negative control): turn u at its speed."""
    speed, norm = np.linalg.norm(u), np.linalg.norm(gradient)
    n, d = gradient / norm, u / speed
    cosine = allowed / norm
    if n @ d <= cosine:
        return u
    cosine = max(-1.0, min(1.0, cosine))
    t = d - (n @ d) * n
    t = t / np.linalg.norm(t) if np.linalg.norm(t) > 1e-12 else np.array([-n[1], n[0]])
    return speed * (cosine * n + math.sqrt(1 - cosine**2) * t)


def test_filter_is_the_projection_onto_the_scaled_half_plane():
    rng = np.random.default_rng(1)
    for _ in range(300):
        u = rng.normal(size=2) * rng.uniform(0.1, 10)
        gradient = rng.normal(size=2) * rng.uniform(0.1, 10)
        allowed = rng.uniform(-0.9, 0.9) * np.linalg.norm(gradient)
        out = np.array(filtered(*u, *gradient, allowed))
        offset = allowed * np.linalg.norm(u)  # the half-plane grad beta . v <= allowed |u|
        assert gradient @ out <= offset + 1e-9 * np.linalg.norm(u) * np.linalg.norm(gradient)
        if gradient @ u <= offset:
            assert np.array_equal(out, u)  # a safe command is not touched, bit for bit
            continue
        # brute force: no point of the half-plane is closer to u
        candidates = u + rng.normal(size=(20000, 2)) * np.linalg.norm(out - u) * 2
        inside = candidates[candidates @ gradient <= offset]
        assert np.min(np.linalg.norm(inside - u, axis=1)) >= np.linalg.norm(out - u) * (1 - 1e-9)
        if allowed >= 0:  # the half-plane holds 0: the projection never speeds up
            assert np.linalg.norm(out) <= np.linalg.norm(u) * (1 + 1e-12)


def test_filter_is_continuous_where_the_command_points_straight_at_the_obstacle():
    """Negative control: the first, turning filter jumps there (pockets chattered)."""
    gradient = np.array([1.0, 0.0])
    allowed = 0.1
    for eps in (1e-6, 1e-9):
        left, right = np.array([1.0, eps]), np.array([1.0, -eps])
        a, b = (
            np.array(filtered(*left, *gradient, allowed)),
            np.array(filtered(*right, *gradient, allowed)),
        )
        assert np.linalg.norm(a - b) < 10 * eps
        assert (
            np.linalg.norm(_turned(left, gradient, allowed) - _turned(right, gradient, allowed))
            > 1.0
        )


def test_the_shield_keeps_the_buffer_from_every_ellipse():
    obstacles = [
        Ellipse.from_axes("A", (0.0, 0.0), (1.0, 0.3), 0.4),
        Ellipse.from_axes("B", (2.5, 0.5), (0.5, 0.5)),
        Ellipse.from_axes("C", (-1.0, 2.0), (2.0, 0.7), -1.0),
    ]
    buffer = 0.05
    safety = SafetyFilter.for_obstacles(obstacles, buffer, 4.0)
    rng = np.random.default_rng(2)
    points = rng.uniform(-4, 5, size=(200000, 2))
    w = np.array([o.w(points) for o in obstacles])
    outside = np.all(w > 0, axis=0)
    shield = np.sum(np.array(safety.weights)[:, None] / w[:, outside], axis=0)
    distance = np.array([o.distance(points[outside]) for o in obstacles])  # (3, N)
    kept = shield <= safety.level
    assert kept.sum() > 1000 and distance[:, kept].min() >= buffer - 1e-9
    # negative control: the level of a buffer ten times smaller lets points closer than 5 cm in
    smaller = SafetyFilter.for_obstacles(obstacles, buffer / 10, 4.0)
    shield_small = np.sum(np.array(smaller.weights)[:, None] / w[:, outside], axis=0)
    assert distance[:, shield_small <= 1].min() < buffer


# -- the README's own example ---------------------------------------------------------


def test_readme_example_robust_kinematic_never_enters_and_reaches():
    scenario = parse_scenario(readme_scenario_text(), source="README")
    problem = validated_problem(scenario, source="README")
    assert problem.field.rule == "robust"
    run = run_kinematic(problem)
    smallest_w, distance = _dense_clearance(problem, run.trajectory)
    assert smallest_w > 0 and distance >= problem.field.safety.buffer - 1e-6
    assert run.metrics.reached_path and outcome(run.metrics).ok
    assert run.trajectory.count("commit") >= 1  # the sliding trap was met and left


def test_readme_example_in_mujoco_exit_statuses(tmp_path, capsys):
    path = tmp_path / "readme.toml"
    path.write_text(readme_scenario_text())
    metrics = tmp_path / "m.json"
    assert main(["run", str(path), "-q", "--json", str(metrics)]) == 0
    data = json.loads(metrics.read_text())
    assert data["contact_steps"] == 0 and data["min_w"] >= 0 and data["reached_path"]
    assert data["entered_obstacle"] is False and data["rule"] == "robust"
    # the paper's rule: the failure is detected and reported (regression test of detection)
    capsys.readouterr()
    assert main(["run", str(path), "-q", "--rule", "rule14"]) == 3
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "collision at t = " in err and "obstacle_W1" in err
    assert main(["run", str(path), "-q", "--rule", "rule14", "--kinematic"]) == 4
    assert "entered the C-space obstacle W1" in capsys.readouterr().err
    assert main(["validate", str(path), "--predict", "--rule", "rule14"]) == 4
    assert "FAILS (entered W_i)" in capsys.readouterr().out
    assert main(["validate", str(path), "--predict"]) == 0
    assert "reaches the path safely" in capsys.readouterr().out


# -- the generated family ---------------------------------------------------------------


@pytest.mark.parametrize("scene", FAMILY, ids=[s.name for s in FAMILY])
def test_family_kinematic_robust_never_enters_a_w_i(scene):
    problem = validated_problem(scene, source=scene.name)
    run = run_kinematic(problem)
    smallest_w, distance = _dense_clearance(problem, run.trajectory, count=4000)
    assert smallest_w > 0 and distance >= problem.field.safety.buffer - 1e-6
    assert outcome(run.metrics).name in ("ok", "stuck")


def test_family_breaks_the_paper_rule():
    """Negative control: the family does what it was built for under rule (14) alone."""
    verdicts = [
        outcome(kinematic_outcome_metrics(validated_problem(_with_rule(s, "rule14")))).name
        for s in FAMILY[::4]
    ]
    assert verdicts.count("entered W_i") >= 3


def _check_mujoco(scene):
    from patrolnav_mj.mujoco.rollout import rollout

    result = rollout(validated_problem(scene, source=scene.name))
    metrics = result.metrics
    assert metrics.contact_steps == 0 and not result.contacts
    assert metrics.min_w >= 0 and metrics.entered_obstacle is False
    assert outcome(metrics).name in ("ok", "stuck"), outcome(metrics).message


@pytest.mark.parametrize("scene", FAMILY[::3], ids=[s.name for s in FAMILY[::3]])
def test_family_mujoco_robust_no_contact_and_min_w_nonnegative(scene):
    _check_mujoco(scene)


@pytest.mark.slow
@pytest.mark.parametrize("scene", FAMILY, ids=[s.name for s in FAMILY])
def test_family_mujoco_robust_all(scene):
    _check_mujoco(scene)


# -- the paper's scenarios --------------------------------------------------------------


@pytest.mark.parametrize("name", ["paper-fig1", "paper-fig2", "paper-fig3", "paper-fig4"])
def test_paper_scenarios_kinematic_identical_under_both_rules(name):
    rules = ("rule14", "robust")
    runs = [run_kinematic(validated_problem(_with_rule(load_builtin(name), r))) for r in rules]
    assert np.array_equal(runs[0].trajectory.positions, runs[1].trajectory.positions)


# -- exit statuses from real runs -------------------------------------------------------

CRAWL = """
name = "crawl"
duration_s = 8.0
[path]
expressions = ["x^2 + y^2 - 1"]
[start]
x = 3.0
y = 0.0
[control]
u_p = 0.0
delta = 0.0001
"""

QUARTIC = """
name = "quartic"
duration_s = 10.0
[path]
expressions = ["x^4 + y^4 - 400"]
[start]
x = 0.0
y = 6.0
"""


def test_exit_status_stuck_from_a_real_run(tmp_path, capsys):
    path = tmp_path / "scene.toml"
    path.write_text(CRAWL)
    assert main(["run", str(path), "-q"]) == 5
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "stuck: t = " in err
    assert main(["run", str(path), "-q", "--exit-zero"]) == 0


def test_steep_path_patrols_at_the_speed_asked_and_exit_8_without_the_normal_limit(
    tmp_path, capsys, monkeypatch
):
    """x^4 + y^4 - 400: the normal gain is far beyond the robot; limited, it patrols.

    Negative control: with the limit switched off (the Python controller) the robot
    oscillates across the path at a tenth of the speed and the run says so (exit 8).
    """
    import controllers.robots.differential_drive

    path = tmp_path / "quartic.toml"
    path.write_text(QUARTIC)
    metrics_file = tmp_path / "m.json"
    assert main(["run", str(path), "-q", "--json", str(metrics_file)]) == 0
    data = json.loads(metrics_file.read_text())
    assert data["patrol_speed_mean"] >= 0.95 * data["patrol_speed_expected"]
    monkeypatch.setenv("PATROLNAV_NATIVE", "0")
    monkeypatch.setattr(
        controllers.robots.differential_drive, "normal_limited", lambda ux, uy, *_: (ux, uy)
    )
    capsys.readouterr()
    assert main(["run", str(path), "-q"]) == 8
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not patrolling" in err


def test_exit_status_unstable_from_a_real_kinematic_run():
    """A kinematic run that exhausts its budget is a failure (6), not minutes of work."""
    import time

    from controllers.sim.filippov import IntegratorOptions

    problem = validated_problem(load_builtin("paper-fig4"))
    begin = time.monotonic()
    options = IntegratorOptions(max_evaluations=1000)  # deterministic, unlike a time limit
    metrics = kinematic_outcome_metrics(problem, options=options)
    assert time.monotonic() - begin < 30.0
    verdict = outcome(metrics)
    assert verdict.exit_status == 6 and "budget exhausted" in verdict.message
    # negative control: the default budget lets the same run finish, safely
    assert outcome(kinematic_outcome_metrics(problem)).ok


CLOSE_START = """
name = "close"
[path]
expressions = ["x^2 + y^2 - 1"]
[[obstacles]]
name = "W1"
center = [3.0, 0.0]
semi_axes = [0.5, 0.5]
[start]
x = {x}
y = 0.0
[control]
rule = "{rule}"
"""


@pytest.mark.parametrize(
    ("x", "rule", "status", "fragment"),
    [
        (3.54, "robust", 2, "closer than 0.05 m: the robot has no room to stop and turn"),
        (3.54, "rule14", 2, "closer than 0.06 m: the robot has no room to stop and turn"),
        (3.57, "robust", 0, ""),  # negative controls: 7 cm is room enough for both
        (3.57, "rule14", 0, ""),
    ],
)
def test_a_start_without_room_to_turn_is_refused(tmp_path, capsys, x, rule, status, fragment):
    path = tmp_path / "close.toml"
    path.write_text(CLOSE_START.format(x=x, rule=rule))
    assert main(["validate", str(path)]) == status
    err = capsys.readouterr().err
    assert (err.count("\n") == 1 and fragment in err) if status else err == ""


@pytest.mark.parametrize(
    ("line", "fragment"),
    [
        ('rule = "bogus"', "rule must be one of robust, rule14 (got 'bogus')"),
        ("safety_buffer = -1.0", "safety_buffer must be in (0, 10] m"),
        ("safety_buffer = 11.0", "safety_buffer must be in (0, 10] m"),
        ("safety_rate = 0.0", "safety_rate must be in (0, 1e6] 1/m"),
        ('safety_rate = "fast"', "control.safety_rate: expected a number"),
    ],
)
def test_bad_safety_settings_are_one_line_exit_2(tmp_path, capsys, line, fragment):
    path = tmp_path / "bad.toml"
    path.write_text(f'name = "t"\n[path]\nexpressions = ["x^2 + y^2 - 1"]\n[control]\n{line}\n')
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fragment in err and "Traceback" not in err


CONCENTRIC = """
name = "filled"
duration_s = 5.0
[path]
expressions = ["x^2 + y^2 - 1"]
[[obstacles]]
name = "inner"
center = [{cx}, 0.0]
semi_axes = [0.999, 0.999]
[start]
x = 3.0
y = 0.0
[control]
rule = "{rule}"
safety_buffer = {buffer}
"""


def test_a_switching_function_that_vanishes_everywhere_is_recognised(tmp_path, capsys):
    """Circle path around a concentric circular obstacle: phi = grad beta . g = 0 everywhere.

    It used to end in 20000 'crossings' at t = 0 (Zeno); rule (14) says sigma = +1 there.
    """
    path = tmp_path / "filled.toml"
    path.write_text(CONCENTRIC.format(cx=0.0, rule="rule14", buffer=0.05))
    problem = validated_problem(parse_scenario(path.read_text()))
    assert problem.field.phi_vanishes and not problem.field.has_switching
    assert main(["run", str(path), "--kinematic", "-q"]) == 0
    # negative control: moved off centre, phi is a real switching function
    path.write_text(CONCENTRIC.format(cx=0.0005, rule="rule14", buffer=0.05))
    assert not validated_problem(parse_scenario(path.read_text())).field.phi_vanishes


def test_a_path_inside_the_safety_buffer_is_refused(tmp_path, capsys):
    path = tmp_path / "filled.toml"
    path.write_text(CONCENTRIC.format(cx=0.0, rule="robust", buffer=0.05))
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "inside the robust rule's safety buffer" in err
    assert "nearest: 'inner' 0.001 m" in err
    path.write_text(CONCENTRIC.format(cx=0.0, rule="robust", buffer=0.0005))  # negative control
    problem = pn.validate(path)  # the scenario's checks pass a 0.5 mm buffer
    assert problem.field.safety is not None
    # ... and the robot's: it cannot patrol at 1 m/s 1 mm from an obstacle (it must be able
    # to brake before it), which validate says with the speed it can hold
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "inside the robust rule's safety buffer" not in err
    assert "the robot cannot patrol this path at the speed the law asks" in err


POCKETS = pocket_family()
POCKET_DEFAULT = [POCKETS[k] for k in (0, 5, 6, 8, 14, 19, 23)]  # those that broke version 1


@pytest.mark.parametrize("scene", POCKET_DEFAULT, ids=[s.name for s in POCKET_DEFAULT])
def test_pockets_mujoco_no_contact_and_min_w_nonnegative(scene):
    _check_mujoco(scene)


@pytest.mark.slow
@pytest.mark.parametrize("scene", POCKETS, ids=[s.name for s in POCKETS])
def test_pockets_all(scene):
    problem = validated_problem(scene, source=scene.name)
    run = run_kinematic(problem)
    smallest_w, distance = _dense_clearance(problem, run.trajectory, count=4000)
    assert smallest_w > 0 and distance >= problem.field.safety.buffer - 1e-6
    _check_mujoco(scene)
