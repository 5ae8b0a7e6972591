"""Videos a person can follow: the robot in frame, a chase camera behind it, a legend, the trail.

Every check projects with MuJoCo's own camera state (``data.cam_xpos``, ``cam_xmat``,
``model.cam_fovy`` of the renderer's model, after ``mj_camlight``) through a pinhole
written here, independent of the renderer's code, and each has a negative control:
the old fixed framing loses the robot on a large ellipse, the old chase camera does
not follow the heading, a trail painted without the depth test covers the robot, a
frame without a legend has none.
"""

from __future__ import annotations

import math
import os

import mujoco
import numpy as np
import pytest

from patrolnav_mj.scenarios.render_settings import RenderSettings
from patrolnav_mj.video import gl
from patrolnav_mj.video.frames import FrameRenderer, RecordedRun, frame_steps

HAVE_GL = gl.probe(os.environ.get("MUJOCO_GL", "egl")) or gl.probe("osmesa")
needs_gl = pytest.mark.skipif(not HAVE_GL, reason="no OpenGL backend (EGL or OSMesa)")

LARGE_ELLIPSE = {
    "name": "large-ellipse",
    "description": "a 10 m x 4 m ellipse, start below it, one obstacle beside it",
    "duration_s": 20.0,
    "path": {"expressions": ["x^2/25 + y^2/4 - 1"]},
    "start": {"x": 0.0, "y": -3.0},
    "obstacles": [{"name": "W1", "center": [2.0, -2.6], "semi_axes": [0.45, 0.45]}],
}
"""A large scenario that is not a circle (10 m x 4 m)."""

CAMERAS = ("overview", "chase", "follow")


@pytest.fixture(scope="module")
def runs(paper_problems, mujoco_runs):
    """The four paper rollouts and the large ellipse's, as the renderer records them."""
    import patrolnav_mj as pn
    from patrolnav_mj.mujoco.rollout import rollout

    recorded = {name: RecordedRun.of(paper_problems[name], r) for name, r in mujoco_runs.items()}
    problem = pn.validate(LARGE_ELLIPSE)
    result = rollout(problem, record_states=True)
    assert result.outcome.ok, result.outcome.message
    recorded["large-ellipse"] = RecordedRun.of(problem, result)
    return recorded


def pinhole(data, model, camera, points, width, height, left=0, top=0):
    """Pixels ``(N, 2)`` of world points through MuJoCo camera ``camera`` in a viewport.

    MuJoCo's frustum: vertical field of view ``cam_fovy``, the viewport's aspect.
    """
    position = data.cam_xpos[camera]
    axes = data.cam_xmat[camera].reshape(3, 3)  # columns: right, up, back
    local = (np.asarray(points) - position) @ axes
    depth = -local[:, 2]
    assert np.all(depth > 0), "a point behind the camera"
    focal = (height / 2) / math.tan(math.radians(model.cam_fovy[camera]) / 2)
    u = left + width / 2 + focal * local[:, 0] / depth
    v = top + height / 2 - focal * local[:, 1] / depth
    return np.column_stack([u, v])


def robot_points(data, model, radius):
    """The robot's footprint circle at the floor and at its top ``(32, 3)`` (m)."""
    base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "base")
    centre = data.xpos[base]
    angles = np.linspace(0, 2 * math.pi, 16, endpoint=False)
    ring = np.column_stack([np.cos(angles), np.sin(angles), np.zeros(16)]) * radius
    floor = centre + ring - np.array([0, 0, centre[2]])
    return np.vstack([floor, floor + np.array([0, 0, 0.1])])


def inside(pixels, left, top, right, bottom):
    return (
        (pixels[:, 0] >= left)
        & (pixels[:, 0] <= right)
        & (pixels[:, 1] >= top)
        & (pixels[:, 1] <= bottom)
    )


def overlaps(pixels, box):
    """Whether any pixel falls in the rectangle ``box`` (left, top, width, height)."""
    return bool(
        np.any(inside(pixels, box.left, box.top, box.left + box.width, box.top + box.height))
    )


