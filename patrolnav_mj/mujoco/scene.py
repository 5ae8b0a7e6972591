"""Build the MuJoCo model of a scenario: the robot scene plus obstacles, outlines and path markers.

The shipped ``scene.xml`` (which includes ``robot.xml``) is loaded with
:class:`mujoco.MjSpec`; the code then

* sizes the robot to the scenario's ``[robot]`` section, changing only the sizes
  that differ from ``robot.xml`` (the XML is the source of truth: :func:`apply_robot`),
  or swaps in the user's ``[robot] mjcf`` robot (:mod:`patrolnav_mj.robots.in_scene`);
* adds per ``W_i`` a prism over a polygon inscribed in the physical ellipse
  (:func:`controllers.geometry.footprint.physical_obstacle`: ``prism (+) disk(R + l)
  subset W_i`` with the margin to spare; a moving one in its own mocap body,
  :mod:`patrolnav_mj.mujoco.moving_scene`), visual-only geoms (a floor disc per ``W_i``,
  the path's dots) and the overview camera.

Units: metres (1 path unit = 1 m), seconds, radians.
"""

from __future__ import annotations

import importlib.resources
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from controllers.geometry.obstacles import Ellipse
from controllers.scenario.config import RobotConfig
from controllers.scenario.resolved import ResolvedScenario
from patrolnav_mj.mujoco import names
from patrolnav_mj.mujoco.moving_scene import obstacle_body
from patrolnav_mj.robots import in_scene

OBSTACLE_HEIGHT = 0.4
"""Height of the obstacle prisms (m)."""

OBSTACLE_POLYGON = 96
"""Vertices of the inscribed polygon of each obstacle's cross-section."""

PATH_MARKER_SPACING = 0.08
"""Distance between path marker dots (m)."""

MAX_PATH_MARKERS = 400
PATH_MARKER_HALF_SIZE = 0.015
PATH_MARKER_HEIGHT = 0.002
PATH_MARKER_LIFT = 0.001


@dataclass(frozen=True)
class SceneModel:
    """A compiled scenario scene and the ids the rollout needs.

    Attributes:
      model: the compiled ``MjModel``.
      robot_geoms: ids of the robot's collision geoms.
      obstacle_geoms: ids of the physical obstacle geoms, in scenario order.
      physical: the physical ellipses (the prisms are inscribed in them).
      cspace: the C-space ellipses ``W_i``.
      control_site: id of the controlled point's site.
      base_body: id of the robot base.
      contact_sensor: id of the robot-obstacle contact sensor.
      clearance_geoms: how many of ``robot_geoms`` the clearance is measured from: 1
        (the shipped chassis), or all of a user's robot (``contacts.clearance``).
    """

    model: mujoco.MjModel
    robot_geoms: tuple[int, ...]
    obstacle_geoms: tuple[int, ...]
    physical: tuple[Ellipse, ...]
    cspace: tuple[Ellipse, ...]
    control_site: int
    base_body: int
    left_actuator: int
    right_actuator: int
    left_joint_dof: int
    right_joint_dof: int
    free_qpos: int
    free_dof: int
    contact_sensor: int
    clearance_geoms: int = 1


def scene_spec() -> mujoco.MjSpec:
    """The shipped scene (robot included) as an editable spec."""
    folder = importlib.resources.files("patrolnav_mj.models")
    with importlib.resources.as_file(folder / names.SCENE_FILE) as path:
        return mujoco.MjSpec.from_file(str(path))


