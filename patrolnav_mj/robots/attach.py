"""Attach a user's robot into a scenario's scene (``MjSpec``), in the frame the rollout reads.

The rollout places the free body at ``(x, y, r)`` with a yaw-only orientation and reads the
heading from that body's x axis, the controlled point from a site, the wheel speeds from
one joint per side and the commands into one actuator per side. So:

* the robot's base body (its subtree, prefixed :data:`PREFIX`; the model's own floor,
  lights and world geoms stay out) is attached as written when it already is the axle
  frame (origin on the axle centre, x forwards, z up: ``DriveLayout.canonical``, e.g.
  ``models/robot.xml``); otherwise its free joint is removed and it is welded, at its pose
  in the axle frame, under a new free body :data:`ROOT_BODY` that is the axle frame;
* a wheel whose positive turn drives backwards has its hinge axis reversed; an actuator
  with ``|gear| != 1`` is rewritten with gear 1 and the same dynamics (``kv g^2``,
  ``ctrlrange / g``, ``forcerange |g|``);
* a skid-steer side's wheel actuators are replaced by one velocity servo on a fixed tendon
  ``L = mean(q_i)`` of the side's wheels (gain ``n kv``, force range ``n`` times a wheel's:
  each wheel gets the torque one of its own servos would give at the side's mean speed), and
  the side's wheels are coupled to turn together (joint equalities, as on a chain drive);
* the robot's ``<option>`` (timestep, integrator, solver) becomes the scene's;
* a site at the controlled point (``l`` ahead of the axle centre, :data:`SITE_LIFT` above the
  robot's top, rounded to the micrometre) and the ``chase`` and
  ``follow`` cameras are added to the free body.

The robot's geoms keep their ``contype`` / ``conaffinity``; the scene's obstacles collide
with every bit (``patrolnav_mj.mujoco.scene``), so they meet whatever the robot's geoms meet.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from patrolnav_mj.robots.inference import DriveLayout
from patrolnav_mj.robots.model_file import robot_spec
from patrolnav_mj.robots.wheels import LOOP_STEPS, Wheel

PREFIX = "robot/"
"""Prefix of every attached element's name."""

ROOT_BODY = "robot/patrolnav_base"
"""The free axle-frame body added when the base is not the axle frame."""

CONTROL_SITE = "robot/patrolnav_control_point"
"""The site at the controlled point."""

SITE_LIFT = 0.01
"""The control site's height above the robot's top (m): only its horizontal position is the
controlled point, but a tilting body moves a site with its height (``models/robot.xml``'s is
1 cm above the chassis)."""

OPTION_FIELDS = (
    "timestep", "integrator", "iterations", "ls_iterations", "solver", "cone", "jacobian",
    "tolerance", "ls_tolerance", "impratio", "noslip_iterations", "noslip_tolerance",
    "ccd_iterations", "ccd_tolerance", "gravity", "disableflags", "enableflags",
)  # fmt: skip
"""The robot's ``<option>`` attributes the scene takes."""


@dataclass(frozen=True)
class AttachedRobot:
    """The names (in the scene) the rollout needs of an attached robot.

    Attributes:
      root: the free body (the axle frame). free_joint: its joint. control_site: the site.
      left_actuator, right_actuator: the actuator per side the controller commands.
      left_joint, right_joint: the joint per side whose speed the governor reads.
      notes: what was changed in the robot, one line each (``patrolnav robot`` prints them).
    """

    root: str
    free_joint: str
    control_site: str
    left_actuator: str
    right_actuator: str
    left_joint: str
    right_joint: str
    notes: tuple[str, ...]


def _free_name(layout: DriveLayout) -> str:
    """The free joint's name (``patrolnav_free`` when the model gives it none)."""
    return layout.free_joint if layout.free_joint else "patrolnav_free"


def _axle_pose(layout: DriveLayout) -> tuple[list[float], list[float]]:
    """``(pos, quat)`` of the base body in the axle frame."""
    forward, up = np.array(layout.forward), np.array(layout.up)
    axes = np.column_stack([forward, np.cross(up, forward), up])  # axle axes in the base frame
    rotation = axes.T  # base axes in the axle frame
    position = -rotation @ np.array(layout.axle_centre)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rotation.ravel())
    return position.tolist(), quat.tolist()


