"""Issue 23, item 7: each bench section has its own ``--help``; compare writes where it says.

``python -m bench compare --help`` printed the generic help, and the quick comparison
wrote to a random temporary folder.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import bench.compare
from bench.__main__ import MODULES, SECTIONS, main

ROOT = Path(__file__).resolve().parent.parent


def _first_line(name: str) -> str:
    doc = (MODULES[name].__doc__ or "").strip()
    if name == "parallel-render":
        doc = (SECTIONS[name].__doc__ or "").strip()
    return doc.splitlines()[0]


def test_compare_help_from_the_command_line_is_the_sections_own():
    done = subprocess.run(
        [sys.executable, "-m", "bench", "compare", "--help"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 0 and done.stderr == "", done.stderr
    assert done.stdout.startswith("usage: python -m bench compare")
    assert _first_line("compare") in done.stdout and "--output DIR" in done.stdout
    assert "bench-output/quick/" in done.stdout
    assert "any of rollout" not in done.stdout  # not the generic help


@pytest.mark.parametrize("name", list(SECTIONS))
def test_every_section_prints_its_own_description(name, capsys):
    assert main([name, "-h"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: python -m bench {name} ") and _first_line(name) in out
    for other in SECTIONS:  # negative control: no other section's description
        if other != name and MODULES[other] is not MODULES[name]:
            assert _first_line(other) not in out, other


def test_the_generic_help_lists_the_sections_and_points_at_theirs(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["--help"])
    assert stop.value.code == 0
    out = capsys.readouterr().out
    assert "any of rollout, predict" in out and "SECTION --help" in out
    assert _first_line("compare") not in out


def test_the_quick_comparison_writes_to_the_stated_folder_and_prints_it(tmp_path, monkeypatch):
    """Where, not what: the study itself is run by tests/test_bench.py."""
    import patrolnav_mj.compare.study as study

    written: list[Path] = []

    def write_outputs(results, scenes, folder):
        written.append(folder)
        return "| table |", []

    monkeypatch.setattr(study, "run_study", lambda scenes: [])
    monkeypatch.setattr(study, "family", lambda **options: ["scene"] * (2 if options else 40))
    monkeypatch.setattr(study, "write_outputs", write_outputs)
    monkeypatch.setattr(bench.compare, "independent_scenes", lambda count: ["scene"] * count)
    monkeypatch.chdir(tmp_path)
    quick = bench.compare.run(True)
    full = bench.compare.run(False)
    chosen = bench.compare.run(True, output=tmp_path / "mine")
    assert written == [Path("bench-output/quick"), Path("bench-output"), tmp_path / "mine"]
    assert quick.startswith("compare: 2 scenes") and full.startswith(
        f"compare: {40 + bench.compare.INDEPENDENT_SCENES} scenes"
    )
    assert f"written to {tmp_path / 'bench-output' / 'quick'}/compare.md" in quick
    assert f"written to {tmp_path / 'bench-output'}/compare.md" in full
    assert f"written to {tmp_path / 'mine'}/compare.md" in chosen
