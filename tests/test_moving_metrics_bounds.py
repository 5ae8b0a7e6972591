"""The closest approach computed only where it may be: the same numbers as over every sample.

:func:`controllers.sim.moving_metrics.moving_clearance` computes the exact distance only at
the samples whose cheap lower bound is near the smallest upper bound
(:meth:`~controllers.geometry.moving_obstacles.MovingEllipse.distance_bounds_along`). The
bounds hold (random points inside, outside, on and at the centre of each moving
obstacle), and on runs of the moving scenes and on random samples the result equals,
bit for bit, the computation over every sample (the way it was done before).
"""

from __future__ import annotations

import copy
import warnings

import numpy as np
import pytest

from controllers.sim.kinematic import run_kinematic
from controllers.sim.moving_metrics import (
    Approach,
    _subsample,
    moving_clearance,
    moving_w_values,
)
from patrolnav_mj.scenarios.files import scenario_from_document
from patrolnav_mj.scenarios.validation import validated_problem
from tests.moving_scenes import SCENES


def _problem(key):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return validated_problem(scenario_from_document(copy.deepcopy(SCENES[key])))


def _every_sample(motions, times, positions):
    """The computation over every (sub)sample, as ``moving_clearance`` did before."""
    values = moving_w_values(motions, times, positions)
    index = _subsample(len(times), [int(np.argmin(row)) for row in values])
    distances = np.array([m.distance_along(times[index], positions[index]) for m in motions])
    approaches = []
    for row, motion in zip(distances, motions, strict=True):
        if motion.moves:
            k = int(np.argmin(row))
            approaches.append(Approach(motion.name, float(row[k]), float(times[index][k])))
    return float(distances.min()), float(values.min()), tuple(approaches)


def _random_samples(problem, seed, count=6000):
    rng = np.random.default_rng(seed)
    times = np.sort(rng.uniform(0.0, 30.0, count))
    points = rng.uniform(-4.0, 4.0, (count, 2))
    # a third of them at or near an obstacle's centre at their time (inside, around the edge)
    for j in range(count // 3):
        motion = problem.motions[int(rng.integers(len(problem.motions)))]
        spread = motion.start.semi_axes()[0] * (j % 3) / 2  # 0: the centre itself
        points[j] = np.add(motion.motion.center_at(float(times[j])), rng.normal(0, 1, 2) * spread)
    return times, points


@pytest.mark.parametrize("key", sorted(SCENES))
def test_the_bounds_hold(key):
    problem = _problem(key)
    times, points = _random_samples(problem, 1)
    for motion in problem.motions:
        lower, upper = motion.distance_bounds_along(times, points)
        exact = motion.distance_along(times, points)
        assert (lower <= exact + 1e-9).all() and (exact <= upper + 1e-9).all()
        assert (exact < 0).any()  # some samples inside


@pytest.mark.parametrize("key", sorted(SCENES))
def test_the_result_is_that_of_every_sample(key):
    problem = _problem(key)
    times, points = _random_samples(problem, 2)
    assert moving_clearance(problem.motions, times, points) == _every_sample(
        problem.motions, times, points
    )
    run = run_kinematic(problem)
    t, positions = run.trajectory.t, run.trajectory.positions
    assert moving_clearance(problem.motions, t, positions) == _every_sample(
        problem.motions, t, positions
    )