@dataclass(frozen=True)
class ShippedRobot:
    """The robot as ``models/robot.xml`` defines it: the source of truth for its shape.

    Attributes (m, rad/s): the five :class:`RobotConfig` sizes the XML fixes, and the
    shape constants the resizing keeps (chassis half height, wheel half width, caster
    radius, caster position as a fraction of the footprint, front caster lift,
    height of the controlled point).
    """

    wheel_radius: float
    track_width: float
    footprint_radius: float
    offset: float
    max_wheel_speed: float
    chassis_half_height: float
    wheel_half_width: float
    caster_radius: float
    caster_fraction: float
    front_caster_lift: float
    control_site_height: float

    def sizes_of(self, robot: RobotConfig) -> dict[str, bool]:
        """Which of the five sizes ``robot`` changes from the XML's."""
        keys = ("wheel_radius", "track_width", "footprint_radius", "offset", "max_wheel_speed")
        return {key: getattr(robot, key) != getattr(self, key) for key in keys}


def shipped_robot(spec: mujoco.MjSpec) -> ShippedRobot:
    """Read the robot's sizes and shape constants from an unmodified scene spec."""
    wheel = spec.geom(names.LEFT_WHEEL_GEOM)
    chassis = spec.geom(names.CHASSIS_GEOM)
    front = spec.geom(names.FRONT_CASTER_GEOM)
    radius = float(wheel.size[0])
    caster_radius = float(front.size[0])
    return ShippedRobot(
        wheel_radius=radius,
        track_width=2.0 * float(spec.body(names.LEFT_WHEEL_BODY).pos[1]),
        footprint_radius=float(chassis.size[0]),
        offset=float(spec.site(names.CONTROL_SITE).pos[0]),
        max_wheel_speed=float(spec.actuator(names.LEFT_MOTOR).ctrlrange[1]),
        chassis_half_height=float(chassis.size[1]),
        wheel_half_width=float(wheel.size[1]),
        caster_radius=caster_radius,
        caster_fraction=float(front.pos[0]) / float(chassis.size[0]),
        front_caster_lift=float(front.pos[2]) - (caster_radius - radius),
        control_site_height=float(spec.site(names.CONTROL_SITE).pos[2]),
    )


def apply_robot(spec: mujoco.MjSpec, robot: RobotConfig) -> None:
    """Resize the robot of ``spec`` to ``robot`` (in place), changing only what differs.

    ``models/robot.xml`` is the source of truth: a scenario that keeps the XML's
    sizes simulates the XML as written (nothing is rewritten); each size the
    scenario changes moves only the elements that depend on it, keeping the XML's
    shape constants (:class:`ShippedRobot`).
    """
    shipped = shipped_robot(spec)
    changed = shipped.sizes_of(robot)
    r = robot.wheel_radius
    if changed["wheel_radius"]:
        spec.body(names.BASE_BODY).pos = [0.0, 0.0, r]
        for geom in (names.LEFT_WHEEL_GEOM, names.RIGHT_WHEEL_GEOM):
            spec.geom(geom).size = [r, shipped.wheel_half_width, r]  # ellipsoid tyre
        for geom in (names.LEFT_WHEEL_VISUAL, names.RIGHT_WHEEL_VISUAL):
            spec.geom(geom).size = [r, shipped.wheel_half_width, 0.0]
    if changed["track_width"]:
        half_track = robot.track_width / 2
        spec.body(names.LEFT_WHEEL_BODY).pos = [0.0, half_track, 0.0]
        spec.body(names.RIGHT_WHEEL_BODY).pos = [0.0, -half_track, 0.0]
    if changed["footprint_radius"]:
        size = [robot.footprint_radius, shipped.chassis_half_height, 0.0]
        spec.geom(names.CHASSIS_GEOM).size = size
        spec.geom(names.CHASSIS_VISUAL).size = size
    if changed["footprint_radius"] or changed["wheel_radius"]:
        caster_x = shipped.caster_fraction * robot.footprint_radius
        bottom = shipped.caster_radius - r  # the caster's centre height in the base frame
        spec.geom(names.FRONT_CASTER_GEOM).pos = [
            caster_x,
            0.0,
            bottom + shipped.front_caster_lift,
        ]
        spec.geom(names.REAR_CASTER_GEOM).pos = [-caster_x, 0.0, bottom]
    if changed["offset"]:
        spec.site(names.CONTROL_SITE).pos = [robot.offset, 0.0, shipped.control_site_height]
    if changed["max_wheel_speed"]:
        for motor in (names.LEFT_MOTOR, names.RIGHT_MOTOR):
            spec.actuator(motor).ctrlrange = [-robot.max_wheel_speed, robot.max_wheel_speed]


