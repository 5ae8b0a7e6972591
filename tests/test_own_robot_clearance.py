"""A user's robot: the clearance is measured from every collision geom (issue 25).

Before 0.4.1 the clearance was measured from ``robot_geoms[0]`` alone (the geom reaching
farthest from the axle), an argument that holds for the shipped robot only (its
chassis holds every other geom's reach, ``tests/test_mujoco.py``). A user's robot can
reach out anywhere (a wheel outside the body, a bumper), so its clearance is the least
``mj_geomDistance`` over all its collision geoms. Checked against an independent
recomputation from the recorded states, with the chassis-only clearance beside it:
for ``tests/robots/motorbot.xml`` on paper-fig4 it said 0.2445 m where the robot came
within 0.2085 m.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from patrolnav_mj.mujoco.contacts import CLEARANCE_RANGE
from patrolnav_mj.mujoco.rollout import CLEARANCE_EVERY, rollout
from patrolnav_mj.scenarios.validation import validated_problem
from tests.test_own_robot import KNOWN, own, with_robot


def _clearances_from_states(result, geoms) -> float:
    """The least distance over ``geoms`` x obstacles at every clearance step (recomputed)."""
    scene = result.scene
    model = scene.model
    data = mujoco.MjData(model)
    best = CLEARANCE_RANGE
    for k in range(0, len(result.qpos), CLEARANCE_EVERY):
        data.qpos[:] = result.qpos[k]
        data.qvel[:] = result.qvel[k]
        mujoco.mj_kinematics(model, data)
        for geom in geoms:
            for obstacle in scene.obstacle_geoms:
                best = min(best, mujoco.mj_geomDistance(model, data, geom, obstacle, best, None))
    return best


@pytest.mark.parametrize("name", sorted(KNOWN))
def test_an_own_robots_clearance_is_its_nearest_geoms(name: str) -> None:
    problem = validated_problem(with_robot("paper-fig4", own(name), duration_s=6.0))
    result = rollout(problem, record_states=True)
    scene = result.scene
    assert scene.clearance_geoms == len(scene.robot_geoms) > 1
    every = _clearances_from_states(result, scene.robot_geoms)
    chassis = _clearances_from_states(result, scene.robot_geoms[:1])
    assert result.metrics.min_clearance_m == pytest.approx(every, abs=1e-12)
    assert every <= chassis  # the chassis alone can only see as near or farther
    assert result.metrics.contact_steps == 0 and every > 0
    if name == "motorbot":  # negative control: there the old, one-geom clearance overstated
        assert chassis - every > 0.03  # measured 0.2445 m against 0.2085 m


def test_the_python_loop_measures_the_same() -> None:
    problem = validated_problem(with_robot("paper-fig4", own("skid4"), duration_s=3.0))
    fast = rollout(problem).metrics.min_clearance_m
    slow = rollout(problem, loop="python").metrics.min_clearance_m
    assert fast == slow


def test_the_shipped_robot_is_still_measured_from_its_chassis() -> None:
    """The shipped robot keeps its one-geom clearance, bit for bit (its argument holds)."""
    from patrolnav_mj.scenarios.files import load_builtin

    shipped = rollout(validated_problem(load_builtin("paper-fig4")), record_states=True)
    assert shipped.scene.clearance_geoms == 1
    every = _clearances_from_states(shipped, shipped.scene.robot_geoms)
    assert shipped.metrics.min_clearance_m == pytest.approx(every, abs=1e-12)
    assert np.isfinite(every)