def _as_servo(spec: mujoco.MjSpec, wheel: Wheel) -> None:
    """Rewrite a wheel's actuator as gear 1 with the same dynamics, or a motor as its loop.

    A velocity servo gets ``kv g^2``, ``ctrlrange / g``, ``forcerange |g|``; a torque motor
    its wheel-speed loop (:func:`patrolnav_mj.robots.wheels._motor`).
    """
    g = wheel.gear
    if g == 1.0 and not wheel.motor:
        return
    actuator = spec.actuator(PREFIX + wheel.actuator)
    kv = wheel.kv * g * g
    actuator.gear = [1.0, 0, 0, 0, 0, 0]
    if wheel.motor:
        actuator.set_to_velocity(kv=kv)
        limit = wheel.ctrl_limit / abs(g)
        actuator.ctrllimited = actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        actuator.ctrlrange = [-limit, limit]
        actuator.forcerange = [-wheel.force_limit * abs(g), wheel.force_limit * abs(g)]
        return
    actuator.gainprm[0] = kv
    actuator.biasprm[2] = -kv
    low, high = (float(v) / g for v in actuator.ctrlrange)
    actuator.ctrlrange = [min(low, high), max(low, high)]
    actuator.forcerange = [abs(g) * float(v) for v in actuator.forcerange]


def _tendon_servo(spec: mujoco.MjSpec, wheels: tuple[Wheel, ...], side: str) -> None:
    """One velocity servo per skid-steer side on the tendon ``mean(q_i)``; its name."""
    n = len(wheels)
    tendon = spec.add_tendon()
    tendon.name = f"{PREFIX}patrolnav_{side}_wheels"
    for wheel in wheels:
        tendon.wrap_joint(PREFIX + wheel.joint, 1.0 / n)
        spec.delete(spec.actuator(PREFIX + wheel.actuator))
    for wheel in wheels[1:]:  # the side's wheels turn together, as on a chain
        coupling = spec.add_equality()
        coupling.type = mujoco.mjtEq.mjEQ_JOINT
        coupling.objtype = mujoco.mjtObj.mjOBJ_JOINT
        coupling.name1 = PREFIX + wheels[0].joint
        coupling.name2 = PREFIX + wheel.joint
        coupling.data[:5] = [0.0, 1.0, 0.0, 0.0, 0.0]
    kv = n * min(w.kv * w.gear * w.gear for w in wheels)
    limit = min(w.ctrl_limit / abs(w.gear) for w in wheels)
    actuator = spec.add_actuator()
    actuator.name = f"{PREFIX}patrolnav_{side}_servo"
    actuator.trntype = mujoco.mjtTrn.mjTRN_TENDON
    actuator.target = tendon.name
    actuator.set_to_velocity(kv=kv)
    actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    actuator.ctrlrange = [-limit, limit]
    force = min(w.force_limit * abs(w.gear) for w in wheels)
    if np.isfinite(force):
        actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        actuator.forcerange = [-n * force, n * force]


def _motor_note(wheel: Wheel) -> str:
    g = abs(wheel.gear)
    return (
        f"actuator '{wheel.actuator}': torque motor run behind a wheel-speed loop tau = "
        f"k (w* - w), k = {wheel.kv * g * g:.4g} N m s/rad (J_eff / ({LOOP_STEPS} dt)), |tau| <= "
        f"{wheel.force_limit * g:.4g} N m, |w*| <= {wheel.ctrl_limit / g:.4g} rad/s (half "
        "tau_max / damping)"
    )