def ellipse_prism(ellipse: Ellipse, height: float, count: int = OBSTACLE_POLYGON) -> np.ndarray:
    """Vertices ``(2 count, 3)`` of a prism over a polygon inscribed in ``ellipse`` (local)."""
    a, b, angle = ellipse.semi_axes()
    t = np.linspace(0.0, 2 * np.pi, count, endpoint=False)
    c, s = math.cos(angle), math.sin(angle)
    local = np.stack([a * np.cos(t), b * np.sin(t)], axis=-1) @ np.array([[c, s], [-s, c]])
    bottom = np.column_stack([local, np.zeros(count)])
    top = np.column_stack([local, np.full(count, height)])
    return np.vstack([bottom, top])


def _path_markers(problem: ResolvedScenario) -> np.ndarray:
    """Points of ``V`` at least ``PATH_MARKER_SPACING`` apart, ``(M, 2)``."""
    from patrolnav_mj.scenarios.validation import path_samples

    kept = np.empty((0, 2))
    for point in path_samples(problem):
        if len(kept) >= MAX_PATH_MARKERS:
            break
        if len(kept) == 0 or np.min(np.linalg.norm(kept - point, axis=1)) >= PATH_MARKER_SPACING:
            kept = np.vstack([kept, point])
    return kept


def marker_boxes(
    points: np.ndarray, half_size: float, height: float
) -> tuple[np.ndarray, np.ndarray]:
    """One mesh of flat boxes at ``points`` ``(M, 2)``: vertices ``(8M, 3)``, faces ``(12M, 3)``.

    A single geom draws in one call: on a software rasteriser each geom has a
    fixed cost, so a path of hundreds of separate dots would dominate a frame.
    """
    corners = np.array(
        [[sx, sy, sz] for sz in (0.0, 1.0) for sy in (-1.0, 1.0) for sx in (-1.0, 1.0)]
    )
    corners[:, :2] *= half_size
    corners[:, 2] *= height
    box_faces = np.array(
        [
            [0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6],  # bottom, top
            [0, 1, 4], [1, 5, 4], [2, 6, 3], [3, 6, 7],  # -y, +y
            [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5],  # -x, +x
        ]
    )  # fmt: skip
    vertices = np.concatenate([corners + np.array([p[0], p[1], PATH_MARKER_LIFT]) for p in points])
    faces = np.concatenate([box_faces + 8 * k for k in range(len(points))])
    return vertices, faces


def _add_mesh_geom(
    body: mujoco.MjsBody,
    spec: mujoco.MjSpec,
    name: str,
    vertices: np.ndarray,
    *,
    position: tuple[float, float, float],
    rgba: tuple[float, float, float, float],
    collides: bool,
    faces: np.ndarray | None = None,
) -> None:
    """A mesh geom (and its mesh, named ``<name>_mesh``) in ``body``.

    ``collides=False`` makes it visual-only: no contacts, no mass, geom group 1.
    """
    mesh = spec.add_mesh()
    mesh.name = f"{name}_mesh"
    mesh.uservert = np.asarray(vertices).ravel().tolist()
    if faces is not None:
        mesh.userface = np.asarray(faces).ravel().tolist()
    geom = body.add_geom()
    geom.name = name
    geom.type = mujoco.mjtGeom.mjGEOM_MESH
    geom.meshname = mesh.name
    geom.pos = list(position)
    geom.rgba = list(rgba)
    if collides:
        geom.contype, geom.conaffinity, geom.condim = 1, 1, 3
    else:
        geom.contype, geom.conaffinity, geom.group, geom.density = 0, 0, 1, 0


