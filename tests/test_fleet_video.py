"""A fleet's video (docs/fleet.md, "Where it runs"): every robot's trail in its colour.

The video is decoded by imageio-ffmpeg (independent of the writer); at the end, near each
robot's controlled point projected through the overview camera, there are pixels of its
colour (its trail), and the frame count is the duration times the fps. The negative
control: the pixels of a colour no robot has are absent there.
"""

from __future__ import annotations

import os

import mujoco
import numpy as np
import pytest

from patrolnav_mj.fleets.scene import build_fleet_scene, robot_colour
from patrolnav_mj.fleets.validation import validated_fleet
from patrolnav_mj.mujoco import names
from patrolnav_mj.scenarios.files import parse_scenario
from patrolnav_mj.scenarios.render_settings import RenderSettings
from patrolnav_mj.video import gl
from patrolnav_mj.video.fleet_video import render_fleet_video
from tests.fleet_scenes import random_fleet
from tests.test_render import decode, project

HAVE_GL = gl.probe(os.environ.get("MUJOCO_GL", "egl")) or gl.probe("osmesa")


def near(frame: np.ndarray, column: float, row: float, rgba: tuple, radius: int = 25) -> int:
    """Pixels within ``radius`` of ``(column, row)`` that are close to ``rgba``'s colour."""
    c, r = round(column), round(row)
    patch = frame[max(0, r - radius) : r + radius, max(0, c - radius) : c + radius].astype(float)
    target = 255.0 * np.array(rgba[:3])
    return int(np.sum(np.linalg.norm(patch - target, axis=2) < 40.0))


@pytest.mark.skipif(not HAVE_GL, reason="no OpenGL backend (EGL or OSMesa) can be created")
def test_every_robot_has_its_trail_in_its_colour(tmp_path) -> None:
    fleet = validated_fleet(parse_scenario(random_fleet(3, "circle", seed=3)), source="v")
    settings = RenderSettings(width=320, height=240, fps=10, inset=False, legend=False)
    video = render_fleet_video(fleet, tmp_path / "fleet.mp4", settings, duration=4.0)
    meta, frames = decode(video.report.path)
    assert len(frames) == 40 and meta["size"] == (320, 240)
    scene = build_fleet_scene(fleet)
    data = mujoco.MjData(scene.model)
    mujoco.mj_forward(scene.model, data)
    camera = mujoco.mj_name2id(scene.model, mujoco.mjtObj.mjOBJ_CAMERA, names.OVERVIEW_CAMERA)
    last = frames[-1]
    for j in range(fleet.size):
        # the trail's middle: where the point was 2 s before the end
        k = int(np.argmin(np.abs(video.result.t - 2.0)))
        x, y = video.result.positions[k, j]
        column, row = project(scene.model, data, camera, (x, y, 0.01), 320, 240)
        assert near(last, column, row, robot_colour(j)) > 0, j
    # negative control: a colour no robot has
    x, y = video.result.positions[-1, 0]
    column, row = project(scene.model, data, camera, (x, y, 0.01), 320, 240)
    assert near(last, column, row, (1.0, 0.0, 1.0, 1.0)) == 0
