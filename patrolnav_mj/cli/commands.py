"""Handlers of the ``patrolnav`` subcommands (the parser: :mod:`patrolnav_mj.cli.parser`).

The scenario, synthesis, export, sweep and robot commands are here; ``run`` and
``figures`` are in :mod:`patrolnav_mj.cli.run_commands`, ``render`` and ``demo`` in
:mod:`patrolnav_mj.cli.video_commands`, what they share in
:mod:`patrolnav_mj.cli.command_support` (all importable from here).
"""

from __future__ import annotations

import argparse
import json
import os
import sys

from controllers.scenario.config import Scenario
from controllers.support.errors import InputError
from patrolnav_mj.cli.command_support import (
    creates_output_folder,
    exit_status,
    failed_run_metrics,
    outcome,
    output_folder,
    with_rule,
)
from patrolnav_mj.cli.run_commands import figures, kinematic_channels, mujoco_channels, run
from patrolnav_mj.cli.video_commands import DEMO_VIDEO, demo, render

__all__ = [
    "DEMO_VIDEO",
    "creates_output_folder",
    "demo",
    "export",
    "failed_run_metrics",
    "figures",
    "kinematic_channels",
    "mujoco_channels",
    "outcome",
    "output_folder",
    "render",
    "robot",
    "run",
    "scenarios",
    "sweep",
    "synth",
    "validate",
]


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


def validate_fleet(args: argparse.Namespace, scenario: Scenario) -> int:
    """``patrolnav validate`` of a fleet: each robot's checks, then the fleet's."""
    from patrolnav_mj.fleets.validation import validated_fleet
    from patrolnav_mj.mujoco.controller_setup import robot_guarantee
    from patrolnav_mj.scenarios.validation import describe

    if args.predict:
        raise InputError("--predict: not available for a fleet (run it: patrolnav run FILE)")
    fleet = validated_fleet(scenario, source=args.scenario)
    sharing = int(fleet.shared.sum()) if fleet.loop is not None else 0
    lines = [
        f"{args.scenario}: a fleet of {fleet.size} robots"
        + (
            f", {sharing} sharing [path] (loop {fleet.loop.length:.3g} m, spacing "
            f"{fleet.loop.length / sharing:.3g} m)"
            if fleet.loop is not None
            else ""
        )
    ]
    for member in fleet.members:
        text = describe(member.problem, f"{args.scenario}: {member.name}")
        guarantee = robot_guarantee(member.problem)
        lines.append(text + (f"\n{guarantee}" if guarantee else ""))
    print("\n".join(lines))
    return 0


def validate(args: argparse.Namespace) -> int:
    """``patrolnav validate``: the checks alone, and what the scenario contains."""
    from patrolnav_mj.scenarios.files import load_scenario
    from patrolnav_mj.scenarios.validation import describe, validated_problem

    scenario = with_rule(load_scenario(args.scenario), args.rule)
    if scenario.robots:
        return validate_fleet(args, scenario)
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
    return exit_status(failed[0] if failed else verdicts[0], exit_zero=False, stream_message=False)


@creates_output_folder
def export(args: argparse.Namespace) -> int:
    """``patrolnav export``: the scenario's complete MJCF."""
    from patrolnav_mj.api import export_mjcf
    from patrolnav_mj.support.atomic import check_output_target

    check_output_target(args.output, inputs=[args.scenario])
    print(export_mjcf(args.scenario, args.output))
    return 0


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
