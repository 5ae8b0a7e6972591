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
import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from controllers.scenario.resolved import ResolvedScenario
from patrolnav_mj.mujoco import names
from patrolnav_mj.scenarios.render_settings import RenderSettings
from patrolnav_mj.video.coverage import CameraPose, Coverage
from patrolnav_mj.video.framing import OverviewFrame, content_points, frame_overview
from patrolnav_mj.video.glview import SceneRenderer, View
from patrolnav_mj.video.narration import Narration, narrate
from patrolnav_mj.video.occlusion import RGB, Prisms, Silhouette, blend, pixels_of
from patrolnav_mj.video.overlay import (
    ALERT_RGB,
    COLLISION_RGB,
    TEXT_DARK,
    WORDS_RGB,
    CaptionBar,
    Strip,
    TextPainter,
    font_size_for,
    frame_box,
    legend_strip,
)
from patrolnav_mj.video.path_dashes import PathDashes
from patrolnav_mj.video.trail import FixedTrail, MovingTrail, project

DEFAULT_FOOTPRINT_M = 0.12
"""The footprint radius the chase and follow cameras of ``robot.xml`` are placed for."""

TRAIL_HALF_WIDTH_M = 0.012
"""Half the trail's width on the floor, for moving cameras (m)."""

CSPACE_RENDER_RGBA = (0.7, 0.6, 0.1, 0.4)
"""The C-space discs' colour in the videos (visual only, on the renderer's copy)."""

ROBOT_TOP_M = 0.1
"""The chassis' top plate, nose and control-point marker are below this height above the
axle (m; the marker's top is at 0.082 m for the default robot)."""

LABEL_DEPTH_TOLERANCE_M = 0.3
"""A label's box may see things this much nearer than its anchor (the prism's own top)."""

RING_COLOURS = ((30, 30, 30), (255, 255, 255))
"""The marker ring: a dark outline under a white line."""

ALERT_RING_COLOURS = ((255, 255, 255), COLLISION_RGB)
"""The ring during a collision or an entry into a ``W_i``: red on a white outline."""

PATH_GROUP = 5
"""The geom group the renderer's copy puts the path markers in: a close view hides it
(:attr:`View.hidden_groups`) and draws :class:`PathDashes` instead."""

