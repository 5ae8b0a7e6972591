"""Closed paths from points: the curve, its pulled-back circle fields, the checks, the runs.

Independent checks: the curve against its waypoints (distance to a dense sampling), the
field identities at 50 digits (sympy's evalf of the same expressions, mpmath for the
radius), finite differences of the compiled ``p``, the paper's circle field (Algorithm 1)
as a second construction of a round waypoint path, dense sampling against the
certificates, and made-up bad point sets (docs/paths.md).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from controllers.algebra.star_paths import FourierRadius, star_synthesis
from controllers.geometry.closed_curves import (
    ASSUMPTION_RESOLUTION,
    curve_clearance,
    curve_from_fourier,
    curve_from_waypoints,
    waypoint_tolerance,
)
from controllers.geometry.obstacles import Ellipse
from controllers.sim.kinematic import run_kinematic
from controllers.support.budget import Deadline
from controllers.support.errors import InputError
from patrolnav_mj.cli import main
from patrolnav_mj.scenarios.files import dump_scenario, parse_scenario, scenario_from_document
from patrolnav_mj.scenarios.validation import describe, validated_problem

SEVEN = [[3, 0], [2, 2], [0, 2.5], [-2, 1.5], [-3, -0.5], [-1, -2], [1.5, -1.5]]
STAR = [
    [(2.0 if k % 2 else 1.0) * math.cos(a), (2.0 if k % 2 else 1.0) * math.sin(a)]
    for k, a in enumerate(np.linspace(0, 2 * math.pi, 10, endpoint=False))
]
POINT_SETS = {
    "seven": (SEVEN, None),
    "seven-clockwise": (SEVEN[::-1], None),
    "star": (STAR, [0.0, 0.0]),
    "triangle-ish": ([[0, 0], [4, 0], [4, 0.01], [0, 4]], None),
    "offset-square": ([[10, 10], [14, 10], [14, 14], [10, 14]], [12.5, 11.0]),
}


def problem_of(path: dict, **extra: object):
    document = {"name": "w", "path": path, "start": {"x": 5.0, "y": 0.0}}
    document.update(extra)
    return validated_problem(scenario_from_document(document))


@pytest.mark.parametrize("name", list(POINT_SETS))
def test_curve_passes_through_its_waypoints(name):
    points, center = POINT_SETS[name]
    curve = curve_from_waypoints(points, center)
    tolerance = waypoint_tolerance(curve)
    assert tolerance <= 1e-7
    waypoints = np.asarray(points, float)
    # the point of the curve on each waypoint's ray
    on_ray = curve.points(curve.angles_of(waypoints))
    assert np.max(np.hypot(*(on_ray - waypoints).T)) <= tolerance
    # independently: the distance to a dense sampling of the curve (spacing below 1e-4)
    dense = curve.samples(400_000)
    for point in waypoints:
        assert np.min(np.hypot(*(dense - point).T)) < 1e-4
    if center is not None:
        assert curve.center == tuple(center)


def test_curve_visits_the_points_in_their_order():
    curve = curve_from_waypoints(SEVEN)
    angles = np.unwrap(curve.angles_of(np.asarray(SEVEN, float)))
    assert np.all(np.diff(angles) > 0)  # listed counterclockwise
    clockwise = curve_from_waypoints(SEVEN[::-1])
    theta = np.linspace(0, 2 * math.pi, 1000)
    np.testing.assert_allclose(clockwise.radius(theta), curve.radius(theta), atol=1e-9)


def test_the_pulled_back_fields_satisfy_the_identities_at_50_digits():
    """``dp/dx . g = 0`` and ``dp/dx . f = -Lambda p`` exactly (evaluated at 50 digits)."""
    curve = curve_from_waypoints(SEVEN)
    x, y = sp.symbols("x y", real=True)
    synthesis = star_synthesis(curve, (x, y))
    p = synthesis.p[0]
    gradient = [sp.diff(p, x), sp.diff(p, y)]
    tangent = gradient[0] * synthesis.g[0] + gradient[1] * synthesis.g[1]
    attracting = gradient[0] * synthesis.f[0] + gradient[1] * synthesis.f[1]
    attracting += synthesis.Lambda[0, 0] * p
    rng = np.random.default_rng(1)
    for point in rng.uniform(-5, 5, size=(6, 2)):
        values = {x: sp.Float(point[0], 50), y: sp.Float(point[1], 50)}
        scale = float(sp.N(sum(abs(e) for e in gradient).subs(values), 50))
        assert abs(float(sp.N(tangent.subs(values), 50))) < 1e-40 * (1 + scale)
        assert abs(float(sp.N(attracting.subs(values), 50))) < 1e-40 * (1 + scale)
        # p vanishes on the curve: r(theta) summed by mpmath at the angle of the point
        theta = math.atan2(point[1] - curve.center[1], point[0] - curve.center[0])
        on_curve = curve.points(np.array([theta]))[0]
        at_curve = {x: sp.Float(on_curve[0], 50), y: sp.Float(on_curve[1], 50)}
        assert abs(float(sp.N(p.subs(at_curve), 50))) < 1e-13


def test_star_synthesis_pickles_by_its_curve():
    """The radius functions are made at run time; expressions pickle through the curve."""
    import pickle

    x, y = sp.symbols("x y", real=True)
    synthesis = star_synthesis(curve_from_waypoints(SEVEN), (x, y))
    again = pickle.loads(pickle.dumps(synthesis))
    assert again.p == synthesis.p and again.g == synthesis.g


def test_compiled_gradient_matches_finite_differences():
    problem = problem_of({"waypoints": SEVEN})
    rng = np.random.default_rng(3)
    points = rng.uniform(-5, 5, size=(50, 2))
    values = problem.field.batch(points)
    h = 1e-6
    for k in range(2):
        step = np.zeros(2)
        step[k] = h
        difference = (problem.geometry.p(points + step) - problem.geometry.p(points - step)) / (
            2 * h
        )
        np.testing.assert_allclose(values[:, 12 + k], difference, rtol=1e-6, atol=1e-7)


def test_a_round_star_path_gives_the_papers_circle_field():
    """Second construction: r(theta) = 1 about (0, 0) is Algorithm 1's circle, eq. (12)."""
    obstacles = [{"name": "W1", "w": "0.5*(x-3.5)^2 + 0.25*y^2 - 1"}]
    star = problem_of({"radius_fourier": [1.0], "center": [0.0, 0.0]}, obstacles=obstacles)
    circle = problem_of({"expressions": ["x^2 + y^2 - 1"]}, obstacles=obstacles)
    rng = np.random.default_rng(5)
    samples = rng.uniform(-6, 6, size=(400, 2))
    samples = samples[np.hypot(*samples.T) > 0.1]
    samples = samples[circle.obstacles[0].w(samples) > 0.1]
    a, b = star.field.batch(samples), circle.field.batch(samples)
    scale = np.abs(b) + 1e-12 * np.abs(b).max(axis=0) + 1e-300
    assert np.max(np.abs(a - b) / scale) < 1e-9
    # waypoints on the unit circle: a curve within 1e-3 of it (the spline between the points)
    angles = np.linspace(0, 2 * math.pi, 9, endpoint=False) + 0.1
    curve = curve_from_waypoints([[math.cos(t), math.sin(t)] for t in angles], [0.0, 0.0])
    assert np.max(np.abs(curve.radius(np.linspace(0, 2 * math.pi, 5000)) - 1.0)) < 1e-3


