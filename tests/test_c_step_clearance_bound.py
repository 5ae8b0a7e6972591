"""The C step's cheap lower bound on the clearance is conservative, and skipping by it is exact.

The C step (:mod:`patrolnav_mj.mujoco.c_step`) computes ``mj_geomDistance`` from the
chassis to an obstacle only when its lower bound (the chassis' bounding sphere against
the vertical cylinder over an ellipse holding the obstacle's mesh) does not prove
the distance irrelevant. These tests check, on scenes that come close (contact,
the robot sliding along obstacles, the robust rule's buffer):

* at every clearance step of the runs, the bound is at most the exact distance of
  every obstacle (and not uselessly loose: within a few centimetres when near);
* the runs' minimum clearance with the skips is the every-step computation's bit
  for bit (no bounds; and the step-by-step Python loop);
* negative controls: a bound made too tight by 5 cm is caught by the same check,
  and a run skipping by it reports another clearance.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from patrolnav_mj.mujoco import rollout as rollout_module
from patrolnav_mj.mujoco.c_step import CLEARANCE_BOUND_TOLERANCE, BoundStep, step_library
from patrolnav_mj.mujoco.contacts import CLEARANCE_RANGE, clearance_bounds

TOO_TIGHT = 0.05
"""How much the negative control's bound overstates (m)."""


def _problems() -> dict[str, object]:
    from patrolnav_mj.scenarios.files import load_builtin
    from patrolnav_mj.scenarios.validation import validated_problem

    fig4 = load_builtin("paper-fig4")
    fig3 = load_builtin("paper-fig3")
    return {
        "fig4-robust": validated_problem(fig4),
        "fig4-collision": validated_problem(fig4, avoidance=False),
        "fig3-robust": validated_problem(fig3),
    }


@pytest.fixture(scope="module")
def runs():
    if step_library() is None:
        pytest.skip("no C compiler: rollout steps in Python")
    found = {}
    for name, problem in _problems().items():
        result = rollout_module.rollout(problem, duration=6.0, record_states=True)
        found[name] = (problem, result)
    return found


def _bound_step(problem, result, data) -> BoundStep:
    from controllers.robots.c_controller import native_controller
    from patrolnav_mj.mujoco.controller_setup import python_controller

    library = step_library()
    assert library is not None
    scene = result.scene
    compiled = native_controller(python_controller(problem, scene))
    assert compiled is not None
    return BoundStep(
        library,
        compiled,
        scene.model,
        data,
        scene.robot_geoms,
        scene.obstacle_geoms,
        int(scene.model.sensor_adr[scene.contact_sensor]),
        rollout_module.CLEARANCE_EVERY,
        CLEARANCE_RANGE,
        1,
    )


def _bounds_and_distances(problem, result, overstate: float = 0.0):
    """``(bounds, distances)`` ``(S, n)`` at the runs' clearance steps (m)."""
    scene = result.scene
    model = scene.model
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    step = _bound_step(problem, result, data)
    rows = clearance_bounds(model, data, scene)
    assert not np.isnan(rows).any()
    step.bound_clearance(rows, CLEARANCE_BOUND_TOLERANCE)
    chassis = scene.robot_geoms[0]
    bounds, distances = [], []
    for k in range(0, len(result.qpos) - 1, rollout_module.CLEARANCE_EVERY):
        data.qpos[:] = result.qpos[k]
        mujoco.mj_kinematics(model, data)
        bounds.append(step.lower_bounds() + overstate)
        distances.append(
            [
                mujoco.mj_geomDistance(model, data, chassis, g, 50.0, None)
                for g in scene.obstacle_geoms
            ]
        )
    return np.array(bounds), np.array(distances)


def _violations(bounds: np.ndarray, distances: np.ndarray) -> int:
    """How many (step, obstacle) pairs have a bound above the exact distance."""
    return int(np.count_nonzero(bounds > distances))


@pytest.mark.parametrize("name", ["fig4-robust", "fig4-collision", "fig3-robust"])
def test_the_bound_is_below_every_exact_distance(runs, name):
    problem, result = runs[name]
    bounds, distances = _bounds_and_distances(problem, result)
    assert _violations(bounds, distances) == 0
    # the runs do come close, and the bound is tight enough there to be worth it
    assert distances.min() < (0.0 if name == "fig4-collision" else 0.2)
    near = distances < 0.5
    assert np.median(distances[near] - bounds[near]) < 0.05
    # negative control: the same check catches a bound that overstates by 5 cm
    assert _violations(bounds + TOO_TIGHT, distances) > 0


def _min_clearance(problem, tolerance: float | None, monkeypatch, *, loop: str = "auto"):
    """The run's reported clearance (m) with skips at ``tolerance`` (``None``: no bounds)."""
    with monkeypatch.context() as patch:
        if tolerance is None:
            patch.setattr(
                rollout_module,
                "clearance_bounds",
                lambda model, data, scene: np.full((len(scene.obstacle_geoms), 6), np.nan),
            )
        else:
            patch.setattr(rollout_module, "CLEARANCE_BOUND_TOLERANCE", tolerance)
        return rollout_module.rollout(problem, duration=6.0, loop=loop).metrics.min_clearance_m


@pytest.mark.parametrize("name", ["fig4-robust", "fig4-collision", "fig3-robust"])
def test_skipping_by_the_bound_gives_the_every_step_clearance(runs, name, monkeypatch):
    problem, result = runs[name]
    every_step = _min_clearance(problem, None, monkeypatch)
    assert result.metrics.min_clearance_m == every_step
    assert _min_clearance(problem, CLEARANCE_BOUND_TOLERANCE, monkeypatch) == every_step
    assert _min_clearance(problem, 0.0, monkeypatch, loop="python") == every_step


def test_a_too_tight_bound_changes_the_reported_clearance(runs, monkeypatch):
    """Negative control: skipping by a bound that overstates by 5 cm is caught."""
    changed = 0
    for name in ("fig4-robust", "fig3-robust"):
        problem, result = runs[name]
        skewed = _min_clearance(problem, -TOO_TIGHT, monkeypatch)
        changed += skewed != result.metrics.min_clearance_m
    assert changed > 0


def test_the_skips_save_most_distances(runs, monkeypatch):
    """The C step computes far fewer distances than one per obstacle per clearance step."""
    made: list[BoundStep] = []

    class Spy(BoundStep):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            made.append(self)

    monkeypatch.setattr(rollout_module, "BoundStep", Spy)
    problem, _ = runs["fig4-robust"]
    result = rollout_module.rollout(problem, duration=6.0)
    steps = len(result.t) - 1
    every = len(result.scene.obstacle_geoms) * -(-steps // rollout_module.CLEARANCE_EVERY)
    assert 0 < made[-1].distance_calls() < every / 4
