"""The C twin of the moving-obstacle rollout (issue 26): the Python run, bit for bit.

* Each motion kind's rows (the field's row, its rate row, the governor's row, the mocap
  pose) in C equal the Python ones bit for bit at many times, and both agree with an
  independent computation (the motion's formulas written again with numpy, rates by
  central differences);
* the compiled moving controller's commands and field values equal the Python
  ``MovingPatrolController``'s bit for bit along random states and times (with the
  feed-forward and without it; the governor's moving check, its braking and its fallback
  to the law's command all taken);
* on the moving scenes of ``tests/moving_scenes.py`` the C loop (the default), the
  compiled controller in the Python loop and the Python reference (``loop="python"``)
  give the same log, contacts and metrics bit for bit; so does a run whose obstacle
  runs over a robot that ignores it (contacts with the mocap geoms);
* negative controls: the C loop without the mocap update, with the time terms zeroed
  in C alone, or with a moving obstacle's clearance bounded as if it stood still,
  differs from the reference, so the equalities above can fail.
"""

from __future__ import annotations

import copy
import math
import warnings

import mujoco
import numpy as np
import pytest

from controllers.fields.moving_field import MovingField
from controllers.geometry.motions import Motion
from controllers.geometry.moving_obstacles import MovingEllipse
from controllers.geometry.obstacles import Ellipse
from controllers.robots.braking_governor import BrakingGovernor
from controllers.robots.c_build import compiler
from controllers.robots.c_controller import native_controller
from controllers.robots.c_moving import MotionRows, MovingNativeController, motion_table
from patrolnav_mj.mujoco import c_step
from patrolnav_mj.mujoco import rollout as rollout_module
from patrolnav_mj.mujoco.contacts import clearance_bounds
from patrolnav_mj.mujoco.controller_setup import python_controller, set_initial_state
from patrolnav_mj.mujoco.moving_scene import ObstacleMover
from patrolnav_mj.mujoco.rollout import rollout
from patrolnav_mj.mujoco.scene import build_scene
from patrolnav_mj.scenarios.files import scenario_from_document
from patrolnav_mj.scenarios.validation import validated_problem
from tests.moving_scenes import SCENES

pytestmark = pytest.mark.skipif(compiler() is None, reason="no C compiler")


def _problem(key: str, **options):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the moving scenes' note
        return validated_problem(scenario_from_document(copy.deepcopy(SCENES[key])), **options)


START = Ellipse.from_axes("M", (1.0, -0.5), (0.6, 0.25), 0.4)

MOTIONS = {
    "linear": Motion("linear", origin=START.center, velocity=(0.3, -0.45)),
    "circle-ccw": Motion("circle", center=(0.2, 0.1), radius=1.3, period=7.0, phase=2.1),
    "circle-cw": Motion("circle", center=(-0.4, 0.0), radius=0.8, period=-5.5, phase=-0.7),
    "polyline": Motion("polyline", waypoints=((-3.0, 0.0), (-1.0, 0.0), (-1.0, -1.0)), speed=0.4),
    "polyline-4": Motion(
        "polyline", waypoints=((0.0, 0.0), (2.0, 0.5), (1.5, 2.0), (-0.5, 1.0)), speed=1.7
    ),
    "rotation": Motion("rotation", origin=START.center, rate=math.radians(-35.0)),
    "standing": Motion("linear", origin=START.center),
}


def _moving(kind: str) -> MovingEllipse:
    motion = MOTIONS[kind]
    center = motion.center_at(0.0)
    start = Ellipse(name="M", center=center, E=START.E, rho=START.rho)
    return MovingEllipse(start, motion)


def _library():
    compiled = native_controller(python_controller(_problem("several")))
    assert isinstance(compiled, MovingNativeController)
    return compiled.library


TIMES = np.concatenate(
    [np.linspace(-3.0, 60.0, 997), [0.0, 5.0, 10.0, 12.5, 2.0 * math.pi, 1e-9, 1e4]]
)
"""Many times, with polyline corners (perimeter 5 m at 0.4 m/s: corners at 5 s and 7.5 s)."""


