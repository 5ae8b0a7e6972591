"""Issue 23, item 3 (videos): a collision is visible, and a frame shows only what is there.

A colliding run (exit 3) kept saying "sliding along the switching curve"; the wheels hid
under the chassis; at close range the path's markers read as black blocks; the legend
listed obstacles and the robot ring in scenes without them.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import mujoco
import numpy as np
import pytest

import patrolnav_mj as pn
from patrolnav_mj.mujoco import names
from patrolnav_mj.mujoco.scene import build_scene
from patrolnav_mj.scenarios.render_settings import settings_from_scenario
from patrolnav_mj.video import gl
from patrolnav_mj.video.frames import FrameRenderer, RecordedRun
from patrolnav_mj.video.narration import ALERT_HOLD_S, CONTACT, INSIDE, narrate
from patrolnav_mj.video.overlay import ALERT_RGB, COLLISION_RGB, WORDS_RGB

HAVE_GL = gl.probe(os.environ.get("MUJOCO_GL", "egl")) or gl.probe("osmesa")
needs_gl = pytest.mark.skipif(not HAVE_GL, reason="no EGL or OSMesa here")

README = (Path(__file__).resolve().parent.parent / "README.md").read_text()


def _readme_scene() -> str:
    section = README[README.index("## Scenario files") :]
    start = section.index("```toml") + len("```toml")
    return section[start : section.index("```", start)]


def _near(frame: np.ndarray, rgb, tolerance: int = 40) -> np.ndarray:
    return np.all(np.abs(frame.astype(int) - np.array(rgb)) <= tolerance, axis=2)


# -- the caption's states -------------------------------------------------------------------


def test_contacts_and_entries_override_the_caption_and_are_held():
    count, dt = 1000, 0.002
    t = np.arange(count) * dt
    positions = np.column_stack([t, np.zeros(count)])
    values = np.zeros((count, 40))
    touching = np.full(count, -1)
    touching[300:305] = 1  # 10 ms: shorter than the merge, kept anyway
    inside = np.full(count, -1)
    inside[100:200] = 0
    sigma = np.full(count, 0.5)  # sliding everywhere: what the old caption said
    arguments = (values, t, positions, sigma, np.zeros((2, 2)), ("W1", "crate"))
    rest = (np.ones((count, 2)), None, np.zeros(2))
    story = narrate(*arguments, *rest, touching=touching, inside=inside)
    expected = np.zeros(count, dtype=int)  # an independent loop over the steps
    for k in range(count):
        if any(0 <= t[k] - t[j] <= ALERT_HOLD_S for j in range(300, 305)):
            expected[k] = CONTACT
        elif any(0 <= t[k] - t[j] <= ALERT_HOLD_S for j in range(100, 200)):
            expected[k] = INSIDE
    alert = expected > 0
    assert np.array_equal(story.state[alert], expected[alert])
    assert np.all(story.state[~alert] < INSIDE)
    assert story.words(302) == "COLLISION: touching crate" and story.alert(302)
    assert story.words(150) == "INSIDE W1: entered the C-space obstacle"
    assert story.words(50) == "sliding along the switching curve" and not story.alert(50)
    # negative control: the same run without contacts or entries says nothing of them
    calm = narrate(*arguments, *rest)
    assert not any(calm.alert(k) for k in range(count))


# -- the frames -----------------------------------------------------------------------------


def _dark(image: np.ndarray, rows: tuple[int, int], robot: tuple[int, int, int, int]) -> int:
    """Near-black pixels (< 60 in every channel) of the picture, the robot's box left out."""
    mask = np.all(image < 60, axis=2)
    mask[: rows[0]] = False
    mask[rows[1] :] = False
    mask[robot[0] : robot[1], robot[2] : robot[3]] = False
    return int(mask.sum())


@pytest.fixture(scope="module")
def colliding():
    problem = pn.validate(_readme_scene(), rule="rule14")
    result = pn.rollout(problem, duration=1.0, record_states=True)
    assert result.outcome.name == "collision" and 0.3 < result.metrics.first_contact_s < 0.45
    return problem, result