def in_view_fractions(renderer, run):
    """Per frame: the whole robot in the free window, and (inset) in the close-up."""
    model, data = renderer.model, renderer.data
    width, height = renderer.settings.width, renderer.settings.height
    radius = run.sketch.footprint_radius
    main = renderer.views[0]
    box = renderer.overview.inset if renderer.overview is not None else None
    in_main, in_inset = [], []
    for step in frame_steps(run.t, 30):
        renderer.pose(int(step))
        points = robot_points(data, model, radius)
        pixels = pinhole(data, model, main.camera, points, width, height)
        free = inside(pixels, 0, renderer.caption_px, width, height - renderer.legend_px)
        in_main.append(bool(np.all(free)) and not (box is not None and overlaps(pixels, box)))
        if box is not None:
            close = pinhole(data, model, renderer.views[1].camera, points, box.width, box.height,
                            box.left, box.top)  # fmt: skip
            in_inset.append(bool(np.all(inside(close, box.left, box.top, box.left + box.width,
                                               box.top + box.height))))  # fmt: skip
    return np.array(in_main), np.array(in_inset)


@needs_gl
@pytest.mark.parametrize(
    "name", ["paper-fig1", "paper-fig2", "paper-fig3", "paper-fig4", "large-ellipse"]
)
def test_the_robot_is_in_every_frame_of_every_camera(runs, name):
    run = runs[name]
    for camera in CAMERAS:
        renderer = FrameRenderer(run, RenderSettings(width=320, height=240, camera=camera))
        try:
            in_main, in_inset = in_view_fractions(renderer, run)
            assert len(in_main) == 600
            assert in_main.all(), f"{camera}: out of frame in {np.flatnonzero(~in_main)[:5]}"
            if camera == "overview":
                assert renderer.overview.inset is not None  # the close-up found a corner
                assert in_inset.all()
        finally:
            renderer.close()


def old_overview(problem):
    """The overview camera before issue 14: a fixed +-1.2 box with the start and the obstacles."""
    points = [np.array([problem.start_point]), np.array([[-1.2, -1.2], [1.2, 1.2]])]
    points += [w.boundary(64) for w in problem.obstacles]
    stacked = np.vstack(points)
    (x0, y0), (x1, y1) = stacked.min(axis=0), stacked.max(axis=0)
    centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
    half = 0.5 * max(x1 - x0, (y1 - y0) * 4 / 3) + 0.6
    height = half / math.tan(math.radians(45.0) / 2) * 0.8
    tilt = math.radians(15.0)
    position = np.array([centre[0], centre[1] - height * math.tan(tilt), height])
    x_axis = np.array([1.0, 0.0, 0.0])
    y_axis = np.array([0.0, math.cos(tilt), math.sin(tilt)])
    return position, np.column_stack([x_axis, y_axis, np.cross(x_axis, y_axis)])


def test_negative_control_the_old_framing_loses_the_robot_on_a_large_ellipse(runs):
    import patrolnav_mj as pn

    run = runs["large-ellipse"]
    position, axes = old_overview(pn.validate(LARGE_ELLIPSE))
    base = run.qpos[frame_steps(run.t, 30), run.base_qpos : run.base_qpos + 3]
    local = (base - position) @ axes
    focal = 120 / math.tan(math.radians(45.0) / 2)
    u = 160 + focal * local[:, 0] / -local[:, 2]
    v = 120 - focal * local[:, 1] / -local[:, 2]
    out = ~inside(np.column_stack([u, v]), 0, 0, 320, 240)
    assert out.mean() > 0.25  # a third of the frames: the check above would fail on it


@needs_gl
def test_the_close_up_shows_the_robot_large(runs):
    run = runs["paper-fig4"]
    renderer = FrameRenderer(run, RenderSettings(width=640, height=480))
    try:
        box = renderer.overview.inset
        sizes = []
        for step in frame_steps(run.t, 5):
            renderer.pose(int(step))
            points = robot_points(renderer.data, renderer.model, run.sketch.footprint_radius)
            pixels = pinhole(renderer.data, renderer.model, renderer.views[1].camera,
                             points, box.width, box.height, box.left, box.top)  # fmt: skip
            sizes.append(np.ptp(pixels[:, 0]))
        assert min(sizes) >= 30, min(sizes)  # pixels across, in a 640x480 video
    finally:
        renderer.close()


