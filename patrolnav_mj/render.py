"""Offscreen videos of MuJoCo patrols.

Pipeline: the rollout records the state of every physics step; frame ``k``
shows the state at simulated time ``k / fps`` (so a video lasts exactly the
simulated duration), with overlays drawn into MuJoCo's scene (the trail of
the controlled point) and onto the image (a caption: scenario, time,
switching sign). The model already carries the path markers and the
translucent C-space discs ``W_i`` beside the physical obstacles. Frames are
streamed to ffmpeg (the binary from imageio-ffmpeg, in a session of its own:
see :class:`FfmpegWriter`): memory stays flat however long the video. The
file is written to a temporary name in the target folder and renamed when
complete.

``CPU_PRESET`` turns off what costs most on a software rasteriser (llvmpipe):
shadows, reflections, multisampling and the skybox; the floor grid and two
lights stay.
"""

from __future__ import annotations

import contextlib
import copy
import math
import queue
import subprocess
import sys
import tempfile
import threading
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controllers.errors import InputError
from controllers.scenario import Problem
from patrolnav_mj import names, signals
from patrolnav_mj.atomic import atomic_path, check_output_target
from patrolnav_mj.gl import INSTALL_HINT, RenderError

CAMERA_CHOICES = names.CAMERA_CHOICES
TRAIL_POINTS = 400
"""Most vertices of the trail polyline of the controlled point."""

TRAIL_WIDTH_PX = 3
TRAIL_RGB = (25, 90, 215)
TRAIL_HEIGHT = 0.012
ENCODER_CRF = 30
"""h264 constant rate factor: small files, good enough for these flat scenes."""

ENCODER_ARGS = ["-preset", "ultrafast", "-threads", "1"]
"""x264's cheapest preset on one thread: the encoder competes with the software
rasteriser for the same cores, so its CPU time is rendering time lost."""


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
    def of(cls, problem: Problem, result: object) -> RecordedRun:
        """From a :class:`~patrolnav_mj.rollout.RolloutResult` recorded with ``record_states``."""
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


def rasterize_polyline(
    pixels: np.ndarray, width: int, height: int, thickness: int = TRAIL_WIDTH_PX
) -> np.ndarray:
    """Flat pixel indices of a polyline ``(M, 2)`` (column, row) drawn ``thickness`` px wide."""
    if len(pixels) < 2:
        return np.empty(0, dtype=np.int64)
    starts, ends = pixels[:-1], pixels[1:]
    lengths = np.linalg.norm(ends - starts, axis=1)
    counts = np.maximum(2, np.ceil(lengths / 0.5).astype(np.int64) + 1)
    counts = np.minimum(counts, 4 * (width + height))  # a segment cut by the view: bounded
    owner = np.repeat(np.arange(len(starts)), counts)
    offsets = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    fraction = (offsets / np.repeat(counts - 1, counts))[:, None]
    samples = starts[owner] + fraction * (ends[owner] - starts[owner])
    radius = thickness // 2
    grid = np.arange(-radius, radius + 1)
    disk = np.array(
        [(dx, dy) for dx in grid for dy in grid if dx * dx + dy * dy <= radius * radius + 1]
    )
    cells = np.rint(samples).astype(np.int64)[:, None, :] + disk[None, :, :]
    cells = cells.reshape(-1, 2)
    inside = (
        (cells[:, 0] >= 0) & (cells[:, 0] < width) & (cells[:, 1] >= 0) & (cells[:, 1] < height)
    )
    cells = cells[inside]
    return np.unique(cells[:, 1] * width + cells[:, 0])


