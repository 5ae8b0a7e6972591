"""Offscreen videos of MuJoCo patrols: simulate, render the frames, encode, in one call.

Pipeline: the rollout records the state of every physics step; the frames
(:mod:`.frames`) are rendered in this process or in worker processes
(:mod:`.parallel`) and streamed to the encoder (:mod:`.encoder`). The file is
written to a temporary name in the target folder and renamed when complete.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from controllers.scenario.resolved import ResolvedScenario
from patrolnav_mj.scenarios.render_settings import (
    RenderSettings,
    settings_from_scenario,
    video_target,
)
from patrolnav_mj.support.atomic import atomic_path
from patrolnav_mj.support.progress import progress_bar
from patrolnav_mj.video.encoder import video_writer
from patrolnav_mj.video.frames import FrameRenderer, RecordedRun, frame_steps


@dataclass(frozen=True)
class RenderReport:
    """What :func:`render_video` wrote."""

    path: Path
    frames: int
    width: int
    height: int
    fps: int
    duration_s: float


def render_frames(
    renderer: FrameRenderer, steps: Sequence[int] | np.ndarray, *, progress: bool, label: str
) -> Iterator[np.ndarray]:
    """Yield the frames ``(H, W, 3)`` uint8 of logged ``steps`` with a progress bar."""
    bar = progress_bar(len(steps), unit="frame", label=label, enabled=progress)
    try:
        for step in steps:
            yield renderer.render(int(step))
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()


def render_video(
    problem: ResolvedScenario,
    output: str | Path,
    settings: RenderSettings | None = None,
    *,
    duration: float | None = None,
    progress: bool = False,
    rollout_result: Any | None = None,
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
    from patrolnav_mj.mujoco.rollout import rollout
    from patrolnav_mj.video.parallel import render_parallel, worker_count

    settings = settings or settings_from_scenario(problem)
    target = video_target(output)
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


def render_still(
    problem: ResolvedScenario,
    output: str | Path,
    time_s: float,
    settings: RenderSettings | None = None,
    *,
    rollout_result: Any | None = None,
) -> Path:
    """Write the frame of simulated time ``time_s`` (s) as a PNG (atomically).

    The frame is what the video shows at that time (the trail so far, the inset,
    the caption and the legend). ``rollout_result``: a rollout with recorded states
    (default: simulate up to ``time_s``).
    """
    from PIL import Image

    from patrolnav_mj.mujoco.rollout import rollout

    settings = settings or settings_from_scenario(problem)
    result = rollout_result or rollout(problem, record_states=True)
    run = RecordedRun.of(problem, result)
    step = int(np.clip(np.searchsorted(result.t, time_s - 1e-9), 0, len(result.t) - 1))
    renderer = FrameRenderer(run, settings)
    try:
        frame = renderer.render(step)
    finally:
        renderer.close()
    target = Path(output)
    with atomic_path(target) as temporary:
        Image.fromarray(frame).save(temporary, format="PNG", optimize=True)
    return target
