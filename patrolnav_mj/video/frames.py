"""Frames of a recorded MuJoCo rollout: the renderer and what it draws.

Frame ``k`` shows the state logged at simulated time ``k / fps`` (:func:`frame_steps`),
with the trail of the controlled point and a caption (:mod:`.overlay`). The model
already carries the path markers and the translucent C-space discs ``W_i`` beside
the physical obstacles.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np

from controllers.scenario.resolved import ResolvedScenario
from patrolnav_mj.mujoco.visual import apply_preset
from patrolnav_mj.scenarios.render_settings import RenderSettings
from patrolnav_mj.video.gl import INSTALL_HINT, RenderError
from patrolnav_mj.video.overlay import CaptionPainter, rasterize_polyline

TRAIL_POINTS = 400
"""Most vertices of the trail polyline of the controlled point."""

TRAIL_RGB = (25, 90, 215)
TRAIL_HEIGHT = 0.012


def frame_steps(t: np.ndarray, fps: int) -> np.ndarray:
    """Indices of the logged steps shown by each frame: frame ``k`` at time ``k / fps``."""
    duration = float(t[-1] - t[0])
    count = max(1, round(duration * fps))
    times = t[0] + np.arange(count) / fps
    return np.clip(np.searchsorted(t, times - 1e-9), 0, len(t) - 1)


def make_renderer(model: object, settings: RenderSettings):  # noqa: ANN201
    """A ``mujoco.Renderer`` for ``settings`` (framebuffer grown if needed)."""
    import mujoco

    model.vis.global_.offwidth = max(model.vis.global_.offwidth, settings.width)
    model.vis.global_.offheight = max(model.vis.global_.offheight, settings.height)
    apply_preset(model, settings.preset)
    try:
        renderer = mujoco.Renderer(model, settings.height, settings.width, max_geom=20000)
    except Exception as error:
        raise RenderError(f"cannot create an OpenGL context ({error}): {INSTALL_HINT}") from None
    if settings.preset == "cpu":
        flags = renderer.scene.flags
        for flag in (
            mujoco.mjtRndFlag.mjRND_SHADOW,
            mujoco.mjtRndFlag.mjRND_REFLECTION,
            mujoco.mjtRndFlag.mjRND_SKYBOX,
        ):
            flags[flag] = 0
    return renderer


@dataclass(frozen=True)
class RecordedRun:
    """A rollout as the renderer needs it (picklable, for worker processes).

    Attributes:
      title: the caption's first words (the scenario name).
      model: the simulated ``MjModel``.
      t: logged times ``(K,)`` (s); qpos: states ``(K, nq)``; positions: the
        controlled point ``(K, 2)`` (m); sigma: the branch in force ``(K,)``.
    """

    title: str
    model: object
    t: np.ndarray
    qpos: np.ndarray
    positions: np.ndarray
    sigma: np.ndarray

    @classmethod
    def of(cls, problem: ResolvedScenario, result: object) -> RecordedRun:
        """From a ``RolloutResult`` (:mod:`patrolnav_mj.mujoco.rollout`) with ``record_states``."""
        if result.qpos is None:
            raise ValueError("rendering needs a rollout with record_states=True")
        return cls(
            problem.scenario.name,
            result.scene.model,
            result.t,
            result.qpos,
            result.positions,
            result.sigma,
        )


class FrameRenderer:
    """Renders frames of a recorded rollout (one GL context; use one per process).

    Args:
      run: the recorded rollout (its model is copied: the preset edits visual options).
      settings: size, camera, preset.
    """

    def __init__(self, run: RecordedRun, settings: RenderSettings) -> None:
        import mujoco

        self._mujoco = mujoco
        self.title = run.title
        self.model = copy.deepcopy(run.model)
        self.data = mujoco.MjData(self.model)
        self.t, self.qpos, self.positions, self.sigma = run.t, run.qpos, run.positions, run.sigma
        self.settings = settings
        self.renderer = make_renderer(self.model, settings)
        self.camera = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, settings.camera)
        self._fixed_camera = (
            int(self.model.cam_mode[self.camera]) == int(mujoco.mjtCamLight.mjCAMLIGHT_FIXED)
            and int(self.model.cam_bodyid[self.camera]) == 0
        )
        self._trail_pixels = np.empty(0, dtype=np.int64)
        self._trail_end = 0
        self._captions = CaptionPainter(max(12, settings.height // 30))

    def close(self) -> None:
        """Free the GL context."""
        self.renderer.close()

    def render(self, step: int) -> np.ndarray:
        """The frame ``(height, width, 3)`` uint8 of logged step ``step``."""
        mujoco = self._mujoco
        self.data.qpos[:] = self.qpos[step]
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)  # tracking cameras use body positions
        self.renderer.update_scene(self.data, camera=self.camera)
        frame = self.renderer.render()
        frame = self._draw_trail(frame, step)
        return self._caption(frame, step)

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates ``(M, 2)`` of world points ``(M, 3)`` and which are in front."""
        position = self.data.cam_xpos[self.camera]
        rotation = self.data.cam_xmat[self.camera].reshape(3, 3)
        local = (points - position) @ rotation  # camera frame: x right, y up, -z forward
        depth = -local[:, 2]
        front = depth > 1e-6
        half_fov = math.radians(self.model.cam_fovy[self.camera]) / 2
        focal = 0.5 * self.settings.height / math.tan(half_fov)
        safe = np.where(front, depth, 1.0)
        u = 0.5 * self.settings.width + focal * local[:, 0] / safe
        v = 0.5 * self.settings.height - focal * local[:, 1] / safe
        return np.stack([u, v], axis=1), front

    def _draw_trail(self, frame: np.ndarray, step: int) -> np.ndarray:
        """The controlled point's path so far, projected and painted onto the frame.

        One polyline painted into the image costs far less than hundreds of line geoms
        in MuJoCo's scene on a software rasteriser. The trail lies on the floor, so it
        is only wrong where an obstacle stands in front of it. For a fixed camera the
        painted pixels are kept and only the new segments are rasterised each frame.
        """
        if step < 1:
            return frame
        flat = frame.reshape(-1, 3)
        if self._fixed_camera:
            end = step + 1
            if end < self._trail_end:  # an earlier frame than the last one: start over
                self._trail_pixels = np.empty(0, dtype=np.int64)
                self._trail_end = 0
            if end > self._trail_end:
                start = max(0, self._trail_end - 1)
                world = np.column_stack(
                    [self.positions[start:end], np.full(end - start, TRAIL_HEIGHT)]
                )
                pixels, front = self.project(world)
                new = rasterize_polyline(pixels[front], self.settings.width, self.settings.height)
                self._trail_pixels = np.union1d(self._trail_pixels, new)
                self._trail_end = end
            flat[self._trail_pixels] = TRAIL_RGB
            return frame
        stride = max(1, math.ceil(step / TRAIL_POINTS))
        points = self.positions[: step + 1 : stride]
        if not np.array_equal(points[-1], self.positions[step]):
            points = np.vstack([points, self.positions[step]])
        world = np.column_stack([points, np.full(len(points), TRAIL_HEIGHT)])
        pixels, front = self.project(world)
        flat[rasterize_polyline(pixels[front], self.settings.width, self.settings.height)] = (
            TRAIL_RGB
        )
        return frame

    def _caption(self, frame: np.ndarray, step: int) -> np.ndarray:
        sigma = float(self.sigma[step])
        if abs(sigma) < 1 - 1e-12:
            branch = f"sliding (sigma_eq = {sigma:+.2f})"
        else:
            branch = f"sigma = {sigma:+.0f} ({'F0 + K' if sigma > 0 else 'F0 - K'})"
        text = f"{self.title}   t = {self.t[step]:5.2f} s   {branch}"
        self._captions.draw(frame, text)
        return frame
