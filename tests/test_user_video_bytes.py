"""Issue 23, item 4: the same run gives the same video file, byte for byte.

``make demo`` rewrote the tracked ``videos/paper-fig4.mp4`` with a few different
bytes, so a fresh clone was dirty after the quick start. The encoder now writes
no metadata and no version tags (``bitexact``) on one x264 thread.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys

import numpy as np
import pytest

import patrolnav_mj as pn
from patrolnav_mj.scenarios.render_settings import RenderSettings
from patrolnav_mj.video import encoder, gl
from patrolnav_mj.video.encoder import video_writer
from tests.test_render import decode

HAVE_GL = gl.probe(os.environ.get("MUJOCO_GL", "egl")) or gl.probe("osmesa")
pytestmark = pytest.mark.skipif(not HAVE_GL, reason="no EGL or OSMesa here")

SIZE = ["--width", "160", "--height", "120", "--fps", "10", "--duration", "0.5"]
VERSION_TAG = re.compile(rb"Lav[fc]\d")  # "Lavf63.1.102": ffmpeg's version, per build


def _cli_render(target, *extra):
    command = [sys.executable, "-m", "patrolnav_mj", "render", "paper-fig2", "-o", str(target)]
    done = subprocess.run(
        [*command, *SIZE, *extra, "-q", "--exit-zero"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    return target.read_bytes()


def _encode(path, frames):
    settings = RenderSettings(width=frames.shape[2], height=frames.shape[1], fps=10)
    with video_writer(path, settings) as writer:
        for frame in frames:
            writer.add_image(frame)
    return path.read_bytes()


def test_the_encoder_output_is_a_function_of_the_frames(tmp_path, monkeypatch):
    frames = np.random.default_rng(3).integers(0, 255, (6, 64, 96, 3), dtype=np.uint8)
    first = _encode(tmp_path / "a.mp4", frames)
    assert _encode(tmp_path / "b.mp4", frames) == first and len(first) > 1000
    assert not VERSION_TAG.search(first)
    changed = frames.copy()
    changed[3, 10:20, 10:20] ^= 0x80
    assert _encode(tmp_path / "c.mp4", changed) != first  # negative control: the frames count
    monkeypatch.setattr(encoder, "DETERMINISTIC_ARGS", [])
    assert VERSION_TAG.search(_encode(tmp_path / "d.mp4", frames))  # what the options remove


def test_two_renders_in_two_processes_write_identical_bytes(tmp_path):
    first = _cli_render(tmp_path / "a.mp4")
    # the second in this process, through the Python API, from a rollout of its own
    result = pn.rollout("paper-fig2", duration=0.5, record_states=True)
    pn.render(result, tmp_path / "b.mp4", width=160, height=120, fps=10)
    assert len(first) > 5000 and (tmp_path / "b.mp4").read_bytes() == first
    _, decoded = decode(tmp_path / "a.mp4")
    assert decoded.shape == (5, 120, 160, 3) and decoded.std() > 5  # a video, not a blank


@pytest.mark.slow
def test_parallel_render_is_deterministic_too(tmp_path):
    first = _cli_render(tmp_path / "a.mp4", "--workers", "2", "--duration", "2")
    assert _cli_render(tmp_path / "b.mp4", "--workers", "2", "--duration", "2") == first
    assert not VERSION_TAG.search(first)
