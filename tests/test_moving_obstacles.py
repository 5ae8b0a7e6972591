"""Moving obstacles (issue 26): the motion table, w_i(x, t) and its derivatives, the field.

Independent references: central finite differences in x and t of the obstacle's own
``w`` (and of the field's shield, ``phi`` and ``beta``), the motion's pose against its
definition, the canonical TOML read back; each refusal with a passing neighbour.
"""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np
import pytest

from controllers.fields.moving_field import BETA_T, PHI_T, SHIELD_T, MovingField
from controllers.fields.switching_law import Out, filtered, filtered_moving
from controllers.geometry.motions import Motion
from controllers.scenario.resolved import resolve
from controllers.support.errors import InputError
from patrolnav_mj.cli import main
from patrolnav_mj.scenarios.files import dump_scenario, parse_scenario, scenario_from_document
from patrolnav_mj.scenarios.validation import validated_problem
from tests.moving_scenes import SCENES

MIXED: dict[str, Any] = {
    "name": "mixed",
    "path": {"expressions": ["x^2 + y^2 - 4"]},
    "start": {"x": 2.6, "y": 0.0},
    "control": {"speed": 1.0, "safety_buffer": 0.08},
    "robot": {"offset": 0.15},  # sideways 1.04 m/s: inequality 5 holds
    "obstacles": [
        {
            "name": "C",
            "semi_axes": [0.3, 0.2],
            "angle_deg": 20.0,
            "motion": {
                "kind": "circle",
                "center": [0.0, 0.0],
                "radius": 1.0,
                "period_s": 14.0,
                "phase_deg": 30.0,
            },
        },
        {
            "name": "R",
            "center": [3.0, 1.0],
            "semi_axes": [0.5, 0.2],
            "motion": {"kind": "rotation", "rate_deg_s": 20.0},
        },
        {
            "name": "L",
            "center": [-3.0, 0.0],
            "semi_axes": [0.4, 0.2],
            "motion": {"kind": "linear", "velocity": [0.3, -0.2]},
        },
        {
            "name": "P",
            "semi_axes": [0.3, 0.3],
            "motion": {"kind": "polyline", "waypoints": [[0, -3], [1, -3], [1, -4]], "speed": 0.4},
        },
        {"name": "S", "center": [0.0, 3.2], "semi_axes": [0.3, 0.2]},
    ],
}


for _obstacle in MIXED["obstacles"]:
    _obstacle["space"] = "physical"


def _problem(document: dict[str, Any] = MIXED):
    return resolve(scenario_from_document(document))


# -- the motions against their definitions ------------------------------------------------


def test_each_motion_places_the_centre_as_its_definition_says():
    circle = Motion("circle", center=(1.0, -2.0), radius=1.5, period=-12.0, phase=0.5)
    for t in (0.0, 1.3, 7.9):
        angle = 0.5 - 2 * math.pi * t / 12.0  # clockwise
        assert circle.center_at(t) == pytest.approx(
            (1 + 1.5 * math.cos(angle), -2 + 1.5 * math.sin(angle))
        )
    line = Motion("polyline", waypoints=((0.0, 0.0), (3.0, 0.0), (3.0, 4.0)), speed=2.0)
    # perimeter 3 + 4 + 5 = 12: at t = 2 the centre is 4 m on, 1 m up the second leg
    assert line.center_at(2.0) == pytest.approx((3.0, 1.0))
    assert line.center_at(6.0 + 2.0) == pytest.approx((3.0, 1.0))  # closed: period 6 s
    assert line.center_at(5.5) == pytest.approx((0.6, 0.8))  # 11 m on: the closing leg
    rotation = Motion("rotation", origin=(1.0, 1.0), rate=0.3)
    assert rotation.center_at(5.0) == (1.0, 1.0) and rotation.turn_at(5.0) == pytest.approx(1.5)


