"""The ``patrolnav`` command line (docs/paper.md, "Contracts").

Every rejected input ends with one line on stderr and exit status 2; Ctrl-C
ends with a line and status 130. Outputs are written atomically (temporary
file, then rename), so an error never leaves a half-written file.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Callable, Sequence
from typing import NoReturn

from controllers.fields.switching_law import RenamedWarning
from controllers.support.errors import InputError
from patrolnav_mj import __version__
from patrolnav_mj.cli import commands
from patrolnav_mj.support import signals

EXIT_USAGE = 2


class _OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line (no usage dump) and exit 2."""

    def error(self, message: str) -> NoReturn:
        raise InputError(f"{message} (see {self.prog} --help)")


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


SCENARIO_HELP = "a built-in name (see 'patrolnav scenarios') or a scenario TOML file"


RULE_CHOICES = ("robust", "rule14", "paper")  # "paper": the old name of "rule14"

EXIT_EPILOG = (
    "exit status: 0 safe and successful; 2 bad input; 3 collision (MuJoCo contact); "
    "4 the controlled point entered a W_i; 5 stuck; 6 unstable; 7 path not reached; "
    "8 not patrolling (far slower than the law asks); 130 Ctrl-C, 143 SIGTERM, 129 SIGHUP. "
    "A failure prints one line on stderr; --exit-zero gives 0 for any completed run."
)


