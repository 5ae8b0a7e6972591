"""The Gymnasium environment patrolnav/Patrol-v0 (issue 28): API, seeding, reward, termination.

The safety shield's checks are in ``tests/test_shield.py``.
"""

from __future__ import annotations

import importlib.metadata
import math
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import patrolnav_mj.learning as learning
from controllers.support.errors import InputError
from patrolnav_mj.learning.features import DISTANCE_CLIP
from patrolnav_mj.learning.gym_env import PatrolEnv
from patrolnav_mj.learning.policies import (
    PaperLawPolicy,
    RandomPolicy,
    StraightToPathPolicy,
    evaluate,
)
from patrolnav_mj.learning.registration import make_env, make_vector

STARTS = """
name = "gym-starts"
base = "paper-fig4"
seed = 3
samples = 1000000
[axes]
"start.radius" = { uniform = [1.5, 6.5] }
"start.bearing_deg" = { uniform = [0, 360] }
"start.theta_deg" = { uniform = [-180, 180] }
"""

OBSTACLES = """
name = "gym-obstacles"
base = "paper-fig1"
seed = 11
samples = 1000000
[axes]
"start.theta_deg" = { uniform = [-180, 180] }
[obstacles]
count = [2]
semi_major = { uniform = [0.4, 0.8] }
semi_minor = { uniform = [0.3, 0.5] }
distance = { uniform = [2.0, 3.5] }
space = "cspace"
path_clearance = 0.3
"""


def checked(env: gymnasium.Env) -> list[str]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    return [str(w.message) for w in caught]


@pytest.mark.parametrize(
    "kwargs",
    [{}, {"shield": True}, {"action_mode": "unicycle"}, {"randomize": STARTS}],
    ids=["plain", "shield", "unicycle", "randomized"],
)
def test_check_env_passes_without_warnings(kwargs):
    env = gymnasium.make(learning.ENV_ID, scenario="paper-fig4", duration=2.0, **kwargs)
    assert checked(env.unwrapped) == []


def test_check_env_catches_an_observation_outside_its_bounds():
    """Negative control: the checker does fail on a broken environment."""

    class Broken(PatrolEnv):
        def _observation(self):
            return super()._observation() + 100.0

    with pytest.raises(AssertionError, match="observation"):
        checked(Broken("paper-fig4", duration=2.0))


def test_registered_on_import_and_by_module_id():
    assert learning.ENV_ID in gymnasium.registry
    env = gymnasium.make("patrolnav_mj.learning:patrolnav/Patrol-v0", scenario="paper-fig2")
    assert isinstance(env.unwrapped, PatrolEnv)
    assert env.unwrapped.metadata["render_fps"] == 50
    plugins = importlib.metadata.entry_points(group="gymnasium.envs")
    (ours,) = [p for p in plugins if p.name == "patrolnav"]
    assert ours.load() is learning.register_envs
    learning.register_envs()  # idempotent
    assert learning.ENV_ID in gymnasium.registry


def test_spaces_are_bounded_and_observations_stay_inside():
    env = PatrolEnv("paper-fig4", duration=3.0, start_noise=1.0)
    space = env.observation_space
    assert np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high))
    assert env.action_space == gymnasium.spaces.Box(-1.0, 1.0, (2,), np.float32)
    names = env.features.names
    assert len(names) == space.shape[0] == 24 and names[6] == "path_distance"
    observation, _ = env.reset(seed=4)
    policy = RandomPolicy(4, hold=5)
    for _ in range(150):
        observation, *_ = env.step(policy(observation) * 3)  # out-of-range actions are clipped
        assert space.contains(observation)


def run(env, seed, steps=60):
    observation, _ = env.reset(seed=seed)
    policy = RandomPolicy(seed)
    trace = [observation]
    for _ in range(steps):
        observation, reward, terminated, truncated, _ = env.step(policy(observation))
        trace.append(np.append(observation, reward))
        if terminated or truncated:
            break
    return trace


def test_seeded_resets_reproduce_and_seeds_differ():
    first = PatrolEnv("paper-fig4", duration=2.0)
    second = PatrolEnv("paper-fig4", duration=2.0)
    a, b = run(first, 7), run(second, 7)
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    starts = {first.reset(seed=seed)[1]["start"] for seed in range(6)}
    assert len(starts) == 6
    # start_noise = 0: the scenario's own start whatever the seed (the paper's scene)
    fixed = PatrolEnv("paper-fig4", duration=2.0, start_noise=0.0)
    assert {fixed.reset(seed=seed)[1]["start"] for seed in range(3)} == {(5.0, 0.0)}


def test_a_sweep_spec_draws_the_obstacles_per_seed():
    env = make_env(randomize=OBSTACLES, duration=2.0)
    scenes = []
    for seed in (0, 1, 2, 0):
        env.reset(seed=seed)
        scenes.append(tuple(o.center for o in env.problem.obstacles))
    assert len(scenes[0]) == 2 and scenes[0] == scenes[3]
    assert len(set(scenes)) == 3
    assert env.observation_space.contains(env.reset(seed=5)[0])


def test_reward_scores_patrolling_not_standing_on_the_path():
    env = PatrolEnv("paper-fig1", duration=2.0)
    features = env.features
    speed, dt = features.asked_speed, env.dt
    point = (1.0, 0.0)
    _, _, _, _, tx, ty = features.path_frame(*point)
    ahead = (point[0] + tx * speed * dt, point[1] + ty * speed * dt)
    assert features.score(point, point, dt, False).reward == pytest.approx(0.0, abs=1e-9)
    assert features.score(point, ahead, dt, False).reward == pytest.approx(1.0, abs=1e-3)
    back = (point[0] - tx * speed * dt, point[1] - ty * speed * dt)
    assert features.score(point, back, dt, False).reward == pytest.approx(-1.0, abs=1e-3)
    far = (4.0, 0.0)  # first-order distance 15/8 m from the unit circle
    assert features.score(far, far, dt, True).reward == pytest.approx(-15 / 8)
    assert features.score(far, far, dt, True).cost == 1.0


