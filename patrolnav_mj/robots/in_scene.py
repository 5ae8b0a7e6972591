"""The user's robot in the scenario's scene: the shipped robot swapped out, the ids gathered.

Layer: ``patrolnav_mj.mujoco`` (it knows the scene's names, :mod:`patrolnav_mj.mujoco.names`);
the rest of :mod:`patrolnav_mj.robots` sits below the scenario files, which read the sizes.

:func:`swap_robot` takes the shipped scene's spec (``scene.xml`` with ``robot.xml``),
removes the shipped robot (its body, actuators and sensors) and the obstacle container,
attaches the robot of ``[robot] mjcf`` (:func:`patrolnav_mj.robots.attach.attach_robot`),
adds the container back after it (the shipped robot's place in the body order: the built-in
robot through this path compiles to the same model), the robot-obstacle contact sensor on
the new robot's subtree and the sensors the dm_control environment reads by name. The floor
and the obstacles get every collision bit the robot's geoms have, so they collide with
whatever the robot collides with.

:func:`robot_ids` gives the ids :class:`patrolnav_mj.mujoco.scene.SceneModel` holds.
"""

from __future__ import annotations

from typing import Any

import mujoco

from controllers.scenario.config import RobotConfig
from patrolnav_mj.mujoco import names
from patrolnav_mj.robots.attach import AttachedRobot, attach_robot, names_of
from patrolnav_mj.robots.config import layout_of
from patrolnav_mj.robots.reach import geom_reach

SHIPPED_SENSORS = (
    names.SENSOR_LEFT_WHEEL_SPEED,
    names.SENSOR_RIGHT_WHEEL_SPEED,
    names.SENSOR_CONTROL_POINT,
    names.SENSOR_HEADING,
    names.SENSOR_BASE_VELOCITY,
)


def swap_robot(spec: mujoco.MjSpec, robot: RobotConfig) -> AttachedRobot:
    """Replace the shipped robot of ``spec`` by ``robot.mjcf``'s (in place; the docstring)."""
    layout = layout_of(robot)
    for actuator in (names.LEFT_MOTOR, names.RIGHT_MOTOR):
        spec.delete(spec.actuator(actuator))
    for sensor in (*SHIPPED_SENSORS, names.CONTACT_SENSOR):
        element = spec.sensor(sensor)
        if element is not None:
            spec.delete(element)
    spec.delete(spec.body(names.BASE_BODY))
    spec.delete(spec.body(names.OBSTACLES_BODY))
    attached = attach_robot(spec, layout, robot.offset)
    spec.worldbody.add_body(name=names.OBSTACLES_BODY)
    contact = spec.add_sensor()
    contact.name = names.CONTACT_SENSOR
    contact.type = mujoco.mjtSensor.mjSENS_CONTACT
    contact.objtype = mujoco.mjtObj.mjOBJ_XBODY
    contact.objname = attached.root
    contact.reftype = mujoco.mjtObj.mjOBJ_BODY
    contact.refname = names.OBSTACLES_BODY
    contact.intprm = [1, 0, 1]  # data="found", as scene.xml's
    _add_named_sensors(spec, attached)
    bits = layout.collision_bits | 1
    floor = spec.geom("floor")
    floor.contype = floor.conaffinity = bits
    return attached


def _add_named_sensors(spec: mujoco.MjSpec, attached: AttachedRobot) -> None:
    """The sensors the dm_control environment reads by name, on the attached robot.

    As ``models/robot.xml``'s: the two wheel speeds (the joints the governor reads), the
    controlled point, the heading and the planar velocity of the free body (its own frame).
    """
    sensor, obj = mujoco.mjtSensor, mujoco.mjtObj
    for name, kind, objtype, objname in (
        (
            names.SENSOR_LEFT_WHEEL_SPEED,
            sensor.mjSENS_JOINTVEL,
            obj.mjOBJ_JOINT,
            attached.left_joint,
        ),
        (
            names.SENSOR_RIGHT_WHEEL_SPEED,
            sensor.mjSENS_JOINTVEL,
            obj.mjOBJ_JOINT,
            attached.right_joint,
        ),
        (names.SENSOR_CONTROL_POINT, sensor.mjSENS_FRAMEPOS, obj.mjOBJ_SITE, attached.control_site),
        (names.SENSOR_HEADING, sensor.mjSENS_FRAMEXAXIS, obj.mjOBJ_XBODY, attached.root),
        (names.SENSOR_BASE_VELOCITY, sensor.mjSENS_FRAMELINVEL, obj.mjOBJ_XBODY, attached.root),
    ):
        element = spec.add_sensor()
        element.name, element.type, element.objtype, element.objname = name, kind, objtype, objname


def collide_with_robot(geom: mujoco.MjsGeom, robot: RobotConfig) -> None:
    """Give an obstacle geom every collision bit of ``robot``'s geoms (the shipped: as is)."""
    if robot.mjcf is not None:
        geom.contype = geom.conaffinity = layout_of(robot).collision_bits | 1


def robot_ids(model: mujoco.MjModel, robot: RobotConfig) -> dict[str, Any]:
    """The :class:`~patrolnav_mj.mujoco.scene.SceneModel` fields of the attached robot.

    ``robot_geoms``: the collision geoms of the robot's subtree, the one reaching farthest
    from the axle centre first (the clearance is measured from it).
    """
    attached = names_of(layout_of(robot))

    def index(kind: mujoco.mjtObj, name: str) -> int:
        found = mujoco.mj_name2id(model, kind, name)
        if found < 0:
            raise ValueError(f"attached robot: no {kind.name} '{name}'")  # a bug, not input
        return found

    root = index(mujoco.mjtObj.mjOBJ_BODY, attached.root)
    joint = mujoco.mjtObj.mjOBJ_JOINT
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    geoms = []
    for geom in range(model.ngeom):
        body = int(model.geom_bodyid[geom])
        while body not in (0, root):
            body = int(model.body_parentid[body])
        if body == root and (model.geom_contype[geom] or model.geom_conaffinity[geom]):
            geoms.append(geom)
    centre = data.xpos[root, :2].copy()
    reach = [geom_reach(model, data, g, centre) for g in geoms]
    order = sorted(range(len(geoms)), key=lambda k: (-reach[k], k))
    free = index(joint, attached.free_joint)
    return {
        "robot_geoms": tuple(geoms[k] for k in order),
        "clearance_geoms": len(geoms),  # a user's geoms may reach out anywhere: all
        "control_site": index(mujoco.mjtObj.mjOBJ_SITE, attached.control_site),
        "base_body": root,
        "left_actuator": index(mujoco.mjtObj.mjOBJ_ACTUATOR, attached.left_actuator),
        "right_actuator": index(mujoco.mjtObj.mjOBJ_ACTUATOR, attached.right_actuator),
        "left_joint_dof": int(model.jnt_dofadr[index(joint, attached.left_joint)]),
        "right_joint_dof": int(model.jnt_dofadr[index(joint, attached.right_joint)]),
        "free_qpos": int(model.jnt_qposadr[free]),
        "free_dof": int(model.jnt_dofadr[free]),
        "contact_sensor": index(mujoco.mjtObj.mjOBJ_SENSOR, names.CONTACT_SENSOR),
    }
