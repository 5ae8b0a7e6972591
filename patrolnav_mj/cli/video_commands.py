"""The ``patrolnav render`` and ``patrolnav demo`` handlers: a MuJoCo rollout to a video.

:func:`render` renders a scenario's rollout to mp4 (its settings from the scenario and
the command line); :func:`demo` renders paper-fig4 to :data:`DEMO_VIDEO` and prints its
metrics. The parser (:mod:`patrolnav_mj.cli.parser`) reaches them through
:mod:`patrolnav_mj.cli.commands`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from controllers.scenario.config import Scenario
from controllers.support.errors import InputError
from patrolnav_mj.cli.command_support import creates_output_folder, exit_status, outcome, with_rule
from patrolnav_mj.scenarios.render_settings import video_target

DEMO_VIDEO = Path("videos") / "paper-fig4.mp4"


@creates_output_folder
def render(args: argparse.Namespace) -> int:
    """``patrolnav render``: a MuJoCo rollout to mp4, with a progress bar."""
    from patrolnav_mj.video.gl import select_backend

    select_backend()  # before anything imports mujoco: MUJOCO_GL is read at import
    from patrolnav_mj.scenarios.files import load_scenario
    from patrolnav_mj.scenarios.validation import validated_problem

    if not 0 <= args.workers <= 256:
        raise InputError(f"--workers must be in [0, 256], got {args.workers}")
    scenario = with_rule(load_scenario(args.scenario), args.rule)
    output = Path(args.output) if args.output is not None else Path(f"{scenario.name}.mp4")
    video_target(output)
    if args.duration is not None and not (0 < args.duration <= 3600):
        raise InputError(f"--duration must be in (0, 3600] seconds (got {args.duration})")
    if scenario.robots:
        return _render_fleet(args, scenario, output)
    problem = validated_problem(scenario, source=args.scenario)
    from patrolnav_mj.scenarios.render_settings import settings_from_scenario

    settings = settings_from_scenario(
        problem,
        width=args.width,
        height=args.height,
        fps=args.fps,
        camera=args.camera,
        inset=False if args.no_inset else None,
        legend=False if args.no_legend else None,
    )
    from patrolnav_mj.mujoco.rollout import rollout
    from patrolnav_mj.video.render import render_video

    result = rollout(problem, duration=args.duration, progress=not args.quiet, record_states=True)
    report = render_video(
        problem,
        output,
        settings,
        duration=args.duration,
        progress=not args.quiet,
        workers=args.workers or None,
        rollout_result=result,
    )
    print(
        f"wrote {report.path} ({report.frames} frames, {report.width}x{report.height}, "
        f"{report.fps} fps, {report.duration_s:g} s)"
    )
    return exit_status(outcome(result.metrics), exit_zero=args.exit_zero)


def _render_fleet(args: argparse.Namespace, scenario: Scenario, output: Path) -> int:
    """``patrolnav render`` of a fleet: every robot in its colour with its trail (overview)."""
    from patrolnav_mj.fleets.validation import validated_fleet
    from patrolnav_mj.scenarios.render_settings import RenderSettings
    from patrolnav_mj.video.fleet_video import render_fleet_video

    if args.camera not in (None, "overview"):
        raise InputError("--camera: a fleet's video is the overview (it frames every robot)")
    fleet = validated_fleet(scenario, source=args.scenario)
    render = scenario.render
    settings = RenderSettings(
        width=args.width or render.width,
        height=args.height or render.height,
        fps=args.fps or render.fps,
        camera="overview",
        inset=False,
        legend=False,
    )
    video = render_fleet_video(fleet, output, settings, duration=args.duration)
    report = video.report
    print(
        f"wrote {report.path} ({report.frames} frames, {report.width}x{report.height}, "
        f"{report.fps} fps, {report.duration_s:g} s, {fleet.size} robots)"
    )
    return exit_status(video.result.outcome, exit_zero=args.exit_zero)


def demo(args: argparse.Namespace) -> int:
    """``patrolnav demo``: paper-fig4 in MuJoCo, its video and its metrics."""
    from patrolnav_mj.video.gl import select_backend

    select_backend()  # before anything imports mujoco: MUJOCO_GL is read at import
    from patrolnav_mj.scenarios.files import load_builtin
    from patrolnav_mj.scenarios.validation import validated_problem

    DEMO_VIDEO.parent.mkdir(parents=True, exist_ok=True)
    video_target(DEMO_VIDEO)
    problem = validated_problem(load_builtin("paper-fig4"), source="paper-fig4")
    from patrolnav_mj.mujoco.rollout import rollout
    from patrolnav_mj.scenarios.render_settings import settings_from_scenario
    from patrolnav_mj.video.render import render_video

    result = rollout(problem, progress=True, record_states=True)
    report = render_video(
        problem, DEMO_VIDEO, settings_from_scenario(problem), progress=True, rollout_result=result
    )
    print(result.metrics.summary())
    print(f"video: {report.path} ({report.frames} frames, {report.duration_s:g} s)")
    return exit_status(outcome(result.metrics), exit_zero=False)