def horizontal_angle(a, b):
    """Angle (deg) between the horizontal parts of two vectors."""
    a, b = np.asarray(a)[:2], np.asarray(b)[:2]
    cosine = np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b))
    return math.degrees(math.acos(np.clip(cosine, -1, 1)))


@needs_gl
@pytest.mark.parametrize("name", ["paper-fig4", "large-ellipse"])
def test_the_chase_camera_looks_along_the_heading(runs, mujoco_runs, name):
    run = runs[name]
    renderer = FrameRenderer(run, RenderSettings(width=160, height=120, camera="chase"))
    base = mujoco.mj_name2id(renderer.model, mujoco.mjtObj.mjOBJ_BODY, "base")
    old_forward = -np.cross([1, 0, 0], [0, 0.908, 0.419])  # the old fixed-orientation chase
    angles, old = [], []
    try:
        for step in frame_steps(run.t, 10):
            renderer.pose(int(step))
            forward = -renderer.data.cam_xmat[renderer.camera].reshape(3, 3)[:, 2]
            heading = renderer.data.xmat[base].reshape(3, 3)[:, 0]  # the robot's x axis
            angles.append(horizontal_angle(forward, heading))
            if name in mujoco_runs:  # and the heading the rollout logged
                logged = mujoco_runs[name].headings[int(step)]
                angles.append(horizontal_angle(forward, [math.cos(logged), math.sin(logged)]))
            old.append(horizontal_angle(old_forward, heading))
            camera = renderer.data.cam_xpos[renderer.camera]
            behind = renderer.data.xpos[base] - camera
            assert horizontal_angle(behind, heading) < 5  # it stands behind the robot
    finally:
        renderer.close()
    assert max(angles) < 3, max(angles)
    assert max(old) > 90  # negative control: a fixed orientation does not follow


@needs_gl
def test_legend_and_caption_are_drawn(runs):
    from patrolnav_mj.video.overlay import BAR_RGB, LEGEND_RGB

    run = runs["paper-fig2"]
    step = int(np.searchsorted(run.t, 2.0))
    with_legend = FrameRenderer(run, RenderSettings(width=320, height=240))
    without = FrameRenderer(run, RenderSettings(width=320, height=240, legend=False))
    try:
        frame = with_legend.render(step)
        bare = without.render(step)
        strip = frame[240 - with_legend.legend_px + 1 :].reshape(-1, 3).astype(int)
        bar = frame[: with_legend.caption_px].reshape(-1, 3).astype(int)
    finally:
        with_legend.close()
        without.close()
    assert with_legend.legend_px > 8 and with_legend.caption_px > 8
    assert without.legend_px == without.caption_px == 0
    background = np.all(strip == LEGEND_RGB, axis=1).mean()
    assert 0.5 < background < 0.97  # a legend: mostly its background, with swatches and text
    trail_blue = (strip[:, 2] > 150) & (strip[:, 0] < 80)
    yellow = (strip[:, 0] > 200) & (strip[:, 1] > 200) & (strip[:, 2] < 170)
    dark_text = strip.sum(axis=1) < 450
    assert trail_blue.sum() > 5 and yellow.sum() > 5 and dark_text.sum() > 20
    assert np.all(bar == BAR_RGB, axis=1).mean() > 0.6 and (bar.min(axis=1) > 200).sum() > 20
    # negative control: the same pixels without the legend are the scene, not a legend
    bare_strip = bare[240 - with_legend.legend_px + 1 :].reshape(-1, 3).astype(int)
    assert np.all(bare_strip == LEGEND_RGB, axis=1).mean() < 0.05