def test_motion_rates_are_the_derivatives_of_the_pose():
    problem = _problem()
    h = 1e-6
    for moving in problem.motions:
        for t in (0.3, 2.7, 9.1):
            a, b = moving.motion.center_at(t + h), moving.motion.center_at(t - h)
            vx, vy, omega = moving.motion.rates(t)
            assert (vx, vy) == pytest.approx(
                ((a[0] - b[0]) / (2 * h), (a[1] - b[1]) / (2 * h)), abs=1e-6
            )
            turn = (moving.motion.turn_at(t + h) - moving.motion.turn_at(t - h)) / (2 * h)
            assert omega == pytest.approx(turn, abs=1e-6)


def test_w_gradient_and_time_derivative_against_finite_differences():
    problem = _problem()
    rng = np.random.default_rng(3)
    points = rng.uniform(-4, 4, size=(50, 2))
    h = 1e-6
    for moving in problem.motions:
        # away from the polyline's corners (at t = 0 its velocity jumps: one-sided, below)
        for t in (0.35, 1.7, 6.2):
            dt = (moving.w(points, t + h) - moving.w(points, t - h)) / (2 * h)
            np.testing.assert_allclose(moving.time_derivative(points, t), dt, rtol=1e-6, atol=1e-6)
            ex, ey = np.array([h, 0.0]), np.array([0.0, h])
            gx = (moving.w(points + ex, t) - moving.w(points - ex, t)) / (2 * h)
            gy = (moving.w(points + ey, t) - moving.w(points - ey, t)) / (2 * h)
            np.testing.assert_allclose(
                moving.gradient(points, t), np.stack([gx, gy], 1), rtol=1e-6, atol=1e-6
            )
    # at a corner the rates are the next leg's: the forward difference
    corner = problem.motions[3]
    forward = (corner.w(points, h) - corner.w(points, 0.0)) / h
    np.testing.assert_allclose(corner.time_derivative(points, 0.0), forward, rtol=1e-4, atol=1e-4)
    # negative control: a rotating ellipse's dw/dt is not its translation's (the E' term)
    spinning = problem.motions[1]
    translation_only = -(spinning.gradient(points, 1.0) @ np.array(spinning.motion.rates(1.0)[:2]))
    assert np.max(np.abs(spinning.time_derivative(points, 1.0) - translation_only)) > 0.1


def test_at_t_the_obstacle_is_the_ellipse_moved_and_turned():
    problem = _problem()
    spinning = problem.motions[1]
    ellipse = spinning.at(2.0)
    a, b, angle = ellipse.semi_axes()
    assert (a, b) == pytest.approx(spinning.start.semi_axes()[:2])
    assert angle == pytest.approx(math.radians(20.0 * 2.0))


def test_field_time_terms_against_finite_differences_in_time():
    problem = _problem()
    field = MovingField(problem.field, problem.motions)
    h = 1e-6
    for x, y, t in ((2.2, 0.7, 1.3), (-1.0, -2.1, 4.0), (0.4, 2.6, 8.5)):
        now = field.evaluate(x, y, t)
        later, earlier = field.evaluate(x, y, t + h), field.evaluate(x, y, t - h)
        for value, rate in ((Out.SHIELD, SHIELD_T), (Out.PHI, PHI_T), (Out.BETA, BETA_T)):
            difference = (later[value] - earlier[value]) / (2 * h)
            assert now[rate] == pytest.approx(difference, rel=1e-5, abs=1e-8)
    # the batch equals the scalar evaluation
    points = np.array([[2.2, 0.7], [-1.0, -2.1]])
    batch = field.batch(points, 1.3)
    np.testing.assert_allclose(batch[0], field.evaluate(2.2, 0.7, 1.3), rtol=1e-12)
    # negative control: without the feed-forward the time terms are zero
    off = MovingField(problem.field, problem.motions, feed_forward=False)
    assert off.evaluate(2.2, 0.7, 1.3)[SHIELD_T] == 0.0


