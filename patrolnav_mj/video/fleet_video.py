"""A fleet's video: every robot in its own colour with its own trail, the overview framing all.

:func:`render_fleet_video` simulates the fleet (:func:`patrolnav_mj.fleets.rollout.run_fleet`,
the states of every control step recorded), then renders frame ``k`` at ``k / fps`` s from the
fleet scene's overview camera (placed on every robot's path, the obstacles and the starts:
:func:`patrolnav_mj.fleets.scene.fleet_bounds`), with, per robot, the last
:data:`TRAIL_S` seconds of its controlled point drawn as a line in its chassis' colour
(:func:`patrolnav_mj.fleets.scene.robot_colour`), added to MuJoCo's scene as connector
geoms. A robot-robot or robot-obstacle contact turns that robot's trail red from then on.
The file is written atomically (:func:`patrolnav_mj.support.atomic.atomic_path`). Units: m, s.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from controllers.fleet.members import Fleet
from controllers.robots.c_layout import LOG_POSITION
from patrolnav_mj.fleets.result import FleetResult, fleet_result
from patrolnav_mj.fleets.rollout import run_fleet
from patrolnav_mj.fleets.scene import build_fleet_scene, robot_colour
from patrolnav_mj.mujoco import names
from patrolnav_mj.scenarios.render_settings import RenderSettings
from patrolnav_mj.support.atomic import atomic_path
from patrolnav_mj.video.encoder import video_writer
from patrolnav_mj.video.glview import apply_preset, disable_costly_flags
from patrolnav_mj.video.recording import frame_steps
from patrolnav_mj.video.render import RenderReport, video_target

TRAIL_S = 6.0
"""How long (s) a robot's trail reaches back."""

TRAIL_POINTS = 60
"""Segments of one trail (its points are spread evenly over :data:`TRAIL_S`)."""

TRAIL_WIDTH = 3.0
"""A trail's line width (pixels)."""

TRAIL_HEIGHT = 0.01
"""A trail's height above the floor (m)."""

CONTACT_COLOUR = (0.9, 0.1, 0.1, 1.0)
"""A trail's colour from a robot's first contact on."""


@dataclass(frozen=True)
class FleetVideo:
    """The video's report and the run it shows."""

    report: RenderReport
    result: FleetResult


def render_fleet_video(
    fleet: Fleet,
    output: str | Path,
    settings: RenderSettings | None = None,
    *,
    duration: float | None = None,
) -> FleetVideo:
    """Simulate the fleet and write its video to ``output`` (module docstring)."""
    settings = settings or RenderSettings()
    target = video_target(output)
    scene = build_fleet_scene(fleet, visuals=True)
    log, _, states = run_fleet(fleet, duration=duration, scene=scene, record_states=True)
    assert states is not None
    result = fleet_result(fleet, log, scene)
    model = scene.model
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, settings.width)
    model.vis.global_.offheight = max(model.vis.global_.offheight, settings.height)
    apply_preset(model, settings.preset)  # "cpu": no shadows, reflections, multisampling
    data = mujoco.MjData(model)
    steps = frame_steps(log.t[: len(states)], settings.fps)
    points = log.log[:, :, LOG_POSITION]
    touched = _first_contacts(fleet, result)
    camera = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, names.OVERVIEW_CAMERA)
    with (
        mujoco.Renderer(model, settings.height, settings.width, max_geom=10000) as renderer,
        atomic_path(target) as temporary,
        video_writer(temporary, settings) as writer,
    ):
        if settings.preset == "cpu":
            disable_costly_flags(renderer.scene)
        for k in steps:
            data.qpos[:] = states[k]
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=camera)
            _add_trails(renderer.scene, points, log.t, int(k), touched)
            writer.add_image(renderer.render())
    report = RenderReport(
        path=target,
        frames=len(steps),
        width=settings.width,
        height=settings.height,
        fps=settings.fps,
        duration_s=len(steps) / settings.fps,
    )
    return FleetVideo(report, result)


def _first_contacts(fleet: Fleet, result: FleetResult) -> list[float]:
    """Per robot the time (s) of its first contact (``inf``: none)."""
    return [
        metrics.first_contact_s if metrics.first_contact_s is not None else float("inf")
        for metrics in result.robots
    ]


def _add_trails(
    scene: mujoco.MjvScene, points: np.ndarray, t: np.ndarray, k: int, touched: list[float]
) -> None:
    """Each robot's trail up to step ``k``: connector lines in its colour (red after contact)."""
    period = float(t[1] - t[0]) if len(t) > 1 else 1.0
    back = max(1, round(TRAIL_S / period))
    first = max(0, k - back)
    picks = np.unique(np.linspace(first, k, TRAIL_POINTS + 1).round().astype(int))
    for j in range(points.shape[1]):
        rgba = np.array(CONTACT_COLOUR if t[k] >= touched[j] else robot_colour(j), np.float32)
        for a, b in itertools.pairwise(picks):
            if scene.ngeom >= scene.maxgeom:
                return
            geom = scene.geoms[scene.ngeom]
            mujoco.mjv_initGeom(
                geom, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3), np.zeros(9), rgba
            )
            start = np.array([*points[a, j], TRAIL_HEIGHT])
            end = np.array([*points[b, j], TRAIL_HEIGHT])
            mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_LINE, TRAIL_WIDTH, start, end)
            scene.ngeom += 1
