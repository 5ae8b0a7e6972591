"""Rollouts in threads give exactly their serial results (no process-global controller)."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from patrolnav_mj.mujoco.rollout import rollout
from patrolnav_mj.scenarios.families import sliding_trap_family
from patrolnav_mj.scenarios.files import builtin_names, load_builtin
from patrolnav_mj.scenarios.validation import validated_problem


def _problems():
    scenes = [load_builtin(name) for name in builtin_names()]
    scenes += sliding_trap_family(duration_s=6.0)[::12]
    return [validated_problem(scene, source=scene.name) for scene in scenes]


def _run(problem, native):
    result = rollout(problem, duration=6.0, native=native)
    return result.positions, result.wheel_commands, result.metrics.status


@pytest.mark.parametrize("native", [True, False], ids=["compiled", "python"])
def test_rollouts_in_a_thread_pool_equal_their_serial_runs(native):
    from controllers.robots.c_controller import native_controller
    from patrolnav_mj.mujoco.controller_setup import python_controller

    problems = _problems()
    if native and native_controller(python_controller(problems[0])) is None:
        pytest.skip("no C compiler: the Python controller is used")
    serial = [_run(problem, native) for problem in problems]
    with ThreadPoolExecutor(max_workers=4) as pool:
        threaded = list(pool.map(lambda problem: _run(problem, native), problems * 2))
    for index, (positions, commands, status) in enumerate(threaded):
        expected = serial[index % len(problems)]
        assert np.array_equal(positions, expected[0]), problems[index % len(problems)].scenario.name
        assert np.array_equal(commands, expected[1]) and status == expected[2]


def test_compiled_and_python_rollouts_mixed_in_threads():
    problems = _problems()[:4]
    serial = [_run(problem, None) for problem in problems]
    jobs = [(problem, native) for problem in problems for native in (None, False)]
    with ThreadPoolExecutor(max_workers=4) as pool:
        threaded = list(pool.map(lambda job: _run(*job), jobs))
    for index, (positions, _, _) in enumerate(threaded):
        assert np.array_equal(positions, serial[index // 2][0])


def test_the_previous_mujoco_callback_is_restored():
    import mujoco

    from patrolnav_mj.mujoco.scene import build_scene

    problem = _problems()[0]
    scene = build_scene(problem)
    calls = []

    def mine(model, data):
        calls.append(1)

    mujoco.set_mjcb_control(mine)
    try:
        result = rollout(problem, duration=0.2, scene=scene, native=True)
        assert mujoco.get_mjcb_control() is mine
    finally:
        mujoco.set_mjcb_control(None)
    assert result.native and result.metrics.status == "ok"
