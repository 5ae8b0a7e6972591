"""Frames of a recorded MuJoCo rollout: the cameras, the views and what is drawn on them.

Frame ``k`` shows the state logged at simulated time ``k / fps`` (:func:`frame_steps`).
The model already carries the path markers and the translucent C-space discs
``W_i`` beside the physical obstacles. On top of MuJoCo's picture:

* the trail of the controlled point, anti-aliased and composited *under* the robot
  and behind the obstacles with the depth buffer (:mod:`.trail`);
* with the overview camera, a close-up of the robot (the chase camera) in a corner
  the content leaves free, and the obstacles' names;
* the caption bar (scenario, time, speed, what the controller does in words:
  :mod:`.narration`) and the legend strip (:mod:`.overlay`).

The overview camera is re-fitted on a copy of the model to everything the video
shows, the whole trajectory included (:mod:`.framing`); the chase and follow
cameras are scaled to the robot's size. Nothing of this touches the simulated
model: the renderer works on a deep copy.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from controllers.scenario.resolved import ResolvedScenario
from patrolnav_mj.mujoco import names
from patrolnav_mj.scenarios.render_settings import RenderSettings
from patrolnav_mj.video.framing import Box, OverviewFrame, content_points, frame_overview
from patrolnav_mj.video.glview import SceneRenderer, View
from patrolnav_mj.video.narration import Narration, narrate
from patrolnav_mj.video.overlay import (
    TEXT_DARK,
    CaptionBar,
    Strip,
    TextPainter,
    font_size_for,
    frame_box,
    legend_strip,
)
from patrolnav_mj.video.trail import (
    CameraPose,
    Coverage,
    FixedTrail,
    MovingTrail,
    blend,
    convex_hull,
    project,
)

DEFAULT_FOOTPRINT_M = 0.12
"""The footprint radius the chase and follow cameras of ``robot.xml`` are placed for."""

TRAIL_HALF_WIDTH_M = 0.012
"""Half the trail's width on the floor, for moving cameras (m)."""

CSPACE_RENDER_RGBA = (0.7, 0.6, 0.1, 0.4)
"""The C-space discs' colour in the videos (visual only, on the renderer's copy)."""

ROBOT_TOP_M = 0.1
"""Every part of the robot is below this height above its axle (m; the control-point
marker's top is at 0.082 m for the default robot)."""

LABEL_DEPTH_TOLERANCE_M = 0.3
"""A label's box may see things this much nearer than its anchor (the prism's own top)."""

MARKED_BELOW_PX = 24.0
"""The overview rings the robot while its footprint is smaller than this (pixels)."""

CONTENT_STRIDE = 10
"""Every how many logged steps the trajectory enters the overview's framing (20 ms)."""


def frame_steps(t: np.ndarray, fps: int) -> np.ndarray:
    """Indices ``(N,)`` of the logged steps shown by each frame: frame ``k`` at ``k / fps`` s."""
    duration = float(t[-1] - t[0])
    count = max(1, round(duration * fps))
    times = t[0] + np.arange(count) / fps
    return np.clip(np.searchsorted(t, times - 1e-9), 0, len(t) - 1)


@dataclass(frozen=True)
class SceneSketch:
    """What the overlays and the framing need to know about the scene (metres).

    Attributes:
      path: samples of the path ``(M, 2)``.
      cspace: the C-space ellipses' outlines, one ``(64, 2)`` each.
      physical: the physical obstacles' outlines, one ``(64, 2)`` each.
      names: the obstacles' names.
      centres: their centres ``(n, 2)``.
      footprint_radius: the robot's footprint radius ``R``.
    """

    path: np.ndarray
    cspace: tuple[np.ndarray, ...]
    physical: tuple[np.ndarray, ...]
    names: tuple[str, ...]
    centres: np.ndarray
    footprint_radius: float


