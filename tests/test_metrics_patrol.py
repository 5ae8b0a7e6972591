"""Reaching and patrolling measures: a tolerance tied to the robot, a settled window."""

from __future__ import annotations

import numpy as np
import pytest

from controllers.sim.metrics import SETTLE_TIME, path_progress, reach_tolerance
from patrolnav_mj.scenarios.files import load_builtin
from patrolnav_mj.scenarios.validation import validated_problem


def _circling(radius, speed, duration=10.0, dt=0.002):
    t = np.arange(0.0, duration, dt)
    angle = speed * t / radius
    positions = radius * np.column_stack([np.cos(angle), np.sin(angle)])
    velocities = speed * np.column_stack([-np.sin(angle), np.cos(angle)])
    return t, positions, velocities


def test_a_robot_circling_12_mm_outside_the_path_has_reached_it():
    geometry = validated_problem(load_builtin("paper-fig1")).geometry
    t, positions, velocities = _circling(1.012, 1.4)
    robot = path_progress(t, positions, velocities, geometry, tolerance=reach_tolerance(0.12))
    assert robot.reached and robot.time_to_path == 0.0
    assert robot.patrol_speed == pytest.approx(1.4, rel=1e-3)
    assert reach_tolerance(0.12) == pytest.approx(0.03)
    # negative control: the point model's 0.01 says "not reached"
    assert not path_progress(t, positions, velocities, geometry).reached


def test_the_patrol_speed_leaves_the_transient_out():
    geometry = validated_problem(load_builtin("paper-fig1")).geometry
    t, positions, velocities = _circling(1.0, 1.0)
    velocities = velocities.copy()
    velocities[t < SETTLE_TIME] *= 0.2  # a slow start right after reaching the path
    settled = path_progress(t, positions, velocities, geometry, settle=SETTLE_TIME)
    raw = path_progress(t, positions, velocities, geometry)
    assert settled.patrol_speed == pytest.approx(1.0, rel=1e-3)
    assert raw.patrol_speed < 0.93  # negative control: the transient pulls the mean down
