"""The driven wheels of a robot MJCF: each wheel, its servo, the heading, the two sides.

See :mod:`patrolnav_mj.robots.inference` for what is read and why; this module checks one
wheel (:func:`wheel`), the heading the wheels agree on (:func:`heading`) and the split
into sides (:func:`sides`). Positions are world (m) at the model's ``qpos0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from controllers.support.errors import InputError

FORWARDS = {
    "+x": (1.0, 0.0, 0.0),
    "-x": (-1.0, 0.0, 0.0),
    "+y": (0.0, 1.0, 0.0),
    "-y": (0.0, -1.0, 0.0),
}
"""``robot.forward``: the heading in the base body's frame."""

AXIS_TOLERANCE = 0.05
"""``|sin|`` below which two directions count as parallel (and a hinge axis as horizontal)."""


@dataclass(frozen=True)
class Wheel:
    """One driven wheel, at the model's ``qpos0`` (world frame of the robot alone).

    Attributes:
      joint, actuator, geom: names (``actuator`` drives ``joint``; ``geom`` the round one).
      radius: m. centre: ``(3,)`` m, the hinge anchor. flip: whether its hinge axis must
        be reversed for a positive speed to drive forwards. gear: the actuator's gear.
      kv: the velocity servo's gain (N m s/rad at the actuator). ctrl_limit: rad/s at the
        actuator, the smaller end of ``ctrlrange``. force_limit: N m at the actuator
        (``inf`` when not force-limited). motor: a torque motor, run behind the
        wheel-speed loop whose servo values these are (:func:`_motor`).
    """

    joint: str
    actuator: str
    geom: str
    radius: float
    centre: tuple[float, float, float]
    flip: bool
    gear: float
    kv: float
    ctrl_limit: float
    force_limit: float
    motor: bool = False


def name_of(model: mujoco.MjModel, kind: mujoco.mjtObj, index: int) -> str:
    """The element's name, or ``#index`` when it has none."""
    return mujoco.mj_id2name(model, kind, index) or f"#{index}"


def collides(model: mujoco.MjModel, geom: int) -> bool:
    """Whether the geom takes part in collisions (``contype`` or ``conaffinity`` set)."""
    return bool(model.geom_contype[geom] or model.geom_conaffinity[geom])


def actuator_of(model: mujoco.MjModel, joint: int) -> int | None:
    """The first actuator with a joint transmission on ``joint``, or ``None``."""
    for actuator in range(model.nu):
        if (
            model.actuator_trntype[actuator] == mujoco.mjtTrn.mjTRN_JOINT
            and model.actuator_trnid[actuator, 0] == joint
        ):
            return actuator
    return None


def _wheel_radius(
    model: mujoco.MjModel, data: mujoco.MjData, geom: int, axis: np.ndarray
) -> float | None:
    """Rolling radius (m) of a geom turning about ``axis`` through its body's hinge, or None."""
    kind = mujoco.mjtGeom(int(model.geom_type[geom]))
    size = model.geom_size[geom]
    local_z = data.geom_xmat[geom].reshape(3, 3)[:, 2]
    along = abs(float(local_z @ axis)) > 1 - AXIS_TOLERANCE
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return float(size[0])
    if kind in (mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_CAPSULE) and along:
        return float(size[0])
    if kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        frame = data.geom_xmat[geom].reshape(3, 3)
        k = int(np.argmax(np.abs(frame.T @ axis)))
        others = [float(size[i]) for i in range(3) if i != k]
        if abs(float(frame[:, k] @ axis)) > 1 - AXIS_TOLERANCE and math.isclose(
            *others, rel_tol=1e-6
        ):
            return others[0]
        return None
    if kind == mujoco.mjtGeom.mjGEOM_MESH:
        mesh = int(model.geom_dataid[geom])
        start, count = int(model.mesh_vertadr[mesh]), int(model.mesh_vertnum[mesh])
        local = model.mesh_vert[start : start + count].astype(float)
        world = data.geom_xpos[geom] + local @ data.geom_xmat[geom].reshape(3, 3).T
        rel = world - data.geom_xpos[geom]
        return float(np.max(np.linalg.norm(rel - np.outer(rel @ axis, axis), axis=1)))
    return None


