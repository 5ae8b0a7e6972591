"""Benchmark study: the paper's law against the usual alternatives, on the same scenes.

``python -m bench compare`` runs every law of :data:`patrolnav_mj.compare.laws.LAWS`
on the paper's four scenarios, our generated family (36 scenes: sliding traps and
random obstacles) and the first :data:`INDEPENDENT_SCENES` scenes of the independent
family that the robot's guarantee accepts (``tests/families/independent_robot_family.py``,
written by a session that saw only the docs and the scenario format), 20 s each,
kinematically and in MuJoCo, prints the summary table and writes
``bench-output/compare.{md,json,png}`` (about 20 minutes on 2 cores).
``--quick``: paper-fig1 and paper-fig2 only, 6 s each (the test suite runs it),
written to ``bench-output/quick/`` so that a full run's outputs stay.
``--output DIR`` writes elsewhere; the folder written is printed.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

OUTPUT = Path("bench-output")
"""Where a full comparison writes (relative to the working directory)."""

QUICK_OUTPUT = OUTPUT / "quick"
"""Where ``--quick`` writes."""

INDEPENDENT_SCENES = 24
"""Scenes of the independent family in a full comparison (the first accepted ones)."""

ROOT = Path(__file__).resolve().parents[1]


def independent_scenes(count: int) -> list[Any]:
    """The first ``count`` independent scenes that validation and the robot's guarantee accept.

    In the family's order (deterministic); their names start ``ind-``.
    """
    import importlib.util
    import tomllib

    import patrolnav_mj as pn
    from controllers.support.errors import InputError
    from patrolnav_mj.mujoco.controller_setup import robot_guarantee

    path = ROOT / "tests" / "families" / "independent_robot_family.py"
    spec = importlib.util.spec_from_file_location("independent_robot_family", path)
    if spec is None or spec.loader is None:
        return []
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    scenes: list[Any] = []
    for text in module.generate(0, 8 * count):
        if len(scenes) >= count:
            break
        try:
            problem = pn.validate(tomllib.loads(text))
            robot_guarantee(problem)
        except InputError:
            continue
        scenes.append(problem)
    return scenes


def run(quick: bool, output: Path | None = None) -> str:
    """The comparison table (Markdown) of every law on the family.

    Args:
      quick: two paper scenes, 6 s each.
      output: the folder of ``compare.{md,json,png}`` (default :data:`OUTPUT`, or
        :data:`QUICK_OUTPUT` with ``quick``); created with its parents.
    """
    from patrolnav_mj.compare.study import PAPER_SCENES, family, run_study, write_outputs

    if quick:
        scenes = family(generated=0, random_count=0, duration_s=6.0, paper=PAPER_SCENES[:2])
    else:
        scenes = family() + independent_scenes(INDEPENDENT_SCENES)
    folder = output if output is not None else (QUICK_OUTPUT if quick else OUTPUT)
    results = run_study(scenes)
    table, _ = write_outputs(results, scenes, folder)
    return (
        f"compare: {len(scenes)} scenes x every law x kinematic + MuJoCo "
        f"(written to {folder.resolve()}/compare.md, .json, .png)\n{table}"
    )
