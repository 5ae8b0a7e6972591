"""Handlers of the ``patrolnav`` subcommands (the parser: :mod:`patrolnav_mj.cli.parser`)."""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import functools
import json
import os
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING

from controllers.support.errors import InputError
from patrolnav_mj.scenarios.render_settings import video_target

if TYPE_CHECKING:
    import numpy as np

    from controllers.scenario.config import Scenario
    from controllers.scenario.resolved import ResolvedScenario
    from controllers.sim.kinematic import KinematicRun
    from controllers.sim.metrics import Metrics
    from controllers.sim.outcome import Outcome
    from patrolnav_mj.mujoco.rollout import RolloutResult


def outcome(metrics: Metrics) -> Outcome:
    """:func:`controllers.sim.outcome.outcome` (imported when first needed)."""
    from controllers.sim.outcome import outcome as verdict

    return verdict(metrics)


def failed_run_metrics(problem: ResolvedScenario, status: str, message: str) -> Metrics:
    """:func:`controllers.sim.metrics.failed_run_metrics` (imported when first needed)."""
    from controllers.sim.metrics import failed_run_metrics as record

    return record(problem, status, message)


@contextlib.contextmanager
def output_folder(folder: str | os.PathLike[str] | None) -> Iterator[None]:
    """Create ``folder`` and its missing parents for a command's output; undo it on failure.

    A user's ``-o runs/obstacles/x.mp4`` (or ``-o runs/obstacles`` for a sweep, whose
    parent is passed here) needs no ``mkdir``. The folders this creates are removed
    again, deepest first and only while empty, when the command fails (bad input,
    Ctrl-C): a refused command leaves nothing behind. A folder that cannot be
    created is one line (``InputError``); a name the output checks refuse anyway
    (empty, a NUL character, an existing file) creates nothing and is left to them.
    """
    created: list[Path] = []
    text = os.fspath(folder) if folder is not None else ""
    if isinstance(text, str) and text.strip() and "\x00" not in text:
        missing = []
        current = Path(text)
        try:
            while not current.exists() and not current.is_symlink():
                missing.append(current)
                if current.parent == current:
                    break
                current = current.parent
        except (OSError, ValueError):
            missing = []
        for path in reversed(missing):
            try:
                path.mkdir()
            except FileExistsError:
                continue
            except OSError as error:
                _remove_empty(created)
                raise InputError(f"{text}: cannot create folder {path}: {error.strerror}") from None
            created.append(path)
    try:
        yield
    except BaseException:
        _remove_empty(created)
        raise


def _remove_empty(folders: list[Path]) -> None:
    """Remove ``folders`` (created in this order) deepest first, each only while empty."""
    for path in reversed(folders):
        with contextlib.suppress(OSError):
            path.rmdir()


Handler = Callable[[argparse.Namespace], int]


def creates_output_folder(handler: Handler) -> Handler:
    """A command whose ``-o`` names a file (or a sweep's folder): its parents are created.

    :func:`output_folder` around the whole command, for ``Path(args.output).parent``.
    """

    @functools.wraps(handler)
    def command(args: argparse.Namespace) -> int:
        output = getattr(args, "output", None)
        with output_folder(Path(output).parent if output else None):
            return handler(args)

    return command


def synth(args: argparse.Namespace) -> int:
    """``patrolnav synth``: Algorithm 1 on the given polynomials."""
    from controllers.algebra.algorithm1 import synthesize
    from controllers.algebra.expressions import default_variables, parse_polynomial, parse_variables
    from controllers.algebra.synthesis_report import synthesis_to_json, synthesis_to_text

    variables = parse_variables(args.vars) if args.vars else default_variables(args.expr)
    polynomials = []
    for index, text in enumerate(args.expr, start=1):
        try:
            polynomials.append(parse_polynomial(text, variables))
        except InputError as error:
            raise InputError(f"expression {index} ({text[:40]!r}): {error}") from None
    result = synthesize(polynomials, variables)
    from controllers.algebra.polynomial_numerics import certainly_empty

    empty = certainly_empty(result)
    if args.json:
        document = synthesis_to_json(result)
        document["path_empty"] = empty
        print(json.dumps(document, indent=2))
    else:
        print(synthesis_to_text(result))
        if empty:
            print(
                "Note: the real path V = {p = 0} is EMPTY (no real point: p keeps one sign); "
                "D_V above is a level set of sum p_i^2 with nothing to converge to."
            )
    return 0


