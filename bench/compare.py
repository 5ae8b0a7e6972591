"""Benchmark study: the paper's law against the usual alternatives, on the same scenes.

``python -m bench compare`` runs every law of :data:`patrolnav_mj.compare.laws.LAWS`
on the paper's four scenarios and a generated family, kinematically and in
MuJoCo, prints the summary table and writes ``bench-output/compare.{md,json,png}``.
``--quick``: paper-fig1 and paper-fig2 only, 6 s each (the test suite runs it).
"""

from __future__ import annotations

from pathlib import Path

OUTPUT = Path("bench-output")


def run(quick: bool) -> str:
    """The comparison table (Markdown) of every law on the family."""
    from patrolnav_mj.compare.study import PAPER_SCENES, family, run_study, write_outputs

    if quick:
        scenes = family(generated=0, random_count=0, duration_s=6.0, paper=PAPER_SCENES[:2])
    else:
        scenes = family()
    results = run_study(scenes)
    table, _ = write_outputs(results, scenes, OUTPUT)
    return (
        f"compare: {len(scenes)} scenes x every law x kinematic + MuJoCo "
        f"(written to {OUTPUT}/compare.md, .json, .png)\n{table}"
    )
