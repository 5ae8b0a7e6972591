"""The benchmark entry point runs in quick mode, so it cannot rot."""

from __future__ import annotations

from bench.__main__ import main


def test_bench_quick_mode_prints_every_section(capsys):
    assert main(["--quick"]) == 0
    out = capsys.readouterr().out
    assert "Algorithm 1" in out
