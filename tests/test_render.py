"""Offscreen videos: decode, frame count and size, motion, atomic output, early errors."""

from __future__ import annotations

import importlib
import os

import imageio_ffmpeg
import numpy as np
import pytest

from patrolnav_mj.cli import main
from patrolnav_mj.mujoco.rollout import rollout
from patrolnav_mj.scenarios.render_settings import RenderSettings
from patrolnav_mj.video import gl
from patrolnav_mj.video.frames import FrameRenderer, RecordedRun
from patrolnav_mj.video.render import render_video

HAVE_GL = gl.probe(os.environ.get("MUJOCO_GL", "egl")) or gl.probe("osmesa")
needs_gl = pytest.mark.skipif(
    not HAVE_GL, reason="no OpenGL backend (EGL or OSMesa) can be created"
)


def decode(path):
    """Frames of an mp4 through imageio-ffmpeg's reader (independent of mediapy's writer)."""
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    width, height = meta["size"]
    frames = np.array([np.frombuffer(f, np.uint8).reshape(height, width, 3) for f in reader])
    return meta, frames


def project(model, data, camera, point, width, height):
    """Pixel (column, row) of a world point seen by a MuJoCo camera."""
    position = data.cam_xpos[camera]
    rotation = data.cam_xmat[camera].reshape(3, 3)
    local = rotation.T @ (np.asarray(point) - position)
    focal = (height / 2) / np.tan(np.deg2rad(model.cam_fovy[camera]) / 2)
    return width / 2 + focal * local[0] / -local[2], height / 2 - focal * local[1] / -local[2]


@needs_gl
def test_short_clip_decodes_with_the_right_frames_and_the_robot_moves(paper_problems, tmp_path):
    problem = paper_problems["paper-fig2"]
    settings = RenderSettings(width=320, height=240, fps=10)
    result = rollout(problem, duration=3.0, record_states=True)  # the governor starts it slowly
    target = tmp_path / "clip.mp4"
    report = render_video(problem, target, settings, rollout_result=result)
    meta, frames = decode(target)
    assert report.frames == 30 and len(frames) == 30  # 3 s at 10 fps: duration = simulated time
    assert meta["size"] == (320, 240) and meta["fps"] == 10
    assert frames.std() > 10 and np.abs(np.diff(frames.astype(int), axis=0)).max() > 50
    # the robot moved: where it was at t = 0 and where it is at the end, the picture changed;
    # far from its path (a corner of the overview the content leaves free), it did not.
    # The overview camera is the renderer's (framed on the run): its pose from MuJoCo.
    renderer = FrameRenderer(RecordedRun.of(problem, result), settings)
    changes = []
    try:
        for step in (0, round(2.9 / result.scene.model.opt.timestep)):
            renderer.pose(step)
            site = result.scene.control_site
            u, v = project(
                renderer.model,
                renderer.data,
                renderer.camera,
                renderer.data.site_xpos[site],
                320,
                240,
            )
            window = (slice(int(v) - 3, int(v) + 4), slice(int(u) - 3, int(u) + 4))
            changes.append(
                np.abs(frames[-1][window].astype(int) - frames[0][window].astype(int)).mean()
            )
        box = renderer.overview.inset  # the close-up changes too: compare a floor corner
    finally:
        renderer.close()
    rows = slice(renderer.caption_px + 4, renderer.caption_px + 30)
    columns = slice(4, 40) if box.left > 160 else slice(280, 316)
    corner = np.abs(frames[-1][rows, columns].astype(int) - frames[0][rows, columns].astype(int))
    assert min(changes) > 5 * max(corner.mean(), 1.0)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["clip.mp4"]


@needs_gl
def test_failed_render_leaves_no_corrupt_file(paper_problems, tmp_path, monkeypatch):
    render_module = importlib.import_module("patrolnav_mj.video.render")

    problem = paper_problems["paper-fig1"]
    result = rollout(problem, duration=1.0, record_states=True)
    target = tmp_path / "video.mp4"
    target.write_bytes(b"previous video")
    calls = {"n": 0}
    original = render_module.FrameRenderer.render

    def failing(self, step):
        calls["n"] += 1
        if calls["n"] > 5:
            raise KeyboardInterrupt  # as if Ctrl-C arrived mid-render
        return original(self, step)

    monkeypatch.setattr(render_module.FrameRenderer, "render", failing)
    with pytest.raises(KeyboardInterrupt):
        render_video(
            problem, target, RenderSettings(width=160, height=120, fps=10), rollout_result=result
        )
    assert target.read_bytes() == b"previous video"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["video.mp4"]  # no temporary left


@pytest.mark.parametrize(
    ("options", "fragment"),
    [
        (["--width", "-640"], "--width must be an integer in [16, 4096]"),
        (["--height", "0"], "--height must be an integer in [16, 4096]"),
        (["--width", "641"], "--width must be even"),
        (["--fps", "0"], "--fps must be an integer in [1, 120]"),
        (["--camera", "drone"], "unknown camera 'drone'"),
        (["-o", "/proc/no-such-folder/x.mp4"], "cannot create folder /proc/no-such-folder"),
        (["-o", "video.avi"], "must be an .mp4 file"),
        (["--duration", "-3"], "expected a positive number"),
    ],
)
def test_bad_render_options_fail_before_rendering(options, fragment, capsys, monkeypatch, tmp_path):
    render_module = importlib.import_module("patrolnav_mj.video.render")

    def forbidden(*args, **kwargs):
        raise AssertionError("rendering started")

    monkeypatch.setattr(render_module, "render_video", forbidden)
    monkeypatch.chdir(tmp_path)
    status = main(["render", "paper-fig1", *options])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and fragment in err, err
    assert list(tmp_path.iterdir()) == []


def test_unwritable_output_folder_is_refused(tmp_path, capsys, monkeypatch):
    from patrolnav_mj.support import atomic

    folder = tmp_path / "locked"
    folder.mkdir()
    folder.chmod(0o500)
    real_access = os.access
    # as root every folder is writable: make the permission check see what a user would
    monkeypatch.setattr(
        atomic.os,
        "access",
        lambda path, mode: False if str(path) == str(folder) else real_access(path, mode),
    )
    try:
        status = main(["render", "paper-fig1", "-o", str(folder / "v.mp4")])
        assert status == 2 and "not writable" in capsys.readouterr().err
        file_as_folder = tmp_path / "plain"
        file_as_folder.write_text("x")
        status = main(["render", "paper-fig1", "-o", str(file_as_folder / "v.mp4")])
        assert status == 2 and "is not a folder" in capsys.readouterr().err
    finally:
        folder.chmod(0o700)


def test_backend_selection_falls_back_to_osmesa(monkeypatch):
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    monkeypatch.setattr(gl, "probe", lambda backend, timeout=60.0: backend == "osmesa")
    assert gl.select_backend() == "osmesa"
    assert os.environ["MUJOCO_GL"] == "osmesa"


def test_backend_selection_names_what_to_install(monkeypatch):
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    monkeypatch.setattr(gl, "probe", lambda backend, timeout=60.0: False)
    with pytest.raises(gl.RenderError, match=r"libegl1.*libosmesa6"):
        gl.select_backend()


def test_user_choice_of_backend_is_respected(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "glfw")
    monkeypatch.setattr(gl, "probe", lambda backend, timeout=60.0: pytest.fail("probed"))
    assert gl.select_backend() == "glfw"
