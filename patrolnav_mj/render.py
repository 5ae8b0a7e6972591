"""Offscreen videos of MuJoCo patrols.

Pipeline: the rollout records the state of every physics step; frame ``k``
shows the state at simulated time ``k / fps`` (so a video lasts exactly the
simulated duration), with overlays drawn into MuJoCo's scene (the trail of
the controlled point) and onto the image (a caption: scenario, time,
switching sign). The model already carries the path markers and the
translucent C-space discs ``W_i`` beside the physical obstacles. Frames are
streamed to ffmpeg (mediapy, the binary from imageio-ffmpeg): memory stays
flat however long the video. The file is written to a temporary name in the
target folder and renamed when complete.

``CPU_PRESET`` turns off what costs most on a software rasteriser (llvmpipe):
shadows, reflections, multisampling and the skybox; the floor grid and two
lights stay.
"""

from __future__ import annotations

import contextlib
import copy
import itertools
import math
import sys
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controllers.errors import InputError
from controllers.scenario import Problem
from patrolnav_mj import names
from patrolnav_mj.atomic import atomic_path, check_writable
from patrolnav_mj.gl import INSTALL_HINT, RenderError

CAMERA_CHOICES = names.CAMERA_CHOICES
TRAIL_POINTS = 150
"""Most line segments in the trail of the controlled point (each geom costs a draw call)."""

TRAIL_WIDTH_PX = 3.0
TRAIL_COLOR = np.array([0.1, 0.35, 0.85, 1.0], dtype=np.float32)
TRAIL_HEIGHT = 0.012
ENCODER_CRF = 30
"""h264 constant rate factor: small files, good enough for these flat scenes."""


@dataclass(frozen=True)
class RenderSettings:
    """Video options, validated before any work (one-line errors).

    Attributes:
      width, height: pixels (even: h264 with yuv420p needs it), 16..4096.
      fps: frames per simulated second, 1..120.
      camera: one of ``CAMERA_CHOICES``.
      preset: ``"cpu"`` (no shadows/reflections/multisampling/skybox) or ``"default"``
        (MuJoCo's visual settings from the model).
    """

    width: int = 640
    height: int = 480
    fps: int = 30
    camera: str = names.OVERVIEW_CAMERA
    preset: str = "cpu"

    def __post_init__(self) -> None:
        for key, value in (("width", self.width), ("height", self.height)):
            if not isinstance(value, int) or not 16 <= value <= 4096:
                raise InputError(f"--{key} must be an integer in [16, 4096], got {value}")
            if value % 2:
                raise InputError(f"--{key} must be even (h264 video), got {value}")
        if not isinstance(self.fps, int) or not 1 <= self.fps <= 120:
            raise InputError(f"--fps must be an integer in [1, 120], got {self.fps}")
        if self.camera not in CAMERA_CHOICES:
            raise InputError(
                f"unknown camera {self.camera!r} (choose from {', '.join(CAMERA_CHOICES)})"
            )
        if self.preset not in ("cpu", "default"):
            raise InputError(f"unknown render preset {self.preset!r} (cpu or default)")


def frame_steps(t: np.ndarray, fps: int) -> np.ndarray:
    """Indices of the logged steps shown by each frame: frame ``k`` at time ``k / fps``."""
    duration = float(t[-1] - t[0])
    count = max(1, round(duration * fps))
    times = t[0] + np.arange(count) / fps
    return np.clip(np.searchsorted(t, times - 1e-9), 0, len(t) - 1)


def apply_preset(model: object, preset: str) -> None:
    """Set the model's visual options for ``preset`` (in place; before creating a Renderer)."""
    if preset != "cpu":
        return
    model.vis.quality.shadowsize = 0
    model.vis.quality.offsamples = 0
    model.light_castshadow[:] = 0
    model.mat_reflectance[:] = 0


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


