"""The benchmark entry point runs in quick mode, so it cannot rot."""

from __future__ import annotations

from bench.__main__ import main


def test_bench_quick_mode_prints_every_section(capsys):
    assert main(["--quick"]) == 0
    out = capsys.readouterr().out
    for header in ("MuJoCo rollout", "Kinematic closed loop", "Algorithm 1"):
        assert header in out
    assert ("Rendering at" in out and "Whole video" in out) or "skipped (no OpenGL" in out
    assert "ratio" in out
