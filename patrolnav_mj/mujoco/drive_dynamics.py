"""What the robot's MJCF says about how fast its wheels can follow a command.

The braking governor (:mod:`controllers.robots.braking_governor`) needs three numbers
of the physical robot, derived here from the compiled model (the XML is the source
of truth), never tuned:

* ``J_c = m r^2 / 2 + J_w`` and ``J_d = J_w + 2 I_z r^2 / b^2``: the inertia one wheel
  servo drives when both wheels turn alike (the robot's mass ``m``) and oppositely
  (its yaw inertia ``I_z`` about the axle centre), with ``J_w`` the wheel's own
  inertia about its hinge plus the joint's armature. A command whose wheel
  increments are ``(dl, dr)`` needs at most ``max(J_c, J_d) max(|dl|, |dr|)`` of torque
  per wheel.
* ``alpha = eta (tau_max - d w_max) / max(J_c, J_d)`` (rad/s^2): the wheel
  acceleration the governor commands, a fraction ``eta`` (:data:`TORQUE_SHARE`) of
  what the servo's torque limit ``tau_max`` leaves after the joint damping ``d`` at
  the top wheel speed; the rest is the servo's authority to absorb what the rigid
  model leaves out (caster and tyre friction, pitching).
* ``e_s = (J_max alpha + d w_max) / k_v + alpha T`` (rad/s): the wheel-speed error of a
  velocity servo of gain ``k_v`` following a ramp of slope ``alpha`` (its lag, in the
  linear range below ``tau_max``) plus one command increment ``alpha T``.

Then ``e_v = r e_s sqrt(1 + (2 l / b)^2)`` bounds the speed error of the controlled
point and ``tail = e_v e_s / alpha`` the distance it moves while the servos remove
a residual error once the commands are zero. The assumptions these rest on
(:func:`drive_problems`): velocity servos with ``k_v > 0``, ``tau_max > d w_max``, and
grip, ``mu >= r alpha / (s g)`` with ``s`` the share of the weight on the driven wheels.

Units: m, s, kg, rad; torques in N m.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from patrolnav_mj.mujoco import names
from patrolnav_mj.robots.reach import geom_bottom

TORQUE_SHARE = 0.8
"""``eta``: the share of the servo's spare torque the commanded acceleration uses."""

HOLDING_SHARE = 0.5
"""At the governor's top wheel speed the damping takes at most this share of ``tau_max``."""

GRIP_SHARE = 0.5
"""The share of the tyres' grip ``mu s g`` a turn's ``|v omega|`` may use: the rest holds the
wheels' traction and braking forces (the friction circle) and the yaw moment that the
frictionless casters cannot give."""

GRAVITY = 9.81
"""m/s^2 (the shipped scene's gravity; the model's own is read when it has one)."""


@dataclass(frozen=True)
class DriveDynamics:
    """The robot's drive, as the governor sees it (the module docstring's symbols).

    Attributes:
      mass: ``m`` (kg), the robot.
      yaw_inertia: ``I_z`` (kg m^2) about the vertical through the axle centre.
      wheel_inertia: ``J_w`` (kg m^2), hinge axis, armature included.
      torque_limit: ``tau_max`` (N m) of each wheel servo.
      servo_gain: ``k_v`` (N m s/rad).
      damping: ``d`` (N m s/rad) of the wheel joints.
      friction: ``mu``, the tyres' sliding friction.
      wheel_load_share: ``s``, the share of the weight the driven wheels carry.
      wheel_accel: ``alpha`` (rad/s^2).
      servo_error: ``e_s`` (rad/s).
      com_offset: ``c`` (m), how far the centre of mass is from the axle along the heading.
      max_yaw_rate: ``omega_max`` (rad/s).
      max_lateral_accel: ``a_lat = GRIP_SHARE mu s g`` (m/s^2), the largest ``|v omega|``.
      max_wheel_speed: ``w_top = min(w_max, HOLDING_SHARE tau_max / d)`` (rad/s): the wheel
        speed the governor commands at most, where the servo holds the damping with torque
        to spare.
    """

    mass: float
    yaw_inertia: float
    wheel_inertia: float
    torque_limit: float
    servo_gain: float
    damping: float
    friction: float
    wheel_load_share: float
    wheel_accel: float
    servo_error: float
    com_offset: float
    max_yaw_rate: float
    max_lateral_accel: float
    max_wheel_speed: float