@pytest.mark.parametrize("kind", sorted(MOTIONS))
def test_each_motion_kinds_rows_in_c_equal_the_python_rows(kind):
    moving = _moving(kind)
    rows = MotionRows(_library(), motion_table([moving], [0.37]))
    mover_pose = []
    for t in TIMES:
        t = float(t)
        row, rate, geometry = (r[0] for r in rows.rows(t))
        assert tuple(row) == (*moving.row(t), 0.37), t
        assert tuple(rate) == moving.rate_row(t), t
        assert tuple(geometry) == moving.geometry_row(t), t
        half = 0.5 * moving.motion.turn_at(t)
        expected = (*moving.motion.center_at(t), math.cos(half), math.sin(half))
        assert tuple(rows.place(0, t)) == expected  # ObstacleMover.move's pose
        mover_pose.append(expected)
    # without the feed-forward the rates are zero, the rows the same
    off = MotionRows(_library(), motion_table([moving], [0.37], feed_forward=False))
    assert not off.rows(3.3)[1].any() and np.array_equal(off.rows(3.3)[0], rows.rows(3.3)[0])


def _independent(kind: str, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centre ``(K, 2)`` and ``E`` ``(K, 2, 2)`` from the motion's definition, again."""
    m = MOTIONS[kind]
    if m.kind == "linear":
        center = np.array(m.origin) + np.outer(t, m.velocity)
    elif m.kind == "circle":
        angle = m.phase + 2.0 * np.pi * t / m.period
        center = np.array(m.center) + m.radius * np.stack([np.cos(angle), np.sin(angle)], 1)
    elif m.kind == "polyline":
        corners = np.array(m.waypoints + m.waypoints[:1])
        legs = np.linalg.norm(np.diff(corners, axis=0), axis=1)
        ends = np.concatenate([[0.0], np.cumsum(legs)])
        arc = np.mod(m.speed * t, ends[-1])
        center = np.stack([np.interp(arc, ends, corners[:, i]) for i in (0, 1)], 1)
    else:
        center = np.tile(m.origin, (len(t), 1))
    turn = m.rate * t if m.kind == "rotation" else 0.0 * t
    c, s = np.cos(turn), np.sin(turn)
    rotation = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)
    matrix = rotation @ np.array(START.E) @ np.swapaxes(rotation, 1, 2)
    return center, matrix


@pytest.mark.parametrize("kind", sorted(MOTIONS))
def test_the_c_rows_agree_with_an_independent_computation(kind):
    rows = MotionRows(_library(), motion_table([_moving(kind)], [1.0]))
    t = np.linspace(0.1, 40.0, 389)
    t = t[np.all(np.abs(np.subtract.outer(t, [5.0, 7.5, 12.5, 15.0])) > 1e-3, axis=1)]
    values = [rows.rows(float(time)) for time in t]
    got = np.array([v[0][0] for v in values])
    center, matrix = _independent(kind, t)
    np.testing.assert_allclose(got[:, :2], center, atol=1e-12)
    np.testing.assert_allclose(got[:, 2:5], matrix[:, [0, 0, 1], [0, 1, 1]], atol=1e-12)
    # the rates: central differences of the centre and of E (away from polyline corners)
    h = 1e-6
    ahead, behind = _independent(kind, t + h), _independent(kind, t - h)
    rate = np.array([v[1][0] for v in values])
    np.testing.assert_allclose(rate[:, :2], (ahead[0] - behind[0]) / (2 * h), atol=1e-7)
    dE = (ahead[1] - behind[1]) / (2 * h)
    np.testing.assert_allclose(rate[:, 2:], dE[:, [0, 0, 1], [0, 1, 1]], atol=1e-7)


def _controllers(key: str, feed_forward: bool = True):
    problem = _problem(key)
    if not feed_forward:
        problem.__dict__["timed_field"] = MovingField(
            problem.field, problem.motions, feed_forward=False
        )
    scene = build_scene(problem)
    python = python_controller(problem, scene)
    compiled = native_controller(python_controller(problem, scene))
    assert isinstance(compiled, MovingNativeController)
    return problem, python, compiled


