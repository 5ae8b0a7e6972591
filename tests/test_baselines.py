"""The baseline laws of ``bench compare`` behave as their papers say, on simple cases.

Each check compares with an independent computation (a general-purpose QP solver,
the analytic circle, MuJoCo's own stuck detection) and has a negative control.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import minimize

from controllers.fields.baseline_laws import (
    GuidingVectorField,
    PotentialField,
    buffer_levels,
)
from controllers.fields.cbf import barrier_filter
from controllers.robots.differential_drive import DifferentialDrive
from controllers.robots.law_controller import LawController
from controllers.scenario.laws import patrol_direction
from controllers.sim.law_runs import simulate_law
from patrolnav_mj import api
from patrolnav_mj.compare.laws import baseline_law
from patrolnav_mj.compare.runner import run_law
from patrolnav_mj.compare.study import wilson
from patrolnav_mj.mujoco.rollout import rollout


def test_the_cbf_filter_is_the_exact_qp():
    """Against SLSQP on random 2-D QPs with 1-4 constraints (feasible by construction)."""
    rng = np.random.default_rng(3)
    violated = 0
    for _ in range(200):
        m = int(rng.integers(1, 5))
        rows = [(*rng.normal(size=2), float(rng.normal())) for _ in range(m)]
        # make the set non-empty: some point satisfies every row with margin
        anchor = rng.normal(size=2)
        rows = [(ax, ay, min(b, ax * anchor[0] + ay * anchor[1] - 0.1)) for ax, ay, b in rows]
        ux, uy = rng.normal(scale=2.0, size=2)
        fx, fy, feasible = barrier_filter(float(ux), float(uy), rows)
        assert feasible
        constraints = [
            {"type": "ineq", "fun": (lambda u, r=r: r[0] * u[0] + r[1] * u[1] - r[2])} for r in rows
        ]
        reference = minimize(
            lambda u, ux=ux, uy=uy: (u[0] - ux) ** 2 + (u[1] - uy) ** 2,
            anchor,
            constraints=constraints,
            method="SLSQP",
            options={"ftol": 1e-14, "maxiter": 500},
        )
        assert math.hypot(fx - reference.x[0], fy - reference.x[1]) < 1e-5
        for ax, ay, b in rows:
            assert ax * fx + ay * fy >= b - 1e-9
        violated += any(ax * ux + ay * uy < b for ax, ay, b in rows)
    assert violated > 50  # negative control: the references themselves break the rows


def test_the_gvf_converges_to_the_circle_at_the_requested_speed():
    problem = api.validate(
        {
            "name": "gvf-circle",
            "duration_s": 15.0,
            "path": {"expressions": ["x^2 + y^2 - 1"]},
            "start": {"x": 3.0, "y": 0.5},
        }
    )
    direction = patrol_direction(problem)
    law = GuidingVectorField(
        problem.polynomials[0], problem.variables, speed=0.8, direction=direction, alpha=None
    )
    run = simulate_law(problem, law, duration=15.0)
    late = run.t > 10.0
    radius = np.linalg.norm(run.positions[late], axis=1)
    assert np.max(np.abs(radius - 1.0)) < 1e-3  # analytic: the unit circle
    speed = np.linalg.norm(run.velocities[late], axis=1)
    np.testing.assert_allclose(speed, 0.8, rtol=0.01)
    # it patrols the way the paper's g does (counterclockwise on the circle)
    x, y = run.positions[late].T
    vx, vy = run.velocities[late].T
    assert np.all(x * vy - y * vx > 0)
    # negative control: without the convergence term the field only circulates
    drifting = GuidingVectorField(
        problem.polynomials[0], problem.variables, speed=0.8, k_e=0.0, alpha=None
    )
    loose = simulate_law(problem, drifting, duration=15.0)
    assert np.max(np.abs(np.linalg.norm(loose.positions[-100:], axis=1) - 1.0)) > 1.0


@pytest.mark.parametrize("name", ["paper-fig2", "paper-fig4"])
def test_the_cbf_filter_keeps_every_barrier_non_negative(name):
    problem = api.validate(name)
    filtered = simulate_law(problem, baseline_law(problem, "gvf-cbf"), duration=20.0)
    levels = buffer_levels(problem.obstacles, problem.scenario.control.safety_buffer)
    barriers = np.array(
        [o.w(filtered.positions) - c for o, c in zip(problem.obstacles, levels, strict=True)]
    )
    assert barriers.min() >= -1e-6
    assert filtered.first_entry_s is None
    # negative control: the same field without the filter drives through W1
    bare = simulate_law(problem, baseline_law(problem, "gvf"), duration=20.0)
    assert bare.first_entry_s is not None


def _gap_scene(both: bool) -> dict:
    """Two discs leaving a 12 cm gap between the start and the unit circle."""
    obstacles = [{"name": "upper", "center": [2.2, 0.36], "semi_axes": [0.3, 0.3]}]
    if both:
        obstacles.append({"name": "lower", "center": [2.2, -0.36], "semi_axes": [0.3, 0.3]})
    return {
        "name": "gap-trap" if both else "gap-open",
        "duration_s": 15.0,
        "path": {"expressions": ["x^2 + y^2 - 1"]},
        "start": {"x": 3.5, "y": 0.0, "theta_deg": 180.0},
        "obstacles": obstacles,
    }


def test_the_potential_fields_local_minimum_is_reproduced_and_reported_stuck():
    trapped = api.validate(_gap_scene(both=True))
    kinematic = run_law(trapped, "potential", mode="kinematic").metrics
    assert kinematic.stuck and not kinematic.reached_path and not kinematic.success
    # the rest point is a true equilibrium of -grad U in front of the gap
    law = baseline_law(trapped, "potential")
    run = run_law(trapped, "potential", mode="kinematic").run
    x, y = run.positions[-1]
    assert x > 2.2 and abs(y) < 1e-3 and math.hypot(*law.command(x, y)) < 1e-3
    # MuJoCo's rollout detects the deadlock by itself (status stuck, exit 5)
    controller = LawController(law, DifferentialDrive(0.04, 0.2, 50.0), 0.06, 1.5)
    result = rollout(trapped, controller=controller, duration=15.0)
    assert result.metrics.status == "stuck" and result.outcome.exit_status == 5
    # negative control: one disc only, no local minimum: the field reaches the path
    open_scene = api.validate(_gap_scene(both=False))
    free = run_law(open_scene, "potential", mode="kinematic").metrics
    assert free.reached_path and not free.stuck
    # and the paper's law gets past the two discs
    assert run_law(trapped, "paper", mode="kinematic").metrics.success


def test_the_law_controller_is_the_shared_point_offset_chain():
    class Constant:
        name = "constant"

        def command(self, x: float, y: float) -> tuple[float, float]:
            return 3.0, -1.0

    drive = DifferentialDrive(0.04, 0.2, 50.0)
    controller = LawController(Constant(), drive, offset=0.06, speed_cap=1.5)
    theta = 0.7
    left, right, sigma = controller.wheel_command(0.0, 0.0, theta)
    # by hand: the cap, then v and omega of point-offset feedback linearization
    scale = 1.5 / math.hypot(3.0, -1.0)
    ux, uy = 3.0 * scale, -1.0 * scale
    v = ux * math.cos(theta) + uy * math.sin(theta)
    omega = (-ux * math.sin(theta) + uy * math.cos(theta)) / 0.06
    expected = np.array([(v - omega * 0.1) / 0.04, (v + omega * 0.1) / 0.04])
    if np.max(np.abs(expected)) > 50.0:
        expected *= 50.0 / np.max(np.abs(expected))
    np.testing.assert_allclose([left, right], expected, rtol=1e-12)
    assert sigma == 1.0


def test_wilson_interval_matches_the_textbook_value():
    low, high = wilson(8, 10)
    assert low == pytest.approx(0.4902, abs=1e-4) and high == pytest.approx(0.9433, abs=1e-4)
    assert wilson(0, 0) == (0.0, 1.0)


def test_potential_field_repulsion_points_away_from_an_obstacle():
    problem = api.validate("paper-fig2")
    law = PotentialField(
        problem.polynomials[0], problem.variables, problem.obstacles, k_att=0.0, speed=0.0
    )
    obstacle = problem.obstacles[0]
    boundary = obstacle.boundary(32)
    outward = boundary - np.asarray(obstacle.center)
    for point, normal in zip(boundary + 0.05 * outward, outward, strict=True):
        ux, uy = law.command(*point)
        assert ux * normal[0] + uy * normal[1] > 0


SCENE_WITH_LAW = """
name = "law-select"
duration_s = 20.0
[path]
expressions = ["x^2 + y^2 - 1"]
[start]
x = 5.0
y = 0.0
[control]
law = "{law}"
[[obstacles]]
name = "W1"
w = "0.5*(x-3.5)^2 + 0.25*y^2 - 1"
"""


@pytest.mark.parametrize("kinematic", [False, True])
def test_a_scenario_selects_its_law_and_runs_through_the_same_pipeline(tmp_path, kinematic, capsys):
    import json

    from patrolnav_mj.cli import main

    scene = tmp_path / "scene.toml"
    scene.write_text(SCENE_WITH_LAW.format(law="gvf-cbf"))
    out = tmp_path / "m.json"
    argv = ["run", str(scene), "-q", "--json", str(out)] + (["--kinematic"] if kinematic else [])
    assert main(argv) == 0
    metrics = json.loads(out.read_text())
    assert metrics["reached_path"] and not metrics["collided"]
    assert metrics["switches"] == 0  # no switching: a smooth law
    assert metrics["min_clearance_m"] >= 0.05 - 1e-3  # the CBF keeps the buffer
    # the same run as the comparison's (same law, same chain): the same arrival
    problem = api.validate(str(scene))
    mode = "kinematic" if kinematic else "mujoco"
    if not kinematic:
        compared = run_law(problem, "gvf-cbf", mode=mode).metrics
        assert compared.time_to_path_s == pytest.approx(metrics["time_to_path_s"], abs=0.05)
    # negative control: the bare GVF from the same file drives into W1 (exit 3 or 4)
    scene.write_text(SCENE_WITH_LAW.format(law="gvf"))
    assert main(argv) in (3, 4)
    capsys.readouterr()
    scene.write_text(SCENE_WITH_LAW.format(law="nonsense"))
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "control.law: unknown law 'nonsense'" in err


def test_a_sweep_varies_the_law_and_its_rows_agree_with_single_runs(tmp_path, capsys):
    import pyarrow.parquet as pq

    from patrolnav_mj.cli import main

    spec = tmp_path / "laws.toml"
    spec.write_text(
        'name = "laws"\nbase = "paper-fig2"\nseed = 1\nsamples = 1\nduration_s = 20.0\n'
        '[axes]\n"control.law" = ["paper", "gvf", "gvf-cbf", "potential"]\n'
    )
    assert main(["sweep", str(spec), "-o", str(tmp_path / "out"), "-q"]) == 0
    rows = pq.read_table(tmp_path / "out" / "part-00000.parquet").to_pylist()
    by_law = {row["param.control.law"]: row for row in rows}
    assert set(by_law) == {"paper", "gvf", "gvf-cbf", "potential"}
    # each row is what a single run of the same scenario gives (exit statuses 0 / 3)
    for law, status in (("paper", 0), ("gvf", 3), ("gvf-cbf", 0)):
        scene = tmp_path / f"{law}.toml"
        scene.write_text(
            SCENE_WITH_LAW.format(law=law).replace('name = "law-select"', f'name = "{law}"')
        )
        assert main(["run", str(scene), "-q"]) == status
        assert by_law[law]["exit_status"] == status
    capsys.readouterr()


@pytest.mark.parametrize("law", ["gvf-cbf", "potential"])
def test_no_avoidance_turns_a_baselines_obstacle_handling_off(law):
    """``avoidance = false`` is the negative control for every law: a baseline then sees no
    obstacle and commands what the plain gvf commands (gvf-cbf) or the attraction alone
    (potential: the same law without obstacles); with avoidance on, the command next to the
    obstacle differs (the control can fail)."""
    from controllers.scenario.laws import baseline_law as registered_law
    from patrolnav_mj.scenarios.files import load_builtin as builtin
    from patrolnav_mj.scenarios.validation import validated_problem

    on = validated_problem(dataclasses.replace(builtin("paper-fig4"), control=_law(law)))
    off = validated_problem(
        dataclasses.replace(builtin("paper-fig4"), control=_law(law)), avoidance=False
    )
    reference = "gvf" if law == "gvf-cbf" else law
    plain = validated_problem(
        dataclasses.replace(builtin("paper-fig4"), control=_law(reference), obstacles=())
    )
    near = [tuple(o.center + np.array([1.3 * o.semi_axes()[0], 0.0])) for o in on.obstacles]
    law_on, law_off, law_plain = (
        registered_law(p, p.scenario.control.law) for p in (on, off, plain)
    )
    differs = False
    for x, y in near:
        assert law_off.command(x, y) == law_plain.command(x, y)
        differs |= law_on.command(x, y) != law_off.command(x, y)
    assert differs


def _law(name: str):
    from controllers.scenario.config import ControlConfig

    return ControlConfig(law=name)
