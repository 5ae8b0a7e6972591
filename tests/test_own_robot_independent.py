"""The four test robots on the independent robot family (issue 25; ``-m slow``).

The family (``tests/families/independent_robot_family.py``) was written by a session that
saw only the docs and the scenario format; each scene here runs with a test robot of
``tests/robots/`` in place of its ``[robot]`` sizes (offset and margin kept:
``bench.robot_guarantee.with_robot``). Every accepted run must be free of contact (MuJoCo's
own contact sensor and pairs) and never enter a ``W_i``; refusals are allowed (a patrol
speed the robot cannot reach, an obstacle too thin for its reach) and counted. The
family's ``negative-control`` scenes (``avoidance = false``) are left out: their
obstacles need not lie in a robot's way (scene 28 does not, for any test robot). The
check's control is ``paper-fig4`` without avoidance, where each robot drives into ``W``. The full
measurement, 200 scenes per robot: ``python -m bench.robot_guarantee --family independent
--laws paper --count 200 --robot tests/robots/NAME.xml`` (docs/robots.md: 0 contacts and
0 entries for each).
"""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import pytest

import patrolnav_mj as pn
from bench.robot_guarantee import _independent, with_robot
from controllers.support.errors import InputError
from patrolnav_mj.mujoco.rollout import rollout
from patrolnav_mj.scenarios.files import load_builtin
from patrolnav_mj.scenarios.validation import validated_problem
from tests.test_own_robot import own

ROBOTS = Path(__file__).resolve().parent / "robots"
HINTS = {"sideways": "-y", "backwards": None, "skid4": None, "motorbot": None}
COUNT = 40


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(HINTS))
def test_each_test_robot_keeps_off_the_obstacles_of_the_independent_family(name: str) -> None:
    runs, refused, controls = 0, 0, 0
    for index, document in enumerate(_independent(COUNT)):
        control = "negative-control" in str(document.get("description", ""))
        scene = with_robot(document, str(ROBOTS / f"{name}.xml"), HINTS[name])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                problem = pn.validate(scene)
                metrics = rollout(problem).metrics
            except InputError:
                refused += 1
                continue
        if control:
            controls += 1
            continue
        runs += 1
        assert metrics.contact_steps == 0, (name, index, metrics.message)
        assert not metrics.entered_obstacle, (name, index, metrics.min_w)
    assert controls == 1 and runs >= COUNT - 6, (runs, refused)  # mostly runnable for each
    # the control: the same check sees the robot enter an obstacle without avoidance
    scenario = dataclasses.replace(load_builtin("paper-fig4"), robot=own(name))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        blind = rollout(validated_problem(scenario, avoidance=False)).metrics
    assert blind.contact_steps > 0 or blind.entered_obstacle, name