def test_the_caption_says_what_the_controller_does(runs):
    run = runs["paper-fig2"]
    narration = run.narration
    at = lambda t: narration.words(int(np.searchsorted(run.t, t)))  # noqa: E731
    # independent: the robot's bearing from W1's centre turns counterclockwise early on
    early = (run.t > 0.5) & (run.t < 3.0)
    relative = run.positions[early] - run.sketch.centres[0]
    bearing = np.unwrap(np.arctan2(relative[:, 1], relative[:, 0]))
    assert bearing[-1] > bearing[0]
    assert at(1.5) == "avoiding: turning left around W1"
    assert at(15.0) == "patrolling the path (counterclockwise)"
    sliding = runs["paper-fig4"].narration
    assert "sliding along the switching curve" in sliding.phrases()
    assert not any("sigma" in p for p in sliding.phrases())


def test_trail_coverage_is_anti_aliased_and_area_true():
    from patrolnav_mj.video.coverage import Coverage
    from patrolnav_mj.video.glview import View

    view = View(0, 0, 0, 64, 32)
    coverage = Coverage(64, 32)
    # a horizontal line at y = 10.3, 3 px wide: each column holds about 3 px of ink
    flat, alpha = coverage.polyline(
        np.array([[5.0, 10.3], [55.0, 10.3]]), np.array([True, True]), 1.5, view
    )
    image = np.zeros(64 * 32)
    image[flat] = alpha
    image = image.reshape(32, 64)
    assert np.allclose(image[:, 10:50].sum(axis=0), 3.0, atol=0.02)
    assert 0.05 < image[8, 20] < 0.95 and 0.05 < image[11, 20] < 0.95  # soft edges
    assert image[10, 20] == 1.0 and image[20, 20] == 0.0
    # a diagonal line: the same ink per unit length
    flat, alpha = coverage.polyline(
        np.array([[5.0, 5.0], [29.0, 29.0]]), np.array([True, True]), 1.5, view
    )
    assert alpha.sum() == pytest.approx(3.0 * 24 * math.sqrt(2) + math.pi * 1.5**2, rel=0.03)


@needs_gl
def test_the_trail_never_covers_the_robot(runs):
    """The trail's pixels avoid every pixel of the robot (MuJoCo's segmentation)."""
    from patrolnav_mj.video.occlusion import blend
    from patrolnav_mj.video.trail import TRAIL_STRIDE, project, trail_points

    run = runs["paper-fig2"]
    settings = RenderSettings(width=320, height=240, camera="chase", legend=False)
    renderer = FrameRenderer(run, settings)
    segmenter = mujoco.Renderer(renderer.model, 240, 320)
    segmenter.enable_segmentation_rendering()
    try:
        model = renderer.model
        robot_bodies = {
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n)
            for n in ("base", "left_wheel", "right_wheel")
        }
        for time_s in (3.0, 12.0):
            step = int(np.searchsorted(run.t, time_s))
            frame = renderer.render(step)
            plain, _ = renderer.renderer.render(renderer.data, renderer.views)
            segmenter.update_scene(renderer.data, camera=renderer.camera)
            ids = segmenter.render()
            geom = np.where(ids[:, :, 1] == int(mujoco.mjtObj.mjOBJ_GEOM), ids[:, :, 0], -1)
            robot = np.isin(geom, [g for g in range(model.ngeom)
                                   if model.geom_bodyid[g] in robot_bodies])  # fmt: skip
            assert robot.sum() > 500  # the robot is big in the chase view
            changed = np.any(frame != plain, axis=2)
            assert changed.sum() > 100  # the trail is drawn
            assert not np.any(changed & robot)  # and never over the robot
            # negative control: the same trail painted without the depth test covers it
            world, _ = trail_points(run.positions)
            upto = step // TRAIL_STRIDE + 1
            pose = renderer.camera_pose(renderer.camera)
            pixels, front = project(world[:upto], pose, renderer.views[0])
            flat, alpha = renderer._coverage.polyline(pixels, front, 2.0, renderer.views[0])
            painted = plain.copy()
            blend(painted, flat, alpha)
            assert np.any(np.any(painted != plain, axis=2) & robot)
    finally:
        segmenter.close()
        renderer.close()


