"""What a robot's MJCF says of its drive: base, wheels, sides, heading and sizes.

Read from the model compiled alone, at its ``qpos0`` (the pose the file writes):

* the **base**: the body of the free joint (``robot.base_body`` picks one of several);
* the **wheels**: actuated hinge joints of bodies welded below the base, with a horizontal
  axis and a round collision geom (cylinder or capsule along the hinge, sphere, ellipsoid
  round about it, or a mesh: its vertices' largest distance from the axis); or the joints
  (or actuators) ``robot.left_wheels`` / ``right_wheels`` name;
* the **heading**: a positive wheel speed about hinge axis ``a`` rolls the wheel along
  ``a x z`` (``v = w r a x z`` without slip); the heading is the direction every wheel's
  positive command drives (``robot.forward`` decides where they disagree); a wheel whose
  positive turn drives backwards gets its hinge axis reversed in the scene (stated);
* the **sides**: left is ``z x heading``;
* the **sizes** (m): wheel radius ``r`` from the wheel geoms; the track ``b``: the distance
  between the two sides' mean wheel centres across the heading; the axle centre: the mean
  of the wheel centres; the footprint ``R``: the largest horizontal distance from the axle
  centre to a point of a collision geom (exact for spheres, capsules, boxes, vertical
  cylinders and meshes; cylinders on their side and ellipsoids sampled and padded); the
  height: the top of the collision geoms above the ground (the lowest collision point);
* the **wheel-speed limit** (rad/s): the velocity actuators' ``ctrlrange`` (over ``|gear|``).

Velocity servos (``<velocity>``, or ``<general>`` with ``biasprm = (0, 0, -kv)``,
``gainprm[0] = kv``) are commanded directly; a torque motor (``<motor>``) is run behind a
stated wheel-speed loop (:func:`patrolnav_mj.robots.wheels._motor`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from controllers.support.errors import InputError
from patrolnav_mj.robots.model_file import compiled, robot_spec
from patrolnav_mj.robots.reach import geom_bottom, geom_reach, geom_top
from patrolnav_mj.robots.wheels import (
    AXIS_TOLERANCE,
    Wheel,
    actuator_of,
    collides,
    heading,
    name_of,
    sides,
    wheel,
)

FLOOR_TOLERANCE = 1e-3
"""A wheel whose lowest point is more than this (m, or 2 % of its radius) above the robot's
lowest collision point is not on the floor."""


@dataclass(frozen=True)
class DriveLayout:
    """The drive a robot MJCF describes (the module docstring).

    Attributes:
      path: the MJCF file. base_body, free_joint: names (``""``: the joint has none).
      left, right: the wheels per side.
      wheel_radius, track_width, footprint_radius, height: m. max_wheel_speed: rad/s.
      forward, up: ``(3,)``, the heading and the vertical in the base body's frame.
      axle_centre: ``(3,)`` m in the base body's frame. canonical: the base already is
        the axle frame (origin on the axle centre, x forwards, z up): attached as written.
      timestep: s; integrator: MuJoCo's name of it. reach_geom: the collision geom farthest
        out (the clearance is measured from it). collision_bits: the union of the collision
        geoms' ``contype`` and ``conaffinity`` bits (the scene's floor and obstacles get them).
    """

    path: str
    base_body: str
    free_joint: str
    left: tuple[Wheel, ...]
    right: tuple[Wheel, ...]
    wheel_radius: float
    track_width: float
    footprint_radius: float
    height: float
    max_wheel_speed: float
    forward: tuple[float, float, float]
    up: tuple[float, float, float]
    axle_centre: tuple[float, float, float]
    canonical: bool
    timestep: float
    integrator: str
    reach_geom: str
    collision_bits: int

    @property
    def wheels(self) -> tuple[Wheel, ...]:
        """Every driven wheel, left side first."""
        return self.left + self.right

    @property
    def skid_steer(self) -> bool:
        """More than one wheel on a side."""
        return len(self.left) > 1 or len(self.right) > 1


def _subtree(model: mujoco.MjModel, root: int) -> list[int]:
    """Bodies of the subtree of ``root`` (itself included)."""
    found = []
    for body in range(model.nbody):
        ancestor = body
        while ancestor not in (0, root):
            ancestor = int(model.body_parentid[ancestor])
        if ancestor == root:
            found.append(body)
    return found


def _base(model: mujoco.MjModel, hint: str | None, where: str) -> tuple[int, int]:
    """``(body, free joint)`` of the robot's base."""
    free = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
    if hint is not None:
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, hint)
        if body < 0:
            raise InputError(f"{where}.base_body: no body '{hint}' in the model")
        joints = [j for j in free if model.jnt_bodyid[j] == body]
        if not joints:
            raise InputError(
                f"{where}.base_body: body '{hint}' has no free joint (<freejoint/>): the base "
                "must move freely on the floor"
            )
        return body, joints[0]
    if not free:
        raise InputError(
            f"{where}: no free joint: the robot's base body needs a <freejoint/> (a fixed-base "
            "model cannot drive)"
        )
    if len(free) > 1:
        bodies = ", ".join(
            name_of(model, mujoco.mjtObj.mjOBJ_BODY, model.jnt_bodyid[j]) for j in free
        )
        raise InputError(f"{where}: several free bodies ({bodies}): name one with robot.base_body")
    return int(model.jnt_bodyid[free[0]]), free[0]


