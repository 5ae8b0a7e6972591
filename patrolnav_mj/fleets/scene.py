"""A fleet's MuJoCo scene: the scenario's scene with one robot per ``[[robots]]`` table.

The scene of the first robot's problem (:func:`patrolnav_mj.mujoco.scene.scene_spec_of`:
floor, obstacles, path markers, cameras) without its robot; then each robot is
``models/robot.xml`` resized to its own sizes (:func:`~patrolnav_mj.mujoco.scene.apply_robot`,
the XML stays the source of truth), its chassis in its own colour
(:data:`ROBOT_COLOURS`), attached with the prefix ``<name>/`` at its start pose. A robot
with a path of its own adds that path's markers. The overview camera frames every path,
obstacle and start. Units: m.
"""

from __future__ import annotations

import importlib.resources
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from controllers.fleet.members import Fleet
from controllers.scenario.resolved import ResolvedScenario
from patrolnav_mj.mujoco import names
from patrolnav_mj.mujoco.scene import (
    PATH_MARKER_HALF_SIZE,
    PATH_MARKER_HEIGHT,
    SceneModel,
    _add_mesh_geom,
    _path_markers,
    apply_robot,
    build_scene,
    frame_overview,
    marker_boxes,
    scene_bounds,
    scene_spec_of,
)

ROBOT_COLOURS = (
    (0.16, 0.38, 0.71, 1.0),
    (0.85, 0.33, 0.10, 1.0),
    (0.20, 0.63, 0.17, 1.0),
    (0.58, 0.40, 0.74, 1.0),
    (0.90, 0.67, 0.00, 1.0),
    (0.09, 0.75, 0.81, 1.0),
    (0.89, 0.47, 0.76, 1.0),
    (0.55, 0.34, 0.29, 1.0),
    (0.50, 0.50, 0.50, 1.0),
    (0.74, 0.74, 0.13, 1.0),
)
"""The robots' chassis colours, in order (the eleventh robot takes the first again)."""


def shipped_robot_spec() -> mujoco.MjSpec:
    """The shipped robot alone (``models/robot.xml``) as an editable spec."""
    folder = importlib.resources.files("patrolnav_mj.models")
    with importlib.resources.as_file(folder / names.ROBOT_FILE) as path:
        return mujoco.MjSpec.from_file(str(path))


def robot_colour(index: int) -> tuple[float, float, float, float]:
    """Robot ``index``'s colour (rgba)."""
    return ROBOT_COLOURS[index % len(ROBOT_COLOURS)]


@dataclass(frozen=True)
class FleetRobotIds:
    """One robot's ids in the compiled fleet model."""

    name: str
    base_body: int
    control_site: int
    left_actuator: int
    right_actuator: int
    left_joint_dof: int
    right_joint_dof: int
    free_qpos: int
    geoms: tuple[int, ...]


@dataclass(frozen=True)
class FleetScene:
    """The compiled fleet model and what the rollout reads of it."""

    model: mujoco.MjModel
    robots: tuple[FleetRobotIds, ...]
    obstacle_geoms: tuple[int, ...]
    single: SceneModel | None = None
    """A fleet of one: the single robot's scene (its start pose is set by ``set_initial_state``)."""

    def owners(self) -> np.ndarray:
        """``(ngeom,)``: per geom its robot's index, ``-2`` for an obstacle, ``-1`` otherwise."""
        from patrolnav_mj.mujoco.c_step import OBSTACLE_OWNER

        table = np.full(self.model.ngeom, -1, dtype=np.intc)
        for index, robot in enumerate(self.robots):
            table[list(robot.geoms)] = index
        table[list(self.obstacle_geoms)] = OBSTACLE_OWNER
        return table


def prefix(name: str) -> str:
    """The element prefix of robot ``name``."""
    return f"{name}/"


