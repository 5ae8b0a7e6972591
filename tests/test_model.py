"""The MJCF models, menagerie-style: compile, step under random commands, names, cameras."""

from __future__ import annotations

import importlib.resources

import mujoco
import numpy as np
import pytest

from controllers.geometry.footprint import robot_fits_footprint
from patrolnav_mj.mujoco import names
from patrolnav_mj.mujoco.scene import build_scene, scene_spec

NAMED_TYPES = [
    (mujoco.mjtObj.mjOBJ_BODY, "nbody", 1),  # body 0 is the world
    (mujoco.mjtObj.mjOBJ_JOINT, "njnt", 0),
    (mujoco.mjtObj.mjOBJ_GEOM, "ngeom", 0),
    (mujoco.mjtObj.mjOBJ_SITE, "nsite", 0),
    (mujoco.mjtObj.mjOBJ_CAMERA, "ncam", 0),
    (mujoco.mjtObj.mjOBJ_LIGHT, "nlight", 0),
    (mujoco.mjtObj.mjOBJ_ACTUATOR, "nu", 0),
    (mujoco.mjtObj.mjOBJ_SENSOR, "nsensor", 0),
    (mujoco.mjtObj.mjOBJ_MESH, "nmesh", 0),
    (mujoco.mjtObj.mjOBJ_MATERIAL, "nmat", 0),
    (mujoco.mjtObj.mjOBJ_TEXTURE, "ntex", 0),
]


def _models(paper_problems):
    yield "scene.xml", scene_spec().compile()
    for name, problem in paper_problems.items():
        yield name, build_scene(problem).model


def test_every_scene_steps_one_second_of_random_commands_without_warnings(paper_problems):
    rng = np.random.default_rng(0)
    for label, model in _models(paper_problems):
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        low, high = model.actuator_ctrlrange.T
        for _ in range(round(1.0 / model.opt.timestep)):
            data.ctrl[:] = rng.uniform(low, high)
            mujoco.mj_step(model, data)
        assert all(w.number == 0 for w in data.warning), label
        assert np.all(np.isfinite(data.qpos)), label


def test_every_element_is_named(paper_problems):
    for label, model in _models(paper_problems):
        for kind, count_name, first in NAMED_TYPES:
            for index in range(first, getattr(model, count_name)):
                name = mujoco.mj_id2name(model, kind, index)
                assert name, f"{label}: unnamed {kind.name} #{index}"


def test_cameras_and_menagerie_conventions():
    model = scene_spec().compile()
    cameras = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i) for i in range(model.ncam)]
    assert len(cameras) >= 2 and set(names.CAMERAS) <= set(cameras)
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert model.opt.timestep == 0.002
    caster = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, names.REAR_CASTER_GEOM)
    assert model.geom_condim[caster] == 1 and model.geom_friction[caster][0] == 0
    folder = importlib.resources.files("patrolnav_mj.models")
    robot_text = (folder / names.ROBOT_FILE).read_text()
    scene_text = (folder / names.SCENE_FILE).read_text()
    assert '<compiler angle="radian" autolimits="true"/>' in robot_text
    assert f'<include file="{names.ROBOT_FILE}"/>' in scene_text
    assert "<worldbody>" in robot_text and 'name="floor"' not in robot_text  # robot only


def test_robot_file_matches_the_default_robot_config():
    from controllers.scenario.config import RobotConfig

    robot = RobotConfig()
    model = scene_spec().compile()
    geom = lambda n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n)  # noqa: E731
    assert model.geom_size[geom(names.LEFT_WHEEL_GEOM)][0] == robot.wheel_radius
    assert model.geom_size[geom(names.CHASSIS_GEOM)][0] == robot.footprint_radius
    left = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, names.LEFT_WHEEL_BODY)
    assert model.body_pos[left][1] * 2 == pytest.approx(robot.track_width)
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, names.CONTROL_SITE)
    assert model.site_pos[site][0] == robot.offset
    assert tuple(model.actuator_ctrlrange[0]) == (-robot.max_wheel_speed, robot.max_wheel_speed)
    assert robot_fits_footprint(robot)


