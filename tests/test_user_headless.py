"""Issue 23, item 1: the README's Python block works on a headless machine as written.

MuJoCo reads ``MUJOCO_GL`` once, when it is imported, and ``pn.rollout`` imports it
before ``pn.render`` could choose a backend. The tests run in fresh processes with
``MUJOCO_GL``, ``DISPLAY`` and ``PYOPENGL_PLATFORM`` unset (the test session sets
``MUJOCO_GL`` in ``conftest.py``, which hid the failure).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from patrolnav_mj.video import gl

ROOT = Path(__file__).resolve().parent.parent
HAVE_GL = gl.probe("egl") or gl.probe("osmesa")
pytestmark = pytest.mark.skipif(not HAVE_GL, reason="no EGL or OSMesa here")

UNSET = ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY", "PYOPENGL_PLATFORM")


def readme_python_block() -> str:
    """The first ``python`` block of README.md's "## Python" section (read, not copied)."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text[text.index("\n## Python\n") :]
    match = re.search(r"```python\n(.*?)```", section, re.S)
    assert match is not None, "README.md: no python block under ## Python"
    return match.group(1)


def headless_python(code: str, folder: Path) -> subprocess.CompletedProcess[str]:
    """Run ``code`` in a fresh interpreter without a display or a chosen GL backend."""
    environment = {k: v for k, v in os.environ.items() if k not in UNSET}
    environment["PYTHONPATH"] = str(ROOT)
    return subprocess.run(
        [sys.executable, "-c", code],
        cwd=folder,
        env=environment,
        capture_output=True,
        text=True,
        timeout=240,
        check=False,
    )


def test_readme_python_block_and_render_of_a_recorded_rollout_run_headless(tmp_path):
    block = readme_python_block()
    assert "pn.rollout(" in block and "pn.render(" in block  # the order that broke
    after = textwrap.dedent(
        """
        import os
        recorded = pn.rollout("paper-fig1", duration=0.4, record_states=True)
        clip = pn.render(recorded, width=160, height=120, fps=10)
        print("CLIP", clip.shape, clip.dtype, float(clip.std()) > 5, os.environ["MUJOCO_GL"])
        """
    )
    process = headless_python(block + after, tmp_path)
    assert process.returncode == 0, process.stderr[-2000:]
    # the block's own printed results: the frames of its render, then the extra clip
    assert "(10, 240, 320, 3)" in process.stdout
    assert re.search(r"CLIP \(4, 120, 160, 3\) uint8 True (egl|osmesa)", process.stdout)
    assert (tmp_path / "paper-fig4.xml").is_file()  # the block's last export ran


def test_negative_control_mujoco_imported_first_cannot_render_headless(tmp_path):
    """Shows that the environment above is headless: with mujoco imported before
    patrolnav could choose, the same render fails with the one RenderError."""
    code = textwrap.dedent(
        """
        import mujoco
        import patrolnav_mj as pn
        from patrolnav_mj.video.gl import RenderError
        recorded = pn.rollout("paper-fig1", duration=0.2, record_states=True)
        try:
            pn.render(recorded, width=96, height=64, fps=10)
        except RenderError as error:
            print("REFUSED", str(error).count(chr(10)))
        """
    )
    process = headless_python(code, tmp_path)
    assert process.returncode == 0, process.stderr[-2000:]
    assert "REFUSED 0" in process.stdout  # one line, naming what to do


def test_default_backend_respects_a_choice_a_display_and_an_imported_mujoco(monkeypatch):
    for name in UNSET:
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setitem(sys.modules, "mujoco", sys.modules.get("mujoco", object()))
    assert gl.default_backend() is None and "MUJOCO_GL" not in os.environ  # too late
    monkeypatch.delitem(sys.modules, "mujoco")
    monkeypatch.setenv("DISPLAY", ":0")
    assert gl.default_backend() is None and "MUJOCO_GL" not in os.environ  # GLFW works
    monkeypatch.delenv("DISPLAY")
    monkeypatch.setattr(gl.ctypes.util, "find_library", lambda name: name == "OSMesa" or None)
    assert gl.default_backend() == "osmesa"
    assert os.environ["MUJOCO_GL"] == os.environ["PYOPENGL_PLATFORM"] == "osmesa"
    monkeypatch.setenv("MUJOCO_GL", "glfw")
    assert gl.default_backend() == "glfw"  # the user's choice is kept
    monkeypatch.delenv("MUJOCO_GL")
    monkeypatch.setattr(gl.ctypes.util, "find_library", lambda name: None)
    assert gl.default_backend() is None and "MUJOCO_GL" not in os.environ