DASH_SPACING_M = 0.08
"""One close-range dash every this much along the path (m), as the scene's markers."""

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
      prisms: the physical obstacles as elliptic prisms (what hides the trail).
      dashes: the close-range dashes' centres on the path ``(D, 2)`` (m).
      dash_tangents: the path's unit tangent there ``(D, 2)``.
    """

    path: np.ndarray
    cspace: tuple[np.ndarray, ...]
    physical: tuple[np.ndarray, ...]
    names: tuple[str, ...]
    centres: np.ndarray
    footprint_radius: float
    prisms: Prisms
    dashes: np.ndarray = dataclasses.field(default_factory=lambda: np.empty((0, 2)))
    dash_tangents: np.ndarray = dataclasses.field(default_factory=lambda: np.empty((0, 2)))


def spaced(points: np.ndarray, spacing: float) -> np.ndarray:
    """Indices of ``points`` ``(M, 2)``, greedily kept at least ``spacing`` apart (m)."""
    kept: list[int] = []
    chosen = np.empty((0, 2))
    for index, point in enumerate(points):
        if len(chosen) == 0 or np.min(np.hypot(*(chosen - point).T)) >= spacing:
            kept.append(index)
            chosen = np.vstack([chosen, point])
    return np.array(kept, dtype=np.int64)


def step_flags(result: Any, problem: ResolvedScenario) -> tuple[np.ndarray, np.ndarray]:
    """Per logged step ``(K,)``: the obstacle the robot touches and the ``W_i`` it is in (-1).

    Contacts are the rollout's (time, robot geom, obstacle geom, distance) at every step
    (``obstacle_<name>`` geoms); "inside" is ``w_i < 0`` at the controlled point.
    """
    t = result.t
    obstacles = problem.obstacles
    touching = np.full(len(t), -1, dtype=np.int64)
    inside = np.full(len(t), -1, dtype=np.int64)
    if not obstacles or len(t) == 0:
        return touching, inside
    index = {names.obstacle_geom(w.name): i for i, w in enumerate(obstacles)}
    dt = float(t[1] - t[0]) if len(t) > 1 else 1.0
    for time_s, _, obstacle_geom, _ in result.contacts:
        if obstacle_geom in index:
            touching[min(len(t) - 1, round((time_s - float(t[0])) / dt))] = index[obstacle_geom]
    values = np.column_stack([w.w(result.positions) for w in obstacles])
    smallest = np.argmin(values, axis=1)
    entered = values[np.arange(len(t)), smallest] < 0
    inside[entered] = smallest[entered]
    return touching, inside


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
      alert: ``(K,)`` the steps where the robot touches an obstacle or the controlled
        point is inside a ``W_i`` (the trail's red stretches).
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
    alert: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0, dtype=bool))

    @classmethod
    def of(cls, problem: ResolvedScenario, result: Any) -> RecordedRun:
        """From a ``RolloutResult`` (:mod:`patrolnav_mj.mujoco.rollout`) with ``record_states``."""
        from patrolnav_mj.scenarios.validation import path_samples

        if result.qpos is None:
            raise ValueError("rendering needs a rollout with record_states=True")
        from patrolnav_mj.mujoco.scene import OBSTACLE_HEIGHT

        obstacles = problem.obstacles
        samples = path_samples(problem)
        physical = result.scene.physical
        prisms = Prisms(
            np.array([e.center for e in physical], dtype=float).reshape(-1, 2),
            np.array([e.matrix for e in physical], dtype=float).reshape(-1, 2, 2),
            np.array([e.rho for e in physical], dtype=float),
            OBSTACLE_HEIGHT,
        )
        path = np.asarray(samples, dtype=float).reshape(-1, 2)
        dashes = path[spaced(path, DASH_SPACING_M)] if len(path) else path
        sketch = SceneSketch(
            path=path,
            cspace=tuple(w.boundary(64) for w in obstacles),
            physical=tuple(shape.boundary(64) for shape in result.scene.physical),
            names=tuple(w.name for w in obstacles),
            centres=np.array([w.center for w in obstacles], dtype=float).reshape(-1, 2),
            footprint_radius=float(problem.scenario.robot.footprint_radius),
            prisms=prisms,
            dashes=dashes,
            dash_tangents=problem.geometry.tangent(dashes) if len(dashes) else dashes,
        )
        positions = result.positions
        if obstacles:
            barrier = np.column_stack([1.0 / np.maximum(w.w(positions), 1e-12) for w in obstacles])
        else:
            barrier = np.zeros((len(positions), 0))
        metrics = result.metrics
        reached = metrics.time_to_path_s if metrics.reached_path else None
        touching, inside = step_flags(result, problem)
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
            touching=touching,
            inside=inside,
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
            (touching >= 0) | (inside >= 0),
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
        self._rings: dict[tuple[int, int, int], list[tuple[np.ndarray, np.ndarray]]] = {}
        self._outlines: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._robot_parts()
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
        self._static_labels: list[tuple[np.ndarray, np.ndarray]] | None = None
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
            shown = self._labels_in_view(static, main, pose)
            self._static_labels = self._label_layers(image, shown, main, pose)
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
        self._outlines = {}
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
        self._draw_labels(frame, main, pose)
        if self.overview is not None:
            self._mark_robot(frame, main, alert=alert)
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

    def _label_layers(
        self, image: np.ndarray, shown: np.ndarray, view: View, pose: CameraPose
    ) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per obstacle, the pixels its label changes and their colours (:data:`RGB`).

        Drawn once on the scene without the robot: nothing else moves in a fixed
        camera's picture, so a frame copies them in (except a label the robot is under).
        An obstacle whose label does not show has no pixels.
        """
        left, top, _, _, _, _ = self._label_boxes(view, pose)
        layers = []
        for index, name in enumerate(self.run.sketch.names):
            if not shown[index]:
                layers.append((np.empty(0, dtype=np.int64), np.empty(0, dtype=RGB)))
                continue
            drawn = image.copy()
            self._labels.draw(drawn, name, int(left[index]), int(top[index]), TEXT_DARK,
                              halo=(255, 255, 255))  # fmt: skip
            changed = np.flatnonzero(np.any(drawn != image, axis=2).ravel())
            layers.append((changed, pixels_of(drawn)[changed]))
        return layers

    def _caption_left(self, step: int, *, title: bool) -> str:
        speed = float(self.run.narration.speed[step])
        text = f"t = {self.t[step]:5.2f} s   {speed:4.2f} m/s"
        return f"{self.title}   {text}" if title else text

    def _ring(self, gap: float, phase: tuple[int, int]) -> list[tuple[np.ndarray, np.ndarray]]:
        """The marker ring's two layers (offsets ``(N, 2)``, coverage ``(N,)``), cached.

        ``gap`` is its radius (pixels, in quarter pixels), ``phase`` the centre's
        sub-pixel position (quarter pixels).
        """
        key = (round(gap * 4), *phase)
        if key not in self._rings:
            size = 2 * math.ceil(gap + 4) + 1
            coverage = Coverage(size, size)
            view = View(0, 0, 0, size, size)
            centre = np.array([size // 2 + phase[0] / 4, size // 2 + phase[1] / 4])
            angles = np.linspace(0.0, 2 * math.pi, 33)
            circle = centre + key[0] / 4 * np.column_stack([np.cos(angles), np.sin(angles)])
            valid = np.ones(len(circle), dtype=bool)
            layers = []
            for half_width in (1.6, 0.7):
                flat, alpha = coverage.polyline(circle, valid, half_width, view)
                rows, columns = np.divmod(flat, size)
                offsets = np.column_stack([columns - size // 2, rows - size // 2])
                layers.append((offsets, alpha))
            self._rings[key] = layers
        return self._rings[key]

    def _mark_robot(self, frame: np.ndarray, view: View, *, alert: bool = False) -> None:
        """A ring around the robot where it is small, so the eye finds it at once.

        Drawn outside the robot's projected footprint: it never covers the robot.
        With ``alert`` (a collision, or the controlled point inside a ``W_i``) the ring
        is red and drawn whatever the robot's size.
        """
        pixels, front = self._robot_extent(view)
        if not np.all(front):
            return
        centre = pixels[:16].mean(axis=0)  # the chassis rim's bottom
        across = float(np.max(np.ptp(pixels, axis=0)))
        if across > MARKED_BELOW_PX and not alert:
            return
        gap = across / 2 + max(3.0, 0.25 * across) + 2.0
        base = np.floor(centre).astype(int)
        phase = (int((centre[0] - base[0]) * 4), int((centre[1] - base[1]) * 4))
        height, width = frame.shape[:2]
        colours = ALERT_RING_COLOURS if alert else RING_COLOURS
        for (offsets, alpha), rgb in zip(self._ring(gap, phase), colours, strict=True):
            columns, rows = base[0] + offsets[:, 0], base[1] + offsets[:, 1]
            inside = (columns >= 0) & (columns < width) & (rows >= 0) & (rows < height)
            blend(frame, rows[inside] * width + columns[inside], alpha[inside], rgb)

    def _robot_parts(self) -> None:
        """What :meth:`_robot_extent` projects, read from the model once.

        The chassis is a cylinder (its rim, a little wider, at its bottom and at
        ``ROBOT_TOP_M`` above the axle: the top plate, the nose and the control-point
        marker are below); every other geom of the robot (wheels, casters) by the
        corners of its bounding box in its own frame (``geom_aabb``).
        """
        mujoco, model = self._mujoco, self.model
        base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, names.BASE_BODY)
        chassis = {
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n)
            for n in (names.CHASSIS_GEOM, names.CHASSIS_VISUAL)
        }
        self._base_body = base
        parts = [
            g
            for g in range(model.ngeom)
            if model.body_rootid[model.geom_bodyid[g]] == base and g not in chassis
        ]
        self._part_geoms = np.array(parts, dtype=np.int64)
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
        aabb = model.geom_aabb[self._part_geoms]  # centre (3), half sizes (3), geom frame
        self._part_corners = aabb[:, None, :3] + signs[None, :, :] * aabb[:, None, 3:]
        geom = next(iter(chassis))
        radius = max(float(model.geom_size[g][0]) for g in chassis) * 1.03 + 0.003
        bottom = float(model.geom_pos[geom][2] - model.geom_size[geom][1])
        angles = np.linspace(0.0, 2 * math.pi, 16, endpoint=False)
        ring = radius * np.column_stack([np.cos(angles), np.sin(angles), np.zeros(16)])
        lift = np.array([[0.0, 0.0, bottom], [0.0, 0.0, ROBOT_TOP_M]])
        self._rim = np.vstack([ring + lift[0], ring + lift[1]])

    def _robot_extent(self, view: View) -> tuple[np.ndarray, np.ndarray]:
        """Pixels ``(N, 2)`` of points around every part of the robot, and which are in front.

        The chassis rim and the corners of the other parts' boxes (:meth:`_robot_parts`)
        at the current state; their convex hull holds the robot's image. Computed once
        per frame and view.
        """
        key = view.camera * 100000 + view.left * 1000 + view.top
        if key not in self._outlines:
            data = self.data
            pose = self.camera_pose(view.camera)
            rotation = data.xmat[self._base_body].reshape(3, 3)
            rim = data.xpos[self._base_body] + self._rim @ rotation.T
            matrices = data.geom_xmat[self._part_geoms].reshape(-1, 3, 3)
            corners = self._part_corners @ matrices.transpose(0, 2, 1)
            corners += data.geom_xpos[self._part_geoms][:, None, :]
            points = np.vstack([rim, corners.reshape(-1, 3)])
            self._outlines[key] = project(points, pose, view)
        return self._outlines[key]

    def robot_outline(self, view: View) -> Silhouette | None:
        """The robot's silhouette in ``view``: a convex region of the image holding it.

        ``None`` when part of the robot is behind the camera (then nothing is hidden).
        """
        pixels, front = self._robot_extent(view)
        if not np.all(front):
            return None
        return Silhouette.of(pixels)

    def _robot_box(self, view: View) -> tuple[float, float, float, float] | None:
        """The robot's bounding box in ``view`` (left, top, right, bottom; pixels), 2 px wider."""
        pixels, front = self._robot_extent(view)
        if not np.any(front):
            return None
        low, high = pixels[front].min(axis=0) - 2, pixels[front].max(axis=0) + 2
        return float(low[0]), float(low[1]), float(high[0]), float(high[1])

    def _label_boxes(self, view: View, pose: CameraPose) -> tuple[np.ndarray, ...]:
        """Per obstacle: its label's box (left, top, width), its anchor and its distance.

        Returns ``(left, top, width, anchor (n, 2), distance (n,), in front (n,))``.
        """
        from patrolnav_mj.mujoco.scene import OBSTACLE_HEIGHT

        sketch = self.run.sketch
        tops = np.column_stack([sketch.centres, np.full(len(sketch.names), OBSTACLE_HEIGHT)])
        pixels, front = project(tops, pose, view)
        distances = -((tops - pose.position) @ pose.rotation)[:, 2]
        widths = np.array([self._labels.width(name) for name in sketch.names])
        left = np.rint(pixels[:, 0] - widths / 2).astype(int)
        top = np.rint(pixels[:, 1] - self._labels.line_height / 2).astype(int)
        return left, top, widths, pixels, distances, front

    def _labels_in_view(self, depth: np.ndarray, view: View, pose: CameraPose) -> np.ndarray:
        """Which obstacles' labels ``(n,)`` fit in ``view`` with nothing in front of them.

        At the label's centre and at the four corners of its box, the depth buffer
        ``depth`` must see nothing nearer than the label's point (less
        ``LABEL_DEPTH_TOLERANCE_M``, the prism's own top).
        """
        names_count = len(self.run.sketch.names)
        shown = np.zeros(names_count, dtype=bool)
        if names_count == 0:
            return shown
        left, top, widths, anchor, distances, front = self._label_boxes(view, pose)
        lines = self._labels.line_height
        height = depth.shape[0]
        for index in range(names_count):
            right, bottom = left[index] + widths[index] - 1, top[index] + lines - 1
            columns = np.array(
                [round(float(anchor[index, 0])), left[index], right, left[index], right]
            )
            rows = np.array(
                [round(float(anchor[index, 1])), top[index], top[index], bottom, bottom]
            )
            if not front[index] or not np.all(view.contains(columns, rows)):
                continue
            seen = self.renderer.linear_depth(depth[height - 1 - rows, columns])
            shown[index] = bool(np.all(seen >= distances[index] - LABEL_DEPTH_TOLERANCE_M))
        return shown

    def _labels_unhidden(self, view: View, pose: CameraPose) -> np.ndarray:
        """Which labels ``(n,)`` a moving camera sees.

        In view, on a prism top it looks down on, and not behind another prism.
        """
        sketch = self.run.sketch
        prisms = sketch.prisms
        left, top, widths, _, _, front = self._label_boxes(view, pose)
        lines = self._labels.line_height
        inside = (
            front
            & (left >= view.left)
            & (left + widths <= view.left + view.width)
            & (top >= view.top)
            & (top + lines <= view.top + view.height)
            & (pose.position[2] > prisms.height)
        )
        for index in np.flatnonzero(inside):
            others = np.arange(len(sketch.names)) != index
            anchor = np.array([[*sketch.centres[index], prisms.height]])
            rest = Prisms(prisms.centres[others], prisms.matrices[others], prisms.rho[others],
                          prisms.height)  # fmt: skip
            inside[index] = not rest.hide(pose.position, anchor)[0]
        return inside

    def _draw_labels(self, frame: np.ndarray, view: View, pose: CameraPose) -> None:
        """The obstacles' names on top of their prisms, where nothing stands in front.

        A label needs its box in view with nothing in front of it (for the fixed
        overview decided once, on the depth of the scene without the robot:
        :meth:`_labels_in_view`; for a moving camera at each frame, from the prisms:
        :meth:`_labels_unhidden`) and its box clear of the robot's: a name never
        covers the robot.
        """
        sketch = self.run.sketch
        if not sketch.names:
            return
        left, top, widths, _, _, _ = self._label_boxes(view, pose)
        robot = self._robot_box(view)
        lines = self._labels.line_height
        if self._static_labels is not None:
            pixels = pixels_of(frame)
            for index, (flat, colours) in enumerate(self._static_labels):
                x0, y0 = int(left[index]), int(top[index])
                if len(flat) and (
                    robot is None
                    or robot[0] > x0 + widths[index]
                    or robot[2] < x0
                    or robot[1] > y0 + lines
                    or robot[3] < y0
                ):
                    pixels[flat] = colours
            return
        shown = self._labels_unhidden(view, pose)
        for index in (int(k) for k in np.flatnonzero(shown)):
            x0, y0 = int(left[index]), int(top[index])
            if robot is not None and not (
                x0 + widths[index] < robot[0]
                or x0 > robot[2]
                or y0 + lines < robot[1]
                or y0 > robot[3]
            ):
                continue  # never over the robot
            name = sketch.names[index]
            self._labels.draw(frame, name, x0, y0, TEXT_DARK, halo=(255, 255, 255), cache=True)
