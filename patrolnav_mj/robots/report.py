"""``patrolnav robot ROBOT.xml``: what was inferred from a robot's MJCF and what was measured.

Layer: ``patrolnav_mj.mujoco`` (it builds a scene and the braking governor).

The lines: the base and how it is attached, the wheels per side, the servos, the
footprint and the offset point, the physics options, the calibration rollout
(:mod:`patrolnav_mj.robots.calibration`: top speed, effective track), the changes made to
the robot in the scene, and the robot's guarantee (``docs/safety.md``) in the reference
scene :data:`REFERENCE_SCENE` (the built-in ``paper-fig4``, its obstacles and start, with
this robot): its quantities, or each of its assumptions that fails on one line
``problem: ...``. A model the inference refuses raises
:class:`~controllers.support.errors.InputError` (one line).
"""

from __future__ import annotations

import dataclasses
import math

from controllers.scenario.config import RobotConfig
from controllers.support.errors import InputError
from patrolnav_mj.robots.attach import names_of
from patrolnav_mj.robots.config import calibration_of, configured, layout_of

REFERENCE_SCENE = "paper-fig4"
"""The built-in scene whose obstacles the guarantee line is computed in."""


def _vector(values: tuple[float, float, float]) -> str:
    return "(" + ", ".join(f"{v:.4g}" for v in values) + ")"


def robot_report(robot: RobotConfig) -> tuple[list[str], list[str]]:
    """``(lines, problems)`` for ``robot`` (its ``mjcf`` set; the module docstring)."""
    from patrolnav_mj.mujoco.controller_setup import braking_governor, python_cap
    from patrolnav_mj.mujoco.drive_dynamics import drive_problems
    from patrolnav_mj.mujoco.governor_setup import scene_dynamics
    from patrolnav_mj.mujoco.scene import build_scene
    from patrolnav_mj.scenarios.files import load_builtin
    from patrolnav_mj.scenarios.validation import validated_problem

    robot = configured(robot, folder=None, given=set())
    layout = layout_of(robot)
    calibration = calibration_of(layout)
    attached = names_of(layout)
    wheels = layout.wheels
    first = wheels[0]
    attach = "attached as written" if layout.canonical else "welded under a free axle-frame body"
    lines = [
        f"{layout.path}: robot",
        f"  base:       body '{layout.base_body}' (free joint "
        f"'{layout.free_joint or '(unnamed)'}'), heading {_vector(layout.forward)} and axle "
        f"centre {_vector(layout.axle_centre)} m in its frame; {attach}",
        "  wheels:     left "
        + ", ".join(f"'{w.joint}'" for w in layout.left)
        + ", right "
        + ", ".join(f"'{w.joint}'" for w in layout.right)
        + f"; radius r = {layout.wheel_radius:.4g} m, track b = {layout.track_width:.4g} m"
        + (" (skid-steer)" if layout.skid_steer else ""),
        f"  servos:     velocity, kv = {first.kv * first.gear**2:.4g} N m s/rad, force limit "
        f"{first.force_limit * abs(first.gear):.4g} N m, wheel-speed limit "
        f"{layout.max_wheel_speed:.4g} rad/s (ctrlrange / |gear|)",
        f"  footprint:  R = {robot.footprint_radius:.4g} m about the axle centre (farthest: geom "
        f"'{layout.reach_geom}'), height {layout.height:.4g} m; offset point l = "
        f"{robot.offset:.4g} m ahead, reach R + l = {robot.reach:.4g} m",
        f"  physics:    timestep {1000 * layout.timestep:.4g} ms, integrator {layout.integrator}",
        f"  measured:   top speed {calibration.top_speed:.4g} m/s (r w_max = "
        f"{layout.wheel_radius * layout.max_wheel_speed:.4g}); spin at +-"
        f"{calibration.spin_wheel_speed:.4g} rad/s turns {calibration.spin_rate:.4g} rad/s: "
        f"effective track {calibration.effective_track:.4g} m"
        + (" (the controller's track)" if layout.skid_steer else ""),
    ]
    lines += [f"  in scene:   {note}" for note in attached.notes]
    scenario = load_builtin(REFERENCE_SCENE)
    problem = validated_problem(dataclasses.replace(scenario, robot=robot))
    scene = build_scene(problem, visuals=False)
    dynamics = scene_dynamics(problem, scene)
    problems = drive_problems(dynamics, robot.wheel_radius)
    cap = python_cap(problem)
    if calibration.top_speed < cap:
        problems.append(
            f"the patrol speed cap {cap:.3g} m/s is above the measured top speed "
            f"{calibration.top_speed:.3g} m/s"
        )
    lines.append(
        f"  drive:      mass {dynamics.mass:.4g} kg, yaw inertia {dynamics.yaw_inertia:.4g} "
        f"kg m^2, wheel inertia {dynamics.wheel_inertia:.4g} kg m^2, tyre friction "
        f"{dynamics.friction:.3g}, load on the wheels {100 * dynamics.wheel_load_share:.3g} %"
    )
    if not problems:
        try:
            governor = braking_governor(problem, scene)
        except InputError as error:
            problems.append(str(error))
        else:
            if governor is not None:
                lines.append(
                    f"  guarantee:  in {REFERENCE_SCENE}: wheels brake at "
                    f"{governor.wheel_accel:.3g} rad/s^2, servo error <= "
                    f"{governor.servo_error:.3g} rad/s, turns within "
                    f"{governor.max_yaw_rate:.3g} rad/s, wheels within "
                    f"{governor.max_wheel_speed:.3g} rad/s, control period "
                    f"{1000 * governor.period:.3g} ms"
                )
    if not math.isfinite(calibration.effective_track):
        problems.append("the calibration spin did not turn the robot")
    return lines, problems