def _add_outcome_options(command: argparse.ArgumentParser) -> None:
    """``--rule`` and ``--exit-zero``, and the exit-status table as the epilog."""
    command.add_argument(
        "--rule",
        choices=RULE_CHOICES,
        help="switching rule: robust (rule (14) with the barrier filter; default) or rule14 "
        "(rule (14) alone; 'paper', its old name, still works); default: the scenario's "
        "[control] rule",
    )
    command.add_argument(
        "--exit-zero",
        action="store_true",
        help="exit 0 for any completed run (the failure is still printed and in the metrics)",
    )
    command.epilog = EXIT_EPILOG


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``patrolnav`` and its subcommands."""
    parser = _OneLineParser(
        prog="patrolnav",
        description=(
            "Patrolling and collision avoidance beyond classical navigation functions "
            "(Possieri & Sassano): synthesise the paper's vector fields with Algorithm 1, "
            "simulate the supervisory closed loop (14)/(17) kinematically or in MuJoCo, "
            "check collisions with MuJoCo contacts, render videos and figures."
        ),
        epilog="Run 'patrolnav COMMAND --help' for the options of a command.",
    )
    parser.add_argument("--version", action="version", version=f"patrolnav {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_OneLineParser)
    sub.required = True

    demo = sub.add_parser(
        "demo",
        help="the main job: the paper's seven-obstacle scenario in MuJoCo, video and metrics",
        description=(
            "Run the paper's seven-obstacle scenario (paper-fig4) in MuJoCo, write "
            "videos/paper-fig4.mp4 and print the metrics."
        ),
    )
    demo.set_defaults(handler=commands.demo)

    scenarios = sub.add_parser(
        "scenarios",
        help="list the built-in scenarios, or export one as a TOML file",
        description="List the built-in scenarios with a one-line description.",
    )
    scenarios.add_argument("--export", metavar="NAME", help="print (or -o write) NAME as TOML")
    scenarios.add_argument("-o", "--output", metavar="FILE", help="with --export: write FILE")
    scenarios.set_defaults(handler=commands.scenarios)

    synth = sub.add_parser(
        "synth",
        help="Algorithm 1: vector fields f, g and Lambda for a path p(x) = 0",
        description=(
            "Run Algorithm 1 on the polynomials p_1 .. p_s (the path is their common zero "
            "set): the reduced module Groebner basis of dp/dx, Lambda, the syzygies giving "
            "f (dp/dx f = -Lambda p) and g (dp/dx g = 0), the singular set and D_V. "
            "Expressions use numbers, the variables, + - * / ** (or ^) and parentheses; "
            "decimals are exact (0.5 is 1/2)."
        ),
        epilog="example: patrolnav synth 'x^2 + y^2 - 1' --json",
    )
    synth.add_argument("expr", nargs="+", metavar="EXPR", help="a polynomial p_i, e.g. 'x^2+y^2-1'")
    synth.add_argument(
        "--vars",
        metavar="x,y",
        help="comma-separated variables in order (default: x,y, or x,y,z when z is used)",
    )
    synth.add_argument(
        "--json", action="store_true", help="print exact JSON (strings sympy parses back)"
    )
    synth.set_defaults(handler=commands.synth)

    validate = sub.add_parser(
        "validate",
        help="check a scenario file (no simulation) and print what it contains",
        description=(
            "Run every check of a scenario without simulating: the TOML keys and types, the "
            "path (real, a curve), the obstacles (ellipses, fitting the robot), Assumption 1 "
            "(no obstacle meets the path, the start is outside them), the singular set, "
            "the gains. Prints the resolved scenario; exit status 2 on the first problem."
        ),
    )
    validate.add_argument("scenario", metavar="FILE", help=SCENARIO_HELP)
    validate.add_argument(
        "--predict",
        action="store_true",
        help="also predict the run: the kinematic point model and the robot's drive model "
        "(the run's own controller on a rigid two-wheel robot with the MJCF's servos; "
        "about 0.1-1 s each), each saying whether the scenario reaches the path safely; "
        "exit status as for 'run', of the first that fails",
    )
    validate.add_argument(
        "--rule", choices=RULE_CHOICES, help="switching rule (default: the scenario's, robust)"
    )
    validate.set_defaults(handler=commands.validate)

    run = sub.add_parser(
        "run",
        help="simulate a scenario (MuJoCo by default) and print its metrics",
        description=(
            "Simulate a scenario and print the metrics: in MuJoCo (default; collisions are "
            "robot-obstacle contacts) or kinematically (--kinematic; the closed loop (17) on "
            "the virtual integrator, collisions are the controlled point entering a W_i)."
        ),
    )
    run.add_argument("scenario", metavar="SCENARIO", help=SCENARIO_HELP)
    run.add_argument("--kinematic", action="store_true", help="kinematic model instead of MuJoCo")
    run.add_argument(
        "--model",
        choices=("integrator", "unicycle"),
        help="with --kinematic: virtual integrator (4) or unicycle (2) with point-offset "
        "feedback linearization (default: integrator)",
    )
    run.add_argument("--duration", type=_positive_float, metavar="S", help="simulated time")
    run.add_argument("--json", metavar="FILE", help="write the metrics as JSON")
    run.add_argument(
        "--csv",
        metavar="FILE",
        help="write the trajectory, every logged channel (columns and units: README, "
        "'Trajectory files')",
    )
    run.add_argument(
        "--no-avoidance",
        action="store_true",
        help="negative control: beta = 0 (the controller ignores the obstacles)",
    )
    run.add_argument(
        "-q",
        "--quiet",
        action="store_true",
        help="quiet: no progress bar and no metrics; only errors and a failed run's line",
    )
    _add_outcome_options(run)
    run.set_defaults(handler=commands.run)

    render = sub.add_parser(
        "render",
        help="MuJoCo rollout to an mp4 video (offscreen EGL), with a progress bar",
        description=(
            "Simulate a scenario in MuJoCo and render it offscreen (EGL, or OSMesa when EGL "
            "cannot start; MUJOCO_GL chooses) to an mp4: the path, the C-space obstacles "
            "beside the physical ones, the trail of the controlled point (under the robot), "
            "the obstacles' names, a caption (time, speed, what the controller does) and a "
            "legend; the overview is framed on everything the run shows and carries a "
            "close-up of the robot. Frames are sampled by simulated time: the video lasts "
            "the simulated duration."
        ),
    )
    render.add_argument("scenario", metavar="SCENARIO", help=SCENARIO_HELP)
    render.add_argument("-o", "--output", metavar="FILE", help="the .mp4 (default: SCENARIO.mp4)")
    render.add_argument(
        "--camera",
        metavar="NAME",
        help="overview (fixed, frames the path, the obstacles and the whole trajectory, with "
        "a close-up of the robot), chase (behind the robot, turning with it) or follow "
        "(tracks the robot from a fixed bearing, 2.5 m away); default from the scenario "
        "(overview)",
    )
    render.add_argument("--width", type=int, metavar="W", help="pixels (even; default 640)")
    render.add_argument("--height", type=int, metavar="H", help="pixels (even; default 480)")
    render.add_argument("--fps", type=int, metavar="F", help="frames per simulated second (30)")
    render.add_argument("--duration", type=_positive_float, metavar="S", help="simulated seconds")
    render.add_argument(
        "--workers",
        type=int,
        default=1,
        metavar="N",
        help="render frame ranges in N processes and join them (default 1; 0 = one per core). "
        "Worth it with many cores: on 2 cores llvmpipe already uses both",
    )
    render.add_argument(
        "--no-inset", action="store_true", help="overview without the close-up of the robot"
    )
    render.add_argument(
        "--no-legend", action="store_true", help="no caption bar and no legend strip"
    )
    render.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    _add_outcome_options(render)
    render.set_defaults(handler=commands.render)

    figures = sub.add_parser(
        "figures",
        help="plots in the spirit of the paper's Figs. 1-7 (PNG, PDF or SVG)",
        description=(
            "Write <scenario>-trajectory.<fmt> (the path V, the C-space obstacles W_i with "
            "the physical obstacles inside, the set Lambda of (16), the trajectory and its "
            "sliding arcs; metres) and <scenario>-beta-V.<fmt> (beta and V = p^2/100 along "
            "the run: the whole run on a linear time axis, the first instants on a log one; "
            "V on a log axis clipped at the integrator's precision), and say whether V "
            "decreases monotonically within that precision."
        ),
    )
    figures.add_argument("scenario", metavar="SCENARIO", help=SCENARIO_HELP)
    figures.add_argument(
        "-o", "--output", default="figures", metavar="DIR", help="folder (default: figures)"
    )
    figures.add_argument("--duration", type=_positive_float, metavar="S", help="simulated time")
    figures.add_argument(
        "--mujoco",
        action="store_true",
        help="also simulate in MuJoCo and draw the robot's controlled point beside the orbit, "
        "and its beta and V beside the kinematic ones",
    )
    figures.add_argument("--format", default="png", metavar="FMT", help="png (default), pdf or svg")
    figures.add_argument(
        "--dpi", type=int, default=200, metavar="N", help="resolution of PNGs (50-1200; 200)"
    )
    figures.set_defaults(handler=commands.figures)

    export = sub.add_parser(
        "export",
        help="write a scenario's complete MJCF (robot and obstacles) for MuJoCo's viewer",
        description=(
            "Write the scenario's complete, self-contained MJCF: the robot, the physical "
            "obstacles, the C-space ellipses and path markers (visual only), the cameras. "
            "It opens in MuJoCo's viewer (python -m mujoco.viewer --mjcf FILE) and in "
            "mujoco.MjModel.from_xml_path, and steps like the rollout's model."
        ),
    )
    export.add_argument("scenario", metavar="SCENARIO", help=SCENARIO_HELP)
    export.add_argument("-o", "--output", required=True, metavar="FILE", help="the .xml to write")
    export.set_defaults(handler=commands.export)

    sweep = sub.add_parser(
        "sweep",
        help="many rollouts over a family of scenarios: a Parquet dataset and its summary",
        description=(
            "Expand a sweep specification (a base scenario and axes: grids and random "
            "distributions with a seed; or a folder of scenario files) and run every scenario "
            "(MuJoCo, or --kinematic) on every core. Each run becomes one row of a Parquet "
            "dataset in DIR (one part file per chunk, written atomically); the summary (rates "
            "with Wilson intervals, the clearance distribution, a plot) is printed and written "
            "to DIR/summary.{json,md,png}. Format: docs/sweeps.md."
        ),
        epilog=(
            "exit status: 0 when every run completed (whatever their outcomes: see the "
            "summary); 2 a bad spec or option, a damaged part, a folder another sweep is "
            "writing, or an output that cannot be written (disk full): nothing half-written; "
            "130 Ctrl-C (complete part files are kept: rerun with --resume)."
        ),
    )
    sweep.add_argument("spec", metavar="SPEC.toml", help="the sweep specification")
    sweep.add_argument("-o", "--output", required=True, metavar="DIR", help="the dataset folder")
    sweep.add_argument(
        "--resume", action="store_true", help="continue DIR: skip the chunks already written"
    )
    sweep.add_argument(
        "--repair",
        action="store_true",
        help="with --resume: rerun the chunks whose part files do not match their SHA-256 "
        "in DIR/parts.sha256 (else such a part is refused by name)",
    )
    sweep.add_argument("--kinematic", action="store_true", help="kinematic model instead of MuJoCo")
    sweep.add_argument(
        "--backend",
        choices=("auto", "threads", "processes", "ray"),
        default="auto",
        help="auto (default: processes for a sweep of at least 4 runs per worker, else "
        "threads), threads (the physics runs without the GIL; the validation holds it), "
        "processes, or ray (chunks as Ray tasks; pip install 'patrolnav[ray]')",
    )
    sweep.add_argument(
        "--address", metavar="ADDR", help="with --backend ray: the cluster (ray.init address)"
    )
    sweep.add_argument(
        "--workers", type=int, metavar="N", help="threads or processes (default: one per core)"
    )
    sweep.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    sweep.set_defaults(handler=commands.sweep)

    robot = sub.add_parser(
        "robot",
        help="what patrolnav infers and measures of your own robot's MJCF (docs/robots.md)",
        description=(
            "Read a robot MJCF (a differential-drive or skid-steer base): print the base, the "
            "wheels, radius, track, footprint, servos, the calibration rollout's top speed and "
            "effective track, and the robot's guarantee in paper-fig4's scene; each problem "
            "on one line (exit 2)."
        ),
    )
    robot.add_argument("mjcf", metavar="ROBOT.xml", help="the robot's MJCF file")
    robot.add_argument("--base-body", metavar="BODY", help="the base body (of the free joint)")
    robot.add_argument(
        "--left-wheels", metavar="J[,J]", help="the left wheel joints or actuators, comma-separated"
    )
    robot.add_argument(
        "--right-wheels", metavar="J[,J]", help="the right wheel joints or actuators"
    )
    robot.add_argument(
        "--forward", choices=("+x", "-x", "+y", "-y"), help="the heading in the base's frame"
    )
    robot.set_defaults(handler=commands.robot)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status."""
    parser = build_parser()
    with signals.handled():  # SIGTERM and SIGHUP stop a command as Ctrl-C does
        try:
            args = parser.parse_args(argv)
            handler: Callable[[argparse.Namespace], int] = args.handler
            with warnings.catch_warnings():
                warnings.showwarning = _show_note  # one line, not a source excerpt
                warnings.simplefilter("once", RenamedWarning)
                return handler(args)
        except InputError as error:
            print(f"patrolnav: error: {_one_line(str(error))}", file=sys.stderr)
            return EXIT_USAGE
        except KeyboardInterrupt as error:  # 130 (SIGINT), 143 (SIGTERM), 129 (SIGHUP)
            print(signals.message(error), file=sys.stderr)
            return signals.exit_status(error)


def _show_note(message, category, filename, lineno, file=None, line=None):  # noqa: ANN001, ANN202
    """Warnings as one ``patrolnav: note: ...`` line on stderr."""
    print(f"patrolnav: note: {_one_line(str(message))}", file=sys.stderr)


def _one_line(message: str) -> str:
    return " ".join(message.split())


if __name__ == "__main__":
    sys.exit(main())
