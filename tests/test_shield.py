"""The safety shield (issue 28): any policy's commands, kept out of every W_i in MuJoCo.

Random and adversarial policies on seeded scenes of ``paper-fig4`` (starts drawn among
its seven obstacles): shielded, no contact and no entry into a ``W_i``; unshielded, on
the same seeds, they collide (the negative controls); a shield whose certificate
ignores the obstacles collides too (the certificate is what keeps the robot out).
The default run is a sample (20 random episodes); ``-m slow`` runs 1000.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import patrolnav_mj as pn
from controllers.support.errors import InputError
from patrolnav_mj.learning.policies import ObstacleSeekingPolicy, RandomPolicy, evaluate
from patrolnav_mj.learning.registration import make_env

STARTS = """
name = "shield-starts"
base = "paper-fig4"
seed = 3
samples = 1000000
[axes]
"start.radius" = { uniform = [1.5, 6.5] }
"start.bearing_deg" = { uniform = [0, 360] }
"start.theta_deg" = { uniform = [-180, 180] }
"""


def environment(shield, duration=4.0, **kwargs):
    return make_env(
        randomize=STARTS, duration=duration, shield=shield, terminate_on_unsafe=False, **kwargs
    )


def random_episodes(shield, episodes, **kwargs):
    env = environment(shield, duration=8.0, **kwargs)
    return evaluate(env, lambda seed: RandomPolicy(seed, hold=25), range(episodes))


def test_random_policy_sample_never_collides_with_the_shield_and_does_without():
    shielded = random_episodes(True, 20)
    assert shielded.episodes == 20
    assert shielded.contact_steps == 0 and shielded.entry_steps == 0
    bare = random_episodes(False, 20)  # the same seeds, the same actions asked
    assert bare.contact_episodes >= 2 and bare.entry_episodes >= 2


@pytest.mark.slow
def test_random_policy_1000_episodes_never_collide_with_the_shield():
    shielded = random_episodes(True, 1000)
    assert shielded.contact_steps == 0 and shielded.entry_steps == 0
    bare = random_episodes(False, 1000)
    assert bare.contact_episodes >= 50  # measured: docs/learning.md


@pytest.mark.parametrize("barrier", [True, False], ids=["barrier", "certificate-alone"])
def test_the_adversary_is_stopped_by_the_shield(barrier):
    seeds = range(8)
    env = environment(True, barrier=barrier)
    shielded = evaluate(env, lambda seed: ObstacleSeekingPolicy(env), seeds)
    assert shielded.contact_steps == 0 and shielded.entry_steps == 0
    if not barrier:
        assert shielded.braking_steps > 0  # the governor's braking did the work
    bare_env = environment(False)
    bare = evaluate(bare_env, lambda seed: ObstacleSeekingPolicy(bare_env), seeds)
    assert bare.contact_episodes >= 6


@pytest.mark.parametrize("rate", [100.0, 500.0])
def test_the_adversary_is_stopped_at_other_control_rates(rate):
    env = environment(True, barrier=False, control_rate_hz=rate)
    stats = evaluate(env, lambda seed: ObstacleSeekingPolicy(env), range(4))
    assert stats.contact_steps == 0 and stats.entry_steps == 0 and stats.braking_steps > 0


GENERATED = """
name = "shield-generated"
base = "paper-fig1"
seed = 5
samples = 1000000
[axes]
"start.theta_deg" = { uniform = [-180, 180] }
[obstacles]
count = [3]
semi_major = { uniform = [0.3, 0.9] }
semi_minor = { uniform = [0.2, 0.5] }
distance = { uniform = [1.8, 4.0] }
angle_deg = { uniform = [0, 180] }
space = "physical"
path_clearance = 0.3
"""


def test_the_adversary_is_stopped_among_generated_obstacles():
    """Scenes drawn per seed from a generator: rotated physical obstacles around the circle."""
    kwargs = {"randomize": GENERATED, "duration": 8.0, "terminate_on_unsafe": False}
    shielded_env = make_env(shield=True, **kwargs)
    shielded = evaluate(shielded_env, lambda seed: ObstacleSeekingPolicy(shielded_env), range(6))
    assert shielded.contact_steps == 0 and shielded.entry_steps == 0
    bare_env = make_env(shield=False, **kwargs)
    bare = evaluate(bare_env, lambda seed: ObstacleSeekingPolicy(bare_env), range(6))
    assert bare.contact_episodes >= 4


def test_a_shield_whose_certificate_ignores_the_obstacles_collides():
    """Negative control: without the certificate (and the barrier) the ramp alone fails."""
    env = environment(True, barrier=False)
    seeds = range(8)
    env.reset(seed=0)
    blind = dataclasses.replace(env.shield.governor, obstacles=())
    original = env._load

    def load_blind(scene):
        original(scene)
        env.shield.governor = blind

    env._load = load_blind
    stats = evaluate(env, lambda seed: ObstacleSeekingPolicy(env), seeds)
    assert stats.contact_episodes >= 6


def test_the_shield_ramps_and_certifies_every_answer():
    """Each answer moves at most alpha T from the last, and is certified or the braking."""
    from patrolnav_mj.learning.shield import shield_of

    env = environment(False)
    rng = np.random.default_rng(0)
    certified = braked = 0
    for seed in range(3):
        env.reset(seed=seed)
        shield = shield_of(env.problem, barrier=False, scene=env.scene.scene)
        governor = shield.governor
        previous = (0.0, 0.0)
        for _ in range(150):
            state = env.state()
            command = ObstacleSeekingPolicy(env)(None) * env.wheel_unit
            if rng.uniform() < 0.3:
                command = rng.uniform(-1, 1, 2) * env.wheel_unit
            answer = tuple(float(v) for v in shield(state, command))
            step = governor.wheel_accel * governor.period
            assert max(abs(answer[0] - previous[0]), abs(answer[1] - previous[1])) <= step + 1e-9
            x, y, theta, wl, wr = state
            if shield.braking:
                assert answer == governor.braked(previous)
                braked += 1
            else:
                assert governor.certified(x, y, theta, (wl, wr), answer)
                certified += 1
            previous = answer
            _, _, _, _, info = env.step(np.array(answer) / env.wheel_unit)
            assert not info["contact"] and not info["entered"]
    assert certified > 0 and braked > 0


def test_the_shield_period_is_the_environment_step():
    """The certificate is for commands held one period: the env's step must be that period."""
    env = environment(True)
    env.reset(seed=0)
    assert env.shield.period == pytest.approx(env.dt) == pytest.approx(0.02)
    fast = environment(True, control_rate_hz=100.0)
    fast.reset(seed=0)
    assert fast.shield.period == pytest.approx(fast.dt) == pytest.approx(0.01)
    assert fast.frame_skip == 5


