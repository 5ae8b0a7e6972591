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
from typing import Any

import numpy as np

from patrolnav_mj.mujoco import names
from patrolnav_mj.mujoco.moving_scene import ObstacleMover
from patrolnav_mj.scenarios.render_settings import RenderSettings
from patrolnav_mj.video.coverage import CameraPose, Coverage
from patrolnav_mj.video.framing import OverviewFrame, content_points, frame_overview
from patrolnav_mj.video.glview import SceneRenderer, View
from patrolnav_mj.video.obstacle_labels import ObstacleLabels
from patrolnav_mj.video.occlusion import Silhouette
from patrolnav_mj.video.overlay import (
    ALERT_RGB,
    COLLISION_RGB,
    WORDS_RGB,
    CaptionBar,
    Strip,
    TextPainter,
    font_size_for,
    frame_box,
    legend_strip,
)
from patrolnav_mj.video.path_dashes import PathDashes
from patrolnav_mj.video.recording import RecordedRun, frame_steps
from patrolnav_mj.video.robot_marks import RobotMarks

__all__ = ["FrameRenderer", "RecordedRun", "frame_steps"]
from patrolnav_mj.video.trail import FixedTrail, MovingTrail

DEFAULT_FOOTPRINT_M = 0.12
"""The footprint radius the chase and follow cameras of ``robot.xml`` are placed for."""

TRAIL_HALF_WIDTH_M = 0.012
"""Half the trail's width on the floor, for moving cameras (m)."""

CSPACE_RENDER_RGBA = (0.7, 0.6, 0.1, 0.4)
"""The C-space discs' colour in the videos (visual only, on the renderer's copy)."""

PATH_GROUP = 5
"""The geom group the renderer's copy puts the path markers in: a close view hides it
(:attr:`View.hidden_groups`) and draws :class:`PathDashes` instead."""