def build_scene(problem: ResolvedScenario, *, visuals: bool = True) -> SceneModel:
    """Compile the scenario's MuJoCo model (``visuals=False``: the physics only, sweeps)."""
    spec, physical = scene_spec_of(problem, visuals=visuals)
    return _scene_model(spec.compile(), problem, physical)


def scene_xml(problem: ResolvedScenario) -> str:
    """The scenario's complete MJCF: robot, obstacles, markers, cameras, self-contained.

    ``mujoco.MjModel.from_xml_string`` of it gives the model that :func:`build_scene`
    compiles (the same dynamics; tested over the first steps of a rollout).
    """
    spec, _ = scene_spec_of(problem)
    spec.compile()
    return spec.to_xml()


def scene_spec_of(
    problem: ResolvedScenario, *, visuals: bool = True
) -> tuple[mujoco.MjSpec, tuple]:
    """The ``MjSpec`` of a resolved scenario (not compiled) and its physical obstacles.

    ``visuals=False`` leaves out what only a person sees (see :func:`build_scene`).
    """
    robot = problem.scenario.robot
    spec = scene_spec()
    if not visuals:
        for texture in list(spec.textures):
            spec.delete(texture)
        for material in spec.materials:
            material.textures = [""] * len(material.textures)
    if robot.mjcf is None:
        apply_robot(spec, robot)
    else:
        in_scene.swap_robot(spec, robot)  # [robot] mjcf: the user's robot (docs/robots.md)
    physical = problem.physical_obstacles
    obstacles_body = spec.body(names.OBSTACLES_BODY)
    for index, (cspace, shape) in enumerate(zip(problem.obstacles, physical, strict=True)):
        body, moving = obstacle_body(spec, problem, index, obstacles_body)  # mocap if moving
        x, y = (0.0, 0.0) if moving else shape.center  # a mocap body sits at the centre
        _add_mesh_geom(
            body,
            spec,
            names.obstacle_geom(cspace.name),
            ellipse_prism(shape, OBSTACLE_HEIGHT),
            position=(x, y, 0.0),
            rgba=(0.82, 0.42, 0.32, 1.0),
            collides=True,
        )
        in_scene.collide_with_robot(spec.geom(names.obstacle_geom(cspace.name)), robot)
        if not visuals:
            continue
        _add_mesh_geom(
            body if moving else spec.worldbody,
            spec,
            names.cspace_geom(cspace.name),
            ellipse_prism(cspace, 0.004, 64),
            position=(*((0.0, 0.0) if moving else cspace.center), 0.001),
            rgba=(0.95, 0.55, 0.3, 0.35),
            collides=False,
        )
    if not visuals:
        return spec, physical
    markers = _path_markers(problem)
    if len(markers):
        vertices, faces = marker_boxes(markers, PATH_MARKER_HALF_SIZE, PATH_MARKER_HEIGHT)
        _add_mesh_geom(
            spec.worldbody,
            spec,
            names.PATH_MARKER_GEOM,
            vertices,
            faces=faces,
            position=(0.0, 0.0, 0.0),
            rgba=(0.1, 0.1, 0.1, 1.0),
            collides=False,
        )
    _place_overview(spec, problem)
    return spec, physical