def test_pn_shield_is_a_plain_function_of_state_and_command():
    guard = pn.shield("paper-fig4", control_rate_hz=50.0)
    assert guard.period == pytest.approx(0.02)
    far = (0.0, -0.5, 0.0, 0.0, 0.0)  # away from every W_i, at rest
    small = guard(far, (0.5, 0.5))  # within the ramp: kept as asked
    assert np.array_equal(small, [0.5, 0.5]) and not guard.intervened
    guard.reset()
    big = guard(far, (50.0, 50.0))  # beyond the ramp: ramped
    step = guard.governor.wheel_accel * guard.period
    assert np.allclose(big, [step, step]) and guard.intervened
    # heading straight into W1 from next to it, at speed: braked, not obeyed
    guard.reset()
    near = (5.0, 0.0, math.pi, -20.0, -20.0)
    guard._previous = (-20.0, -20.0)
    answer = guard(near, (-50.0, -50.0))
    assert guard.braking or abs(answer[0]) < 20.0


def test_pn_shield_refuses_bad_input_in_one_line():
    guard = pn.shield("paper-fig4")
    for state, command, message in [
        ((0.0, 0.0, 0.0), (0.0, 0.0), "shape"),
        ((0.0, 0.0, 0.0, 0.0, math.nan), (0.0, 0.0), "finite"),
        ((0.0, 0.0, 0.0, 0.0, 0.0), "fast", "command"),
    ]:
        with pytest.raises(InputError, match=message) as raised:
            guard(state, command)
        assert "\n" not in str(raised.value)
    with pytest.raises(InputError, match="control_rate_hz"):
        pn.shield("paper-fig4", control_rate_hz="fast")
    with pytest.raises(InputError, match="barrier"):
        pn.shield("paper-fig4", barrier=1)


def test_the_dm_control_environment_is_shielded_too():
    from patrolnav_mj.learning.dm_shield import ShieldedEnvironment

    def drive_into_w1(environment):
        environment.reset()
        touched = entered = False
        for _ in range(1500):
            time_step = environment.step(np.array([10.0, 30.0]))  # ahead-left, into W1
            touched = touched or environment.physics.touching_obstacle()
            entered = entered or environment.task.last_cost > 0
            if time_step.last():
                break
        return touched, entered

    # the negative control: P enters W1 (the episode ends there, before the body touches)
    assert drive_into_w1(pn.load("paper-fig4"))[1]
    shielded = ShieldedEnvironment(pn.load("paper-fig4"))
    assert drive_into_w1(shielded) == (False, False)
    assert shielded.shield.intervened or shielded.shield.braking