@dataclass(frozen=True)
class RecordedRun:
    """A rollout as the renderer needs it (picklable, for worker processes).

    Attributes:
      title: the caption's first words (the scenario name).
      model: the simulated ``MjModel``.
      t: logged times ``(K,)`` (s); qpos: states ``(K, nq)``; positions: the
        controlled point ``(K, 2)`` (m); sigma: the branch in force ``(K,)``.
      sketch: the scene for the overlays and the framing.
      narration: what the controller does at each step, in words.
      base_qpos: where the robot's free joint starts in ``qpos``.
    """

    title: str
    model: Any
    t: np.ndarray
    qpos: np.ndarray
    positions: np.ndarray
    sigma: np.ndarray
    sketch: SceneSketch
    narration: Narration
    base_qpos: int

    @classmethod
    def of(cls, problem: ResolvedScenario, result: Any) -> RecordedRun:
        """From a ``RolloutResult`` (:mod:`patrolnav_mj.mujoco.rollout`) with ``record_states``."""
        from patrolnav_mj.scenarios.validation import path_samples

        if result.qpos is None:
            raise ValueError("rendering needs a rollout with record_states=True")
        obstacles = problem.obstacles
        samples = path_samples(problem)
        sketch = SceneSketch(
            path=np.asarray(samples, dtype=float),
            cspace=tuple(w.boundary(64) for w in obstacles),
            physical=tuple(shape.boundary(64) for shape in result.scene.physical),
            names=tuple(w.name for w in obstacles),
            centres=np.array([w.center for w in obstacles], dtype=float).reshape(-1, 2),
            footprint_radius=float(problem.scenario.robot.footprint_radius),
        )
        positions = result.positions
        if obstacles:
            barrier = np.column_stack([1.0 / np.maximum(w.w(positions), 1e-12) for w in obstacles])
        else:
            barrier = np.zeros((len(positions), 0))
        metrics = result.metrics
        reached = metrics.time_to_path_s if metrics.reached_path else None
        narration = narrate(
            problem.field.batch(positions),
            result.t,
            positions,
            result.sigma,
            sketch.centres,
            sketch.names,
            barrier,
            reached,
            samples.mean(axis=0) if len(samples) else np.zeros(2),
        )
        return cls(
            problem.scenario.name,
            result.scene.model,
            result.t,
            result.qpos,
            positions,
            result.sigma,
            sketch,
            narration,
            int(result.scene.free_qpos),
        )


def _quaternion(rotation: np.ndarray) -> np.ndarray:
    import mujoco

    quaternion = np.empty(4)
    mujoco.mju_mat2Quat(quaternion, np.ascontiguousarray(rotation).ravel())
    return quaternion


