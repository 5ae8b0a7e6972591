"""Names of the MJCF elements the code refers to: the one place they are spelled out."""

from __future__ import annotations

ROBOT_FILE = "robot.xml"
SCENE_FILE = "scene.xml"

# robot.xml
BASE_BODY = "base"
BASE_JOINT = "base_free"
CHASSIS_GEOM = "chassis"
CHASSIS_VISUAL = "chassis_visual"
LEFT_WHEEL_BODY = "left_wheel"
RIGHT_WHEEL_BODY = "right_wheel"
LEFT_WHEEL_JOINT = "left_wheel_hinge"
RIGHT_WHEEL_JOINT = "right_wheel_hinge"
LEFT_WHEEL_GEOM = "left_wheel_tyre"
RIGHT_WHEEL_GEOM = "right_wheel_tyre"
LEFT_WHEEL_VISUAL = "left_wheel_visual"
RIGHT_WHEEL_VISUAL = "right_wheel_visual"
FRONT_CASTER_GEOM = "front_caster"
REAR_CASTER_GEOM = "rear_caster"
LEFT_MOTOR = "left_motor"
RIGHT_MOTOR = "right_motor"
AXLE_SITE = "axle_center"
CONTROL_SITE = "control_point"
ROBOT_GEOMS = (CHASSIS_GEOM, LEFT_WHEEL_GEOM, RIGHT_WHEEL_GEOM, FRONT_CASTER_GEOM, REAR_CASTER_GEOM)
"""Every collision geom of the robot (a robot-obstacle contact involves one of them)."""

SENSOR_LEFT_WHEEL_SPEED = "left_wheel_speed"
SENSOR_RIGHT_WHEEL_SPEED = "right_wheel_speed"
SENSOR_CONTROL_POINT = "control_point_pos"
SENSOR_HEADING = "base_heading"
SENSOR_BASE_VELOCITY = "base_velocity"
"""The robot sensors, read by name by :class:`patrolnav_mj.mujoco.env.PatrolPhysics`."""

# scene.xml
OVERVIEW_CAMERA = "overview"
CHASE_CAMERA = "chase"
FOLLOW_CAMERA = "follow"
CAMERAS = (OVERVIEW_CAMERA, CHASE_CAMERA, FOLLOW_CAMERA)

OBSTACLES_BODY = "obstacles"
CONTACT_SENSOR = "robot_obstacle_contacts"

# added in code (patrolnav_mj.mujoco.scene)
OBSTACLE_GEOM_PREFIX = "obstacle_"
CSPACE_GEOM_PREFIX = "cspace_"
PATH_MARKER_PREFIX = "path_marker"
PATH_MARKER_GEOM = "path_markers"


def obstacle_geom(name: str) -> str:
    """The physical obstacle geom of the scenario obstacle ``name``."""
    return f"{OBSTACLE_GEOM_PREFIX}{name}"


def cspace_geom(name: str) -> str:
    """The visual-only C-space outline geom of obstacle ``name``."""
    return f"{CSPACE_GEOM_PREFIX}{name}"
