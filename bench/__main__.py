"""``python -m bench [--quick] [SECTION ...]``: print the benchmark tables.

Every ratio is measured side by side in one run (interleaved repetitions,
median); absolute times are printed for context only: these machines are
shared and noisy.
"""

from __future__ import annotations

import argparse
import sys

from bench import algorithm1, compare, kinematic, predict, render, rollout, sweep

SECTIONS = {
    "rollout": rollout.run,
    "predict": predict.run,
    "render": render.run,
    "parallel-render": render.run_parallel,
    "kinematic": kinematic.run,
    "algorithm1": algorithm1.run,
    "compare": compare.run,
    "sweep": sweep.run,
}


NEEDS_GL = {"render", "parallel-render"}


def _have_gl() -> bool:
    import os

    from patrolnav_mj.video import gl

    return gl.probe(os.environ.get("MUJOCO_GL", "egl")) or gl.probe("osmesa")


def main(argv: list[str] | None = None) -> int:
    """Run the selected sections (all by default)."""
    parser = argparse.ArgumentParser(prog="python -m bench", description=__doc__.splitlines()[0])
    parser.add_argument(
        "sections",
        nargs="*",
        metavar="SECTION",
        help=f"any of {', '.join(SECTIONS)} (default: all)",
    )
    parser.add_argument("--quick", action="store_true", help="tiny sizes (the test suite uses it)")
    args = parser.parse_args(argv)
    unknown = [name for name in args.sections if name not in SECTIONS]
    if unknown:
        parser.error(f"unknown section {unknown[0]!r} (choose from {', '.join(SECTIONS)})")
    for name in args.sections or list(SECTIONS):
        if name in NEEDS_GL and not _have_gl():
            print(f"{name}: skipped (no OpenGL backend: EGL or OSMesa)\n")
            continue
        print(SECTIONS[name](args.quick))
        print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