def _yaw_inertia_about(model: mujoco.MjModel, data: mujoco.MjData, root: int) -> float:
    """``I_zz`` (kg m^2) of the subtree of body ``root`` about the vertical through its origin."""
    axis_x, axis_y = data.xpos[root, 0], data.xpos[root, 1]
    total = 0.0
    for body in range(model.nbody):
        ancestor = body
        while ancestor not in (0, root):
            ancestor = int(model.body_parentid[ancestor])
        if ancestor != root:
            continue
        rotation = data.ximat[body].reshape(3, 3)
        inertia = rotation @ np.diag(model.body_inertia[body]) @ rotation.T
        dx = data.xipos[body, 0] - axis_x
        dy = data.xipos[body, 1] - axis_y
        total += float(inertia[2, 2]) + float(model.body_mass[body]) * (dx * dx + dy * dy)
    return total


def drive_dynamics(
    model: mujoco.MjModel,
    *,
    base_body: int,
    left_actuator: int,
    right_actuator: int,
    left_joint_dof: int,
    wheel_radius: float,
    track_width: float,
    max_wheel_speed: float,
    period: float,
) -> DriveDynamics:
    """The drive of a compiled scene's robot (the module docstring), for a control period (s)."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    mass = float(model.body_subtreemass[base_body])
    yaw = _yaw_inertia_about(model, data, base_body)
    joints = _driven_joints(model, left_actuator)
    wheel_body = int(model.jnt_bodyid[joints[0]])
    wheel = sum(_hinge_inertia(model, data, j) for j in joints)
    gear = abs(float(model.actuator_gear[left_actuator, 0])) or 1.0
    torque = gear * min(
        abs(float(model.actuator_forcerange[a, i]))
        for a in (left_actuator, right_actuator)
        for i in (0, 1)
    )
    gain = gear * gear * float(model.actuator_gainprm[left_actuator, 0])
    damping = float(model.dof_damping[left_joint_dof])
    if len(joints) > 1:  # a skid-steer side's tendon servo drives them all alike
        damping = sum(float(model.dof_damping[model.jnt_dofadr[j]]) for j in joints)
    common = mass * wheel_radius * wheel_radius / 2.0 + wheel
    differential = wheel + 2.0 * yaw * wheel_radius * wheel_radius / (track_width * track_width)
    largest = max(common, differential)
    top_wheel = max_wheel_speed
    if damping > 0:
        top_wheel = min(max_wheel_speed, HOLDING_SHARE * torque / damping)
    spare = torque - damping * top_wheel
    axle = _axle(model, data, joints)
    com_offset = _com_offset(data, base_body, axle)
    top_speed = wheel_radius * top_wheel
    kinematic_yaw = 2.0 * wheel_radius * top_wheel / track_width
    coupling = wheel_radius * mass * com_offset
    if coupling > 0 and spare > 0:
        budget = 0.5 * spare / coupling
        ratio = top_speed / track_width
        yaw_rate = min(kinematic_yaw, -ratio + math.sqrt(ratio * ratio + 2.0 * budget))
    else:
        yaw_rate = kinematic_yaw
    velocity_terms = coupling * (0.5 * yaw_rate * yaw_rate + top_speed * yaw_rate / track_width)
    alpha = TORQUE_SHARE * (spare - velocity_terms) / largest if spare > 0 else 0.0
    lag = (largest * alpha + damping * top_wheel + velocity_terms) / gain
    error = 2.0 * lag + alpha * period
    tyre = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, names.LEFT_WHEEL_GEOM)
    if tyre < 0:  # another robot (patrolnav_mj.robots): the driven wheel's collision geom
        tyre = _collision_geom(model, wheel_body)
    friction = float(model.geom_friction[tyre, 0]) if tyre >= 0 else 0.0
    share = _wheel_load_share(model, data, base_body, axle, wheel_radius)
    return DriveDynamics(
        mass=mass,
        yaw_inertia=yaw,
        wheel_inertia=wheel,
        torque_limit=torque,
        servo_gain=gain,
        damping=damping,
        friction=friction,
        wheel_load_share=share,
        wheel_accel=alpha,
        servo_error=error,
        com_offset=com_offset,
        max_yaw_rate=yaw_rate,
        max_lateral_accel=GRIP_SHARE * friction * share * GRAVITY,
        max_wheel_speed=top_wheel,
    )


def _driven_joints(model: mujoco.MjModel, actuator: int) -> list[int]:
    """The joints an actuator turns: its joint, or the joints of its fixed tendon."""
    if model.actuator_trntype[actuator] != mujoco.mjtTrn.mjTRN_TENDON:
        return [int(model.actuator_trnid[actuator, 0])]
    tendon = int(model.actuator_trnid[actuator, 0])
    start, count = int(model.tendon_adr[tendon]), int(model.tendon_num[tendon])
    return [int(model.wrap_objid[k]) for k in range(start, start + count)]


def _hinge_inertia(model: mujoco.MjModel, data: mujoco.MjData, joint: int) -> float:
    """``J_w`` (kg m^2): the joint's body's inertia about the hinge, plus its armature."""
    body = int(model.jnt_bodyid[joint])
    rotation = data.ximat[body].reshape(3, 3)
    hinge = data.xmat[body].reshape(3, 3) @ model.jnt_axis[joint]
    inertia = rotation @ np.diag(model.body_inertia[body]) @ rotation.T
    return float(hinge @ inertia @ hinge) + float(model.dof_armature[model.jnt_dofadr[joint]])


def _collision_geom(model: mujoco.MjModel, body: int) -> int:
    """The first collision geom of ``body``, or -1."""
    for geom in range(model.ngeom):
        if model.geom_bodyid[geom] == body and (
            model.geom_contype[geom] or model.geom_conaffinity[geom]
        ):
            return geom
    return -1


def signed_com_offset(model: mujoco.MjModel, base_body: int, left_actuator: int) -> float:
    """``c`` (m), signed: the centre of mass ahead of the axle along the heading (< 0 behind)."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    axle = _axle(model, data, _driven_joints(model, left_actuator))
    heading = data.xmat[base_body].reshape(3, 3)[:, 0]
    return float(np.dot(data.subtree_com[base_body] - axle, heading))