def image_fractions(points, camera, rotation, aspect, fovy_deg=45.0):
    """Where points land in an image, as fractions of its width and height (pinhole)."""
    local = (points - camera) @ rotation
    depth = -local[:, 2]
    focal = 0.5 / math.tan(math.radians(fovy_deg) / 2)  # per unit of image height
    return 0.5 + focal * local[:, 0] / depth / aspect, 0.5 - focal * local[:, 1] / depth


def test_fit_camera_is_exact_and_tight():
    """Every point lands in the window, and 1 % closer some point would not."""
    from patrolnav_mj.scenarios.render_settings import Window, fit_camera, overview_rotation

    rng = np.random.default_rng(3)
    rotation = overview_rotation()
    window = Window(0.1, 0.9, 0.2, 0.95)
    for aspect, scale in ((4 / 3, 1.0), (16 / 9, 12.0), (0.5, 40.0)):
        points = rng.normal(size=(300, 3)) * [scale, scale / 3, 0.2] + [2.0, -1.0, 0.2]
        position = fit_camera(points, rotation, 45.0, aspect, window)
        u, v = image_fractions(points, position, rotation, aspect)
        eps = 1e-9
        assert np.all((u >= 0.1 - eps) & (u <= 0.9 + eps) & (v >= 0.2 - eps) & (v <= 0.95 + eps))
        forward = -rotation[:, 2]
        distance = float(np.min((points - position) @ forward))
        closer = position + 0.01 * distance * forward
        u, v = image_fractions(points, closer, rotation, aspect)
        assert not np.all((u >= 0.1) & (u <= 0.9) & (v >= 0.2) & (v <= 0.95))


@needs_gl
def test_render_command_without_inset_and_legend(tmp_path, capsys):
    from patrolnav_mj.cli import main
    from tests.test_render import decode

    target = tmp_path / "plain.mp4"
    argv = ["render", "paper-fig2", "-o", str(target), "--duration", "1", "--fps", "10"]
    argv += ["--width", "160", "--height", "120", "--no-inset", "--no-legend", "-q"]
    assert main([*argv, "--exit-zero"]) == 0
    _, frames = decode(target)
    assert frames.shape == (10, 120, 160, 3)
    assert "wrote" in capsys.readouterr().out


def test_prisms_hide_exactly_what_stands_in_the_way():
    """Against sampling each segment: inside an ellipse and below the prisms' height."""
    from controllers.geometry.obstacles import Ellipse
    from patrolnav_mj.video.occlusion import Prisms

    ellipses = [
        Ellipse.from_axes("a", (1.0, 0.5), (0.8, 0.3), 0.4),
        Ellipse.from_axes("b", (-1.5, -0.5), (0.5, 0.5)),
    ]
    prisms = Prisms(
        np.array([e.center for e in ellipses]),
        np.array([e.matrix for e in ellipses]),
        np.array([e.rho for e in ellipses]),
        0.4,
    )
    rng = np.random.default_rng(5)
    origin = np.array([0.2, -3.0, 0.9])
    points = np.column_stack([rng.uniform(-4, 4, 2000), rng.uniform(-2, 4, 2000), np.zeros(2000)])
    t = np.linspace(0, 1, 4001)[None, :, None]
    path = origin + t * (points[:, None, :] - origin)  # (N, T, 3)
    blocked = np.zeros(len(points), dtype=bool)
    for e in ellipses:
        inside = e.w(path[..., :2].reshape(-1, 2)).reshape(path.shape[:2]) <= 0
        blocked |= np.any(inside & (path[..., 2] <= 0.4), axis=1)
    hidden = prisms.hide(origin, points)
    assert 50 < hidden.sum() < 1950  # some hidden, some not
    assert np.mean(hidden == blocked) > 0.998  # the sampling's own resolution
    prepared = prisms.prepare(points)
    assert np.array_equal(prisms.hide_prepared(origin, prepared), hidden)