def test_an_entry_terminates_with_cost_and_the_duration_truncates():
    env = PatrolEnv("paper-fig4", duration=4.0, start_noise=0.0)
    stats = evaluate(env, lambda seed: StraightToPathPolicy(env), [0])
    assert stats.entry_episodes == 1 and stats.steps < env.max_steps  # W1 is in the way
    # the termination penalty: worse than any continuation
    assert stats.returns[0] < -(1 + DISTANCE_CLIP) * (env.max_steps - stats.steps)
    env.reset(seed=0)
    policy = PaperLawPolicy(env)
    observation, _ = env.reset(seed=0)
    for step in range(1, env.max_steps + 1):
        observation, _, terminated, truncated, info = env.step(policy(observation))
        assert not terminated and info["cost"] == 0.0
        assert truncated == (step == env.max_steps)
    assert env.max_steps == math.ceil(4.0 / env.dt) == 200


@pytest.mark.parametrize("name", ["paper-fig1", "paper-fig4"])
def test_the_paper_law_scores_higher_than_random_and_straight_to_path(name):
    env = PatrolEnv(name, duration=20.0, start_noise=0.3)
    seeds = [0, 1]
    paper = evaluate(env, lambda seed: PaperLawPolicy(env), seeds)
    straight = evaluate(env, lambda seed: StraightToPathPolicy(env), seeds)
    random = evaluate(env, lambda seed: RandomPolicy(seed), seeds)
    assert paper.unsafe_episodes == 0
    assert min(paper.returns) > max(straight.returns)
    assert min(paper.returns) > max(random.returns)
    # straight-to-path reaches the path and stands there: no progress (fig1), or hits W1
    assert max(straight.returns) < 0


def test_bad_arguments_and_actions_raise_one_line_input_errors():
    for kwargs, message in [
        ({"action_mode": "torque"}, "action_mode"),
        ({"render_mode": "human"}, "render_mode"),
        ({"camera": "drone"}, "camera"),
        ({"nearest_obstacles": 99}, "nearest_obstacles"),
        ({"control_rate_hz": 10.0}, "control_rate_hz"),
        ({"start_noise": -1.0}, "start_noise"),
        ({"duration": "long"}, "duration"),
        ({"width": 3}, "width"),
        ({"shield": "yes"}, "shield"),
    ]:
        with pytest.raises(InputError, match=message) as raised:
            PatrolEnv("paper-fig2", **kwargs)
        assert "\n" not in str(raised.value)
    with pytest.raises(InputError, match="randomize"):
        make_env(randomize=42)
    with pytest.raises(InputError, match="randomize"):
        PatrolEnv("paper-fig4", randomize="spec.toml")
    with pytest.raises(InputError, match="no obstacle"):
        PatrolEnv("paper-fig1", shield=True)
    with pytest.raises(InputError, match="unknown-scene"):
        PatrolEnv("unknown-scene")
    env = PatrolEnv("paper-fig2", duration=1.0)
    env.reset(seed=0)
    for action, message in [([np.nan, 0.0], "finite"), ([1.0, 2.0, 3.0], "shape"), ("go", "2")]:
        with pytest.raises(InputError, match=message):
            env.step(action)


def test_the_vector_form_steps_many_environments_in_one_process():
    vector = make_vector(3, scenario="paper-fig4", duration=1.0)
    observations, _ = vector.reset(seed=10)
    assert observations.shape == (3, 24)
    single = PatrolEnv("paper-fig4", duration=1.0)
    for index in range(3):
        expected, _ = single.reset(seed=10 + index)
        assert np.array_equal(observations[index], expected)
    actions = np.zeros((3, 2), np.float32)
    _, rewards, _, _, info = vector.step(actions)
    assert rewards.shape == (3,) and info["cost"].shape == (3,)
    vector.close()
    with pytest.raises(InputError, match="num_envs"):
        make_vector(0)


@pytest.mark.gl
def test_rgb_array_renders_the_project_cameras():
    env = gymnasium.make(
        learning.ENV_ID, scenario="paper-fig4", render_mode="rgb_array", width=96, height=64
    )
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (64, 96, 3) and frame.dtype == np.uint8 and frame.std() > 5
    chase = PatrolEnv("paper-fig4", render_mode="rgb_array", camera="chase", width=64, height=64)
    chase.reset(seed=0)
    assert not np.array_equal(chase.render(), frame[:, :64])
    env.close()
    chase.close()


def test_the_dm_control_task_terminates_on_entry_and_rewards_progress():
    import patrolnav_mj as pn

    environment = pn.load("paper-fig4")
    time_step = environment.reset()
    assert time_step.observation["path"].shape == (6,)
    assert time_step.observation["obstacles"].shape == (12,)
    # full speed ahead and left: P runs into W1 (centre (3.5, 0)) within a second
    steps = 0
    while not time_step.last() and steps < 1000:
        time_step = environment.step(np.array([10.0, 30.0]))
        steps += 1
    assert time_step.last() and time_step.discount == 0.0 and steps < 1000
    assert environment.task.last_cost == 1.0
    assert time_step.reward < -(1 + DISTANCE_CLIP) * 1000