def _hinted(model: mujoco.MjModel, names: tuple[str, ...], key: str) -> list[int]:
    """Joint ids of the names (joints, or actuators with a joint transmission)."""
    joints = []
    for name in names:
        joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if joint < 0:
            actuator = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
            if actuator < 0 or model.actuator_trntype[actuator] != mujoco.mjtTrn.mjTRN_JOINT:
                raise InputError(f"{key}: no joint or joint actuator '{name}' in the model")
            joint = int(model.actuator_trnid[actuator, 0])
        joints.append(joint)
    return joints


def _candidates(model: mujoco.MjModel, data: mujoco.MjData, base: int) -> list[int]:
    """Actuated horizontal hinges of bodies below the base (the wheel candidates)."""
    found = []
    for body in _subtree(model, base):
        if body == base or model.body_jntnum[body] != 1:
            continue
        joint = int(model.body_jntadr[body])
        parent = int(model.body_parentid[body])
        if model.body_weldid[parent] != model.body_weldid[base]:
            continue
        if model.jnt_type[joint] != mujoco.mjtJoint.mjJNT_HINGE:
            continue
        if actuator_of(model, joint) is None:
            continue
        axis = data.xaxis[joint]
        if abs(axis[2]) > AXIS_TOLERANCE:
            continue
        found.append(joint)
    return found


def infer(
    path: str,
    *,
    base_body: str | None = None,
    left_wheels: tuple[str, ...] | None = None,
    right_wheels: tuple[str, ...] | None = None,
    forward: str | None = None,
    where: str = "robot",
) -> DriveLayout:
    """The drive of the robot MJCF at ``path`` (the module docstring); one-line errors."""
    spec = robot_spec(path, f"{where}.mjcf")
    model = compiled(spec, path, f"{where}.mjcf")
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    if model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4:
        raise InputError(
            f"{where}.mjcf: {path}: option integrator RK4 is not supported (it calls the "
            "controller four times per step; the rollout's controller runs once): use Euler, "
            "implicit or implicitfast"
        )
    base, free = _base(model, base_body, where)
    if not mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, base):
        raise InputError(f"{where}.mjcf: {path}: the base body (of the free joint) needs a name")
    if (left_wheels is None) != (right_wheels is None):
        raise InputError(f"{where}: give both left_wheels and right_wheels, or neither")
    if left_wheels is not None and right_wheels is not None:
        hinted = (
            _hinted(model, left_wheels, f"{where}.left_wheels"),
            _hinted(model, right_wheels, f"{where}.right_wheels"),
        )
        joints = hinted[0] + hinted[1]
    else:
        hinted = None
        joints = _candidates(model, data, base)
    if not joints:
        raise InputError(
            f"{where}.mjcf: {path}: no pair of wheels found: no actuated hinge joint with a "
            f"horizontal axis below body '{name_of(model, mujoco.mjtObj.mjOBJ_BODY, base)}' (name "
            "them with robot.left_wheels and robot.right_wheels)"
        )
    return _layout(model, data, base, free, joints, hinted, forward, path, where)