@pytest.mark.parametrize("feed_forward", [True, False])
@pytest.mark.parametrize("key", ["several", "rotating", "head-on"])
def test_the_compiled_moving_controller_equals_the_python_one(key, feed_forward, monkeypatch):
    problem, python, compiled = _controllers(key, feed_forward)
    fallbacks = [0]  # the governor's moving fallback: the static obstacles checked alone
    standing = BrakingGovernor._standing

    def counted(self):
        fallbacks[0] += 1
        return standing(self)

    monkeypatch.setattr(BrakingGovernor, "_standing", counted)
    rng = np.random.default_rng(26)
    braked = 0
    for _ in range(1500):
        t = float(rng.uniform(0.0, 20.0))
        x, y = rng.uniform(-3.5, 3.5, 2)
        theta = float(rng.uniform(-math.pi, math.pi))
        wheels = (float(rng.uniform(-15, 15)), float(rng.uniform(-15, 15)))
        python.time = compiled.time = t
        assert python.wheel_command(x, y, theta, wheels) == compiled.wheel_command(
            x, y, theta, wheels
        )
        assert python.braking == compiled.braking
        braked += compiled.braking
        np.testing.assert_array_equal(
            compiled.field_values(x, y), np.array(problem.timed_field.evaluate(x, y, t))
        )
    assert fallbacks[0] > braked  # the fallback ran and gave the law's command
    if key == "several":  # with obstacles that stand still it may brake too
        assert braked > 0


def _log(result) -> np.ndarray:
    return np.column_stack([result.positions, result.headings, result.sigma, result.wheel_commands])


def _same_run(result, reference) -> None:
    np.testing.assert_array_equal(_log(result), _log(reference))
    assert result.contacts == reference.contacts
    assert result.metrics.to_dict() == reference.metrics.to_dict()


DURATION = 8.0
"""Seconds of each default comparison (the whole scene under ``-m slow``)."""


@pytest.mark.parametrize("key", sorted(SCENES))
def test_the_c_loop_equals_the_python_loop_bit_for_bit(key):
    problem = _problem(key)
    reference = rollout(problem, duration=DURATION, loop="python", record_states=True)
    assert not reference.native
    mixed = rollout(problem, duration=DURATION, native=True, loop="python")
    c = rollout(problem, duration=DURATION, record_states=True)
    assert c.native and mixed.native
    _same_run(c, reference)
    _same_run(mixed, reference)
    np.testing.assert_array_equal(c.qpos, reference.qpos)
    assert c.metrics.status == "ok" and c.metrics.contact_steps == 0


@pytest.mark.slow
@pytest.mark.parametrize("key", sorted(SCENES))
def test_the_whole_scenes_c_loop_equals_the_python_loop(key):
    problem = _problem(key)
    _same_run(rollout(problem), rollout(problem, loop="python"))


def _run_over():
    return _problem("head-on-on-path", avoidance=False)


def test_contacts_with_a_moving_obstacle_are_counted_alike():
    problem = _run_over()
    reference = rollout(problem, loop="python")
    c = rollout(problem)
    assert c.native and reference.metrics.contact_steps > 0
    assert any("M1" in " ".join(contact[1:3]) for contact in c.contacts)
    _same_run(c, reference)


def test_without_the_mocap_update_the_c_loop_differs(monkeypatch):
    """Negative control: the obstacle left where it starts never runs over the robot."""
    problem = _run_over()
    reference = rollout(problem, loop="python")
    bind = c_step.BoundStep.bind_moving

    def standing(self, sensors, place, table, mocap, data):
        bind(self, sensors, place, motion_table([], []), [], data)  # the sensors, no poses

    monkeypatch.setattr(c_step.BoundStep, "bind_moving", standing)
    still = rollout(problem)
    assert still.native
    assert still.metrics.contact_steps != reference.metrics.contact_steps


def test_with_the_time_terms_zeroed_in_c_alone_the_trajectory_differs(monkeypatch):
    problem = _problem("several")
    reference = rollout(problem, duration=DURATION, loop="python")
    built = MovingNativeController.__init__

    def without_rates(self, controller, library_path):
        built(self, controller, library_path)
        self.table[1] = 0.0  # MT_FEED_FORWARD: the C's rate rows are zero

    monkeypatch.setattr(MovingNativeController, "__init__", without_rates)
    c = rollout(problem, duration=DURATION)
    assert c.native
    assert not np.array_equal(_log(c), _log(reference))


