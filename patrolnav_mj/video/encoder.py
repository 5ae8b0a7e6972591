"""Streaming h264 encoding: raw frames piped to ffmpeg from a background thread.

Frames are streamed to ffmpeg (the binary from imageio-ffmpeg, in a session of its
own: see :class:`FfmpegWriter`), so memory stays flat however long the video.
"""

from __future__ import annotations

import contextlib
import queue
import subprocess
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import IO

import numpy as np

from patrolnav_mj.scenarios.render_settings import RenderSettings
from patrolnav_mj.support import signals
from patrolnav_mj.video.gl import RenderError

ENCODER_CRF = 28
"""h264 constant rate factor: small files, good enough for these flat scenes."""

ENCODER_ARGS = ["-preset", "ultrafast", "-threads", "1"]
"""x264's cheapest preset on one thread: the encoder competes with the software
rasteriser for the same cores, so its CPU time is rendering time lost."""

DETERMINISTIC_ARGS = ["-map_metadata", "-1", "-fflags", "+bitexact", "-flags:v", "+bitexact"]
"""Output options that make the file a function of the frames alone: no metadata
copied, no muxer or encoder version tag (``bitexact``). With ``-threads 1`` x264 is
deterministic, so the same frames give the same bytes (a re-rendered tracked video,
``make demo``'s ``videos/paper-fig4.mp4``, leaves a clone clean; tested)."""


class EncoderError(RenderError):
    """The video encoder (ffmpeg) failed; the message is its last line (one line, exit 2)."""


class FfmpegWriter:
    """Raw RGB frames piped to ffmpeg (the binary of imageio-ffmpeg), encoded to h264.

    The encoder runs in a session of its own (:func:`patrolnav_mj.support.signals.start_child`):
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
            *ENCODER_ARGS, *DETERMINISTIC_ARGS, "-y", str(self.path),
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
            self._stdin.write(np.ascontiguousarray(frame).data)
        except (BrokenPipeError, ValueError, OSError):
            self._process.wait()
            raise self._failure() from None

    def close(self) -> None:
        """Finish the video; raise :class:`EncoderError` (or the interrupt) if ffmpeg failed."""
        try:
            with contextlib.suppress(BrokenPipeError, OSError):
                self._stdin.close()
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
            self._stdin.close()
        signals.stop_child(self._process)
        self._log.close()

    @property
    def _stdin(self) -> IO[bytes]:
        stream = self._process.stdin
        if stream is None:  # never: the encoder is started with stdin=PIPE
            raise EncoderError(f"{self.path}: the video encoder has no input pipe")
        return stream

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