def _layout(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    base: int,
    free: int,
    joints: list[int],
    hinted: tuple[list[int], list[int]] | None,
    hint: str | None,
    path: str,
    where: str,
) -> DriveLayout:
    pairs = [wheel(model, data, joint, where) for joint in joints]
    wheels = [w for w, _ in pairs]
    rotation = data.xmat[base].reshape(3, 3).copy()
    axes = [data.xaxis[j].copy() for j in joints]
    ahead = heading(wheels, [d for _, d in pairs], axes, hint, rotation, where)
    wheels = [
        dataclasses.replace(w, flip=bool(math.copysign(1.0, w.gear) * float(d @ ahead) < 0))
        for w, (_, d) in zip(wheels, pairs, strict=True)
    ]
    geoms = [
        g
        for b in _subtree(model, base)
        for g in range(model.ngeom)
        if model.geom_bodyid[g] == b and collides(model, g)
    ]
    bottoms = [geom_bottom(model, data, g) for g in geoms]
    ground = min(bottoms)
    lowest = name_of(model, mujoco.mjtObj.mjOBJ_GEOM, geoms[int(np.argmin(bottoms))])
    for w in wheels:
        above = w.centre[2] - w.radius - ground
        if above > max(FLOOR_TOLERANCE, 0.02 * w.radius):
            raise InputError(
                f"{where}: wheels not on the floor: wheel '{w.joint}' (geom '{w.geom}') is "
                f"{1000 * above:.3g} mm above the robot's lowest point (geom '{lowest}')"
            )
    radii = [w.radius for w in wheels]
    if max(radii) > 1.01 * min(radii):
        raise InputError(
            f"{where}: the wheels' radii differ ({', '.join(f'{r:g}' for r in radii)} m)"
        )
    middle = np.mean([w.centre for w in wheels], axis=0)
    lateral = np.cross([0.0, 0.0, 1.0], ahead)
    left, right = sides(wheels, lateral, middle, hinted, where)
    mean_left = np.mean([w.centre for w in left], axis=0)
    mean_right = np.mean([w.centre for w in right], axis=0)
    stagger = abs(float((mean_left - mean_right) @ ahead))
    track = float((mean_left - mean_right) @ lateral)
    if stagger > 0.02 * track:
        raise InputError(
            f"{where}: ambiguous wheels: the left and right wheels are {1000 * stagger:.3g} mm "
            "apart along the heading (not on one axle)"
        )
    reaches = [geom_reach(model, data, g, middle[:2]) for g in geoms]
    top = max(geom_top(model, data, g) for g in geoms)
    radius = radii[0] if max(radii) == min(radii) else float(np.mean(radii))
    forward = rotation.T @ ahead
    axle = rotation.T @ (middle - data.xpos[base])
    canonical = bool(
        np.max(np.abs(axle)) < 1e-12
        and np.max(np.abs(forward - [1.0, 0.0, 0.0])) < 1e-12
        and abs(rotation[2, 2] - 1.0) < 1e-12
        and not any(w.flip for w in wheels)
    )
    return DriveLayout(
        path=path,
        base_body=name_of(model, mujoco.mjtObj.mjOBJ_BODY, base),
        free_joint=mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, free) or "",
        left=tuple(left),
        right=tuple(right),
        wheel_radius=radius,
        track_width=track,
        footprint_radius=max(reaches),
        height=top - ground,
        max_wheel_speed=min(w.ctrl_limit / abs(w.gear) for w in wheels),
        forward=(float(forward[0]), float(forward[1]), float(forward[2])),
        up=(float(rotation[2, 0]), float(rotation[2, 1]), float(rotation[2, 2])),
        axle_centre=(float(axle[0]), float(axle[1]), float(axle[2])),
        canonical=canonical,
        timestep=float(model.opt.timestep),
        integrator=mujoco.mjtIntegrator(model.opt.integrator).name.removeprefix("mjINT_").lower(),
        reach_geom=name_of(model, mujoco.mjtObj.mjOBJ_GEOM, geoms[int(np.argmax(reaches))]),
        collision_bits=int(
            np.bitwise_or.reduce([model.geom_contype[g] | model.geom_conaffinity[g] for g in geoms])
        ),
    )