def test_the_feed_forward_switch_reaches_the_c_loop():
    problem = _problem("several")
    off = MovingField(problem.field, problem.motions, feed_forward=False)
    problem.__dict__["timed_field"] = off
    reference = rollout(problem, duration=DURATION, loop="python")
    c = rollout(problem, duration=DURATION)
    _same_run(c, reference)
    on = rollout(_problem("several"), duration=DURATION)
    assert not np.array_equal(_log(c), _log(on))


def test_a_moving_obstacle_has_no_static_clearance_bound():
    problem = _problem("several")
    scene = build_scene(problem)
    model = scene.model
    data = mujoco.MjData(model)
    set_initial_state(scene, data, problem)
    rows = clearance_bounds(model, data, scene)
    moves = [m.moves for m in problem.motions]
    assert np.isnan(rows[moves]).all()
    assert np.isfinite(rows[[not m for m in moves]]).all()  # the static ones keep theirs


def test_a_stale_bound_for_a_moving_obstacle_changes_the_clearance(monkeypatch):
    """Negative control: bounding a moving obstacle by its ellipse at t = 0 skips distances
    that matter once it has moved, and the C loop's clearance is no longer the reference's."""
    problem = _problem("circling")
    reference = rollout(problem, duration=DURATION, loop="python")

    def stale(model, data, scene):
        rows = clearance_bounds(model, data, scene)
        for i, shape in enumerate(scene.physical):
            if np.isnan(rows[i]).all():
                a, b, angle = shape.semi_axes()
                rows[i] = (*shape.center, 1.1 * a, 1.1 * b, math.cos(angle), math.sin(angle))
        return rows

    monkeypatch.setattr(rollout_module, "clearance_bounds", stale)
    c = rollout(problem, duration=DURATION)
    np.testing.assert_array_equal(_log(c), _log(reference))  # the run is the same
    assert c.metrics.min_clearance_m != reference.metrics.min_clearance_m  # its clearance is not
    assert c.metrics.min_clearance_m > reference.metrics.min_clearance_m + 0.1


def test_the_mover_places_what_the_c_step_places():
    problem = _problem("several")
    scene = build_scene(problem)
    mover = ObstacleMover(scene.model, problem.motions)
    rows = MotionRows(_library(), mover.table())
    data = mujoco.MjData(scene.model)
    for t in (0.0, 0.002, 3.141, 19.998):
        mover.move(data, t)
        for j, mocap in enumerate(mover.mocap_ids):
            x, y, c, s = rows.place(j, t)
            assert tuple(data.mocap_pos[mocap]) == (x, y, 0.0)
            assert tuple(data.mocap_quat[mocap]) == (c, 0.0, 0.0, s)


@pytest.mark.slow
@pytest.mark.parametrize("index", range(12))
def test_generated_moving_scenes_run_alike_in_c_and_in_python(index):
    """The first scenes of the moving family (``bench moving``), each as validate accepts it."""
    from controllers.support.errors import InputError
    from patrolnav_mj.scenarios.moving_family import moving_family

    document = moving_family(index + 1)[index]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            problem = validated_problem(scenario_from_document(document))
        c = rollout(problem)
    except InputError:
        pytest.skip("refused by validate or by the robot's inequality")
    _same_run(c, rollout(problem, loop="python"))


def test_moving_rollouts_in_threads_are_the_serial_ones():
    """Each C loop moves its own mocap bodies with its own motion table."""
    from concurrent.futures import ThreadPoolExecutor

    problems = [_problem(key) for key in ("several", "rotating", "circling")]
    serial = [rollout(problem, duration=3.0) for problem in problems]
    with ThreadPoolExecutor(3) as pool:
        threaded = list(pool.map(lambda problem: rollout(problem, duration=3.0), problems))
    for alone, together in zip(serial, threaded, strict=True):
        assert together.native
        _same_run(together, alone)