def test_bad_waypoints_each_have_their_own_message():
    cases = {
        "fewer than 4": ([[0, 0], [1, 0], [1, 1]], "at least 4 waypoints"),
        "self-intersecting": ([[0, 0], [1, 0], [0, 1], [1, 1]], "meets the edge"),
        "duplicates": ([[0, 0], [1, 0], [1, 1], [1, 0], [0, 1]], "duplicate waypoints"),
        "closed by repeating": ([[0, 0], [2, 0], [2, 2], [0, 2], [0, 0]], "repeats the first"),
        "not star-shaped": ([[0, 0], [2, 0], [2, 2], [1, 0.5], [0, 2]], "not star-shaped"),
        "on one line": ([[0, 0], [1, 0], [2, 0], [3, 0]], "turns back on itself"),
    }
    messages = {}
    for label, (points, _) in cases.items():
        with pytest.raises(InputError) as caught:
            curve_from_waypoints(points)
        messages[label] = str(caught.value)
        assert messages[label].startswith("path.waypoints") and "\n" not in messages[label]
    for label, (_, fragment) in cases.items():
        # each message has its own words: its fragment appears in it and in no other
        assert [other for other, text in messages.items() if fragment in text] == [label]
    with pytest.raises(InputError, match=r"not star-shaped about path\.center"):
        curve_from_waypoints([[0, 0], [4, 0], [4, 4], [0, 4]], [5.0, 5.0])
    with pytest.raises(InputError, match="is the centre of the radial map"):
        curve_from_waypoints([[0, 0], [4, 0], [4, 4], [0, 4]], [0.0, 0.0])
    # the offending points are named, with their index and coordinates
    with pytest.raises(InputError, match=r"path\.waypoints\[3\] \(1, 0\.5\)"):
        curve_from_waypoints([[0, 0], [2, 0], [2, 2], [1, 0.5], [0, 2]])