def _scene_model(model: mujoco.MjModel, problem: ResolvedScenario, physical: tuple) -> SceneModel:
    def index(kind: mujoco.mjtObj, name: str) -> int:
        return mujoco.mj_name2id(model, kind, name)

    joint, geom = mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_GEOM
    obstacles = tuple(index(geom, names.obstacle_geom(w.name)) for w in problem.obstacles)
    if problem.scenario.robot.mjcf is not None:  # the user's robot (patrolnav_mj.robots)
        ids = in_scene.robot_ids(model, problem.scenario.robot)
        cspace = problem.obstacles
        return SceneModel(model, obstacle_geoms=obstacles, physical=physical, cspace=cspace, **ids)
    return SceneModel(
        model=model,
        robot_geoms=tuple(index(geom, n) for n in names.ROBOT_GEOMS),
        obstacle_geoms=obstacles,
        physical=physical,
        cspace=problem.obstacles,
        control_site=index(mujoco.mjtObj.mjOBJ_SITE, names.CONTROL_SITE),
        base_body=index(mujoco.mjtObj.mjOBJ_BODY, names.BASE_BODY),
        left_actuator=index(mujoco.mjtObj.mjOBJ_ACTUATOR, names.LEFT_MOTOR),
        right_actuator=index(mujoco.mjtObj.mjOBJ_ACTUATOR, names.RIGHT_MOTOR),
        left_joint_dof=int(model.jnt_dofadr[index(joint, names.LEFT_WHEEL_JOINT)]),
        right_joint_dof=int(model.jnt_dofadr[index(joint, names.RIGHT_WHEEL_JOINT)]),
        free_qpos=int(model.jnt_qposadr[index(joint, names.BASE_JOINT)]),
        free_dof=int(model.jnt_dofadr[index(joint, names.BASE_JOINT)]),
        contact_sensor=index(mujoco.mjtObj.mjOBJ_SENSOR, names.CONTACT_SENSOR),
    )


def scene_bounds(problem: ResolvedScenario) -> tuple[float, float, float, float]:
    """``(xmin, xmax, ymin, ymax)`` (m) around the path, the obstacles and the start.

    The path is its certified samples (:func:`patrolnav_mj.scenarios.validation.path_samples`),
    each obstacle its C-space ellipse ``W_i`` (which holds the physical prism), the start
    the controlled point grown by the robot's reach ``R + l``.
    """
    from patrolnav_mj.scenarios.validation import path_samples

    reach = problem.scenario.robot.reach
    start = np.asarray(problem.start_point, dtype=float)
    points = [path_samples(problem), start + reach * np.array([[-1, -1], [1, 1]])]
    points += [w.boundary(64) for w in problem.obstacles]
    stacked = np.vstack(points)
    low, high = stacked.min(axis=0), stacked.max(axis=0)
    return float(low[0]), float(high[0]), float(low[1]), float(high[1])


def _place_overview(spec: mujoco.MjSpec, problem: ResolvedScenario) -> None:
    """Put the overview camera where it frames the path, the obstacles and the start.

    The camera looks down, tilted towards +y (:func:`render_settings.overview_rotation`),
    at the smallest distance that holds the content of :func:`scene_bounds` (the box's
    corners on the floor and at the obstacles' height) in a 4:3 image with a 5 % margin
    (:func:`render_settings.fit_camera`). Videos re-fit it to the recorded trajectory and
    their own size (:mod:`patrolnav_mj.video.framing`).
    """
    frame_overview(spec, scene_bounds(problem))


def frame_overview(spec: mujoco.MjSpec, bounds: tuple[float, float, float, float]) -> None:
    """The overview camera on ``bounds`` ``(xmin, xmax, ymin, ymax)`` (m): ``_place_overview``."""
    from patrolnav_mj.scenarios.render_settings import (
        OVERVIEW_FOVY_DEG,
        Window,
        fit_camera,
        overview_rotation,
    )

    x0, x1, y0, y1 = bounds
    corners = np.array(
        [[x, y, z] for x in (x0, x1) for y in (y0, y1) for z in (0.0, OBSTACLE_HEIGHT)]
    )
    rotation = overview_rotation()
    window = Window(0.05, 0.95, 0.05, 0.95)
    position = fit_camera(corners, rotation, OVERVIEW_FOVY_DEG, 4 / 3, window)
    camera = spec.camera(names.OVERVIEW_CAMERA)
    camera.pos = position.tolist()
    camera.fovy = OVERVIEW_FOVY_DEG
    camera.alt.type = mujoco.mjtOrientation.mjORIENTATION_XYAXES
    camera.alt.xyaxes = [*rotation[:, 0], *rotation[:, 1]]
