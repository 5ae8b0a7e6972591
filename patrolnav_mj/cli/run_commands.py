"""The ``patrolnav run`` and ``patrolnav figures`` handlers: one run, its metrics, CSV and figures.

:func:`run` simulates one scenario (MuJoCo, or ``--kinematic``) and prints and writes
its metrics and trajectory (the CSV columns: :func:`kinematic_channels`,
:func:`mujoco_channels`); :func:`figures` draws the paper-style figures of a run.
The parser (:mod:`patrolnav_mj.cli.parser`) reaches them through
:mod:`patrolnav_mj.cli.commands`.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from controllers.support.errors import InputError
from patrolnav_mj.cli.command_support import exit_status, failed_run_metrics, outcome, with_rule

if TYPE_CHECKING:
    import numpy as np

    from controllers.scenario.config import Scenario
    from controllers.sim.kinematic import KinematicRun
    from patrolnav_mj.fleets.result import FleetResult
    from patrolnav_mj.mujoco.rollout import RolloutResult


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
    scenario = with_rule(load_scenario(args.scenario), args.rule)
    if scenario.robots:
        return run_fleet_command(args, scenario)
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
            return exit_status(outcome(metrics), exit_zero=args.exit_zero)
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
    return exit_status(outcome(metrics), exit_zero=args.exit_zero)


def run_fleet_command(args: argparse.Namespace, scenario: Scenario) -> int:
    """``patrolnav run`` of a fleet: every robot in one rollout, per-robot and fleet lines."""
    from patrolnav_mj.fleets.run import run_fleet_scenario
    from patrolnav_mj.fleets.validation import validated_fleet
    from patrolnav_mj.support.atomic import write_csv_atomic, write_text_atomic

    if args.model not in (None, "integrator"):
        raise InputError("--model: a fleet's kinematic model is the integrator (sampled)")
    fleet = validated_fleet(
        scenario, avoidance=False if args.no_avoidance else None, source=args.scenario
    )
    result = run_fleet_scenario(
        fleet, duration=args.duration, kinematic=args.kinematic, progress=not args.quiet
    )
    verdict = result.outcome
    if not args.quiet:
        print(fleet_summary(result))
    if args.csv:
        header = ["t"] + [f"{n}_{c}" for n in result.names for c in ("x", "y", "theta", "factor")]
        columns = [result.t]
        for j in range(len(result.names)):
            columns += [result.positions[:, j, 0], result.positions[:, j, 1]]
            columns += [result.headings[:, j], result.factors[:, j]]
        write_csv_atomic(args.csv, header, columns)
    if args.json:
        import json

        write_text_atomic(args.json, json.dumps(result.to_dict(), indent=2) + "\n")
    return exit_status(verdict, exit_zero=args.exit_zero)


def fleet_summary(result: FleetResult) -> str:
    """The lines ``patrolnav run`` prints for a fleet."""
    verdict = result.outcome
    lines = [f"fleet of {len(result.names)} robots: {verdict.name}"]
    for name, metrics, o in zip(result.names, result.robots, result.outcomes, strict=True):
        speed = metrics.patrol_speed_mean
        reached = (
            f"path at {metrics.time_to_path_s:.3g} s"
            if metrics.reached_path
            else "path not reached"
        )
        lines.append(
            f"  {name}: {o.name}; {reached}"
            + (f", patrol {abs(speed):.3g} m/s" if speed is not None else "")
            + (f" ({o.message})" if o.message else "")
        )
    if result.pair_contacts:
        first = result.pair_contacts[0]
        lines.append(
            f"  robot-robot contacts: {len(result.pair_contacts)}, first {first.robots[0]} - "
            f"{first.robots[1]} at t = {first.t:.4g} s"
        )
    if result.min_pair_gap_m is not None and result.min_pair is not None:
        lines.append(
            f"  least gap between robots: {result.min_pair_gap_m:.3g} m ({result.min_pair[0]} - "
            f"{result.min_pair[1]} at t = {result.min_pair_t:.3g} s)"
        )
    if result.spacing_error is not None:
        formed = result.time_to_formation_s
        lines.append(
            f"  spacing error (last 10 %): {100 * result.spacing_error:.3g} % of the spacing; "
            + (
                f"formation (below {100 * result.tolerance:g} %) from t = {formed:.3g} s"
                if formed is not None
                else f"never below {100 * result.tolerance:g} %"
            )
        )
    return "\n".join(lines)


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