def test_the_moving_filter_meets_the_constraint_with_dh_dt():
    rng = np.random.default_rng(5)
    for _ in range(500):
        ux, uy, gx, gy = rng.normal(size=4)
        allowed, rate = rng.uniform(-2, 2), rng.uniform(-3, 3)
        vx, vy = filtered_moving(ux, uy, gx, gy, allowed, rate)
        assert gx * vx + gy * vy + rate <= allowed * math.hypot(ux, uy) + 1e-9
    # with no motion it is the static filter
    assert filtered_moving(1.0, 0.5, 0.3, 0.9, 0.1, 0.0) == filtered(1.0, 0.5, 0.3, 0.9, 0.1)


# -- the scenario format ------------------------------------------------------------------


def test_motion_table_reads_inline_and_as_a_sub_table_and_writes_back():
    inline = scenario_from_document(MIXED)
    assert dump_scenario(parse_scenario(dump_scenario(inline))) == dump_scenario(inline)
    assert parse_scenario(dump_scenario(inline)) == inline
    text = """name = "sub"
[path]
expressions = ["x^2 + y^2 - 4"]
[[obstacles]]
name = "M1"
center = [3.0, 0.0]
semi_axes = [0.3, 0.2]
[obstacles.motion]
kind = "linear"
velocity = [0.0, 0.5]
"""
    scenario = parse_scenario(text)
    assert scenario.obstacles[0].motion is not None
    assert scenario.obstacles[0].motion.velocity == (0.0, 0.5)


def _mutated(index: int, **motion: Any) -> dict[str, Any]:
    document = copy.deepcopy(MIXED)
    document["obstacles"][index]["motion"] = motion
    return document


BAD_MOTIONS = [
    (_mutated(2, kind="linear"), "motion.velocity: missing key"),
    (_mutated(2, kind="linear", velocity=[0.1]), "motion.velocity: expected 2 values"),
    (_mutated(2, kind="linear", velocty=[0.1, 0.0]), "did you mean 'velocity'"),
    (_mutated(2, kind="spiral"), "motion.kind: expected one of"),
    (_mutated(2, kind="linear", velocity=[0.1, 0.0], radius=1.0), "motion.radius: not a key"),
    (_mutated(0, kind="circle", center=[0, 0], radius=-1.0, period_s=3.0), "motion.radius"),
    (_mutated(0, kind="circle", center=[0, 0], radius=1.0, period_s=0.0), "motion.period_s"),
    (_mutated(3, kind="polyline", waypoints=[[0, 0]], speed=1.0), "motion.waypoints"),
    (_mutated(3, kind="polyline", waypoints=[[0, 0], [0, 0]], speed=1.0), "motion.waypoints"),
    (_mutated(3, kind="polyline", waypoints=[[0, -3], [1, -3]], speed=0.0), "motion.speed"),
]


@pytest.mark.parametrize(("document", "message"), BAD_MOTIONS)
def test_a_bad_motion_is_one_line_naming_the_key(document, message, tmp_path, capsys):
    with pytest.raises(InputError, match=message.replace("(", r"\(")) as error:
        validated_problem(scenario_from_document(document))
    assert "\n" not in str(error.value) and "obstacles[" in str(error.value)
    # the command line: exit 2, one line, no traceback
    path = tmp_path / "bad.toml"
    path.write_text(dump_scenario(scenario_from_document(MIXED)).replace("mixed", "bad"))
    assert main(["validate", str(path)]) == 0  # the neighbour passes


def test_a_circle_motion_refuses_a_centre_it_does_not_start_at():
    document = copy.deepcopy(MIXED)
    document["obstacles"][0]["center"] = [5.0, 5.0]
    with pytest.raises(InputError, match=r"obstacles\[0\] \(C\): center: a 'circle' motion"):
        validated_problem(scenario_from_document(document))
    start = Motion("circle", center=(0.0, 0.0), radius=1.0, period=14.0, phase=math.radians(30))
    document["obstacles"][0]["center"] = list(start.center_at(0.0))
    validated_problem(scenario_from_document(document))  # where it starts: accepted