@creates_output_folder
def scenarios(args: argparse.Namespace) -> int:
    """``patrolnav scenarios``: list the built-ins, or export one as TOML."""
    from patrolnav_mj.scenarios.files import builtin_names, dump_scenario, load_builtin
    from patrolnav_mj.support.atomic import write_text_atomic

    if args.export:
        text = dump_scenario(load_builtin(args.export))
        if args.output is not None:
            write_text_atomic(args.output, text)
        else:
            print(text, end="")
        return 0
    names = builtin_names()
    width = max(len(n) for n in names)
    for name in names:
        print(f"{name.ljust(width)}  {load_builtin(name).description}")
    return 0


def validate(args: argparse.Namespace) -> int:
    """``patrolnav validate``: the checks alone, and what the scenario contains."""
    from patrolnav_mj.scenarios.files import load_scenario
    from patrolnav_mj.scenarios.validation import describe, validated_problem

    scenario = _with_rule(load_scenario(args.scenario), args.rule)
    problem = validated_problem(scenario, source=args.scenario)
    from patrolnav_mj.mujoco.controller_setup import robot_guarantee

    guarantee = robot_guarantee(problem)
    print(describe(problem, args.scenario) + (f"\n{guarantee}" if guarantee else ""))
    if not args.predict:
        return 0
    from controllers.sim.kinematic import kinematic_outcome_metrics
    from patrolnav_mj.mujoco.robot_prediction import predicted_robot_metrics

    kinematic = kinematic_outcome_metrics(problem)
    robot = predicted_robot_metrics(problem)
    verdicts = []
    for label, metrics in (("kinematic", kinematic), ("robot, drive model", robot)):
        verdict = outcome(metrics)
        verdicts.append(verdict)
        verb = "reaches the path safely" if verdict.ok else f"FAILS ({verdict.name})"
        print(
            f"prediction ({label}, rule {problem.field.rule}): {verb}"
            + (f": {verdict.message}" if verdict.message else "")
            + (
                f"; path reached at t = {metrics.time_to_path_s:.3g}"
                + (" s" if metrics.mode != "kinematic" else "")
                if metrics.reached_path
                else ""
            )
        )
    failed = [verdict for verdict in verdicts if not verdict.ok]
    return _exit_status(failed[0] if failed else verdicts[0], exit_zero=False, stream_message=False)


def _with_rule(scenario: Scenario, rule: str | None) -> Scenario:
    """The scenario with ``[control] rule`` replaced by a command-line ``--rule``."""
    if rule is None:
        return scenario
    return dataclasses.replace(scenario, control=dataclasses.replace(scenario.control, rule=rule))


def _exit_status(verdict: Outcome, *, exit_zero: bool, stream_message: bool = True) -> int:
    """The exit status of a completed run, with its one line on stderr when it failed."""
    if verdict.ok:
        return 0
    if stream_message:
        print(f"patrolnav: run failed ({verdict.name}): {verdict.message}", file=sys.stderr)
    return 0 if exit_zero else verdict.exit_status


