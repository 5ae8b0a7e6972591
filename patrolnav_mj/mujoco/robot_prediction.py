"""``patrolnav validate --predict``'s robot: the run's controller on the cheap drive model.

:func:`predicted_robot_metrics` builds the scenario's scene (no visuals), reads the
drive from the MJCF (:mod:`patrolnav_mj.mujoco.drive_dynamics`), and runs the very
controller a MuJoCo rollout would run (compiled when a compiler is available, the
braking governor included, at the scenario's control rate and physics step) on the
rigid two-wheel model of :mod:`controllers.robots.drive_model`. The log has the
rollout's layout, so the same metrics and the same verdict apply
(:func:`patrolnav_mj.mujoco.rollout_metrics.rollout_metrics`, the stuck screen of
:mod:`patrolnav_mj.mujoco.run_checks`); the record's ``mode`` is
:data:`PREDICTION_MODE`. What the model leaves out (contacts, tyre slip, casters) is
listed in :mod:`controllers.robots.drive_model`.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from controllers.robots.c_layout import LOG_HEADING, LOG_POSITION, LOG_SIGMA
from controllers.robots.drive_model import DriveModel
from controllers.scenario.resolved import ResolvedScenario
from controllers.sim.metrics import Metrics, failed_run_metrics
from patrolnav_mj.mujoco.controller_setup import control_decimation, patrol_controller
from patrolnav_mj.mujoco.drive_dynamics import signed_com_offset
from patrolnav_mj.mujoco.governor_setup import scene_dynamics
from patrolnav_mj.mujoco.rollout_metrics import rollout_metrics
from patrolnav_mj.mujoco.run_checks import STUCK_TIME_S, WARNING_CHECK_EVERY, stuck_message
from patrolnav_mj.mujoco.scene import SceneModel, build_scene

PREDICTION_MODE = "drive-model"
"""``Metrics.mode`` of a prediction (times in seconds, as in MuJoCo runs)."""


def drive_model(problem: ResolvedScenario, scene: SceneModel) -> DriveModel:
    """The scene's robot as a :class:`DriveModel` (every quantity read from the MJCF)."""
    robot = problem.scenario.robot
    model = scene.model
    dynamics = scene_dynamics(problem, scene)
    return DriveModel(
        wheel_radius=robot.wheel_radius,
        track_width=robot.track_width,
        offset=robot.offset,
        mass=dynamics.mass,
        yaw_inertia=dynamics.yaw_inertia,
        wheel_inertia=dynamics.wheel_inertia,
        com_offset=signed_com_offset(model, scene.base_body, scene.left_actuator),
        torque_limit=dynamics.torque_limit,
        servo_gain=dynamics.servo_gain,
        damping=dynamics.damping,
        timestep=float(model.opt.timestep),
    )


def predicted_robot_metrics(problem: ResolvedScenario, *, duration: float | None = None) -> Metrics:
    """The metrics the robot is predicted to reach: the rollout's controller on the model.

    ``duration``: simulated seconds (default the scenario's). A start the rollout would
    not simulate gives ``status = "invalid_start"``, as a rollout does.
    """
    scene = build_scene(problem, visuals=False)
    if problem.start_problems:
        return failed_run_metrics(
            problem,
            "invalid_start",
            "; ".join(problem.start_problems),
            mode=PREDICTION_MODE,
            model="differential-drive",
        )
    robot = drive_model(problem, scene)
    duration = problem.scenario.duration_s if duration is None else float(duration)
    steps = max(1, round(duration / robot.timestep)) + 1
    controller = patrol_controller(problem, scene)
    controller.reset()
    start = (*problem.start_point, problem.start_heading)
    log = robot.simulate(
        controller.wheel_command, start, steps, control_decimation(problem, scene.model)
    ).values
    status, message = "ok", ""
    window = round(STUCK_TIME_S / robot.timestep)
    for k in range(WARNING_CHECK_EVERY, steps, WARNING_CHECK_EVERY):
        message = stuck_message(log, k, window, robot.timestep)
        if message:
            status, log = "stuck", log[: k + 1]
            break
    if not np.isfinite(log).all():
        status, message = "unstable", "non-finite state in the drive model"
        log = log[: int(np.argmin(np.isfinite(log).all(axis=1)))] if len(log) > 1 else log
    t = np.arange(len(log)) * robot.timestep
    metrics = rollout_metrics(
        problem,
        t,
        log[:, LOG_POSITION],
        log[:, LOG_HEADING],
        log[:, LOG_SIGMA],
        [],
        0,
        None,
        status,
        message,
    )
    return dataclasses.replace(metrics, mode=PREDICTION_MODE, contact_steps=None)