class FrameRenderer:
    """Renders frames of a recorded rollout (one GL context; use one per process).

    Args:
      run: the recorded rollout (its model is copied: cameras and visual options are
        edited on the copy only).
      settings: size, camera, preset, inset, legend.

    Attributes:
      model, data: the copy being drawn and its state (after :meth:`pose`, the cameras'
        ``data.cam_xpos`` / ``cam_xmat`` are those of the frame).
      camera: id of the main view's camera.
      views: the views drawn (the main one first, then the inset if any).
      overview: the overview's framing (``None`` with another camera).
      caption_px, legend_px: rows taken by the caption bar and the legend strip.
    """

    def __init__(self, run: RecordedRun, settings: RenderSettings) -> None:
        import mujoco

        self._mujoco = mujoco
        self.run = run
        self.title = run.title
        self.settings = settings
        self.model = copy.deepcopy(run.model)
        self.data = mujoco.MjData(self.model)
        self.t, self.qpos, self.positions, self.sigma = run.t, run.qpos, run.positions, run.sigma
        width, height = settings.width, settings.height
        camera_id = lambda name: mujoco.mj_name2id(  # noqa: E731
            self.model, mujoco.mjtObj.mjOBJ_CAMERA, name
        )
        self.camera = camera_id(settings.camera)
        self._chase = camera_id(names.CHASE_CAMERA)
        self._scale_robot_cameras(camera_id)
        self._tint_cspace()
        size = font_size_for(height)
        self._show_title = True
        self._caption: CaptionBar | None = None
        self._legend: Strip | None = None
        self.caption_px = self.legend_px = 0
        if settings.legend:
            self._caption = self._fitting_caption(width, size)
            self.caption_px = self._caption.height
            strip = legend_strip(width, max(8, size - 2))
            self.legend_px = strip.shape[0]
            self._legend = Strip(strip, height - self.legend_px)
        self.views = [View(self.camera, 0, 0, width, height)]
        self.overview: OverviewFrame | None = None
        if settings.camera == names.OVERVIEW_CAMERA:
            self.overview = self._place_overview(width, height)
            if self.overview.inset is not None:
                box = self.overview.inset
                self.views.append(View(self._chase, box.left, box.top, box.width, box.height))
        self.renderer = SceneRenderer(self.model, width, height, settings.preset, len(self.views))
        self._labels = TextPainter(max(8, size - 2))
        self._inset_label = TextPainter(max(8, size - 3))
        self.pose(0)
        main = self.views[0]
        half_width = max(1.0, height / 320)
        coverage = self._coverage = Coverage(width, height)
        self._fixed_trail: FixedTrail | None = None
        self._moving_trail: MovingTrail | None = None
        if self.overview is not None:
            self._fixed_trail = FixedTrail(
                self.positions,
                self.camera_pose(self.camera),
                main,
                coverage,
                half_width,
                self.renderer.raw_depth,
            )
        else:
            self._moving_trail = MovingTrail(
                self.positions, main, coverage, TRAIL_HALF_WIDTH_M, self.renderer.raw_depth
            )
        self._inset_trail: MovingTrail | None = None
        if len(self.views) > 1:
            self._inset_trail = MovingTrail(
                self.positions,
                self.views[1],
                coverage,
                TRAIL_HALF_WIDTH_M,
                self.renderer.raw_depth,
            )

    # -- set-up ---------------------------------------------------------------------

    def _scale_robot_cameras(self, camera_id: Any) -> None:
        scale = self.run.sketch.footprint_radius / DEFAULT_FOOTPRINT_M
        for name in (names.CHASE_CAMERA, names.FOLLOW_CAMERA):
            index = camera_id(name)
            if index >= 0:
                self.model.cam_pos[index] *= scale
                self.model.cam_pos0[index] *= scale
                self.model.cam_poscom0[index] *= scale

    def _tint_cspace(self) -> None:
        """The translucent C-space discs in a colour that reads on the floor (this copy only).

        The scene's lights add up to about 1.75, which bleaches the discs' orange to a
        pale yellow; a darker base colour comes out as the legend's orange.
        """
        mujoco = self._mujoco
        for name in self.run.sketch.names:
            index = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, names.cspace_geom(name))
            if index >= 0:
                self.model.geom_rgba[index] = CSPACE_RENDER_RGBA

    def _fitting_caption(self, width: int, size: int) -> CaptionBar:
        """The largest caption font (down to 8 px) on which every caption of the run fits."""
        phrases = self.run.narration.phrases()
        for font in range(size, 7, -1):
            bar = CaptionBar(width, font)
            sample = self._caption_left(len(self.t) - 1, title=True) + "    "
            texts = [sample + p for p in phrases]
            if bar.fits(texts):
                self._show_title = True
                return bar
            sample = self._caption_left(len(self.t) - 1, title=False) + "    "
            if bar.fits([sample + p for p in phrases]):
                self._show_title = False
                return bar
        self._show_title = False
        return CaptionBar(width, 8)

    def _place_overview(self, width: int, height: int) -> OverviewFrame:
        sketch = self.run.sketch
        base = self.qpos[::CONTENT_STRIDE, self.run.base_qpos : self.run.base_qpos + 2]
        trajectory = np.vstack([base, self.positions[::CONTENT_STRIDE], self.positions[-1:]])
        content = content_points(
            sketch.path,
            list(sketch.cspace),
            list(sketch.physical),
            trajectory,
            sketch.footprint_radius + 0.03,
        )
        frame = frame_overview(
            content,
            width,
            height,
            top_px=self.caption_px,
            bottom_px=self.legend_px,
            inset=self.settings.inset,
        )
        self.model.cam_pos[self.camera] = frame.position
        self.model.cam_quat[self.camera] = _quaternion(frame.rotation)
        self.model.cam_fovy[self.camera] = frame.fovy_deg
        return frame

    # -- per frame --------------------------------------------------------------------

    def close(self) -> None:
        """Free the GL context."""
        self.renderer.close()

    def pose(self, step: int) -> None:
        """Put the copy in the state of logged step ``step`` (kinematics and cameras)."""
        mujoco = self._mujoco
        self.data.qpos[:] = self.qpos[step]
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)

    def camera_pose(self, camera: int) -> CameraPose:
        """The pose of ``camera`` in the current state (MuJoCo's ``cam_xpos`` / ``cam_xmat``)."""
        return CameraPose(
            self.data.cam_xpos[camera].copy(),
            self.data.cam_xmat[camera].reshape(3, 3).copy(),
            float(self.model.cam_fovy[camera]),
        )

    def render(self, step: int) -> np.ndarray:
        """The frame ``(height, width, 3)`` uint8 of logged step ``step``."""
        self.pose(step)
        frame, depth = self.renderer.render(self.data, self.views)
        main = self.views[0]
        if self._fixed_trail is not None:
            self._fixed_trail.draw(frame, depth, step, self.robot_outline(main))
        if self._moving_trail is not None:
            pose = self.camera_pose(self.camera)
            self._moving_trail.draw(frame, depth, step, pose, self.robot_outline(main))
        self._draw_labels(frame, depth, self.views[0], self.camera_pose(self.camera))
        if self.overview is not None:
            self._mark_robot(frame, self.views[0])
        if self._inset_trail is not None:
            inset = self.views[1]
            pose = self.camera_pose(inset.camera)
            self._inset_trail.draw(frame, depth, step, pose, self.robot_outline(inset))
            frame_box(frame, inset.left, inset.top, inset.width, inset.height)
            self._inset_label.draw(
                frame,
                "close-up",
                inset.left + 4,
                inset.top + 2,
                (250, 250, 250),
                halo=(40, 40, 40),
                cache=True,
            )
        if self._caption is not None and self._legend is not None:
            left = self._caption_left(step, title=self._show_title)
            self._caption.draw(frame, left, self.run.narration.words(step))
            self._legend.draw(frame)
        return frame

    def _caption_left(self, step: int, *, title: bool) -> str:
        speed = float(self.run.narration.speed[step])
        text = f"t = {self.t[step]:5.2f} s   {speed:4.2f} m/s"
        return f"{self.title}   {text}" if title else text

    def _mark_robot(self, frame: np.ndarray, view: View) -> None:
        """A ring around the robot where it is small, so the eye finds it at once.

        Drawn outside the robot's projected footprint: it never covers the robot.
        """
        pose = self.camera_pose(view.camera)
        base = np.asarray(self.data.qpos[self.run.base_qpos : self.run.base_qpos + 3], float)
        radius = self.run.sketch.footprint_radius
        angles = np.linspace(0.0, 2 * math.pi, 33)
        ring = base + radius * np.column_stack([np.cos(angles), np.sin(angles), 0 * angles])
        pixels, front = project(ring, pose, view)
        if not np.all(front):
            return
        centre = pixels.mean(axis=0)
        across = float(np.max(np.ptp(pixels, axis=0)))
        if across > MARKED_BELOW_PX:
            return
        gap = across / 2 + max(3.0, 0.25 * across) + 2.0
        circle = centre + gap * np.column_stack([np.cos(angles), np.sin(angles)])
        valid = np.ones(len(circle), dtype=bool)
        for half_width, rgb in ((1.6, (30, 30, 30)), (0.7, (255, 255, 255))):
            flat, alpha = self._coverage.polyline(circle, valid, half_width, view)
            blend(frame, flat, alpha, rgb)

    def _robot_cylinder(self, view: View) -> tuple[np.ndarray, np.ndarray]:
        """Pixels ``(48, 2)`` of the robot's footprint cylinder in ``view`` and which are in front.

        The cylinder of radius ``R`` (a little more) from the floor to
        ``ROBOT_TOP_M`` above the axle holds every part of the robot.
        """
        pose = self.camera_pose(view.camera)
        base = np.asarray(self.data.qpos[self.run.base_qpos : self.run.base_qpos + 3], float)
        radius = self.run.sketch.footprint_radius * 1.04 + 0.005
        angles = np.linspace(0.0, 2 * math.pi, 24, endpoint=False)
        ring = radius * np.column_stack([np.cos(angles), np.sin(angles), np.zeros(24)])
        floor = base + ring - np.array([0.0, 0.0, base[2]])
        top = floor + np.array([0.0, 0.0, base[2] + ROBOT_TOP_M])
        return project(np.vstack([floor, top]), pose, view)

    def robot_outline(self, view: View) -> np.ndarray | None:
        """The robot's silhouette in ``view``: a convex polygon ``(P, 2)`` (pixels) holding it.

        ``None`` when part of the robot is behind the camera (then nothing is hidden).
        """
        pixels, front = self._robot_cylinder(view)
        if not np.all(front):
            return None
        return convex_hull(pixels)

    def _robot_box(self, view: View, pose: CameraPose) -> tuple[float, ...] | None:
        """The robot's bounding box in ``view`` (left, top, right, bottom; pixels), 2 px wider."""
        pixels, front = self._robot_cylinder(view)
        if not np.any(front):
            return None
        low, high = pixels[front].min(axis=0) - 2, pixels[front].max(axis=0) + 2
        return float(low[0]), float(low[1]), float(high[0]), float(high[1])

    def _draw_labels(
        self, frame: np.ndarray, depth: np.ndarray, view: View, pose: CameraPose
    ) -> None:
        """The obstacles' names on top of their prisms, where nothing stands in front.

        A label is drawn only if, at its centre and at the four corners of its box, the
        depth buffer sees nothing nearer than the label's point: a name never covers
        the robot (or another obstacle in front of its own).
        """
        from patrolnav_mj.mujoco.scene import OBSTACLE_HEIGHT

        sketch = self.run.sketch
        if not sketch.names:
            return
        tops = np.column_stack([sketch.centres, np.full(len(sketch.names), OBSTACLE_HEIGHT)])
        pixels, front = project(tops, pose, view)
        distances = -((tops - pose.position) @ pose.rotation)[:, 2]
        painter = self._labels
        height = depth.shape[0]
        for index, name in enumerate(sketch.names):
            u, v = (float(x) for x in pixels[index])
            if not front[index]:
                continue
            width = painter.width(name)
            left = round(u - width / 2)
            top = round(v - painter.line_height / 2)
            columns = np.array([u, left, left + width - 1, left, left + width - 1])
            rows = np.array(
                [v, top, top, top + painter.line_height - 1, top + painter.line_height - 1]
            )
            columns, rows = np.rint(columns).astype(int), np.rint(rows).astype(int)
            if not np.all(view.contains(columns, rows)):
                continue
            robot = self._robot_box(view, pose)
            if robot is not None and not (
                left + width < robot[0]
                or left > robot[2]
                or top + painter.line_height < robot[1]
                or top > robot[3]
            ):
                continue  # never over the robot
            seen = self.renderer.linear_depth(depth[height - 1 - rows, columns])
            if np.any(seen < distances[index] - LABEL_DEPTH_TOLERANCE_M):
                continue
            painter.draw(frame, name, left, top, TEXT_DARK, halo=(255, 255, 255), cache=True)