def names_of(layout: DriveLayout) -> AttachedRobot:
    """The names :func:`attach_robot` gives the robot of ``layout`` in the scene."""
    root = PREFIX + layout.base_body if layout.canonical else ROOT_BODY
    free = PREFIX + _free_name(layout) if layout.canonical else f"{ROOT_BODY}_free"
    notes: list[str] = []
    if not layout.canonical:
        notes.append(
            f"body '{layout.base_body}' welded under a free axle-frame body (its heading is "
            f"{np.round(layout.forward, 3).tolist()} in its frame, its axle centre at "
            f"{np.round(layout.axle_centre, 4).tolist()} m)"
        )
    notes += [
        f"joint '{w.joint}': hinge axis reversed (a positive speed drives forwards)"
        for w in layout.wheels
        if w.flip
    ]
    commanded = []
    for side, wheels in (("left", layout.left), ("right", layout.right)):
        notes += [_motor_note(w) for w in wheels if w.motor]
        if len(wheels) > 1:
            commanded.append(f"{PREFIX}patrolnav_{side}_servo")
            notes.append(
                f"{side} side: {len(wheels)} wheel servos driven as one velocity servo on the "
                "tendon mean(q) of the side's wheels, coupled to turn together (joint equality)"
            )
            continue
        commanded.append(PREFIX + wheels[0].actuator)
        if wheels[0].gear != 1.0 and not wheels[0].motor:
            notes.append(
                f"actuator '{wheels[0].actuator}': gear {wheels[0].gear:g} rewritten as gear 1, "
                f"kv {wheels[0].kv * wheels[0].gear ** 2:g} (the same dynamics)"
            )
    return AttachedRobot(
        root=root,
        free_joint=free,
        control_site=CONTROL_SITE,
        left_actuator=commanded[0],
        right_actuator=commanded[1],
        left_joint=PREFIX + layout.left[0].joint,
        right_joint=PREFIX + layout.right[0].joint,
        notes=tuple(notes),
    )


def attach_robot(scene: mujoco.MjSpec, layout: DriveLayout, offset: float) -> AttachedRobot:
    """Attach the robot of ``layout`` into ``scene`` (in place; the module docstring).

    ``offset``: ``l`` (m), where the control site goes.
    """
    names = names_of(layout)
    child = robot_spec(layout.path)
    base = child.body(layout.base_body)
    free_joint = next(j for j in base.joints if j.type == mujoco.mjtJoint.mjJNT_FREE)
    free_joint.name = _free_name(layout)
    for name in OPTION_FIELDS:
        setattr(scene.option, name, getattr(child.option, name))
    if layout.canonical:
        root = scene.worldbody.add_frame().attach_body(base, PREFIX, "")
    else:
        child.delete(free_joint)
        root = scene.worldbody.add_body()
        root.name = ROOT_BODY
        root.pos = [0.0, 0.0, layout.wheel_radius]
        root.add_freejoint().name = names.free_joint
        welded = root.add_frame().attach_body(base, PREFIX, "")
        welded.pos, welded.quat = _axle_pose(layout)  # replaces its pose in the file
        welded.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT
    for wheel in layout.wheels:
        if wheel.flip:
            joint = scene.joint(PREFIX + wheel.joint)
            joint.axis = [-float(v) for v in joint.axis]
    for side, wheels in (("left", layout.left), ("right", layout.right)):
        if len(wheels) > 1:
            _tendon_servo(scene, wheels, side)
        else:
            _as_servo(scene, wheels[0])
    height = round(layout.height - layout.wheel_radius + SITE_LIFT, 6)  # to the micrometre
    root.add_site(name=CONTROL_SITE, pos=[offset, 0.0, height], size=[0.012, 0, 0])
    scale = max(1.0, layout.footprint_radius / 0.12)
    chase = root.add_camera(name="chase", pos=[-0.8 * scale, 0.0, 0.45 * scale], fovy=50.0)
    chase.mode = mujoco.mjtCamLight.mjCAMLIGHT_TARGETBODY
    chase.targetbody = root.name
    follow = root.add_camera(name="follow", pos=[0.0, -2.0 * scale, 1.57 * scale])
    follow.mode = mujoco.mjtCamLight.mjCAMLIGHT_TRACK
    follow.alt.type = mujoco.mjtOrientation.mjORIENTATION_XYAXES
    follow.alt.xyaxes = [1.0, 0.0, 0.0, 0.0, 0.617, 0.787]
    return names