LOOP_STEPS = 4
"""A torque motor's wheel-speed loop: its time constant ``J_eff / k`` in physics steps."""


def _motor(
    model: mujoco.MjModel, actuator: int, name: str, where: str
) -> tuple[float, float, float, float]:
    """A torque motor behind a wheel-speed loop, as the velocity servo it becomes.

    The loop is ``tau = k (w* - w)`` on the joint, ``|tau| <= tau_max`` (the motor's own
    limit: ``gear`` times its ``ctrlrange`` (times ``gainprm[0]``) or ``forcerange``), with
    ``k = J_eff / (LOOP_STEPS dt)``, ``J_eff = m r^2 / 2 + J_w`` (the robot's mass ``m`` on
    the wheel's radius, the wheel's inertia about the hinge with its armature; the
    explicit Euler integrator: at most ``J_w / dt``), and ``w*`` within half the no-load
    speed ``tau_max / d`` of the joint's damping ``d``. Returned in a velocity servo's
    actuator units: ``(gear, k / g^2, w_max |g|, tau_max / |g|)``; the scene rewrites the
    actuator so (:mod:`patrolnav_mj.robots.attach`, stated by ``patrolnav robot``).
    """
    gear = float(model.actuator_gear[actuator, 0])
    limits = []
    if model.actuator_ctrllimited[actuator]:
        gain = abs(float(model.actuator_gainprm[actuator, 0]))
        limits.append(gain * min(abs(float(v)) for v in model.actuator_ctrlrange[actuator]))
    if model.actuator_forcelimited[actuator]:
        limits.append(min(abs(float(v)) for v in model.actuator_forcerange[actuator]))
    if not limits or min(limits) <= 0:
        raise InputError(
            f"{where}: torque motor '{name}' has no torque limit (ctrlrange or forcerange)"
        )
    torque = abs(gear) * min(limits)
    joint = int(model.actuator_trnid[actuator, 0])
    damping = float(model.dof_damping[model.jnt_dofadr[joint]])
    if not damping > 0:
        raise InputError(
            f"{where}: torque motor '{name}': its joint has no damping, so the model gives no "
            "top wheel speed (tau_max / damping): give the wheel joint a damping"
        )
    top = 0.5 * torque / damping
    return gear, math.nan, top * abs(gear), torque / abs(gear)


def motor_gain(model: mujoco.MjModel, data: mujoco.MjData, joint: int, radius: float) -> float:
    """``k`` (N m s/rad) of a torque motor's wheel-speed loop (:func:`_motor`)."""
    body = int(model.jnt_bodyid[joint])
    root = body
    while model.body_parentid[root] != 0:
        root = int(model.body_parentid[root])
    rotation = data.ximat[body].reshape(3, 3)
    hinge = data.xaxis[joint]
    inertia = rotation @ np.diag(model.body_inertia[body]) @ rotation.T
    wheel_inertia = float(hinge @ inertia @ hinge) + float(
        model.dof_armature[model.jnt_dofadr[joint]]
    )
    effective = float(model.body_subtreemass[root]) * radius * radius / 2.0 + wheel_inertia
    gain = effective / (LOOP_STEPS * model.opt.timestep)
    if model.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER:
        gain = min(gain, wheel_inertia / model.opt.timestep)
    return gain