def test_bad_waypoints_on_the_command_line_one_line_exit_2(tmp_path, capsys):
    for points in ("[[0,0],[1,0],[1,1]]", "[[0,0],[1,0],[0,1],[1,1]]", "[[0, 0], [1, 2]] "):
        scenario = tmp_path / "bad.toml"
        scenario.write_text(f'name = "bad"\n[path]\nwaypoints = {points}\n')
        assert main(["validate", str(scenario)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err and "path.waypoints" in err
    for text, fragment in (
        ('waypoints = [[0, 0]]\nexpressions = ["x"]', "give one of expressions, waypoints"),
        ('expressions = ["x^2 + y^2 - 4"]\ncenter = [0, 0]', "center: only applies to"),
        ("waypoints = [[3, 0], [0, 2], [-3, 0], [0, -2]]\nvariables = ['x', 'y', 'z']", "plane"),
        ("waypoints = [[3, 0], [0, 2], [-3, 0], [0, -2]]\ncenter = [0, 1e9]", "path.center"),
    ):
        scenario.write_text(f'name = "bad"\n[path]\n{text}\n')
        assert main(["validate", str(scenario)]) == 2
        err = capsys.readouterr().err
        assert fragment in err and err.count("\n") == 1, text


def test_radius_fourier_form_and_its_positivity_certificate():
    curve = curve_from_fourier([2.0, 0.3, -0.2, 0.0, 0.1], [1.0, -1.0])
    theta = np.linspace(0, 2 * math.pi, 7)
    expected = 2.0 + 0.3 * np.cos(theta) - 0.2 * np.sin(theta) + 0.1 * np.sin(2 * theta)
    np.testing.assert_allclose(curve.radius(theta), expected, atol=1e-15)
    curve_from_fourier([1.0, 0.99, 0.0])  # r >= 0.01: accepted
    with pytest.raises(InputError, match=r"not star-shaped .* r\(theta\) <="):
        curve_from_fourier([1.0, 1.2, 0.0])  # r < 0 near theta = pi
    with pytest.raises(InputError, match="odd number"):
        curve_from_fourier([1.0, 0.5])


def test_assumption_1_against_the_curve_is_certified_and_sound():
    curve = curve_from_waypoints(SEVEN)
    dense = curve.samples(200_000)
    deadline = Deadline(100_000, "test")
    rng = np.random.default_rng(11)
    seen = set()
    for _ in range(60):
        center = rng.uniform(-4, 4, size=2)
        obstacle = Ellipse.from_axes("W", tuple(center), tuple(rng.uniform(0.1, 1.0, 2)), 0.7)
        verdict = curve_clearance(
            curve, obstacle, max_intervals=200_000, deadline=deadline, what="test"
        )
        inside = obstacle.w(dense) <= 0
        if verdict.status == "clear":
            assert not np.any(inside)  # the certificate agrees with a dense sampling
        if verdict.status == "meets":
            assert obstacle.w(np.array(verdict.point)) <= 0
        seen.add(verdict.status)
    assert {"clear", "meets"} <= seen
    # a disc touching the curve from outside (its centre on the curve's outer normal)
    theta = 0.5
    point = curve.points(np.array([theta]))[0]
    r, slope = float(curve.radius(theta)), float(curve.radius(theta, 1))
    tangent = slope * np.array([math.cos(theta), math.sin(theta)])
    tangent += r * np.array([-math.sin(theta), math.cos(theta)])
    normal = np.array([tangent[1], -tangent[0]]) / np.linalg.norm(tangent)  # outward (ccw)
    for gap, status in ((1e-3, "clear"), (1e-8, "close")):
        obstacle = Ellipse.from_axes("T", tuple(point + (0.3 + gap) * normal), (0.3, 0.3), 0.0)
        verdict = curve_clearance(
            curve, obstacle, max_intervals=200_000, deadline=deadline, what="test"
        )
        assert verdict.status == status, gap
    assert ASSUMPTION_RESOLUTION == 1e-6


def test_validate_refuses_an_obstacle_on_the_waypoint_curve():
    on_curve = [{"name": "W", "center": [0, 2.5], "semi_axes": [0.3, 0.2]}]
    with pytest.raises(InputError, match=r"Assumption 1 violated: the obstacle meets the path"):
        problem_of({"waypoints": SEVEN}, obstacles=on_curve)


def _obstacle_scene():
    return {
        "waypoints": SEVEN,
    }, [
        {"name": "crate", "center": [3.6, 1.8], "semi_axes": [0.5, 0.3], "angle_deg": 30.0},
        {"name": "W2", "w": "(x+1)^2 + (y+3.2)^2 - 0.5"},
        {"name": "W3", "center": [-1.5, 2.7], "semi_axes": [0.4, 0.25], "space": "physical"},
    ]


def test_obstacles_avoided_on_a_waypoint_path_kinematic():
    path, obstacles = _obstacle_scene()
    for control in ({"speed": 1.0}, {"speed": -1.0}, {"u_p": 1.0, "rule": "rule14"}):
        problem = problem_of(path, obstacles=obstacles, control=control)
        run = run_kinematic(problem)
        metrics = run.metrics
        assert metrics.status == "ok" and metrics.reached_path, control
        assert not metrics.collided and not metrics.entered_obstacle
        assert metrics.min_clearance_m > 0.04
        distances = np.min([o.distance(run.trajectory.positions) for o in problem.obstacles], 0)
        assert distances.min() > 0.04  # independent: the ellipses' exact distance
        if "speed" in control:
            assert math.copysign(1.0, metrics.patrol_speed_mean) == control["speed"]


def test_obstacles_avoided_on_a_waypoint_path_mujoco():
    from patrolnav_mj.mujoco.rollout import rollout

    path, obstacles = _obstacle_scene()
    problem = problem_of(path, obstacles=obstacles, control={"speed": 1.0})
    result = rollout(problem)
    metrics = result.metrics
    assert metrics.status == "ok" and metrics.reached_path
    assert not metrics.collided and not metrics.entered_obstacle and not len(result.contacts)
    assert metrics.min_clearance_m > 0.1
    assert abs(metrics.patrol_speed_mean - 1.0) < 0.05


def test_waypoint_scenario_file_round_trip_and_validate_output(tmp_path, capsys):
    text = (
        'name = "wp"\n[path]\nwaypoints = [[3, 0], [2, 2], [0, 2.5], [-2, 1.5], [-3, -0.5], '
        "[-1, -2], [1.5, -1.5]]\ncenter = [0.0, 0.2]\n[control]\nspeed = 1.0\n"
    )
    scenario = parse_scenario(text)
    assert scenario.path.waypoints[0] == (3.0, 0.0) and scenario.path.center == (0.0, 0.2)
    dumped = dump_scenario(scenario)
    assert "expressions" not in dumped
    assert parse_scenario(dumped) == scenario
    problem = validated_problem(scenario)
    shown = describe(problem, "wp")
    assert "7 waypoints" in shown and "passes its waypoints within" in shown
    path = tmp_path / "wp.toml"
    path.write_text(text)
    assert main(["run", str(path), "--kinematic", "--duration", "4", "-q"]) == 0
    capsys.readouterr()


def test_start_at_the_centre_is_refused():
    with pytest.raises(InputError, match="singular set"):
        problem_of({"waypoints": SEVEN, "center": [0.0, 0.0]}, start={"x": 0.0, "y": 0.0})


def test_path_samples_and_scene_of_a_waypoint_path():
    from patrolnav_mj.mujoco.scene import scene_bounds
    from patrolnav_mj.scenarios.validation import path_samples

    problem = problem_of({"waypoints": SEVEN})
    samples = path_samples(problem)
    assert len(samples) >= 1000
    assert np.max(np.abs(problem.geometry.p(samples))) < 1e-12
    x0, x1, y0, y1 = scene_bounds(problem)
    assert x0 <= -3.0 and x1 >= 5.0 and y0 <= -2.0 and y1 >= 2.5


def test_a_figure_of_a_waypoint_path(tmp_path, capsys):
    path = tmp_path / "wp.toml"
    path.write_text(
        'name = "wp"\nduration_s = 3.0\n[path]\nradius_fourier = [2.0, 0.3, 0.0, 0.0, 0.2]\n'
        "[control]\nspeed = 1.0\n"
    )
    assert main(["figures", str(path), "-o", str(tmp_path)]) == 0
    assert (tmp_path / "wp-trajectory.png").stat().st_size > 10_000
    capsys.readouterr()


def test_fourier_radius_bounds_are_bounds():
    radius = FourierRadius((0.0, 0.0), 1.0, (0.2, -0.1, 0.05), (0.0, 0.3, -0.02))
    theta = np.linspace(0, 2 * math.pi, 10_001)
    for order in range(4):
        assert np.max(np.abs(radius.radius(theta, order))) <= radius.bound(order)
        # the derivative of order n against a finite difference of order n - 1
        if order:
            h = 1e-6
            difference = (
                radius.radius(theta + h, order - 1) - radius.radius(theta - h, order - 1)
            ) / (2 * h)
            np.testing.assert_allclose(radius.radius(theta, order), difference, atol=1e-6)


def test_a_video_of_a_waypoint_path():
    import patrolnav_mj as pn

    document = {
        "name": "wp-video",
        "path": {"waypoints": SEVEN},
        "control": {"speed": 1.0},
        "start": {"x": 5.0, "y": 0.0},
    }
    frames = pn.render(document, duration=1.0, width=160, height=120, fps=4)
    assert frames.shape == (4, 120, 160, 3) and frames.std() > 5
