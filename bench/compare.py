"""Benchmark study: the paper's law against the usual alternatives, on the same scenes.

``python -m bench compare`` runs every law of :data:`patrolnav_mj.compare.laws.LAWS`
on the paper's four scenarios and a generated family (40 scenes, 20 s each),
kinematically and in MuJoCo, prints the summary table and writes
``bench-output/compare.{md,json,png}`` (about 10 minutes on 2 cores).
``--quick``: paper-fig1 and paper-fig2 only, 6 s each (the test suite runs it),
written to ``bench-output/quick/`` so that a full run's outputs stay.
``--output DIR`` writes elsewhere; the folder written is printed.
"""

from __future__ import annotations

from pathlib import Path

OUTPUT = Path("bench-output")
"""Where a full comparison writes (relative to the working directory)."""

QUICK_OUTPUT = OUTPUT / "quick"
"""Where ``--quick`` writes."""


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
        scenes = family()
    folder = output if output is not None else (QUICK_OUTPUT if quick else OUTPUT)
    results = run_study(scenes)
    table, _ = write_outputs(results, scenes, folder)
    return (
        f"compare: {len(scenes)} scenes x every law x kinematic + MuJoCo "
        f"(written to {folder.resolve()}/compare.md, .json, .png)\n{table}"
    )