class CaptionPainter:
    """Draws one line of text in a dark box onto frames, from a cache of glyph masks.

    Each character is rasterised once (Pillow, FreeType); a frame then costs a few
    numpy blends on the caption's box instead of a full-image round trip through PIL.
    """

    def __init__(self, size: int) -> None:
        from PIL import ImageFont

        self._font = ImageFont.load_default(size=size)
        ascent, descent = self._font.getmetrics()
        self._height = ascent + descent
        self._glyphs: dict[str, tuple[np.ndarray, int]] = {}

    def _glyph(self, char: str) -> tuple[np.ndarray, int]:
        if char not in self._glyphs:
            from PIL import Image, ImageDraw

            advance = max(1, round(self._font.getlength(char)))
            image = Image.new("L", (advance + 2, self._height), 0)
            ImageDraw.Draw(image).text((0, 0), char, font=self._font, fill=255)
            self._glyphs[char] = (np.asarray(image, dtype=np.float32) / 255.0, advance)
        return self._glyphs[char]

    def draw(self, frame: np.ndarray, text: str, origin: tuple[int, int] = (4, 4)) -> None:
        """Paint ``text`` onto ``frame`` ``(H, W, 3)`` uint8 in place."""
        pad = 6
        glyphs = [self._glyph(c) for c in text]
        width = sum(advance for _, advance in glyphs) + 2 * pad + 2
        x0, y0 = origin
        x1 = min(frame.shape[1], x0 + width)
        y1 = min(frame.shape[0], y0 + self._height + 2 * pad)
        alpha = np.zeros((y1 - y0, width), dtype=np.float32)
        cursor = pad
        for mask, advance in glyphs:
            h, w = mask.shape
            piece = alpha[pad : pad + h, cursor : cursor + w]
            np.maximum(piece, mask[: piece.shape[0], : piece.shape[1]], out=piece)
            cursor += advance
        alpha = alpha[:, : x1 - x0, None]
        box = frame[y0:y1, x0:x1].astype(np.float32) * 0.42  # dark translucent box
        frame[y0:y1, x0:x1] = (box + (255.0 - box) * alpha).astype(np.uint8)


@dataclass(frozen=True)
class RenderReport:
    """What :func:`render_video` wrote."""

    path: Path
    frames: int
    width: int
    height: int
    fps: int
    duration_s: float


class EncoderError(RenderError):
    """The video encoder (ffmpeg) failed; the message is its last line (one line, exit 2)."""


class FfmpegWriter:
    """Raw RGB frames piped to ffmpeg (the binary of imageio-ffmpeg), encoded to h264.

    The encoder runs in a session of its own (:func:`patrolnav_mj.signals.start_child`):
    a Ctrl-C sent to the terminal's process group reaches patrolnav only, which then
    ends the encoder itself (:meth:`abort`) before removing the temporary file. An
    encoder that fails after a signal reports that signal's interrupt, not an error.
    """

    def __init__(self, path: Path, settings: RenderSettings) -> None:
        import imageio_ffmpeg

        self.path = Path(path)
        self.shape = (settings.height, settings.width, 3)
        command = [
            imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error",
            "-f", "rawvideo", "-vcodec", "rawvideo", "-pix_fmt", "rgb24",
            "-s", f"{settings.width}x{settings.height}", "-r", f"{settings.fps}", "-i", "-",
            "-an", "-vcodec", "h264", "-pix_fmt", "yuv420p", "-vb", "0", "-crf", f"{ENCODER_CRF}",
            *ENCODER_ARGS, "-y", str(self.path),
        ]  # fmt: skip
        # ffmpeg's messages: a file without a name, so nothing is left behind
        self._log = tempfile.TemporaryFile()  # noqa: SIM115 (closed by close/abort)
        try:
            self._process = signals.start_child(
                command, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=self._log
            )
        except OSError as error:
            self._log.close()
            raise EncoderError(f"cannot start the video encoder: {error.strerror}") from None

    def add_image(self, frame: np.ndarray) -> None:
        """Write one frame ``(height, width, 3)`` uint8."""
        if frame.shape != self.shape or frame.dtype != np.uint8:
            raise ValueError(f"frame {frame.shape} {frame.dtype} is not {self.shape} uint8")
        try:
            self._process.stdin.write(np.ascontiguousarray(frame).data)
        except (BrokenPipeError, ValueError, OSError):
            self._process.wait()
            raise self._failure() from None

    def close(self) -> None:
        """Finish the video; raise :class:`EncoderError` (or the interrupt) if ffmpeg failed."""
        try:
            with contextlib.suppress(BrokenPipeError, OSError):
                self._process.stdin.close()
            if self._process.wait() != 0:
                raise self._failure()
        finally:
            signals.stop_child(self._process)
            self._log.close()

    def abort(self) -> None:
        """End the encoder at once (the partial output is the caller's to remove)."""
        with contextlib.suppress(ProcessLookupError):
            self._process.kill()
        with contextlib.suppress(BrokenPipeError, OSError):
            self._process.stdin.close()
        signals.stop_child(self._process)
        self._log.close()

    def _failure(self) -> BaseException:
        status = self._process.returncode
        if status is not None and status < 0 and -status in signals.HANDLED:
            return signals.interrupt_for(-status)  # the encoder was stopped by a signal
        self._log.seek(0)
        lines = self._log.read().decode("utf-8", "replace").strip().splitlines()
        last = lines[-1] if lines else "no message"
        return signals.translate(
            EncoderError(f"{self.path}: the video encoder failed (exit {status}): {last}")
        )


