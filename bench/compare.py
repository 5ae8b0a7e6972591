"""Benchmark study: the paper's law against the usual alternatives, on the same scenes.

``python -m bench compare`` runs every law of :data:`patrolnav_mj.compare.laws.LAWS`
on the paper's four scenarios and a generated family, kinematically and in
MuJoCo, prints the summary table and writes ``bench-output/compare.{md,json,png}``.
``--quick``: paper-fig1 and paper-fig2 only, 6 s each, written to a temporary folder
(the test suite runs it).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

OUTPUT = Path("bench-output")


def run(quick: bool) -> str:
    """The comparison table (Markdown) of every law on the family."""
    from patrolnav_mj.compare.study import PAPER_SCENES, family, run_study, write_outputs

    if quick:  # the test suite: a private folder, so a full run's outputs stay
        scenes = family(generated=0, random_count=0, duration_s=6.0, paper=PAPER_SCENES[:2])
        output = Path(tempfile.mkdtemp(prefix="patrolnav-compare-"))
    else:
        scenes = family()
        output = OUTPUT
    results = run_study(scenes)
    table, _ = write_outputs(results, scenes, output)
    return (
        f"compare: {len(scenes)} scenes x every law x kinematic + MuJoCo "
        f"(written to {output}/compare.md, .json, .png)\n{table}"
    )
