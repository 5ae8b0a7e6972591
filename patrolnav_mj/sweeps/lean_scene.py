"""The MuJoCo scene of a sweep run: ``build_scene``'s model without what only a person sees.

:func:`patrolnav_mj.mujoco.scene.build_scene` adds, besides the robot and the
obstacle prisms, visual-only geoms (``contype = conaffinity = 0``, no mass): a
translucent disc per ``W_i``, one mesh of dots along the path (its sampling alone
costs about 15 ms), and places the overview camera; the shipped scene's floor
grid and skybox textures take about 25 ms of every compile. None of them takes
part in the dynamics, so the sweep scene leaves them out
(``build_scene(problem, visuals=False)``), and the rollout on it gives the metrics
of the full model bit for bit (tested).
"""

from __future__ import annotations

from controllers.scenario.resolved import ResolvedScenario
from patrolnav_mj.mujoco.scene import SceneModel, build_scene


def lean_scene(problem: ResolvedScenario) -> SceneModel:
    """The compiled scene of ``problem`` with its physics only (no visual-only geoms)."""
    return build_scene(problem, visuals=False)