def overview_box(renderer: FrameRenderer) -> Box | None:
    """Where the close-up inset is in the frames of ``renderer`` (``None``: no inset)."""
    return renderer.overview.inset if renderer.overview is not None else None


def project_robot(renderer: FrameRenderer, view: View) -> tuple[np.ndarray, bool]:
    """Pixel ``(2,)`` of the robot's axle centre in ``view``, and whether it is in front.

    For the overlays' own use; tests project independently.
    """
    pose = renderer.camera_pose(view.camera)
    base = renderer.data.qpos[renderer.run.base_qpos : renderer.run.base_qpos + 3]
    pixels, front = project(np.asarray(base, dtype=float)[None, :], pose, view)
    return pixels[0], bool(front[0])


def robot_pixels_across(renderer: FrameRenderer, view: View) -> float:
    """The robot's footprint diameter in pixels at the current state, seen in ``view``."""
    pose = renderer.camera_pose(view.camera)
    base = np.asarray(renderer.data.qpos[renderer.run.base_qpos : renderer.run.base_qpos + 3])
    radius = renderer.run.sketch.footprint_radius
    angles = np.linspace(0, 2 * math.pi, 16, endpoint=False)
    ring = base + radius * np.column_stack([np.cos(angles), np.sin(angles), np.zeros(16)])
    pixels, _ = project(ring, pose, view)
    return float(np.max(np.ptp(pixels, axis=0)))
