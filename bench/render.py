"""Benchmark: the render pipeline against the bare MuJoCo render loop of the same views.

Pipeline = the physics (the recorded rollout, per frame of video) + scene update
from the recorded state + MuJoCo drawing every view of the frame (the overview and
its close-up inset) + reading the colours + the trail composited under the robot
and behind the obstacles + the obstacles' names, the ring, caption and legend +
h264 encoding (one long-lived encoder as in a real render), per frame. Bare = scene
update + MuJoCo drawing the same views + reading the colours, nothing else (what
``mujoco.Renderer.update_scene`` + ``render()`` do, once per view). Both at
640x480 (quick: 160x120), interleaved in blocks, medians; the ratio is frames/s of
the pipeline over the bare loop. Two more rows put the cost of the inset (a bare
loop of the overview alone) and of MuJoCo's default visuals in proportion.
"""

from __future__ import annotations

import os
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from bench.timing import table


def _problem() -> Any:
    from patrolnav_mj.scenarios.files import load_builtin
    from patrolnav_mj.scenarios.validation import validated_problem

    return validated_problem(load_builtin("paper-fig4"))


def run(quick: bool) -> str:
    """Pipeline vs bare loop of the same views, the inset's cost, the CPU preset's gain."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    from patrolnav_mj.mujoco.rollout import rollout
    from patrolnav_mj.scenarios.render_settings import RenderSettings
    from patrolnav_mj.video.encoder import video_writer
    from patrolnav_mj.video.frames import FrameRenderer, RecordedRun, frame_steps

    width, height = (160, 120) if quick else (640, 480)
    frames_per_block = 10 if quick else 60
    blocks = 2 if quick else 9
    duration = 2.0 if quick else 20.0
    problem = _problem()
    result = rollout(problem, duration=duration, record_states=True)
    steps = frame_steps(result.t, 30)
    recorded = RecordedRun.of(problem, result)

    def frame_renderer(preset: str) -> FrameRenderer:
        return FrameRenderer(recorded, RenderSettings(width=width, height=height, preset=preset))

    def bare_loop(renderer: FrameRenderer, views: int) -> Callable[[int], float]:
        """Scene update + MuJoCo drawing the first ``views`` views + reading the colours."""
        chosen = renderer.views[:views]

        def block(start: int) -> float:
            begin = time.perf_counter()
            for step in steps[start : start + frames_per_block]:
                renderer.pose(int(step))
                renderer.renderer.render(renderer.data, chosen, depth=False)
            return (time.perf_counter() - begin) / frames_per_block

        return block

    cpu = frame_renderer("cpu")
    view_count = len(cpu.views)
    bare_block = bare_loop(cpu, view_count)
    single_block = bare_loop(cpu, 1)
    default = frame_renderer("default")
    default_block = bare_loop(default, view_count)
    sim_seconds_per_frame = {"value": 0.0}

    def pipeline_block(start: int, writer: Any) -> float:
        begin = time.perf_counter()
        for step in steps[start : start + frames_per_block]:
            writer.add_image(cpu.render(int(step)))
        elapsed = time.perf_counter() - begin
        return elapsed / frames_per_block + sim_seconds_per_frame["value"]

    # the physics of the pipeline: the recorded rollout, per frame of video
    begin = time.perf_counter()
    rollout(problem, duration=duration, record_states=True, scene=result.scene)
    sim_seconds_per_frame["value"] = (time.perf_counter() - begin) / len(steps)
    bare, pipeline, single, defaults = [], [], [], []
    settings = RenderSettings(width=width, height=height)
    with (
        tempfile.TemporaryDirectory() as folder,
        video_writer(Path(folder) / "b.mp4", settings) as writer,
    ):
        for block in range(blocks):
            start = (block * frames_per_block) % max(1, len(steps) - frames_per_block)
            bare.append(bare_block(start))
            pipeline.append(pipeline_block(start, writer))
            single.append(single_block(start))
            defaults.append(default_block(start))
    cpu.close()
    default.close()
    bare_s, pipeline_s, single_s, default_s = (
        statistics.median(x) for x in (bare, pipeline, single, defaults)
    )
    views = "overview + close-up inset" if view_count > 1 else "overview"
    rows = [
        (f"bare MuJoCo loop, same views ({views})", f"{1 / bare_s:.1f}", "1.00"),
        (
            "render pipeline (trail, labels, caption, legend, encoding, physics)",
            f"{1 / pipeline_s:.1f}",
            f"{bare_s / pipeline_s:.2f}",
        ),
        (
            "bare MuJoCo loop, overview alone (no inset)",
            f"{1 / single_s:.1f}",
            f"{bare_s / single_s:.2f}",
        ),
        ("MuJoCo default visuals (bare loop)", f"{1 / default_s:.1f}", f"{bare_s / default_s:.2f}"),
    ]
    return (
        f"Rendering at {width}x{height}, frames/s (ratio to the bare CPU-preset loop)\n"
        + table(rows, ("loop", "frames/s", "ratio"))
        + f"\nCPU preset speed-up over MuJoCo defaults: {default_s / bare_s:.1f}x"
    )


def run_parallel(quick: bool) -> str:
    """A whole video rendered by one renderer against one process per core."""
    import os as _os

    _os.environ.setdefault("MUJOCO_GL", "egl")
    from patrolnav_mj.mujoco.rollout import rollout
    from patrolnav_mj.scenarios.render_settings import RenderSettings
    from patrolnav_mj.video.parallel import default_workers
    from patrolnav_mj.video.render import render_video

    problem = _problem()
    duration = 5.0 if quick else 20.0
    width, height = (160, 120) if quick else (640, 480)
    result = rollout(problem, duration=duration, record_states=True)
    settings = RenderSettings(width=width, height=height)
    cores = default_workers()
    repeats = 1 if quick else 3
    serial, parallel = [], []
    with tempfile.TemporaryDirectory() as folder:
        for _ in range(repeats):
            begin = time.perf_counter()
            render_video(
                problem, Path(folder) / "s.mp4", settings, rollout_result=result, workers=1
            )
            serial.append(time.perf_counter() - begin)
            begin = time.perf_counter()
            render_video(
                problem, Path(folder) / "p.mp4", settings, rollout_result=result, workers=cores
            )
            parallel.append(time.perf_counter() - begin)
    serial_s, parallel_s = statistics.median(serial), statistics.median(parallel)
    frames = round(duration * settings.fps)
    rows = [
        (
            "one renderer (llvmpipe threads: default)",
            f"{serial_s:.2f} s",
            f"{frames / serial_s:.1f}",
            "1.00",
        ),
        (
            f"{cores} processes, frame ranges joined",
            f"{parallel_s:.2f} s",
            f"{frames / parallel_s:.1f}",
            f"{serial_s / parallel_s:.2f}",
        ),
    ]
    return f"Whole video ({frames} frames, {width}x{height}) on {cores} cores\n" + table(
        rows, ("renderer", "wall", "frames/s", "speed-up")
    )