def _servo(
    model: mujoco.MjModel, actuator: int, name: str, where: str
) -> tuple[float, float, float, float]:
    """``(gear, kv, ctrl_limit, force_limit)`` of a velocity servo; refuses other kinds.

    A torque motor gives its loop's values (:func:`_motor`), ``kv`` NaN until
    :func:`motor_gain`.
    """
    gain, bias = model.actuator_gainprm[actuator], model.actuator_biasprm[actuator]
    gear = model.actuator_gear[actuator]
    if model.actuator_dyntype[actuator] != mujoco.mjtDyn.mjDYN_NONE:
        raise InputError(f"{where}: actuator '{name}': activation dynamics are not supported")
    if model.actuator_gaintype[actuator] != mujoco.mjtGain.mjGAIN_FIXED:
        raise InputError(f"{where}: actuator '{name}': only a fixed gain is supported")
    biastype = model.actuator_biastype[actuator]
    if any(gear[1:]) or gear[0] == 0:
        raise InputError(f"{where}: actuator '{name}': gear must be one number, not zero")
    if biastype == mujoco.mjtBias.mjBIAS_NONE:
        return _motor(model, actuator, name, where)
    velocity = bias[0] == 0 and bias[1] == 0 and bias[2] < 0 and math.isclose(-bias[2], gain[0])
    if biastype != mujoco.mjtBias.mjBIAS_AFFINE or not velocity:
        raise InputError(
            f"{where}: actuator '{name}' is not a velocity servo (gainprm[0] = kv, biasprm = "
            "(0, 0, -kv)): only velocity actuators are supported"
        )
    if not model.actuator_ctrllimited[actuator]:
        raise InputError(
            f"{where}: actuator '{name}' has no ctrlrange: the wheel-speed limit is read from it"
        )
    low, high = model.actuator_ctrlrange[actuator]
    limit = min(abs(float(low)), abs(float(high)))
    force = math.inf
    if model.actuator_forcelimited[actuator]:
        force = min(abs(float(v)) for v in model.actuator_forcerange[actuator])
    return float(gear[0]), float(gain[0]), limit, force


def wheel(
    model: mujoco.MjModel, data: mujoco.MjData, joint: int, where: str
) -> tuple[Wheel, np.ndarray]:
    """The wheel of a hinge joint and its drive direction ``sign(gear) a x z`` ``(3,)``."""
    name = name_of(model, mujoco.mjtObj.mjOBJ_JOINT, joint)
    if model.jnt_type[joint] != mujoco.mjtJoint.mjJNT_HINGE:
        raise InputError(f"{where}: wheel joint '{name}' is not a hinge")
    axis = data.xaxis[joint].copy()
    if abs(axis[2]) > AXIS_TOLERANCE:
        raise InputError(f"{where}: wheel joint '{name}': its hinge axis is not horizontal")
    actuator = actuator_of(model, joint)
    if actuator is None:
        raise InputError(f"{where}: wheel joint '{name}' has no actuator")
    actuator_name = name_of(model, mujoco.mjtObj.mjOBJ_ACTUATOR, actuator)
    gear, kv, ctrl, force = _servo(model, actuator, actuator_name, where)
    body = int(model.jnt_bodyid[joint])
    centre = data.xanchor[joint].copy()
    for geom in range(model.ngeom):
        if model.geom_bodyid[geom] != body or not collides(model, geom):
            continue
        radius = _wheel_radius(model, data, geom, axis)
        if radius is None:
            continue
        rel = data.geom_xpos[geom] - centre
        off = float(np.linalg.norm(rel - (rel @ axis) * axis))
        geom_name = name_of(model, mujoco.mjtObj.mjOBJ_GEOM, geom)
        if off > max(1e-4, 0.01 * radius):
            raise InputError(
                f"{where}: wheel geom '{geom_name}' is {1000 * off:.3g} mm off the axis of its "
                f"hinge '{name}'"
            )
        drive = math.copysign(1.0, gear) * np.cross(axis, [0.0, 0.0, 1.0])
        drive /= np.linalg.norm(drive)
        motor = math.isnan(kv)
        if motor:
            kv = motor_gain(model, data, joint, radius) / (gear * gear)
        wheel = Wheel(
            name,
            actuator_name,
            geom_name,
            radius,
            tuple(centre),
            False,
            gear,
            kv,
            ctrl,
            force,
            motor,
        )
        return wheel, drive
    raise InputError(
        f"{where}: wheel joint '{name}': no round collision geom (cylinder or capsule along the "
        f"hinge, sphere, ellipsoid, mesh) on body "
        f"'{name_of(model, mujoco.mjtObj.mjOBJ_BODY, body)}'"
    )


