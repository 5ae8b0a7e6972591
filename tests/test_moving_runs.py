"""Moving obstacles (issue 26) in closed loop: the kinematic point and the MuJoCo robot.

The scenes of ``tests/moving_scenes.py``: an obstacle crossing the path at half the
patrol speed head-on (across the path and along it), one coming from behind, one
circling the path, a spinning ellipse, several at once. Kinematic: the dense output
never enters a ``W_i(t)`` (the obstacles' own ``w`` at each time). MuJoCo: no contact
(MuJoCo's contact sensor and contact list), ``min w >= 0``. Negative controls: without
the time-derivative term the same scenes enter; MuJoCo's mocap bodies stand where the
motions say; a moving obstacle that runs over a robot that ignores it is a contact.
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np
import pytest

from controllers.fields.moving_field import MovingField
from controllers.robots.kinematic_models import PointLift
from controllers.sim.filippov import IntegratorOptions, SimulationError, simulate
from controllers.sim.kinematic import run_kinematic
from patrolnav_mj.mujoco.moving_scene import ObstacleMover, body_name
from patrolnav_mj.mujoco.rollout import rollout
from patrolnav_mj.mujoco.scene import build_scene
from patrolnav_mj.scenarios.files import scenario_from_document
from patrolnav_mj.scenarios.validation import validated_problem
from tests.moving_scenes import SCENES


def _problem(key: str, **control):
    document = copy.deepcopy(SCENES[key])
    document["control"].update(control)
    return validated_problem(scenario_from_document(document))


def _dense_min_w(problem, trajectory, count=8000):
    """``min_i w_i(x(t), t)`` on a fine grid of the dense output (and the solver's steps)."""
    times = np.union1d(np.linspace(0.0, trajectory.t[-1], count), trajectory.t)
    points = trajectory.state_at(times)[:, :2]
    return min(float(m.w_along(times, points).min()) for m in problem.motions)


@pytest.mark.parametrize("key", sorted(SCENES))
def test_kinematic_point_never_enters_a_moving_obstacle(key):
    problem = _problem(key)
    run = run_kinematic(problem)
    assert run.metrics.entered_obstacle is False
    assert _dense_min_w(problem, run.trajectory) > 0
    # the kept set: at least the buffer from every W_i(t) (exact distances, sampled)
    assert run.metrics.min_clearance_m >= problem.scenario.control.safety_buffer - 1e-6
    assert run.metrics.closest_approach  # reported for each moving obstacle


DEFAULT = ("head-on-on-path", "rotating", "several")
"""The MuJoCo scenes of the default suite (every scene under ``-m slow``)."""


def _slow_unless(keys, default):
    return [k if k in default else pytest.param(k, marks=pytest.mark.slow) for k in keys]


BUDGET = IntegratorOptions(max_evaluations=100_000)
"""A run with the feed-forward needs under 6000 field evaluations in these scenes."""


@pytest.mark.parametrize(
    "key", _slow_unless(["head-on-on-path", "several", "rotating"], ("head-on-on-path",))
)
def test_without_the_time_derivative_term_the_point_runs_into_the_obstacle(key):
    problem = _problem(key)
    lift, start, duration = PointLift(), problem.start_point, problem.scenario.duration_s
    # with the term: through, within the budget, never inside
    trajectory = simulate(problem.timed_field, lift, start, duration, BUDGET)
    assert _dense_min_w(problem, trajectory) > 0
    # without it: the steps collapse against the obstacle's boundary (or it enters)
    off = MovingField(problem.field, problem.motions, feed_forward=False)
    try:
        trajectory = simulate(off, lift, start, duration, BUDGET)
    except SimulationError as error:
        assert "budget exhausted" in str(error)
    else:
        assert _dense_min_w(problem, trajectory) < 0


@pytest.mark.parametrize("key", _slow_unless(sorted(SCENES), DEFAULT))
def test_mujoco_robot_has_no_contact_with_moving_obstacles(key):
    problem = _problem(key)
    metrics = rollout(problem).metrics
    assert metrics.status == "ok"
    assert metrics.contact_steps == 0 and not metrics.collided
    assert metrics.min_w is not None and metrics.min_w >= 0
    assert metrics.entered_obstacle is False
    names = {a["obstacle"] for a in metrics.closest_approach or ()}
    assert names == {m.name for m in problem.motions if m.moves}


@pytest.mark.parametrize(
    "key", _slow_unless(["head-on-on-path", "several", "rotating"], ("several",))
)
def test_mujoco_without_the_time_derivative_term_enters(key):
    problem = _problem(key)
    problem.__dict__["timed_field"] = MovingField(
        problem.field, problem.motions, feed_forward=False
    )
    metrics = rollout(problem).metrics
    assert metrics.entered_obstacle and metrics.min_w < 0


def test_mocap_bodies_stand_where_the_motions_say():
    problem = _problem("several")
    scene = build_scene(problem)
    model = scene.model
    data = mujoco.MjData(model)
    mover = ObstacleMover(model, problem.motions)
    moving = [m for m in problem.motions if m.moves]
    assert len(mover.moving) == len(moving) == 3
    for t in (0.0, 1.234, 7.5):
        mover.move(data, t)
        mujoco.mj_forward(model, data)
        for m in moving:
            body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body_name(m.name))
            np.testing.assert_allclose(data.xpos[body][:2], m.motion.center_at(t), atol=1e-12)
    # the static obstacles stay in the static body
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body_name("S1")) == -1


def test_a_moving_obstacle_running_over_a_robot_that_ignores_it_is_a_contact():
    problem = validated_problem(
        scenario_from_document(copy.deepcopy(SCENES["head-on-on-path"])), avoidance=False
    )
    metrics = rollout(problem).metrics
    assert metrics.collided and metrics.contact_steps > 0
    assert "M1" in " ".join(metrics.first_contact_geoms or ())


def test_a_static_scene_builds_no_mocap_body():
    document = copy.deepcopy(SCENES["several"])
    document["obstacles"] = document["obstacles"][3:]  # the two static ones
    problem = validated_problem(scenario_from_document(document))
    assert not problem.moving
    assert build_scene(problem).model.nmocap == 0


def test_the_closest_approach_is_the_smallest_distance_to_the_obstacle_at_each_time():
    problem = _problem("head-on")
    run = run_kinematic(problem)
    (approach,) = run.metrics.closest_approach
    moving = problem.motions[0]
    # independently: the obstacle at each sample's time as a static ellipse, its distance
    t, positions = run.trajectory.t, run.trajectory.positions
    distances = np.array(
        [
            float(moving.at(float(time)).distance(point[None])[0])
            for time, point in zip(t, positions, strict=True)
        ]
    )
    assert approach["obstacle"] == "M1"
    assert approach["distance_m"] == pytest.approx(distances.min(), abs=1e-9)
    assert approach["t_s"] == pytest.approx(t[int(np.argmin(distances))])
    # the summary and the JSON carry it; a static scene's record has no such key
    assert "closest approach" in run.metrics.summary()
    static = validated_problem(scenario_from_document({**SCENES["head-on"], "obstacles": []}))
    assert "closest_approach" not in run_kinematic(static).metrics.to_dict()
