"""``validate --predict``'s robot: the drive model, checked against analytic values and MuJoCo.

The model (:mod:`controllers.robots.drive_model`) against the closed-form response of
a velocity servo (linear and saturated), and the whole prediction
(:mod:`patrolnav_mj.mujoco.robot_prediction`) against MuJoCo rollouts of the same
scenes: the same verdict, the path reached at nearly the same time, on the paper's
scenes, a failing rule and a sample of the independent family. Negative controls:
a model with a much weaker servo predicts a different run, and the failing rule is
predicted as failing.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

import patrolnav_mj as pn
from controllers.robots.drive_model import DriveModel
from controllers.sim.outcome import outcome
from controllers.support.errors import InputError
from patrolnav_mj.cli import main
from patrolnav_mj.mujoco.robot_prediction import (
    PREDICTION_MODE,
    drive_model,
    predicted_robot_metrics,
)
from patrolnav_mj.mujoco.rollout import rollout
from patrolnav_mj.mujoco.scene import build_scene

ROBOT = DriveModel(
    wheel_radius=0.04,
    track_width=0.2,
    offset=0.06,
    mass=1.5,
    yaw_inertia=0.02,
    wheel_inertia=1e-4,
    com_offset=0.0,
    torque_limit=0.25,
    servo_gain=1.0,
    damping=5e-4,
    timestep=1e-4,
)


def constant(left: float, right: float):
    return lambda x, y, theta, wheels: (left, right, 1.0)


def test_linear_servo_follows_the_closed_form_response():
    """Equal small commands: ``J_c dw/dt = k_v (u - w) - d w``, an exponential."""
    u, steps = 0.1, 2000
    log = ROBOT.simulate(constant(u, u), (0.0, 0.0, 0.0), steps, 1)
    common = ROBOT.wheel_inertia + ROBOT.mass * ROBOT.wheel_radius**2 / 2
    gain = ROBOT.servo_gain + ROBOT.damping
    final = ROBOT.servo_gain * u / gain
    t = (steps - 1) * ROBOT.timestep  # the last row is the state before the last step
    # distance = r * integral of w(t): w = final (1 - exp(-t / tau))
    tau = common / gain
    expected = ROBOT.wheel_radius * final * (t - tau * (1 - math.exp(-t / tau)))
    x_end = log.values[-1, 0] - log.values[0, 0]
    assert x_end == pytest.approx(expected, rel=2e-3)
    assert np.allclose(log.values[:, 1], 0.0) and np.allclose(log.values[:, 2], 0.0)


def test_saturated_servo_ramps_at_the_torque_limit():
    """A large command saturates the servo: ``J_c dw/dt = tau_max - d w`` (a ramp at first)."""
    steps = 1000
    log = ROBOT.simulate(constant(50.0, 50.0), (0.0, 0.0, 0.0), steps, 1)
    common = ROBOT.wheel_inertia + ROBOT.mass * ROBOT.wheel_radius**2 / 2
    t = (steps - 1) * ROBOT.timestep  # the last row is the state before the last step
    rate = ROBOT.torque_limit / common  # damping is negligible at these wheel speeds
    expected = ROBOT.wheel_radius * rate * t * t / 2
    assert log.values[-1, 0] - log.values[0, 0] == pytest.approx(expected, rel=2e-2)


def test_opposite_wheels_turn_in_place_with_the_turning_inertia():
    steps = 1000
    log = ROBOT.simulate(constant(-50.0, 50.0), (0.0, 0.0, 0.0), steps, 1)
    r, b = ROBOT.wheel_radius, ROBOT.track_width
    turning = ROBOT.wheel_inertia + 2 * ROBOT.yaw_inertia * r * r / (b * b)
    t = (steps - 1) * ROBOT.timestep  # the last row is the state before the last step
    expected = (r / (b / 2)) * (ROBOT.torque_limit / turning) * t * t / 2
    assert log.values[-1, 2] == pytest.approx(expected, rel=2e-2)
    x, y = log.values[-1, :2]
    assert math.hypot(x + ROBOT.offset, y) == pytest.approx(ROBOT.offset, abs=1e-9)  # axle stays


def test_controller_sees_the_measured_wheel_speeds_every_decimation_steps():
    seen = []

    def command(x, y, theta, wheels):
        seen.append(wheels)
        return 10.0, 10.0, 1.0

    ROBOT.simulate(command, (0.0, 0.0, 0.0), 40, 10)
    assert len(seen) == 4 and seen[0] == (0.0, 0.0)
    assert 0 < seen[1][0] < seen[2][0] < seen[3][0] < 10.0


@pytest.mark.parametrize("name", ["paper-fig2", "paper-fig4"])
def test_prediction_agrees_with_mujoco_on_the_paper_scenes(name):
    problem = pn.validate(name)
    predicted = predicted_robot_metrics(problem)
    simulated = rollout(problem).metrics
    assert predicted.mode == PREDICTION_MODE and simulated.mode == "mujoco"
    assert outcome(predicted).ok and outcome(simulated).ok
    assert predicted.time_to_path_s == pytest.approx(simulated.time_to_path_s, rel=0.1)
    assert predicted.patrol_speed_mean == pytest.approx(simulated.patrol_speed_mean, rel=0.05)
    assert predicted.min_w == pytest.approx(simulated.min_w, abs=0.02)


def test_a_much_weaker_servo_predicts_a_different_run():
    """Negative control: the prediction depends on the drive the MJCF describes."""
    problem = pn.validate("paper-fig2")
    scene = build_scene(problem, visuals=False)
    robot = drive_model(problem, scene)
    assert robot.mass == pytest.approx(1.5 + 2 * 0.1, rel=1e-9)  # base inertial + two tyres
    assert robot.com_offset < 0  # the MJCF's centre of mass is behind the axle
    from patrolnav_mj.mujoco.controller_setup import patrol_controller

    runs = []
    for model in (robot, dataclasses.replace(robot, torque_limit=robot.torque_limit / 20)):
        controller = patrol_controller(problem, scene)
        controller.reset()
        start = (*problem.start_point, problem.start_heading)
        runs.append(model.simulate(controller.wheel_command, start, 2000, 1).values)
    assert np.abs(runs[0][:, :2] - runs[1][:, :2]).max() > 0.05


def readme_example(tmp_path: Path) -> Path:
    from tests.test_safety import readme_scenario_text

    path = tmp_path / "readme.toml"
    path.write_text(readme_scenario_text())
    return path


def test_the_paper_rule_failure_is_predicted_for_the_robot(tmp_path, capsys):
    path = readme_example(tmp_path)
    assert main(["validate", str(path), "--predict", "--rule", "rule14"]) == 4
    out = capsys.readouterr().out
    assert "prediction (kinematic, rule rule14): FAILS (entered W_i)" in out
    assert "prediction (robot, drive model, rule rule14): FAILS (entered W_i)" in out
    assert main(["validate", str(path), "--predict"]) == 0
    out = capsys.readouterr().out
    assert "prediction (robot, drive model, rule robust): reaches the path safely" in out


def _independent(count: int) -> list[str]:
    root = Path(__file__).resolve().parent / "families" / "independent_robot_family.py"
    spec = importlib.util.spec_from_file_location("independent_robot_family", root)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return list(module.generate(0, count))


def _agreement(texts: list[str]) -> tuple[int, int, list[tuple[str, str, str]]]:
    same = total = 0
    differ = []
    for text in texts:
        try:
            problem = pn.validate(tomllib.loads(text))
            predicted = outcome(predicted_robot_metrics(problem)).name
            simulated = outcome(rollout(problem).metrics).name
        except InputError:
            continue
        total += 1
        if predicted == simulated:
            same += 1
        else:
            differ.append((problem.scenario.name, predicted, simulated))
    return same, total, differ


def test_prediction_agrees_with_mujoco_on_an_independent_sample():
    """The first 12 scenes of the independent family: the same verdict on at least 10."""
    same, total, differ = _agreement(_independent(12))
    assert total >= 10 and same >= total - 2, differ


@pytest.mark.slow
def test_prediction_agrees_with_mujoco_on_150_independent_scenes():
    """Measured: 138 of 145 accepted scenes get MuJoCo's verdict (95 %)."""
    same, total, differ = _agreement(_independent(150))
    assert total >= 120 and same >= 0.9 * total, differ