def heading(
    wheels: list[Wheel],
    drives: list[np.ndarray],
    axes: list[np.ndarray],
    hint: str | None,
    rotation: np.ndarray,
    where: str,
) -> np.ndarray:
    """The heading ``(3,)`` (world, horizontal unit): the wheels' common drive, or the hint."""
    first = drives[0]
    for wheel, drive in zip(wheels, drives, strict=True):
        if abs(float(np.cross(drive, first)[2])) > AXIS_TOLERANCE:
            raise InputError(
                f"{where}: wheel hinges '{wheels[0].joint}' and '{wheel.joint}' are not parallel"
            )
    if hint is not None:
        if hint not in FORWARDS:
            raise InputError(f"{where}.forward: one of {', '.join(FORWARDS)}, got {hint!r}")
        heading = rotation @ np.array(FORWARDS[hint])
        if abs(heading[2]) > AXIS_TOLERANCE or abs(float(heading @ axes[0])) > AXIS_TOLERANCE:
            raise InputError(
                f"{where}.forward: {hint} is not across the wheel axes on the floor (the wheels "
                f"turn about {np.round(rotation.T @ axes[0], 3).tolist()} in the base frame)"
            )
        heading[2] = 0.0
        return heading / np.linalg.norm(heading)
    signs = [float(np.sign(d @ first)) for d in drives]
    if min(signs) != max(signs):
        back = [w.joint for w, s in zip(wheels, signs, strict=True) if s < 0]
        raise InputError(
            f"{where}: ambiguous heading: a positive speed drives wheels {', '.join(back)} the "
            "other way from the rest: set robot.forward (+x, -x, +y or -y of the base body)"
        )
    return first


def sides(
    wheels: list[Wheel],
    lateral: np.ndarray,
    middle: np.ndarray,
    hinted: tuple[list[int], list[int]] | None,
    where: str,
) -> tuple[list[Wheel], list[Wheel]]:
    """``(left, right)``: the wheels on each side of ``middle`` across ``lateral`` (left)."""
    side = [float((np.array(w.centre) - middle) @ lateral) for w in wheels]
    if hinted is not None:
        count = len(hinted[0])
        for index, (wheel, y) in enumerate(zip(wheels, side, strict=True)):
            if (y > 0) != (index < count):
                key = "left_wheels" if index < count else "right_wheels"
                raise InputError(f"{where}.{key}: wheel '{wheel.joint}' is on the other side")
        return wheels[:count], wheels[count:]
    if len(wheels) == 1:
        raise InputError(
            f"{where}: no pair of wheels found: one driven wheel ('{wheels[0].joint}') only"
        )
    if any(abs(y) < 1e-6 for y in side):
        raise InputError(f"{where}: ambiguous wheels: a driven wheel sits on the centre line")
    left = [w for w, y in zip(wheels, side, strict=True) if y > 0]
    right = [w for w, y in zip(wheels, side, strict=True) if y < 0]
    if not left or not right:
        joints = ", ".join(w.joint for w in wheels)
        raise InputError(
            f"{where}: no pair of wheels found: the driven wheels ({joints}) are all on one side"
        )
    if len(left) != len(right):
        raise InputError(
            f"{where}: ambiguous wheels: {len(left)} on the left ({_joints(left)}), "
            f"{len(right)} on the right ({_joints(right)}): name them with "
            "robot.left_wheels and robot.right_wheels"
        )
    return left, right


def _joints(wheels: list[Wheel]) -> str:
    return ", ".join(w.joint for w in wheels)