def run(args: argparse.Namespace) -> int:
    """``patrolnav run``: one rollout, metrics printed and optionally written."""
    from patrolnav_mj.scenarios.files import load_scenario
    from patrolnav_mj.scenarios.validation import validated_problem
    from patrolnav_mj.support.atomic import (
        check_output_targets,
        write_csv_atomic,
        write_text_atomic,
    )

    check_output_targets({"--json": args.json, "--csv": args.csv}, inputs=[args.scenario])
    if args.model is not None and not args.kinematic:
        raise InputError("--model chooses the kinematic model: use it with --kinematic")
    model = args.model or "integrator"
    if args.duration is not None and not (0 < args.duration <= 3600):
        raise InputError(f"--duration must be in (0, 3600] seconds (got {args.duration})")
    scenario = _with_rule(load_scenario(args.scenario), args.rule)
    problem = validated_problem(
        scenario, avoidance=False if args.no_avoidance else None, source=args.scenario
    )
    if args.kinematic:
        from controllers.sim.filippov import SimulationError
        from controllers.sim.kinematic import run_kinematic

        try:
            kinematic_run = run_kinematic(problem, duration=args.duration, model=model)
        except SimulationError as error:
            metrics = failed_run_metrics(problem, "unstable", str(error))
            if not args.quiet:
                print(metrics.summary())
            if args.json:
                write_text_atomic(args.json, metrics.to_json_text() + "\n")
            return _exit_status(outcome(metrics), exit_zero=args.exit_zero)
        metrics = kinematic_run.metrics
        header, columns = kinematic_channels(kinematic_run)
    else:
        from patrolnav_mj.mujoco.rollout import rollout

        mujoco_run = rollout(problem, duration=args.duration, progress=not args.quiet)
        metrics = mujoco_run.metrics
        header, columns = mujoco_channels(mujoco_run)
    if not args.quiet:  # -q: only errors and the failure line
        print(metrics.summary())
    if args.csv:
        write_csv_atomic(args.csv, header, columns)
    if args.json:
        write_text_atomic(args.json, metrics.to_json_text() + "\n")
    return _exit_status(outcome(metrics), exit_zero=args.exit_zero)


@creates_output_folder
def export(args: argparse.Namespace) -> int:
    """``patrolnav export``: the scenario's complete MJCF."""
    from patrolnav_mj.api import export_mjcf
    from patrolnav_mj.support.atomic import check_output_target

    check_output_target(args.output, inputs=[args.scenario])
    print(export_mjcf(args.scenario, args.output))
    return 0


def kinematic_channels(result: KinematicRun) -> tuple[list[str], list[np.ndarray]]:
    """The columns of a kinematic run's CSV (README, "Trajectory files")."""
    trajectory = result.trajectory
    problem = result.problem
    from controllers.geometry.obstacles import min_w

    smallest = min_w(problem.obstacles, trajectory.positions)
    inside = (smallest < 0).astype(int)
    header = ["t", "x", "y", "theta", "mode", "ux", "uy", "min_w", "inside_w"]
    columns = [
        trajectory.t,
        trajectory.positions[:, 0],
        trajectory.positions[:, 1],
        trajectory.headings,
        trajectory.modes,
        trajectory.velocities[:, 0],
        trajectory.velocities[:, 1],
        smallest,
        inside,
    ]
    return header, columns


def mujoco_channels(result: RolloutResult) -> tuple[list[str], list[np.ndarray]]:
    """The columns of a MuJoCo rollout's CSV (README, "Trajectory files")."""
    import numpy as np

    pose = result.pose
    t = result.t
    contact = np.zeros(len(t), dtype=int)
    dt = t[1] - t[0] if len(t) > 1 else 1.0
    for time_s, *_ in result.contacts:
        contact[min(len(t) - 1, round(time_s / dt))] = 1
    smallest = result.min_w
    header = [
        "t",
        "x",
        "y",
        "theta",
        "axle_x",
        "axle_y",
        "sigma",
        "wheel_left",
        "wheel_right",
        "min_w",
        "inside_w",
        "contact",
    ]
    columns = [
        t,
        result.positions[:, 0],
        result.positions[:, 1],
        pose[:, 2],
        pose[:, 0],
        pose[:, 1],
        result.sigma,
        result.wheel_commands[:, 0],
        result.wheel_commands[:, 1],
        smallest,
        (smallest < 0).astype(int),
        contact,
    ]
    return header, columns


