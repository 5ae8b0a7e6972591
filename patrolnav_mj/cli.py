"""The ``patrolnav`` command line (SPEC section 4).

Every rejected input ends with one line on stderr and exit status 2; Ctrl-C
ends with a line and status 130. Outputs are written atomically (temporary
file, then rename), so an error never leaves a half-written file.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence

from controllers.errors import InputError

EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


class _OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line (no usage dump) and exit 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise InputError(f"{self.prog}: {message} (see {self.prog} --help)")


def _synth(args: argparse.Namespace) -> int:
    from controllers.algorithm1 import synthesize
    from controllers.expressions import default_variables, parse_polynomial, parse_variables
    from controllers.report import synthesis_to_json, synthesis_to_text

    variables = parse_variables(args.vars) if args.vars else default_variables(args.expr)
    polynomials = []
    for index, text in enumerate(args.expr, start=1):
        try:
            polynomials.append(parse_polynomial(text, variables))
        except InputError as error:
            raise InputError(f"expression {index} ({text[:40]!r}): {error}") from None
    result = synthesize(polynomials, variables)
    if args.json:
        print(json.dumps(synthesis_to_json(result), indent=2))
    else:
        print(synthesis_to_text(result))
    return 0


def _demo(args: argparse.Namespace) -> int:
    from controllers.algorithm1 import synthesize
    from controllers.expressions import parse_polynomial, parse_variables
    from controllers.report import synthesis_to_text

    variables = parse_variables("x,y")
    result = synthesize([parse_polynomial("x^2 + y^2 - 1", variables)], variables)
    print(synthesis_to_text(result))
    return 0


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
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_OneLineParser)
    commands.required = True

    demo = commands.add_parser(
        "demo",
        help="run the main job on its embedded default scenario",
        description="Run the main job on its embedded default scenario and print the result.",
    )
    demo.set_defaults(handler=_demo)

    synth = commands.add_parser(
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
    synth.set_defaults(handler=_synth)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        handler: Callable[[argparse.Namespace], int] = args.handler
        return handler(args)
    except InputError as error:
        print(f"patrolnav: error: {_one_line(str(error))}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("patrolnav: interrupted; no partial output was kept", file=sys.stderr)
        return EXIT_INTERRUPTED


def _one_line(message: str) -> str:
    return " ".join(message.split())


if __name__ == "__main__":
    sys.exit(main())
