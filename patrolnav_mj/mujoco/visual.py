"""Visual presets of a compiled scene (what the videos and ``physics.render`` draw).

``"cpu"`` turns off what costs most on a software rasteriser (llvmpipe): shadows,
reflections and multisampling (and, on the renderer, the skybox); the floor grid
and two lights stay. ``"default"`` keeps the model's own visual settings.
"""

from __future__ import annotations

import mujoco


def apply_preset(model: mujoco.MjModel, preset: str) -> None:
    """Set the model's visual options for ``preset`` (in place; before creating a Renderer)."""
    if preset != "cpu":
        return
    model.vis.quality.shadowsize = 0
    model.vis.quality.offsamples = 0
    model.light_castshadow[:] = 0
    model.mat_reflectance[:] = 0
