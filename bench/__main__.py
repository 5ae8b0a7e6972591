"""``python -m bench [--quick] [--output DIR] [SECTION ...]``: print the benchmark tables.

Every ratio is measured side by side in one run (interleaved repetitions,
median); absolute times are printed for context only: these machines are
shared and noisy. ``python -m bench SECTION --help`` says what one section
measures and where it writes.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

from bench import (
    algorithm1,
    compare,
    gym_env,
    kinematic,
    moving,
    own_robot,
    predict,
    render,
    robot_guarantee,
    rollout,
    sweep,
)

SECTIONS: dict[str, Callable[[bool], str]] = {
    "rollout": rollout.run,
    "predict": predict.run,
    "render": render.run,
    "parallel-render": render.run_parallel,
    "kinematic": kinematic.run,
    "algorithm1": algorithm1.run,
    "compare": compare.run,
    "sweep": sweep.run,
    "robot": robot_guarantee.run,
    "gym": gym_env.run,
    "own-robot": own_robot.run,
    "moving": moving.run,
    "moving-speed": moving.run_speed,
}

MODULES: dict[str, ModuleType] = {
    "rollout": rollout,
    "predict": predict,
    "render": render,
    "parallel-render": render,
    "kinematic": kinematic,
    "algorithm1": algorithm1,
    "compare": compare,
    "sweep": sweep,
    "robot": robot_guarantee,
    "gym": gym_env,
    "own-robot": own_robot,
    "moving": moving,
    "moving-speed": moving,
}
"""The module whose docstring describes each section (``--help``)."""

NEEDS_GL = {"render", "parallel-render"}

HELP_FLAGS = ("-h", "--help")


def _have_gl() -> bool:
    import os

    from patrolnav_mj.video import gl

    return gl.probe(os.environ.get("MUJOCO_GL", "egl")) or gl.probe("osmesa")


def section_description(name: str) -> str:
    """What section ``name`` measures: its module's docstring (and its function's)."""
    module_doc = (MODULES[name].__doc__ or "").strip()
    function_doc = (SECTIONS[name].__doc__ or "").strip()
    if name in ("parallel-render", "moving-speed"):  # a shared module: its function first
        return f"{function_doc}\n\n{module_doc}"
    return module_doc


def section_parser(name: str) -> argparse.ArgumentParser:
    """The parser of ``python -m bench NAME``: its description and the options it reads."""
    parser = argparse.ArgumentParser(
        prog=f"python -m bench {name}",
        description=section_description(name),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--quick", action="store_true", help="tiny sizes (the test suite uses it)")
    if name == "compare":
        parser.add_argument(
            "--output",
            type=Path,
            metavar="DIR",
            help=f"the folder of compare.{{md,json,png}} (default {compare.OUTPUT}/, "
            f"with --quick {compare.QUICK_OUTPUT}/); the path is printed",
        )
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the selected sections (all by default); ``SECTION --help``: that section's help."""
    argv = list(sys.argv[1:] if argv is None else argv)
    named = [word for word in argv if word in SECTIONS]
    if named and any(flag in argv for flag in HELP_FLAGS):
        for name in named:
            section_parser(name).print_help()
            print()
        return 0
    parser = argparse.ArgumentParser(
        prog="python -m bench",
        description=(__doc__ or "").strip().splitlines()[0],
        epilog="python -m bench SECTION --help: what that section measures and writes",
    )
    parser.add_argument(
        "sections",
        nargs="*",
        metavar="SECTION",
        help=f"any of {', '.join(SECTIONS)} (default: all)",
    )
    parser.add_argument("--quick", action="store_true", help="tiny sizes (the test suite uses it)")
    parser.add_argument(
        "--output",
        type=Path,
        metavar="DIR",
        help=f"where compare writes (default {compare.OUTPUT}/, with --quick "
        f"{compare.QUICK_OUTPUT}/)",
    )
    args = parser.parse_args(argv)
    unknown = [name for name in args.sections if name not in SECTIONS]
    if unknown:
        parser.error(f"unknown section {unknown[0]!r} (choose from {', '.join(SECTIONS)})")
    for name in args.sections or list(SECTIONS):
        if name in NEEDS_GL and not _have_gl():
            print(f"{name}: skipped (no OpenGL backend: EGL or OSMesa)\n")
            continue
        if name == "compare":
            print(compare.run(args.quick, output=args.output))
        else:
            print(SECTIONS[name](args.quick))
        print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
