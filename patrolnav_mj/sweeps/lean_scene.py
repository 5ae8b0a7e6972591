"""The MuJoCo scene of a sweep run: ``build_scene``'s model without what only a person sees.

:func:`patrolnav_mj.mujoco.scene.build_scene` adds, besides the robot and the
obstacle prisms, visual-only geoms (``contype = conaffinity = 0``, no mass): a
translucent disc per ``W_i``, one mesh of dots along the path (its sampling alone
costs about 15 ms), and places the overview camera; the shipped scene's floor
grid and skybox textures take about 25 ms of every compile. None of them takes
part in the dynamics, so the sweep scene leaves them out: the same robot
(:func:`~patrolnav_mj.mujoco.scene.apply_robot`), the same obstacle prisms (the same
function adds them), and the rollout on it gives the metrics of ``build_scene``'s
model bit for bit (tested).
"""

from __future__ import annotations

import mujoco

from controllers.scenario.resolved import ResolvedScenario
from patrolnav_mj.mujoco import names
from patrolnav_mj.mujoco.scene import (
    OBSTACLE_HEIGHT,
    SceneModel,
    _add_mesh_geom,
    _scene_model,
    apply_robot,
    ellipse_prism,
    scene_spec,
)


def lean_scene(problem: ResolvedScenario) -> SceneModel:
    """The compiled scene of ``problem`` with its physics only (no visual-only geoms)."""
    spec = scene_spec()
    for texture in list(spec.textures):  # visual only: generating them is most of a compile
        spec.delete(texture)
    for material in spec.materials:
        material.textures = [""] * len(material.textures)
    apply_robot(spec, problem.scenario.robot)
    physical = problem.physical_obstacles
    body = spec.body(names.OBSTACLES_BODY)
    for cspace, shape in zip(problem.obstacles, physical, strict=True):
        _add_mesh_geom(
            body,
            spec,
            names.obstacle_geom(cspace.name),
            ellipse_prism(shape, OBSTACLE_HEIGHT),
            position=(shape.center[0], shape.center[1], 0.0),
            rgba=(0.82, 0.42, 0.32, 1.0),
            collides=True,
        )
    model: mujoco.MjModel = spec.compile()
    return _scene_model(model, problem, physical)
