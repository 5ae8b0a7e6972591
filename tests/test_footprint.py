"""Physical obstacles inside their C-space ellipses, footprint included: proven numerically."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from controllers.algebra.expressions import parse_variables
from controllers.geometry.footprint import enclosing_cspace_ellipse, physical_obstacle
from controllers.geometry.obstacles import Ellipse, ObstacleError
from patrolnav_mj.mujoco import names
from patrolnav_mj.mujoco.controller_setup import set_initial_state
from patrolnav_mj.mujoco.scene import build_scene, ellipse_prism


def _disk_sweep(polygon, radius, count=180):
    """Points of polygon (+) circle(radius): edge samples moved by radius in every direction."""
    edges = []
    for k in range(len(polygon)):
        a, b = polygon[k], polygon[(k + 1) % len(polygon)]
        s = np.linspace(0, 1, 9)[:, None]
        edges.append(a + s * (b - a))
    edge_points = np.vstack(edges)
    angles = np.linspace(0, 2 * np.pi, count, endpoint=False)
    ring = radius * np.stack([np.cos(angles), np.sin(angles)], -1)
    return (edge_points[:, None, :] + ring[None, :, :]).reshape(-1, 2)


@pytest.mark.parametrize("name", ["paper-fig2", "paper-fig3", "paper-fig4"])
def test_prism_grown_by_the_reach_lies_inside_w_with_the_margin(paper_problems, name):
    problem = paper_problems[name]
    robot = problem.scenario.robot
    scene = build_scene(problem)
    model = scene.model
    for cspace, geom in zip(problem.obstacles, scene.obstacle_geoms, strict=True):
        mesh = model.geom_dataid[geom]
        start, count = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        # the compiled mesh (MuJoCo recentres it: add the geom frame back)
        vertices = model.mesh_vert[start : start + count]
        rotation = np.zeros(9)
        mujoco.mju_quat2Mat(rotation, model.geom_quat[geom])
        world = vertices @ rotation.reshape(3, 3).T + model.geom_pos[geom]
        footprint = np.unique(np.round(world[:, :2], 12), axis=0)
        # convex hull order of the footprint polygon
        center = footprint.mean(axis=0)
        order = np.argsort(np.arctan2(*(footprint - center).T[::-1]))
        polygon = footprint[order]
        assert float(np.max(cspace.w(_disk_sweep(polygon, robot.reach)))) < 0
        # with the margin: the prism grown by R + l + margin still lies in W_i
        assert float(np.max(cspace.w(_disk_sweep(polygon, robot.reach + robot.margin - 1e-6)))) < 0


@pytest.mark.parametrize("name", ["paper-fig2", "paper-fig4"])
def test_robot_on_the_cspace_boundary_keeps_the_margin_by_mujoco_distance(paper_problems, name):
    # independent check by MuJoCo's own geometry: put the robot with its controlled point on
    # dW_i, facing every way, and ask mj_geomDistance for the gap to the obstacle geom
    problem = paper_problems[name]
    robot = problem.scenario.robot
    scene = build_scene(problem)
    model, data = scene.model, mujoco.MjData(scene.model)
    set_initial_state(scene, data, problem)
    address = scene.free_qpos
    for cspace, geom in zip(problem.obstacles, scene.obstacle_geoms, strict=True):
        for point in cspace.boundary(48):
            for theta in np.linspace(0, 2 * np.pi, 8, endpoint=False):
                data.qpos[address : address + 2] = point - robot.offset * np.array(
                    [math.cos(theta), math.sin(theta)]
                )
                data.qpos[address + 2] = robot.wheel_radius
                data.qpos[address + 3 : address + 7] = [
                    math.cos(theta / 2),
                    0,
                    0,
                    math.sin(theta / 2),
                ]
                mujoco.mj_kinematics(model, data)
                gap = min(
                    mujoco.mj_geomDistance(model, data, g, geom, 1.0, None)
                    for g in scene.robot_geoms
                )
                assert gap >= robot.margin - 1e-4


def test_enclosing_ellipse_round_trip_and_growth():
    variables = parse_variables("x,y")
    shape = Ellipse.from_axes("crate", (1.0, 2.0), (0.6, 0.3), math.radians(30))
    reach = 0.2
    cspace = enclosing_cspace_ellipse(shape, reach)
    prism = ellipse_prism(shape, 0.1)[:, :2] + np.asarray(shape.center)
    assert float(np.max(cspace.w(_disk_sweep(prism, reach)))) < 0
    a, b, _ = cspace.semi_axes()
    assert a >= 0.6 + reach and b >= 0.3 + reach
    # minimality (of the coaxial family): shrinking a little breaks containment
    smaller = Ellipse.from_axes("s", shape.center, (a - 2e-3, b - 2e-3), math.radians(30))
    boundary = shape.boundary(4096)
    normals = boundary - np.asarray(shape.center)
    grown = np.vstack(
        [boundary + reach * np.stack([np.cos(t), np.sin(t)]) for t in np.linspace(0, 2 * np.pi, 90)]
    )
    assert float(np.max(smaller.w(grown))) > 0
    del variables, normals


def test_too_thin_cspace_obstacle_is_rejected():
    thin = Ellipse.from_axes("thin", (0.0, 0.0), (2.0, 0.15), 0.0)
    with pytest.raises(ObstacleError, match="too thin"):
        physical_obstacle(thin, 0.2)


def test_names_of_obstacle_geoms(paper_problems):
    scene = build_scene(paper_problems["paper-fig4"])
    for cspace, geom in zip(
        paper_problems["paper-fig4"].obstacles, scene.obstacle_geoms, strict=True
    ):
        assert mujoco.mj_id2name(
            scene.model, mujoco.mjtObj.mjOBJ_GEOM, geom
        ) == names.obstacle_geom(cspace.name)
