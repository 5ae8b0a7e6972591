"""How far a collision geom reaches: its lowest and highest point, its horizontal reach.

Positions from ``MjData`` after ``mj_forward`` (world frame, m). Exact for spheres,
capsules, boxes, meshes (their vertices) and cylinders standing upright; a cylinder on its
side (its rims) and an ellipsoid (a parametric grid) are sampled, and the sampled reach is
padded by what the sampling can miss (``radius (1 - cos(pi / n))`` per sampled circle).
Planes, height fields and other unbounded or unsupported shapes reach nothing.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

SAMPLES = 256
"""Points per sampled circle."""


def _frame(data: mujoco.MjData, geom: int) -> tuple[np.ndarray, np.ndarray]:
    return data.geom_xpos[geom].copy(), data.geom_xmat[geom].reshape(3, 3).copy()


def _points(model: mujoco.MjModel, data: mujoco.MjData, geom: int) -> tuple[np.ndarray, float]:
    """``(points (n, 3), pad)``: the geom's extreme points (world) and the sampling's pad (m).

    Spheres and capsules are their centres / segment ends with ``pad`` = the radius (a reach
    adds it exactly); the others have the radius in ``pad`` only for the sampling error.
    """
    kind = mujoco.mjtGeom(int(model.geom_type[geom]))
    size = model.geom_size[geom]
    centre, rotation = _frame(data, geom)
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return centre[None, :], float(size[0])
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        axis = rotation[:, 2] * size[1]
        return np.stack([centre - axis, centre + axis]), float(size[0])
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
        return centre + (signs * size[:3]) @ rotation.T, 0.0
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        t = np.linspace(0.0, 2 * math.pi, SAMPLES, endpoint=False)
        rim = np.stack([np.cos(t), np.sin(t), np.zeros_like(t)], axis=1) * size[0]
        rims = [rim + np.array([0.0, 0.0, h]) for h in (-size[1], size[1])]
        return centre + np.vstack(rims) @ rotation.T, float(size[0]) * (
            1 - math.cos(math.pi / SAMPLES)
        )
    if kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        u = np.linspace(0.0, 2 * math.pi, SAMPLES, endpoint=False)
        v = np.linspace(-math.pi / 2, math.pi / 2, SAMPLES // 2 + 1)
        uu, vv = np.meshgrid(u, v)
        local = (
            np.stack(
                [np.cos(vv) * np.cos(uu), np.cos(vv) * np.sin(uu), np.sin(vv)], axis=-1
            ).reshape(-1, 3)
            * size[:3]
        )
        pad = float(np.max(size[:3])) * (1 - math.cos(math.pi / (SAMPLES // 2)))
        return centre + local @ rotation.T, pad
    if kind == mujoco.mjtGeom.mjGEOM_MESH:
        mesh = int(model.geom_dataid[geom])
        start, count = int(model.mesh_vertadr[mesh]), int(model.mesh_vertnum[mesh])
        local = model.mesh_vert[start : start + count].astype(float)
        return centre + local @ rotation.T, 0.0
    return np.empty((0, 3)), 0.0


def _round(model: mujoco.MjModel, geom: int) -> bool:
    kind = mujoco.mjtGeom(int(model.geom_type[geom]))
    return kind in (mujoco.mjtGeom.mjGEOM_SPHERE, mujoco.mjtGeom.mjGEOM_CAPSULE)


def geom_bottom(model: mujoco.MjModel, data: mujoco.MjData, geom: int) -> float:
    """The geom's lowest height (m); ``inf`` for an unsupported shape."""
    kind = mujoco.mjtGeom(int(model.geom_type[geom]))
    size = model.geom_size[geom]
    centre, rotation = _frame(data, geom)
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:  # exact: the lower rim's lowest point
        axis_z = rotation[2, 2]
        rim = size[0] * math.sqrt(max(0.0, 1.0 - axis_z * axis_z))
        return float(centre[2] - abs(axis_z) * size[1] - rim)
    if kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID:  # exact: the support function along -z
        return float(centre[2] - np.linalg.norm(rotation[2, :] * size[:3]))
    points, pad = _points(model, data, geom)
    if not len(points):
        return math.inf
    return float(np.min(points[:, 2])) - (pad if _round(model, geom) else 0.0)


def geom_top(model: mujoco.MjModel, data: mujoco.MjData, geom: int) -> float:
    """The geom's highest point (m); ``-inf`` for an unsupported shape."""
    kind = mujoco.mjtGeom(int(model.geom_type[geom]))
    size = model.geom_size[geom]
    centre, rotation = _frame(data, geom)
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        axis_z = rotation[2, 2]
        rim = size[0] * math.sqrt(max(0.0, 1.0 - axis_z * axis_z))
        return float(centre[2] + abs(axis_z) * size[1] + rim)
    if kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        return float(centre[2] + np.linalg.norm(rotation[2, :] * size[:3]))
    points, pad = _points(model, data, geom)
    if not len(points):
        return -math.inf
    return float(np.max(points[:, 2])) + (pad if _round(model, geom) else 0.0)


def geom_reach(model: mujoco.MjModel, data: mujoco.MjData, geom: int, centre: np.ndarray) -> float:
    """The largest horizontal distance (m) from ``centre`` ``(2,)`` to a point of the geom.

    An upright cylinder reaches ``|c - centre| + radius`` exactly; ``0`` for an unsupported
    shape.
    """
    kind = mujoco.mjtGeom(int(model.geom_type[geom]))
    size = model.geom_size[geom]
    position, rotation = _frame(data, geom)
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER and abs(rotation[2, 2]) == 1.0:
        return float(math.hypot(*(position[:2] - centre))) + float(size[0])
    points, pad = _points(model, data, geom)
    if not len(points):
        return 0.0
    return float(np.max(np.hypot(*(points[:, :2] - centre).T))) + pad