def _axle(model: mujoco.MjModel, data: mujoco.MjData, joints: list[int]) -> np.ndarray:
    """``(3,)`` (m): the mean position of the driven wheels' bodies (one wheel: its own)."""
    if len(joints) == 1:
        return data.xpos[int(model.jnt_bodyid[joints[0]])]
    return np.mean([data.xpos[int(model.jnt_bodyid[j])] for j in joints], axis=0)


def _com_offset(data: mujoco.MjData, base_body: int, axle: np.ndarray) -> float:
    """``|c|`` (m): the distance from the axle to the robot's centre of mass along the heading."""
    heading = data.xmat[base_body].reshape(3, 3)[:, 0]
    return abs(float(np.dot(data.subtree_com[base_body] - axle, heading)))


def _wheel_load_share(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    base_body: int,
    axle: np.ndarray,
    wheel_radius: float,
) -> float:
    """The share of the weight on the driven wheels: the lever rule about the casters.

    A support is a collision geom of the base (or welded to it) behind the axle whose lowest
    point is within :data:`SUPPORT_LIFT` wheel radii of the floor (``axle z - r``).

    With the centre of mass a distance ``c`` behind the axle and the rear support a
    distance ``k`` behind it, the wheels carry ``1 - c / k`` (1 when the centre of mass
    is on the axle or ahead of the rear support's lever).
    """
    com = data.subtree_com[base_body]
    heading = data.xmat[base_body].reshape(3, 3)[:, 0]
    behind = float(np.dot(axle - com, heading))
    rear = math.inf
    weld = model.body_weldid[base_body]  # the base and the bodies welded to it
    for geom in range(model.ngeom):
        if model.body_weldid[model.geom_bodyid[geom]] != weld or not (
            model.geom_contype[geom] or model.geom_conaffinity[geom]
        ):
            continue
        offset = float(np.dot(axle - data.geom_xpos[geom], heading))
        floor = axle[2] - wheel_radius
        if (
            offset > SUPPORT_TOLERANCE
            and data.geom_xpos[geom, 2] - model.geom_rbound[geom] < axle[2]
            and geom_bottom(model, data, geom) < floor + SUPPORT_LIFT * wheel_radius
        ):
            rear = min(rear, offset)
    if behind <= 0 or not math.isfinite(rear):
        return 1.0
    return max(0.0, 1.0 - behind / rear)


SUPPORT_LIFT = 0.25
"""How high (in wheel radii) above the floor a geom's lowest point may be to count as a
support (a chassis above the floor is not one)."""

SUPPORT_TOLERANCE = 1e-9
"""A support less than this (m) behind the axle is on it (rounding, not a lever)."""