class FrameRenderer:
    """Renders frames of a recorded rollout (one GL context; use one per process).

    Args:
      problem: the scenario (caption).
      scene: the simulated :class:`~patrolnav_mj.model.SceneModel`.
      qpos: recorded states ``(K, nq)``; positions ``(K, 2)``; sigma ``(K,)``; t ``(K,)``.
    """

    def __init__(
        self,
        problem: Problem,
        scene: object,
        t: np.ndarray,
        qpos: np.ndarray,
        positions: np.ndarray,
        sigma: np.ndarray,
        settings: RenderSettings,
    ) -> None:
        import mujoco

        self._mujoco = mujoco
        self.problem = problem
        self.model = copy.deepcopy(scene.model)  # the preset edits visual options: keep a copy
        self.data = mujoco.MjData(self.model)
        self.t, self.qpos, self.positions, self.sigma = t, qpos, positions, sigma
        self.settings = settings
        self.renderer = make_renderer(self.model, settings)
        self.camera = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, settings.camera)
        from PIL import ImageFont

        self._font = ImageFont.load_default(size=max(12, settings.height // 30))

    def close(self) -> None:
        """Free the GL context."""
        self.renderer.close()

    def render(self, step: int) -> np.ndarray:
        """The frame ``(height, width, 3)`` uint8 of logged step ``step``."""
        mujoco = self._mujoco
        self.data.qpos[:] = self.qpos[step]
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)
        self.renderer.update_scene(self.data, camera=self.camera)
        self._add_trail(step)
        frame = self.renderer.render()
        return self._caption(frame, step)

    def _add_trail(self, step: int) -> None:
        """The controlled point's path so far, as line segments on the floor."""
        scene = self.renderer.scene
        mujoco = self._mujoco
        if step < 1:
            return
        stride = max(1, math.ceil(step / TRAIL_POINTS))
        points = self.positions[: step + 1 : stride]
        if not np.array_equal(points[-1], self.positions[step]):
            points = np.vstack([points, self.positions[step]])
        room = scene.maxgeom - scene.ngeom
        points = points[-(room + 1) :]
        line = mujoco.mjtGeom.mjGEOM_LINE
        zero3, zero9 = np.zeros(3), np.zeros(9)
        for a, b in itertools.pairwise(points):
            geom = scene.geoms[scene.ngeom]
            mujoco.mjv_initGeom(geom, line, zero3, zero3, zero9, TRAIL_COLOR)
            mujoco.mjv_connector(
                geom,
                line,
                TRAIL_WIDTH_PX,
                np.array([a[0], a[1], TRAIL_HEIGHT]),
                np.array([b[0], b[1], TRAIL_HEIGHT]),
            )
            scene.ngeom += 1

    def _caption(self, frame: np.ndarray, step: int) -> np.ndarray:
        from PIL import Image, ImageDraw

        sigma = float(self.sigma[step])
        if abs(sigma) < 1 - 1e-12:
            branch = f"sliding (sigma_eq = {sigma:+.2f})"
        else:
            branch = f"sigma = {sigma:+.0f} ({'F0 + K' if sigma > 0 else 'F0 - K'})"
        text = f"{self.problem.scenario.name}   t = {self.t[step]:5.2f} s   {branch}"
        image = Image.fromarray(frame)
        draw = ImageDraw.Draw(image, "RGBA")
        box = draw.textbbox((0, 0), text, font=self._font)
        pad = 6
        draw.rectangle((4, 4, 4 + box[2] + 2 * pad, 4 + box[3] + 2 * pad), fill=(0, 0, 0, 150))
        draw.text((4 + pad, 4 + pad), text, font=self._font, fill=(255, 255, 255, 255))
        return np.asarray(image)


@dataclass(frozen=True)
class RenderReport:
    """What :func:`render_video` wrote."""

    path: Path
    frames: int
    width: int
    height: int
    fps: int
    duration_s: float


def _configure_ffmpeg() -> None:
    import imageio_ffmpeg
    import mediapy

    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())


@contextlib.contextmanager
def video_writer(path: Path, settings: RenderSettings) -> Iterator[object]:
    """A streaming mediapy writer (h264, ``ENCODER_CRF``)."""
    import mediapy

    _configure_ffmpeg()
    with mediapy.VideoWriter(
        path,
        shape=(settings.height, settings.width),
        fps=settings.fps,
        crf=ENCODER_CRF,
        ffmpeg_args=["-preset", "veryfast"],
    ) as writer:
        yield writer


def render_frames(
    renderer: FrameRenderer, steps: Sequence[int], *, progress: bool, label: str
) -> Iterator[np.ndarray]:
    """Yield the frames of ``steps`` with a progress bar (frames done, time left)."""
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(
            total=len(steps),
            unit="frame",
            desc=label,
            file=sys.stderr,
            disable=not sys.stderr.isatty(),
        )
    try:
        for step in steps:
            yield renderer.render(int(step))
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()


def render_video(
    problem: Problem,
    output: str | Path,
    settings: RenderSettings | None = None,
    *,
    duration: float | None = None,
    progress: bool = False,
    rollout_result: object | None = None,
) -> RenderReport:
    """Simulate a scenario in MuJoCo and write its video to ``output`` (atomically).

    Args:
      problem: the resolved scenario.
      output: the ``.mp4`` path; its folder must exist and be writable.
      settings: size, fps, camera, preset (default from the scenario's ``[render]``).
      duration: simulated seconds (default: the scenario's).
      progress: progress bars on stderr.
      rollout_result: a rollout with recorded states to render instead of simulating.
    """
    from patrolnav_mj.rollout import rollout

    settings = settings or settings_from_scenario(problem)
    target = check_writable(output)
    if target.suffix.lower() != ".mp4":
        raise InputError(f"{target}: the video must be an .mp4 file")
    result = rollout_result or rollout(
        problem, duration=duration, progress=progress, record_states=True
    )
    if result.qpos is None:
        raise ValueError("render_video needs a rollout with record_states=True")
    steps = frame_steps(result.t, settings.fps)
    renderer = FrameRenderer(
        problem, result.scene, result.t, result.qpos, result.positions, result.sigma, settings
    )
    try:
        with atomic_path(target) as temporary, video_writer(temporary, settings) as writer:
            for frame in render_frames(renderer, steps, progress=progress, label="rendering"):
                writer.add_image(frame)
    finally:
        renderer.close()
    return RenderReport(
        path=target,
        frames=len(steps),
        width=settings.width,
        height=settings.height,
        fps=settings.fps,
        duration_s=len(steps) / settings.fps,
    )


def settings_from_scenario(problem: Problem, **overrides: object) -> RenderSettings:
    """The scenario's ``[render]`` defaults with command-line overrides (``None`` = keep)."""
    render = problem.scenario.render
    values = {
        "width": render.width,
        "height": render.height,
        "fps": render.fps,
        "camera": render.camera,
    }
    values.update({k: v for k, v in overrides.items() if v is not None})
    return RenderSettings(**values)