def fleet_spec(fleet: Fleet, *, visuals: bool = True) -> mujoco.MjSpec:
    """The fleet's ``MjSpec`` (module docstring), not compiled."""
    base = fleet.members[0].problem
    spec, _ = scene_spec_of(base, visuals=visuals)
    for actuator in (names.LEFT_MOTOR, names.RIGHT_MOTOR):
        spec.delete(spec.actuator(actuator))
    for sensor in list(spec.sensors):
        spec.delete(sensor)
    spec.delete(spec.body(names.BASE_BODY))
    seen = {_path_key(base)}
    for index, member in enumerate(fleet.members):
        child = shipped_robot_spec()
        robot = member.problem.scenario.robot
        apply_robot(child, robot)
        colour = list(robot_colour(index))
        for geom in (names.CHASSIS_GEOM, names.CHASSIS_VISUAL):
            child.geom(geom).rgba = colour
        body = child.body(names.BASE_BODY)
        theta = member.problem.start_heading
        x, y = member.problem.start_point
        body.pos = [x - robot.offset * math.cos(theta), y - robot.offset * math.sin(theta),
                    robot.wheel_radius]  # fmt: skip
        body.quat = [math.cos(theta / 2), 0.0, 0.0, math.sin(theta / 2)]
        spec.worldbody.add_frame().attach_body(body, prefix(member.name), "")
        key = _path_key(member.problem)
        if visuals and key not in seen:
            seen.add(key)
            markers = _path_markers(member.problem)
            if len(markers):
                vertices, faces = marker_boxes(markers, PATH_MARKER_HALF_SIZE, PATH_MARKER_HEIGHT)
                _add_mesh_geom(
                    spec.worldbody,
                    spec,
                    f"{names.PATH_MARKER_GEOM}_{member.name}",
                    vertices,
                    faces=faces,
                    position=(0.0, 0.0, 0.0),
                    rgba=(colour[0], colour[1], colour[2], 1.0),
                    collides=False,
                )
    if visuals:
        frame_overview(spec, fleet_bounds(fleet))
    return spec


def _path_key(problem: ResolvedScenario) -> str:
    return repr(problem.scenario.path)


def fleet_bounds(fleet: Fleet) -> tuple[float, float, float, float]:
    """``(xmin, xmax, ymin, ymax)`` (m) around every robot's path, the obstacles and starts."""
    boxes = np.array([scene_bounds(m.problem) for m in fleet.members])
    return (
        float(boxes[:, 0].min()),
        float(boxes[:, 1].max()),
        float(boxes[:, 2].min()),
        float(boxes[:, 3].max()),
    )


def build_fleet_scene(fleet: Fleet, *, visuals: bool = True) -> FleetScene:
    """Compile the fleet's model and gather each robot's ids.

    A fleet of one is the single robot's scene itself (:func:`build_scene`, its names
    unprefixed): one robot through the fleet code is today's single-robot run, bit for bit.
    """
    if fleet.size == 1:
        return _single(build_scene(fleet.members[0].problem, visuals=visuals), fleet)
    model = fleet_spec(fleet, visuals=visuals).compile()

    def index(kind: mujoco.mjtObj, name: str) -> int:
        found = mujoco.mj_name2id(model, kind, name)
        if found < 0:
            raise RuntimeError(f"fleet scene: no {kind.name} {name!r}")  # a bug, not input
        return found

    obj = mujoco.mjtObj
    robots = []
    for member in fleet.members:
        p = prefix(member.name)
        joint = index(obj.mjOBJ_JOINT, p + names.BASE_JOINT)
        robots.append(
            FleetRobotIds(
                name=member.name,
                base_body=index(obj.mjOBJ_BODY, p + names.BASE_BODY),
                control_site=index(obj.mjOBJ_SITE, p + names.CONTROL_SITE),
                left_actuator=index(obj.mjOBJ_ACTUATOR, p + names.LEFT_MOTOR),
                right_actuator=index(obj.mjOBJ_ACTUATOR, p + names.RIGHT_MOTOR),
                left_joint_dof=int(
                    model.jnt_dofadr[index(obj.mjOBJ_JOINT, p + names.LEFT_WHEEL_JOINT)]
                ),
                right_joint_dof=int(
                    model.jnt_dofadr[index(obj.mjOBJ_JOINT, p + names.RIGHT_WHEEL_JOINT)]
                ),
                free_qpos=int(model.jnt_qposadr[joint]),
                geoms=tuple(index(obj.mjOBJ_GEOM, p + g) for g in names.ROBOT_GEOMS),
            )
        )
    obstacles = tuple(
        index(obj.mjOBJ_GEOM, names.obstacle_geom(w.name))
        for w in fleet.members[0].problem.obstacles
    )
    return FleetScene(model, tuple(robots), obstacles)


def _single(scene: SceneModel, fleet: Fleet) -> FleetScene:
    """The fleet scene of a single robot's :class:`SceneModel`."""
    model = scene.model
    robot = FleetRobotIds(
        name=fleet.members[0].name,
        base_body=scene.base_body,
        control_site=scene.control_site,
        left_actuator=scene.left_actuator,
        right_actuator=scene.right_actuator,
        left_joint_dof=scene.left_joint_dof,
        right_joint_dof=scene.right_joint_dof,
        free_qpos=scene.free_qpos,
        geoms=tuple(scene.robot_geoms),
    )
    return FleetScene(model, (robot,), tuple(scene.obstacle_geoms), single=scene)