def drive_problems(dynamics: DriveDynamics, wheel_radius: float) -> list[str]:
    """The assumptions of the robot's guarantee that fail, each as its inequality."""
    problems: list[str] = []
    if not dynamics.wheel_load_share > 0:
        return [
            "the driven wheels must carry some of the weight (the centre of mass is at or "
            "behind the rear support)"
        ]
    if not dynamics.servo_gain > 0:
        problems.append(
            f"the wheel servos need a velocity gain kv > 0 (got {dynamics.servo_gain:g})"
        )
    if not dynamics.wheel_accel > 0:
        problems.append(
            "the wheel servos' torque limit must exceed the damping at the top wheel speed "
            f"(tau_max = {dynamics.torque_limit:g} N m)"
        )
    grip = wheel_radius * dynamics.wheel_accel / (dynamics.wheel_load_share * GRAVITY)
    if dynamics.friction < grip:
        problems.append(
            f"the tyres' friction must be >= {grip:.3g} for the wheels not to slip at the "
            f"commanded acceleration (got {dynamics.friction:g})"
        )
    return problems


CALIBRATION_S = 0.8
"""Seconds each leg of :func:`measured_servo_error`'s manoeuvre is held."""

ERROR_MARGIN = 1.25
"""The servo error the governor assumes: this times the largest one measured (and at least
the linear servo's lag of the module docstring)."""


def measured_servo_error(
    model: mujoco.MjModel,
    *,
    left_actuator: int,
    right_actuator: int,
    left_joint_dof: int,
    right_joint_dof: int,
    obstacle_geoms: tuple[int, ...],
    wheel_accel: float,
    targets: list[tuple[float, float]],
    point_speed: tuple[float, float] = (0.0, 0.0),
    yaw_rate: float = 0.0,
    window_s: float = 0.0,
) -> tuple[float, float, float]:
    """``(e_s, E_w, H_w)``: how far the wheels stray from commands ramped at ``alpha``.

    ``e_s`` (rad/s) is the largest ``|w - c|``; ``E_w`` (m) the largest distance the
    controlled point's velocity error moves it over any window of ``window_s`` seconds,
    ``int |v(w) - v(c)| dt`` with ``v(w) = (r (w_l + w_r) / 2, l r (w_r - w_l) / b)`` in the
    body frame, ``point_speed = (r / 2, l r / b)`` its two factors; ``H_w`` (rad) the most
    the heading's error ``int |r (e_r - e_l) / b| dt = int 2 |f_2 (e_r - e_l)| / l dt`` turns
    it over such a window (``yaw_rate = r / b``: rad/s of heading per rad/s of ``e_r - e_l``).

    The robot starts at rest where the model puts it, with the obstacles made
    untouchable, and follows each of ``targets`` (wheel speeds, rad/s) for
    :data:`CALIBRATION_S` s, the commands ramped at ``wheel_accel``: the forward run,
    turns and spins at the governor's limits, reversals and stops it commands. The
    error includes what the rigid model of the module docstring leaves out: contacts
    that come and go as the body rolls in a turn, the casters, the tyres' slip.
    """
    calibration = copy.copy(model)
    for geom in obstacle_geoms:
        calibration.geom_contype[geom] = 0
        calibration.geom_conaffinity[geom] = 0
    data = mujoco.MjData(calibration)
    mujoco.mj_forward(calibration, data)
    dt = calibration.opt.timestep
    step = wheel_accel * dt
    command = [0.0, 0.0]
    worst = 0.0
    errors: list[float] = []
    turns: list[float] = []
    for target in targets:
        for _ in range(round(CALIBRATION_S / dt)):
            dl = target[0] - command[0]
            dr = target[1] - command[1]
            largest = max(abs(dl), abs(dr))
            if largest > step:
                dl, dr = dl * step / largest, dr * step / largest
            command = [command[0] + dl, command[1] + dr]
            data.ctrl[left_actuator] = command[0]
            data.ctrl[right_actuator] = command[1]
            mujoco.mj_step(calibration, data)
            el = float(data.qvel[left_joint_dof]) - command[0]
            er = float(data.qvel[right_joint_dof]) - command[1]
            worst = max(worst, abs(el), abs(er))
            errors.append(math.hypot(point_speed[0] * (el + er), point_speed[1] * (er - el)))
            turns.append(abs(yaw_rate * (er - el)))
    return worst, _window_integral(errors, window_s, dt), _window_integral(turns, window_s, dt)


def _window_integral(values: list[float], window_s: float, dt: float) -> float:
    """The largest integral of ``values`` (sampled every ``dt`` s) over ``window_s`` s."""
    window = max(1, round(window_s / dt))
    running = np.concatenate([[0.0], np.cumsum(values)]) * dt
    spans = running[window:] - running[:-window] if len(running) > window else running[-1:]
    return float(np.max(spans))