class _BackgroundWriter:
    """Feeds frames to a writer from a thread.

    Rendering goes on while a frame is piped to ffmpeg (a write blocks until ffmpeg
    has read the whole frame).
    """

    def __init__(self, writer: FfmpegWriter, depth: int = 4) -> None:
        self._writer = writer
        self._queue: queue.Queue = queue.Queue(maxsize=depth)
        self._error: BaseException | None = None
        self._aborted = False
        self._thread = threading.Thread(target=self._run, name="video-writer", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while True:
            frame = self._queue.get()
            if frame is None:
                return
            if self._error is None and not self._aborted:
                try:
                    self._writer.add_image(frame)
                except BaseException as error:
                    self._error = error

    def add_image(self, frame: np.ndarray) -> None:
        """Queue one frame (raises what the writer thread met)."""
        if self._error is not None:
            raise signals.translate(self._error)
        self._queue.put(frame)

    def close(self) -> None:
        """Wait until every queued frame is written, then finish the video."""
        self._queue.put(None)
        self._thread.join()
        if self._error is not None:
            self._writer.abort()
            raise signals.translate(self._error)
        self._writer.close()

    def abort(self) -> None:
        """Stop now: end the encoder, drop the queued frames."""
        self._aborted = True
        self._writer.abort()  # a write blocked in the thread fails at once
        with contextlib.suppress(queue.Full):
            self._queue.put(None, timeout=10)  # the thread drops frames now: room soon
        self._thread.join(timeout=10)


@contextlib.contextmanager
def video_writer(path: Path, settings: RenderSettings) -> Iterator[_BackgroundWriter]:
    """A streaming h264 writer (``ENCODER_CRF``) fed from a background thread.

    On any exception (an interrupt included) the encoder is ended before the
    exception goes on, so the caller can remove the partial file.
    """
    background = _BackgroundWriter(FfmpegWriter(path, settings))
    try:
        yield background
    except BaseException:
        background.abort()
        raise
    try:
        background.close()  # the encoder finishes the file (a signal may come meanwhile)
    except BaseException:
        background.abort()
        raise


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
    workers: int | None = 1,
) -> RenderReport:
    """Simulate a scenario in MuJoCo and write its video to ``output`` (atomically).

    Args:
      problem: the resolved scenario.
      output: the ``.mp4`` path; its folder must exist and be writable.
      settings: size, fps, camera, preset (default from the scenario's ``[render]``).
      duration: simulated seconds (default: the scenario's).
      progress: progress bars on stderr.
      rollout_result: a rollout with recorded states to render instead of simulating.
      workers: rendering processes (1, the default: this process only; ``None``: one
        per core). Fewer are used for short videos (:func:`parallel_render.worker_count`).
        On a 2-core machine llvmpipe already spreads one renderer over both cores, so
        extra processes gain little there (see the benchmark); they pay off with more cores.
    """
    from patrolnav_mj.parallel_render import render_parallel, worker_count
    from patrolnav_mj.rollout import rollout

    settings = settings or settings_from_scenario(problem)
    target = check_output_target(output)
    if target.suffix.lower() != ".mp4":
        raise InputError(f"{target}: the video must be an .mp4 file")
    result = rollout_result or rollout(
        problem, duration=duration, progress=progress, record_states=True
    )
    run = RecordedRun.of(problem, result)
    steps = frame_steps(result.t, settings.fps)
    count = worker_count(workers, len(steps))
    with atomic_path(target) as temporary:
        if count > 1:
            render_parallel(run, steps, temporary, settings, count, progress=progress)
        else:
            renderer = FrameRenderer(run, settings)
            try:
                with video_writer(temporary, settings) as writer:
                    for frame in render_frames(
                        renderer, steps, progress=progress, label="rendering"
                    ):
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
