"""Rendering a recorded rollout with several processes: frame ranges in workers, then joined.

The states are recorded first (the rollout), so frames are independent: each
worker -- a fresh ``python -m patrolnav_mj.video.parallel JOB`` process, so
no GL state is ever inherited through ``fork`` and the caller's main module is
never re-imported -- gets a contiguous range of frames, renders it with its own
GL context and encodes it to a segment; the segments are then joined in order
with ffmpeg's concat demuxer (stream copy, no re-encoding). The result has the
same frames, in the same order, as a serial render (pixels equal up to the
encoder: each segment starts with its own keyframe). Each worker's llvmpipe
gets ``cores // workers`` rasteriser threads so the processes do not fight
over the cores.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import selectors
import subprocess
import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from patrolnav_mj.scenarios.render_settings import RenderSettings
from patrolnav_mj.support import signals
from patrolnav_mj.support.progress import progress_bar
from patrolnav_mj.video.encoder import DETERMINISTIC_ARGS, video_writer
from patrolnav_mj.video.frames import FrameRenderer, RecordedRun
from patrolnav_mj.video.gl import RenderError

MIN_FRAMES_PER_WORKER = 60
"""Below this many frames per worker, the start-up of a process is not worth it."""


@dataclass(frozen=True)
class SegmentJob:
    """One worker's share: ``steps`` (logged step per frame) into ``path``."""

    run: RecordedRun
    steps: np.ndarray
    path: str
    settings: RenderSettings


def default_workers() -> int:
    """One worker per core the process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def worker_count(requested: int | None, frames: int) -> int:
    """How many workers to use for ``frames`` frames (``None``: all cores)."""
    workers = default_workers() if requested is None else max(1, int(requested))
    return max(1, min(workers, frames // MIN_FRAMES_PER_WORKER))


def _print_count(count: int) -> None:
    print(count, flush=True)


def render_segment(job: SegmentJob, report: Callable[[int], object] | None = None) -> None:
    """Render and encode one range of frames, calling ``report(n)`` every 10 frames.

    The default report prints ``n`` on a line, which the parent of a worker reads.
    """
    report = report or _print_count
    renderer = FrameRenderer(job.run, job.settings)
    try:
        with video_writer(Path(job.path), job.settings) as writer:
            for index, step in enumerate(job.steps):
                writer.add_image(renderer.render(int(step)))
                if index % 10 == 9:
                    report(10)
    finally:
        renderer.close()
    report(len(job.steps) % 10)


def concatenate(segments: list[Path], output: Path) -> None:
    """Join mp4 segments in order into ``output`` without re-encoding."""
    import imageio_ffmpeg

    listing = Path(segments[0]).parent / "segments.txt"
    listing.write_text("".join(f"file '{s.resolve()}'\n" for s in segments))
    command = [
        imageio_ffmpeg.get_ffmpeg_exe(), "-loglevel", "error", "-y", "-f", "concat",
        "-safe", "0", "-i", str(listing), "-c", "copy", *DETERMINISTIC_ARGS[:4], "-f", "mp4",
        str(output),
    ]  # fmt: skip
    try:
        subprocess.run(command, check=True, capture_output=True, start_new_session=True)
    except subprocess.CalledProcessError as error:
        last = (error.stderr or b"").decode("utf-8", "replace").strip().splitlines()[-1:]
        failure = RenderError(
            f"{output}: joining the video segments failed: {last[0] if last else 'no message'}"
        )
        raise signals.translate(failure) from None


def render_parallel(
    run: RecordedRun,
    steps: np.ndarray,
    output: Path,
    settings: RenderSettings,
    workers: int,
    *,
    progress: bool = False,
) -> None:
    """Render ``steps`` ``(N,)`` (logged step per frame) of ``run`` with ``workers`` processes.

    The segments are joined into the path ``output``.
    """
    chunks = [c for c in np.array_split(np.asarray(steps), workers) if len(c)]
    environment = dict(os.environ, LP_NUM_THREADS=str(max(1, default_workers() // len(chunks))))
    bar = progress_bar(len(steps), unit="frame", label="rendering", enabled=progress)
    with tempfile.TemporaryDirectory(prefix="patrolnav-render-") as folder:
        jobs = [
            SegmentJob(run, chunk, str(Path(folder) / f"segment{index:03d}.mp4"), settings)
            for index, chunk in enumerate(chunks)
        ]
        processes = []
        try:
            # the first range is rendered here, the others by fresh worker processes
            for index, job in enumerate(jobs[1:], start=1):
                job_file = Path(folder) / f"job{index:03d}.pickle"
                job_file.write_bytes(pickle.dumps(job))
                processes.append(
                    signals.start_child(  # own session: a terminal's Ctrl-C reaches us only
                        [sys.executable, "-m", "patrolnav_mj.video.parallel", str(job_file)],
                        stdout=subprocess.PIPE,
                        stderr=subprocess.PIPE,
                        env=environment,
                        text=True,
                    )
                )
            render_segment(jobs[0], report=(bar.update if bar is not None else (lambda n: None)))
            _follow(processes, bar)
        except BaseException:
            for process in processes:  # SIGTERM: a worker ends its own encoder, then exits
                with contextlib.suppress(ProcessLookupError):
                    process.terminate()
            for process in processes:
                signals.stop_child(process)
            raise
        finally:
            if bar is not None:
                bar.close()
        concatenate([Path(job.path) for job in jobs], output)


def _follow(processes: list[subprocess.Popen[str]], bar: Any) -> None:
    """Wait for the workers, advancing the progress bar; raise if one failed."""
    selector = selectors.DefaultSelector()
    for process in processes:
        if process.stdout is not None:  # started with stdout=PIPE: always
            selector.register(process.stdout, selectors.EVENT_READ)
    open_streams = len(selector.get_map())
    while open_streams:
        for key, _ in selector.select(timeout=1.0):
            stream: Any = key.fileobj
            line = stream.readline()
            if not line:
                selector.unregister(key.fileobj)
                open_streams -= 1
            elif bar is not None and line.strip().isdigit():
                bar.update(int(line))
    for process in processes:
        _, error = process.communicate()
        if process.returncode != 0:
            last = (error or "").strip().splitlines()[-1:] or ["no message"]
            failure = RenderError(f"a render worker failed (exit {process.returncode}): {last[0]}")
            raise signals.translate(failure)


def main(argv: list[str]) -> int:
    """Worker entry point: ``python -m patrolnav_mj.video.parallel JOB.pickle``.

    The job file is written by :func:`render_parallel` in its private temporary folder.
    """
    job = pickle.loads(Path(argv[0]).read_bytes())
    with signals.handled():
        try:
            render_segment(job)
        except KeyboardInterrupt as error:  # SIGTERM from the parent: encoder ended, quiet
            return signals.exit_status(error)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