def figures(args: argparse.Namespace) -> int:
    """``patrolnav figures``: the paper-style figures of a kinematic (and MuJoCo) run."""
    from controllers.sim.kinematic import run_kinematic
    from patrolnav_mj.figures.plots import (
        FigureOptions,
        barrier_lyapunov_figure,
        kinematic_run,
        mujoco_run,
        trajectory_figure,
    )
    from patrolnav_mj.scenarios.files import load_scenario
    from patrolnav_mj.scenarios.validation import validated_problem
    from patrolnav_mj.support.atomic import check_output_target

    options = FigureOptions(format=args.format, dpi=args.dpi)
    folder = Path(args.output)
    if folder.exists() and not folder.is_dir():
        raise InputError(f"{folder}: not a folder")
    if args.duration is not None and not (0 < args.duration <= 3600):
        raise InputError(f"--duration must be in (0, 3600] seconds (got {args.duration})")
    scenario = load_scenario(args.scenario)
    problem = validated_problem(scenario, source=args.scenario)
    targets = [
        folder / f"{scenario.name}-{kind}.{options.format}" for kind in ("trajectory", "beta-V")
    ]
    try:
        folder.mkdir(parents=True, exist_ok=True)  # only once the scenario is known to be good
    except OSError as error:  # an unwritable parent, /proc, a file on the way
        raise InputError(f"-o {folder}: cannot create the folder: {error.strerror}") from None
    for target in targets:
        check_output_target(target, inputs=[args.scenario])
    runs = [kinematic_run(run_kinematic(problem, duration=args.duration))]
    if args.mujoco:
        from patrolnav_mj.mujoco.rollout import rollout

        runs.append(mujoco_run(rollout(problem, duration=args.duration, progress=True)))
    start = problem.start_point
    trajectory = trajectory_figure(
        problem,
        runs,
        targets[0],
        title=f"{scenario.name}: trajectory from x0 = ({start[0]:g}, {start[1]:g}) m",
        options=options,
    )
    curves, check = barrier_lyapunov_figure(
        problem,
        runs,
        targets[1],
        title=f"{scenario.name}: barrier beta and Lyapunov V along the run",
        options=options,
    )
    print(trajectory)
    print(curves)
    print(check.sentence())
    return 0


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
    scenario = _with_rule(load_scenario(args.scenario), args.rule)
    output = Path(args.output) if args.output is not None else Path(f"{scenario.name}.mp4")
    video_target(output)
    if args.duration is not None and not (0 < args.duration <= 3600):
        raise InputError(f"--duration must be in (0, 3600] seconds (got {args.duration})")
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
    return _exit_status(outcome(result.metrics), exit_zero=args.exit_zero)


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
    return _exit_status(outcome(result.metrics), exit_zero=False)


@creates_output_folder
def sweep(args: argparse.Namespace) -> int:
    """``patrolnav sweep``: many rollouts, a Parquet dataset and its summary."""
    from patrolnav_mj.sweeps.sweep import run_sweep

    report = run_sweep(
        args.spec,
        args.output,
        resume=args.resume,
        kinematic=args.kinematic,
        backend=args.backend,
        workers=args.workers,
        address=args.address,
        progress=not args.quiet,
        repair=args.repair,
    )
    print(report.text, end="")
    print(f"dataset: {report.folder} ({report.summary['runs']} rows; summary.md, summary.png)")
    return 0


def robot(args: argparse.Namespace) -> int:
    """``patrolnav robot``: what was inferred and measured of a robot MJCF; problems exit 2."""
    from controllers.scenario.config import RobotConfig
    from patrolnav_mj.robots.report import robot_report

    def wheels(text: str | None) -> tuple[str, ...] | None:
        return None if text is None else tuple(n.strip() for n in text.split(",") if n.strip())

    config = RobotConfig(
        mjcf=os.path.abspath(args.mjcf),
        base_body=args.base_body,
        left_wheels=wheels(args.left_wheels),
        right_wheels=wheels(args.right_wheels),
        forward=args.forward,
    )
    lines, problems = robot_report(config)
    print("\n".join(lines))
    for problem in problems:
        print(f"problem: {' '.join(problem.split())}", file=sys.stderr)
    return 2 if problems else 0