CONTENT_STRIDE = 10
"""Every how many logged steps the trajectory enters the overview's framing (20 ms)."""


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
        self._mover = ObstacleMover(self.model, run.motions) if run.motions else None
        width, height = settings.width, settings.height
        camera_id = lambda name: mujoco.mj_name2id(  # noqa: E731
            self.model, mujoco.mjtObj.mjOBJ_CAMERA, name
        )
        self.camera = camera_id(settings.camera)
        self._chase = camera_id(names.CHASE_CAMERA)
        self._scale_robot_cameras(camera_id)
        self._tint_cspace()
        markers = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, names.PATH_MARKER_GEOM)
        if markers >= 0:
            self.model.geom_group[markers] = PATH_GROUP  # shown by the overview only
        alert = run.alert if len(run.alert) == len(run.t) else np.zeros(len(run.t), dtype=bool)
        self._alerted = bool(alert.any())
        size = font_size_for(height)
        self._show_title = True
        self._caption: CaptionBar | None = None
        self._legend: Strip | None = None
        self.caption_px = self.legend_px = 0
        if settings.legend:
            self._caption = self._fitting_caption(width, size)
            self.caption_px = self._caption.height
            strip = legend_strip(width, max(8, size - 2), self.legend_items())
            self.legend_px = strip.shape[0]
            self._legend = Strip(strip, height - self.legend_px)
        close = (PATH_GROUP,)  # a view near the robot: dashes instead of the markers
        overview = settings.camera == names.OVERVIEW_CAMERA
        self.views = [View(self.camera, 0, 0, width, height, () if overview else close)]
        self.overview: OverviewFrame | None = None
        if overview:
            self.overview = self._place_overview(width, height)
            if self.overview.inset is not None:
                box = self.overview.inset
                self.views.append(
                    View(self._chase, box.left, box.top, box.width, box.height, close)
                )
        self.renderer = SceneRenderer(self.model, width, height, settings.preset, len(self.views))
        self.renderer.option.geomgroup[PATH_GROUP] = 1
        self._labels = TextPainter(max(8, size - 2))
        self._inset_label = TextPainter(max(8, size - 3))
        self._marks = RobotMarks(mujoco, self.model, self.data, self.camera_pose)
        self._obstacle_labels = ObstacleLabels(
            run.sketch, self._labels, self._marks, self.renderer.linear_depth
        )
        main = self.views[0]
        half_width = max(1.0, height / 320)
        coverage = self._coverage = Coverage(width, height)
        self._fixed_trail: FixedTrail | None = None
        self._moving_trail: MovingTrail | None = None
        self._red_fixed: FixedTrail | None = None  # the collision's stretches, in red
        self._red_moving: MovingTrail | None = None
        self._red_inset: MovingTrail | None = None
        self._dashes: PathDashes | None = None
        self._inset_dashes: PathDashes | None = None
        sketch = run.sketch
        if self.overview is not None:
            image, static = self._without_robot(main)
            pose = self.camera_pose(self.camera)
            fixed = (pose, main, coverage, half_width, self.renderer.raw_depth, static)
            background = image if settings.preset == "cpu" else None
            self._fixed_trail = FixedTrail(self.positions, *fixed, background)
            if self._alerted:
                self._red_fixed = FixedTrail(
                    self.positions, *fixed, background, rgb=COLLISION_RGB, shown=alert
                )
            self._obstacle_labels.fix(image, static, main, pose)
        else:
            moving = (main, coverage, TRAIL_HALF_WIDTH_M, sketch.prisms)
            self._moving_trail = MovingTrail(self.positions, *moving)
            if self._alerted:
                self._red_moving = MovingTrail(
                    self.positions, *moving, rgb=COLLISION_RGB, shown=alert
                )
            self._dashes = PathDashes(
                sketch.dashes, sketch.dash_tangents, main, coverage, sketch.prisms
            )
        self._inset_trail: MovingTrail | None = None
        if len(self.views) > 1:
            inset = (self.views[1], coverage, TRAIL_HALF_WIDTH_M, sketch.prisms)
            self._inset_trail = MovingTrail(self.positions, *inset)
            if self._alerted:
                self._red_inset = MovingTrail(
                    self.positions, *inset, rgb=COLLISION_RGB, shown=alert
                )
            self._inset_dashes = PathDashes(
                sketch.dashes, sketch.dash_tangents, self.views[1], coverage, sketch.prisms
            )

    # -- set-up ---------------------------------------------------------------------

    def legend_items(self) -> list[str]:
        """The legend's entries for this video: only what it can show.

        The C-space band and the obstacles only in a scene with obstacles, the red
        "collision" only for a run that touches one or enters a ``W_i``, the robot
        (and its marker ring) only in the overview, where it can be small.
        """
        items = ["path"]
        if self.run.sketch.names:
            items += ["C-space W_i", "obstacle"]
        items.append("trail")
        if self._alerted:
            items.append("collision")
        if self.settings.camera == names.OVERVIEW_CAMERA:
            items.append("robot")
        return [*items, "grid 1 m"]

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
        if self._mover is not None:  # moving obstacles: their mocap bodies at the step's time
            self._mover.move(self.data, float(self.t[step]))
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
        self._marks.forget()
        frame, _ = self.renderer.render(self.data, self.views, depth=False)
        main = self.views[0]
        pose = self.camera_pose(self.camera)
        alert = self.run.narration.alert(step) if len(self.run.narration.state) else False
        focus = self.positions[step]
        if self._fixed_trail is not None:
            outline = self.robot_outline(main)
            self._fixed_trail.draw(frame, step, outline)
            if self._red_fixed is not None:
                self._red_fixed.draw(frame, step, outline)
        if self._moving_trail is not None:
            outline = self.robot_outline(main)
            if self._dashes is not None:
                self._dashes.draw(frame, pose, focus, outline)
            self._moving_trail.draw(frame, step, pose, outline)
            if self._red_moving is not None:
                self._red_moving.draw(frame, step, pose, outline)
        self._obstacle_labels.draw(frame, main, pose)
        if self.overview is not None:
            self._marks.mark(frame, main, alert=alert)
        elif alert:  # a close main view: a red border round the picture
            top, bottom = self.caption_px, self.settings.height - self.legend_px
            frame_box(frame, 3, top + 3, self.settings.width - 6, bottom - top - 6,
                      COLLISION_RGB, 3)  # fmt: skip
        if self._inset_trail is not None:
            inset = self.views[1]
            inset_pose = self.camera_pose(inset.camera)
            outline = self.robot_outline(inset)
            if self._inset_dashes is not None:
                self._inset_dashes.draw(frame, inset_pose, focus, outline)
            self._inset_trail.draw(frame, step, inset_pose, outline)
            if self._red_inset is not None:
                self._red_inset.draw(frame, step, inset_pose, outline)
            if alert:
                frame_box(frame, inset.left, inset.top, inset.width, inset.height,
                          COLLISION_RGB, 3)  # fmt: skip
            else:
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
            words = self.run.narration.words(step)
            self._caption.draw(frame, left, words, ALERT_RGB if alert else WORDS_RGB)
            self._legend.draw(frame)
        return frame

    def _without_robot(self, view: View) -> tuple[np.ndarray, np.ndarray]:
        """The image ``(H, W, 3)`` and depth buffer ``(H, W)`` of ``view`` without the robot.

        The robot is put 50 m under the floor (the floor hides it) and the view drawn;
        then the state of step 0 is restored.
        """
        self.pose(0)
        z = self.run.base_qpos + 2
        self.data.qpos[z] -= 50.0
        self._mujoco.mj_kinematics(self.model, self.data)
        self._mujoco.mj_camlight(self.model, self.data)
        image, depth = self.renderer.render(self.data, [view], depth=[view])
        static = depth.copy()
        self.pose(0)
        return image, static

    def _caption_left(self, step: int, *, title: bool) -> str:
        speed = float(self.run.narration.speed[step])
        text = f"t = {self.t[step]:5.2f} s   {speed:4.2f} m/s"
        return f"{self.title}   {text}" if title else text

    def robot_outline(self, view: View) -> Silhouette | None:
        """The robot's silhouette in ``view`` (:meth:`RobotMarks.outline`)."""
        return self._marks.outline(view)
