"""Robot-obstacle contacts and clearance, read from MuJoCo (one definition for all callers).

The rollout (:mod:`.rollout`) and the dm_control environment (:mod:`.env`) both
ask these questions; they use these functions, so they agree on which geoms
count: the robot's collision geoms (:attr:`SceneModel.robot_geoms`, the chassis
first) against the obstacle prisms (:attr:`SceneModel.obstacle_geoms`).
"""

from __future__ import annotations

import mujoco

from patrolnav_mj.mujoco.scene import SceneModel

CLEARANCE_RANGE = 1.0
"""Clearances are computed up to this distance (m); farther reads as this value."""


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

    The chassis is the robot's nearest geom to any obstacle: every other robot geom
    lies within the chassis' footprint disk and below its top, and the obstacles are
    vertical prisms taller than the robot, so one ``mj_geomDistance`` per obstacle
    suffices (``tests/test_mujoco.py`` checks this against all robot geoms).
    """
    best = distmax
    chassis = scene.robot_geoms[0]
    for obstacle in scene.obstacle_geoms:
        best = min(best, mujoco.mj_geomDistance(model, data, chassis, obstacle, best, None))
    return best
