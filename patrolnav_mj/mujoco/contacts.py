"""Robot-obstacle contacts and clearance, read from MuJoCo (one definition for all callers).

The rollout (:mod:`.rollout`) and the dm_control environment (:mod:`.env`) both
ask these questions; they use these functions, so they agree on which geoms
count: the robot's collision geoms (:attr:`SceneModel.robot_geoms`, the chassis
first) against the obstacle prisms (:attr:`SceneModel.obstacle_geoms`).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from patrolnav_mj.mujoco.scene import SceneModel

CLEARANCE_RANGE = 1.0
"""Clearances are computed up to this distance (m); farther reads as this value."""

BOUND_COLUMNS = 6
"""Columns of :func:`clearance_bounds`: ``(cx, cy, a, b, cos, sin)`` of an ellipse."""

BOUND_FIT = 1e-5
"""How far (relative) the mesh's vertices may lie out of the obstacle's ellipse before the
obstacle gets no bound: MuJoCo keeps mesh vertices in single precision (measured 4e-8
out on paper-fig4's W1); the ellipse is then grown by what the vertices need."""


def touching_obstacle(model: mujoco.MjModel, data: mujoco.MjData, scene: SceneModel) -> bool:
    """Whether the robot touches an obstacle now (the model's contact sensor; no Python loop)."""
    return bool(data.sensordata[model.sensor_adr[scene.contact_sensor]])


def robot_obstacle_contacts(
    model: mujoco.MjModel, data: mujoco.MjData, scene: SceneModel
) -> list[tuple[str, str, float]]:
    """``(geom, geom, dist)`` for every robot-obstacle pair in MuJoCo's contact list (m)."""
    robot, obstacles = set(scene.robot_geoms), set(scene.obstacle_geoms)
    found = []
    for index in range(data.ncon):
        g1, g2 = (int(g) for g in data.contact.geom[index])
        if (g1 in robot and g2 in obstacles) or (g2 in robot and g1 in obstacles):
            found.append(
                (
                    mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g1) or str(g1),
                    mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g2) or str(g2),
                    float(data.contact.dist[index]),
                )
            )
    return found


def clearance(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    scene: SceneModel,
    distmax: float = CLEARANCE_RANGE,
) -> float:
    """Smallest signed distance (m) between the robot and an obstacle geom, capped at ``distmax``.

    Measured from the first :attr:`SceneModel.clearance_geoms` robot geoms. For the
    shipped robot that is the chassis alone: it is the robot's nearest geom to any
    obstacle (every other robot geom lies within the chassis' footprint disk and below
    its top, and the obstacles are vertical prisms taller than the robot), so one
    ``mj_geomDistance`` per obstacle suffices (``tests/test_mujoco.py`` checks this
    against all robot geoms). A user's robot is measured from every collision geom.
    """
    best = distmax
    for geom in scene.robot_geoms[: scene.clearance_geoms]:
        for obstacle in scene.obstacle_geoms:
            best = min(best, mujoco.mj_geomDistance(model, data, geom, obstacle, best, None))
    return best


def clearance_bounds(model: mujoco.MjModel, data: mujoco.MjData, scene: SceneModel) -> np.ndarray:
    """``(n, 6)``: per obstacle geom, an ellipse ``(cx, cy, a, b, cos, sin)`` holding it, or NaN.

    Row ``i`` is the physical ellipse of obstacle ``i`` (centre ``(cx, cy)`` in m,
    semi-axes ``a >= b`` in m, the direction ``(cos, sin)`` of ``a``), kept only after
    checking that every vertex of the obstacle's mesh, placed in the world by ``data``
    (``geom_xpos``/``geom_xmat``: a state after ``mj_forward``; the obstacles are
    static), lies in it: the ellipse is grown about its centre by the largest scaled
    radius ``sigma = max sqrt((u/a)^2 + (v/b)^2)`` of the vertices (``a, b`` times
    ``max(1, sigma)``; no bound when ``sigma > 1 + BOUND_FIT``). Then the obstacle, the
    convex hull of those vertices (what MuJoCo's distance sees), lies in the vertical
    cylinder over the (grown) ellipse, and the C step's lower bound on the
    chassis' distance to it (:mod:`patrolnav_mj.mujoco.c_step`) is conservative. A row
    of NaN (a mesh that does not fit, or a geom that is not a mesh) makes the C step
    compute that obstacle's distance whenever it would have without bounds. So does a
    geom on a mocap body (a moving obstacle, :mod:`patrolnav_mj.mujoco.moving_scene`):
    the ellipse of one time bounds nothing later, and its row is NaN.
    """
    rows = np.full((len(scene.obstacle_geoms), BOUND_COLUMNS), np.nan)
    for row, (geom, shape) in enumerate(zip(scene.obstacle_geoms, scene.physical, strict=True)):
        if model.body_mocapid[model.geom_bodyid[geom]] >= 0:
            continue  # it moves: never skipped
        a, b, angle = shape.semi_axes()
        c, s = np.cos(angle), np.sin(angle)
        mesh = int(model.geom_dataid[geom])
        if model.geom_type[geom] != mujoco.mjtGeom.mjGEOM_MESH or mesh < 0 or b <= 0:
            continue
        first, count = int(model.mesh_vertadr[mesh]), int(model.mesh_vertnum[mesh])
        local = np.asarray(model.mesh_vert[first : first + count], dtype=float)
        world = data.geom_xpos[geom] + local @ data.geom_xmat[geom].reshape(3, 3).T
        dx, dy = world[:, 0] - shape.center[0], world[:, 1] - shape.center[1]
        u, v = dx * c + dy * s, dy * c - dx * s
        scaled = np.sqrt((u / a) ** 2 + (v / b) ** 2)
        sigma = max(1.0, float(scaled.max())) if count else math.inf
        if sigma <= 1.0 + BOUND_FIT:
            rows[row] = (shape.center[0], shape.center[1], a * sigma, b * sigma, c, s)
    return rows