@needs_gl
def test_a_collision_is_said_marked_and_drawn_red(colliding):
    problem, result = colliding
    run = RecordedRun.of(problem, result)
    settings = settings_from_scenario(problem, width=320, height=240)
    renderer = FrameRenderer(run, settings)
    try:
        assert "collision" in renderer.legend_items()
        before = renderer.render(int(np.searchsorted(result.t, 0.1)))  # not yet inside W1
        during = renderer.render(int(np.searchsorted(result.t, 0.9)))  # pressed on W1
        bar = slice(0, renderer.caption_px)
        inset = renderer.views[1]
        border = during[inset.top - 3 : inset.top - 1, inset.left : inset.left + inset.width]
        calm_border = before[inset.top - 2 : inset.top, inset.left : inset.left + inset.width]
    finally:
        renderer.close()
    assert run.narration.words(int(np.searchsorted(result.t, 0.9))) == "COLLISION: touching W1"
    assert _near(during[bar], ALERT_RGB, 30).sum() > 10  # the caption's words, in red
    assert _near(before[bar], ALERT_RGB, 30).sum() == 0  # negative control: before it
    assert _near(before[bar], WORDS_RGB, 30).sum() > 10
    assert _near(border, COLLISION_RGB, 10).mean() > 0.95  # the close-up's red frame
    assert _near(calm_border, COLLISION_RGB, 10).sum() == 0
    outside = np.ones(during.shape[:2], dtype=bool)  # the overview, the close-up left out
    outside[: renderer.caption_px] = False
    outside[settings.height - renderer.legend_px :] = False  # its "collision" swatch
    outside[inset.top - 4 : inset.top + inset.height + 4, inset.left - 4 :][
        :, : inset.width + 8
    ] = False
    assert (_near(during, COLLISION_RGB, 40) & outside).sum() > 20  # the red ring and trail
    assert (_near(before, COLLISION_RGB, 40) & outside).sum() == 0


@needs_gl
def test_close_views_draw_dashes_not_black_blocks_and_the_legend_lists_what_is_there():
    problem = pn.validate("paper-fig1")  # no obstacles
    result = pn.rollout(problem, duration=12.1, record_states=True)
    run = RecordedRun.of(problem, result)
    step = int(np.searchsorted(result.t, 12.0))  # on the path: trail and path overlap
    for camera in ("chase", "follow"):
        settings = settings_from_scenario(problem, camera=camera, width=320, height=240)
        renderer = FrameRenderer(run, settings)
        try:
            assert renderer.legend_items() == ["path", "trail", "grid 1 m"]
            frame = renderer.render(step)
            left, top, right, bottom = renderer.robot_outline(renderer.views[0]).box()
            dashes = renderer._dashes
            renderer._dashes = None
            bare = renderer.render(step)  # the markers hidden, no dashes
            renderer.views[0] = dataclasses.replace(renderer.views[0], hidden_groups=())
            blocks = renderer.render(step)  # the scene's markers: the old picture
        finally:
            renderer.close()
        assert dashes is not None

        robot = (max(0, int(top) - 2), int(bottom) + 3, max(0, int(left) - 2), int(right) + 3)
        rows = (renderer.caption_px, settings.height - renderer.legend_px)
        assert _dark(frame, rows, robot) == 0, camera  # the black blocks are gone
        assert _dark(blocks, rows, robot) > 20, camera  # negative control: the markers
        assert np.any(np.abs(frame.astype(int) - bare).sum(axis=2) > 60), camera  # dashes drawn
    overview = FrameRenderer(run, settings_from_scenario(problem, width=320, height=240))
    try:
        assert overview.legend_items() == ["path", "trail", "robot", "grid 1 m"]
    finally:
        overview.close()


def test_the_wheels_stick_out_of_the_chassis_as_visual_geoms_only():
    problem = pn.validate("paper-fig1")
    model = build_scene(problem).model
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)

    def geom(name):
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)

    axle = data.site_xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, names.AXLE_SITE)]
    radius = problem.scenario.robot.footprint_radius
    for side in ("left", "right"):
        visual = geom(f"{side}_wheel_visual")
        tyre = geom(f"{side}_wheel_tyre")
        outer = abs(data.geom_xpos[visual][1] - axle[1]) + model.geom_size[visual][1]
        assert radius < outer <= radius + problem.scenario.robot.margin  # seen, within margin
        for part in (visual, geom(f"{side}_wheel_spoke")):
            assert model.geom_contype[part] == model.geom_conaffinity[part] == 0
        # the simulated tyre stays inside the footprint, as tests/test_model.py requires
        tyre_outer = abs(data.geom_xpos[tyre][1] - axle[1]) + model.geom_size[tyre][1]
        assert tyre_outer <= radius
    wheel_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, names.LEFT_WHEEL_BODY)
    assert model.body_mass[wheel_body] == pytest.approx(0.1)  # the tyre's mass alone
