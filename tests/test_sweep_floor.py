"""The sweep's physics floor replays the rollouts' own trajectories (bench/sweep.py's floor).

:func:`patrolnav_mj.sweeps.floor.replay` steps a scene with a rollout's logged wheel
commands and nothing else per step; the benchmark's ratios to the floor mean
something only if that is the same physics: the same states bit for bit, contacts
included. Negative control: the commands one step late give another trajectory.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from patrolnav_mj.sweeps import floor


def _runs():
    from patrolnav_mj.mujoco.rollout import rollout
    from patrolnav_mj.scenarios.files import load_builtin
    from patrolnav_mj.scenarios.validation import validated_problem
    from patrolnav_mj.sweeps.lean_scene import lean_scene

    fig4 = load_builtin("paper-fig4")
    found = []
    for problem in (validated_problem(fig4), validated_problem(fig4, avoidance=False)):
        scene = lean_scene(problem)
        found.append(
            (problem, scene, rollout(problem, duration=3.0, scene=scene, record_states=True))
        )
    return found


@pytest.fixture(scope="module")
def runs():
    if not floor.available():
        pytest.skip("no C compiler")
    return _runs()


def _start(problem, scene):
    from patrolnav_mj.mujoco.controller_setup import set_initial_state

    data = mujoco.MjData(scene.model)
    set_initial_state(scene, data, problem)
    return data


def test_the_replay_is_the_rollout_bit_for_bit(runs):
    for problem, scene, result in runs:
        data = _start(problem, scene)
        commands = result.wheel_commands[:-1]
        with floor.installed():
            steps = floor.replay(
                scene.model, data, commands, scene.left_actuator, scene.right_actuator
            )
        assert steps == len(result.t) - 1
        assert np.array_equal(data.qpos, result.qpos[-1])
        assert np.array_equal(data.qvel, result.qvel[-1])
    assert runs[1][2].contacts  # the second run collides: contacts replayed too


def test_threads_replay_the_same_and_late_commands_do_not(runs):
    items = []
    for problem, scene, result in runs:
        items.append((scene.model, _start(problem, scene), result.wheel_commands[:-1],
                      scene.left_actuator, scene.right_actuator))  # fmt: skip
    assert floor.replay_all(items, workers=2) == sum(len(r.t) - 1 for _, _, r in runs)
    for (_, data, *_), (_, _, result) in zip(items, runs, strict=True):
        assert np.array_equal(data.qpos, result.qpos[-1])
    # negative control: the same commands one step late
    problem, scene, result = runs[0]
    data = _start(problem, scene)
    late = np.vstack([result.wheel_commands[:1], result.wheel_commands[:-2]])
    with floor.installed():
        floor.replay(scene.model, data, late, scene.left_actuator, scene.right_actuator)
    assert not np.array_equal(data.qpos, result.qpos[-1])


def test_the_callback_is_put_back(runs):
    before = mujoco.get_mjcb_control()
    with floor.installed():
        assert mujoco.get_mjcb_control() is not None
    assert mujoco.get_mjcb_control() == before


@pytest.mark.slow
def test_the_large_bench_reports_its_ratio_to_the_floor():
    """``python -m bench.sweep --large`` (here 4 runs): the sweep end to end against its floor."""
    from bench.sweep import run_large

    if not floor.available():
        pytest.skip("no C compiler")
    text = run_large(runs=4, workers=1, backend="threads")
    assert "sweep, end to end" in text and "floor of its first" in text
    line = next(line for line in text.splitlines() if line.startswith("sweep, end to end"))
    ratio = float(line.split()[-1])
    assert 0.0 < ratio < 1.5
