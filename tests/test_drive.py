"""Wheel kinematics in MuJoCo and the controller chain."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from controllers.robots.differential_drive import DifferentialDrive
from controllers.robots.kinematic_models import point_offset_linearization
from patrolnav_mj.mujoco.controller_setup import set_initial_state
from patrolnav_mj.mujoco.scene import build_scene

DRIVE = DifferentialDrive(wheel_radius=0.04, track_width=0.2, max_wheel_speed=50.0)


def _steady_body_velocity(problem, left, right, seconds=1.5):
    scene = build_scene(problem)
    model, data = scene.model, mujoco.MjData(scene.model)
    set_initial_state(scene, data, problem)
    for _ in range(round(seconds / model.opt.timestep)):
        data.ctrl[scene.left_actuator] = left
        data.ctrl[scene.right_actuator] = right
        mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)
    xmat = data.xmat[scene.base_body].reshape(3, 3)
    # free joint: qvel[0:3] world linear velocity of the body origin, qvel[3:6] local angular
    linear = data.qvel[scene.free_dof : scene.free_dof + 3]
    forward = float(linear @ xmat[:, 0])
    yaw_rate = float(data.qvel[scene.free_dof + 5])
    return forward, yaw_rate


@pytest.mark.parametrize(
    ("v", "omega"), [(1.0, 0.0), (0.5, 1.0), (1.0, -1.0), (0.0, 2.0), (-0.5, 0.5)]
)
def test_commanded_body_velocity_is_measured(paper_problems, v, omega):
    left, right = DRIVE.wheel_speeds(v, omega)
    assert DRIVE.body_velocity(left, right) == pytest.approx((v, omega))
    forward, yaw_rate = _steady_body_velocity(paper_problems["paper-fig1"], left, right)
    # stated tolerance: 2 % of the command, at least 0.01 (tyre creep, contact penetration)
    assert forward == pytest.approx(v, rel=0.02, abs=0.01)
    assert yaw_rate == pytest.approx(omega, rel=0.02, abs=0.01)


def test_saturation_keeps_the_curvature(paper_problems):
    v, omega = 3.0, 4.0  # beyond the 50 rad/s wheel limit
    left, right = DRIVE.wheel_speeds(v, omega)
    assert max(abs(left), abs(right)) > DRIVE.max_wheel_speed
    s_left, s_right = DRIVE.saturate(left, right)
    assert max(abs(s_left), abs(s_right)) == pytest.approx(DRIVE.max_wheel_speed)
    s_v, s_omega = DRIVE.body_velocity(s_left, s_right)
    assert s_omega / s_v == pytest.approx(omega / v, rel=1e-12)
    forward, yaw_rate = _steady_body_velocity(paper_problems["paper-fig1"], s_left, s_right)
    assert yaw_rate / forward == pytest.approx(omega / v, rel=0.02)


def test_feedback_linearization_moves_the_offset_point_with_u():
    # Pdot = [[c, -l s], [s, l c]] [v, omega] must equal u
    rng = np.random.default_rng(2)
    for ux, uy, theta in rng.uniform(-3, 3, size=(50, 3)):
        v, omega = point_offset_linearization(ux, uy, theta, 0.06)
        pdot = np.array(
            [
                math.cos(theta) * v - 0.06 * math.sin(theta) * omega,
                math.sin(theta) * v + 0.06 * math.cos(theta) * omega,
            ]
        )
        np.testing.assert_allclose(pdot, [ux, uy], atol=1e-12)


def test_controller_caps_the_command_and_keeps_its_direction(paper_problems):
    import dataclasses

    from controllers.fields.switching_law import Out, braking_cap
    from patrolnav_mj.mujoco.controller_setup import python_controller
    from patrolnav_mj.scenarios.validation import validated_problem

    robust = paper_problems["paper-fig2"]
    scenario = robust.scenario
    paper = validated_problem(
        dataclasses.replace(scenario, control=dataclasses.replace(scenario.control, rule="rule14"))
    )
    raw = paper.field.rule_field((5.0, 0.0))
    controller = python_controller(paper)
    ux, uy, sigma = controller.virtual_command(5.0, 0.0)
    assert math.hypot(ux, uy) == pytest.approx(controller.speed_cap)
    np.testing.assert_allclose(
        np.array([ux, uy]) / controller.speed_cap, raw / np.linalg.norm(raw), atol=1e-12
    )
    assert sigma == 1.0
    # the robust controller brakes 9 cm from W1 (inside the braking distance, heading partly
    # towards it), same direction
    controller = python_controller(robust)
    ux, uy, sigma = controller.virtual_command(5.0, 0.0)
    out = robust.field.evaluate(5.0, 0.0)
    shield, gradient = out[Out.SHIELD], (out[Out.DSHIELD_X], out[Out.DSHIELD_Y])
    expected = braking_cap(controller.speed_cap, shield, *gradient, robust.field.safety.level, *raw)
    assert expected < controller.speed_cap
    assert math.hypot(ux, uy) == pytest.approx(expected, rel=1e-12)
    np.testing.assert_allclose(np.array([ux, uy]) / expected, raw / np.linalg.norm(raw), atol=1e-12)