def _surface_points(model, data, geom):
    """Points on the surface of a sphere, ellipsoid or cylinder geom, world frame."""
    size = model.geom_size[geom]
    u = np.linspace(0, 2 * np.pi, 73)
    kind = mujoco.mjtGeom(int(model.geom_type[geom]))
    if kind in (mujoco.mjtGeom.mjGEOM_SPHERE, mujoco.mjtGeom.mjGEOM_ELLIPSOID):
        radii = size if kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID else size[[0, 0, 0]]
        v = np.linspace(0, np.pi, 37)
        uu, vv = np.meshgrid(u, v)
        sphere = np.stack([np.cos(uu) * np.sin(vv), np.sin(uu) * np.sin(vv), np.cos(vv)], -1)
        local = sphere * radii
    else:
        assert kind == mujoco.mjtGeom.mjGEOM_CYLINDER
        uu, hh = np.meshgrid(u, np.linspace(-size[1], size[1], 9))
        local = np.stack([size[0] * np.cos(uu), size[0] * np.sin(uu), hh], -1)
    local = local.reshape(-1, 3)
    return data.geom_xpos[geom] + local @ data.geom_xmat[geom].reshape(3, 3).T


def test_robot_geoms_lie_within_the_footprint_radius(paper_problems):
    # every collision geom of the robot within R of the axle centre, in the plane
    scene = build_scene(paper_problems["paper-fig1"])
    model, data = scene.model, mujoco.MjData(scene.model)
    mujoco.mj_forward(model, data)
    axle = data.site_xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, names.AXLE_SITE)][:2]
    radius = paper_problems["paper-fig1"].scenario.robot.footprint_radius
    for geom in scene.robot_geoms:
        points = _surface_points(model, data, geom)
        farthest = np.max(np.linalg.norm(points[:, :2] - axle, axis=1))
        assert farthest <= radius + 1e-9, mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, geom)


def test_path_markers_and_cspace_outlines_have_no_contacts(paper_problems):
    scene = build_scene(paper_problems["paper-fig4"])
    model = scene.model
    visual = [
        g
        for g in range(model.ngeom)
        if (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or "").startswith(
            (names.PATH_MARKER_PREFIX, names.CSPACE_GEOM_PREFIX)
        )
    ]
    assert len(visual) == 1 + len(paper_problems["paper-fig4"].obstacles)  # one marker mesh
    assert all(model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0 for g in visual)


def test_the_mjcf_is_the_source_of_truth_for_the_robot():
    """RobotConfig's defaults and the footprint constants are the XML's own values."""
    import dataclasses

    from controllers.geometry import footprint
    from controllers.scenario.config import RobotConfig
    from patrolnav_mj.mujoco.scene import apply_robot, shipped_robot

    shipped = shipped_robot(scene_spec())
    defaults = RobotConfig()
    for key in ("wheel_radius", "track_width", "footprint_radius", "offset", "max_wheel_speed"):
        assert getattr(defaults, key) == pytest.approx(getattr(shipped, key), abs=1e-12), key
    assert pytest.approx(shipped.wheel_half_width, abs=1e-12) == footprint.WHEEL_HALF_WIDTH
    assert pytest.approx(shipped.caster_radius, abs=1e-12) == footprint.CASTER_RADIUS
    assert pytest.approx(shipped.caster_fraction, abs=1e-12) == footprint.CASTER_FRACTION
    # the default robot simulates the XML as written: apply_robot changes nothing
    untouched = scene_spec()
    apply_robot(untouched, defaults)
    assert untouched.to_xml() == scene_spec().to_xml()
    # negative control: a scenario size is applied, and only what depends on it moves
    wider = scene_spec()
    apply_robot(wider, dataclasses.replace(defaults, track_width=0.3))
    assert wider.body(names.LEFT_WHEEL_BODY).pos[1] == pytest.approx(0.15)
    assert wider.to_xml() != scene_spec().to_xml()
    assert list(wider.geom(names.FRONT_CASTER_GEOM).pos) == list(
        scene_spec().geom(names.FRONT_CASTER_GEOM).pos
    )