def test_a_polynomial_obstacle_may_move():
    document = copy.deepcopy(MIXED)
    document["obstacles"][2] = {
        "name": "L",
        "w": "(x+3)^2/0.16 + y^2/0.04 - 1",
        "motion": {"kind": "linear", "velocity": [0.3, -0.2]},
    }
    problem = _problem(document)
    assert problem.motions[2].at(1.0).center == pytest.approx((-2.7, -0.2))
    document["obstacles"][2]["motion"] = {
        "kind": "circle",
        "center": [0.0, 0.0],
        "radius": 2.5,
        "period_s": 30.0,
    }
    with pytest.raises(InputError, match=r"w: a 'circle' motion starts at"):
        _problem(document)


def test_a_static_scene_resolves_without_motions():
    document = copy.deepcopy(MIXED)
    for obstacle in document["obstacles"]:
        obstacle.pop("motion", None)
        obstacle.setdefault("center", [0.0, -3.5])
    problem = _problem(document)
    assert not problem.moving and problem.motions == ()
    with pytest.raises(ValueError):
        problem.timed_field  # noqa: B018


# -- validate: the guarantee's inequalities, each with its negative control -----------------


def _obstacle_speed(document: dict[str, Any], speed: float) -> dict[str, Any]:
    document = copy.deepcopy(document)
    document["obstacles"][0]["motion"]["velocity"] = [speed, 0.0]
    return document


def test_validate_refuses_an_obstacle_faster_than_the_guarantee():
    base = SCENES["head-on"]
    validated_problem(scenario_from_document(_obstacle_speed(base, 0.5)))
    with pytest.raises(
        InputError, match=r"edge speed <= 0.5 x the robot's top speed 1.5 m/s = 0.75"
    ):
        validated_problem(scenario_from_document(_obstacle_speed(base, 0.8)))
    validated_problem(scenario_from_document(_obstacle_speed(base, 0.74)))  # just under


def test_validate_refuses_a_buffer_the_control_period_crosses():
    document = copy.deepcopy(SCENES["head-on"])
    document["control"]["control_rate_hz"] = 50.0  # T = 0.02 s: (0.5 + 1.5) 0.02 = 0.04
    document["control"]["safety_buffer"] = 0.035
    with pytest.raises(
        InputError, match=r"control.safety_buffer: .* control period 0.02 s = 0.04 m"
    ):
        validated_problem(scenario_from_document(document))
    document["control"]["safety_buffer"] = 0.04
    validated_problem(scenario_from_document(document))


def test_validate_refuses_the_paper_rule_with_a_moving_obstacle():
    document = copy.deepcopy(SCENES["head-on"])
    document["control"]["rule"] = "rule14"
    with pytest.raises(InputError, match=r'control.rule: moving obstacles need rule = "robust"'):
        validated_problem(scenario_from_document(document))


def test_validate_accepts_a_moving_obstacle_across_the_path_but_not_a_static_one():
    document = copy.deepcopy(SCENES["head-on-on-path"])
    validated_problem(scenario_from_document(document))  # on the path at t = 0, moving
    document["obstacles"][0] = {
        "name": "M1",
        "center": [-1.0, 1.732],
        "semi_axes": [0.3, 0.2],
        "space": "physical",
    }
    with pytest.raises(InputError, match="Assumption 1"):
        validated_problem(scenario_from_document(document))


def test_validate_refuses_a_start_inside_a_moving_obstacle_at_t0():
    document = copy.deepcopy(SCENES["head-on"])
    document["obstacles"][0]["center"] = [2.6, 0.0]
    with pytest.raises(InputError, match="start"):
        validated_problem(scenario_from_document(document))


def test_the_command_line_refuses_in_one_line_with_exit_2(tmp_path, capsys):
    path = tmp_path / "fast.toml"
    fast = scenario_from_document(_obstacle_speed(SCENES["head-on"], 0.9))
    path.write_text(dump_scenario(fast))
    assert main(["validate", str(path)]) == 2
    error = capsys.readouterr().err.strip()
    assert error.count("\n") == 0 and "Traceback" not in error
    assert "obstacles[0] (M1).motion" in error and "0.75 m/s" in error
