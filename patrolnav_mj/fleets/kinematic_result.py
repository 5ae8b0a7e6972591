"""A kinematic fleet run's verdicts (the point model: :mod:`controllers.fleet.kinematic`).

Per robot the kinematic metrics record (an entry: its point inside a ``W_i`` or inside
another robot's disc), the fleet's figures as :mod:`patrolnav_mj.fleets.result` gives a
MuJoCo run's, the spacing tolerance :data:`~patrolnav_mj.fleets.result.KINEMATIC_TOLERANCE`.
"""

from __future__ import annotations

import math

import numpy as np

from controllers.fleet.kinematic import FleetTrace
from controllers.fleet.members import Fleet
from controllers.sim.metrics import SETTLE_TIME, Metrics, clearance, obstacle_entry, path_progress
from patrolnav_mj.fleets.result import (
    KINEMATIC_TOLERANCE,
    FleetResult,
    formation,
    stuck_status,
)


def kinematic_fleet_result(fleet: Fleet, trace: FleetTrace) -> FleetResult:
    """The verdicts of a kinematic fleet run (``run_fleet_kinematic`` of controllers.fleet).

    Per robot the kinematic metrics record: an entry is its point inside a ``W_i`` or inside
    another robot's disc (``|P_j - P_k| < rho_jk``, named ``robot <name>``); stuck as in
    MuJoCo (its point moved less than ``STUCK_DISTANCE`` over :data:`WAIT_TIME_S`); the spacing
    tolerance is :data:`KINEMATIC_TOLERANCE`.
    """
    t, positions = trace.t, trace.positions
    period = float(t[1] - t[0]) if len(t) > 1 else 1.0
    robots = []
    for j, member in enumerate(fleet.members):
        problem = member.problem
        points = positions[:, j]
        velocities = np.gradient(points, t, axis=0) if len(t) > 1 else np.zeros_like(points)
        entered, when, name = obstacle_entry(problem.obstacles, t, points)
        for k in range(fleet.size):
            if k == j:
                continue
            inside = np.flatnonzero(np.hypot(*(points - positions[:, k]).T) < trace.radii[j, k])
            if len(inside) and (when is None or t[inside[0]] < when):
                entered, when, name = True, float(t[inside[0]]), f"robot {fleet.names[k]}"
        distance, smallest_w = clearance(problem.obstacles, points)
        progress = path_progress(t, points, velocities, problem.geometry, settle=SETTLE_TIME)
        status, message = stuck_status(fleet, j, t, positions, period)
        heading = velocities[-1]
        robots.append(
            Metrics(
                scenario=problem.scenario.name,
                mode="kinematic",
                model="integrator (sampled)",
                duration_s=float(t[-1]),
                collided=entered,
                first_contact_s=when,
                contact_steps=None,
                min_clearance_m=distance,
                reached_path=progress.reached,
                time_to_path_s=progress.time_to_path,
                path_error_rms_m=progress.error_rms,
                patrol_speed_mean=progress.patrol_speed,
                switches=None,
                final_state=(
                    float(points[-1, 0]),
                    float(points[-1, 1]),
                    math.atan2(float(heading[1]), float(heading[0])),
                ),
                min_w=smallest_w,
                status=status,
                message=message,
                entered_obstacle=entered,
                first_entry_s=when,
                first_entry_obstacle=name,
                rule=problem.field.rule,
            )
        )
    gaps = [
        (float(np.min(np.hypot(*(positions[:, j] - positions[:, k]).T)) - trace.radii[j, k]), j, k)
        for j in range(fleet.size)
        for k in range(j + 1, fleet.size)
    ]
    gap, pair, closest_t = None, None, None
    if gaps:
        value, j, k = min(gaps)
        separation = np.hypot(*(positions[:, j] - positions[:, k]).T) - trace.radii[j, k]
        gap, pair, closest_t = (
            value,
            (fleet.names[j], fleet.names[k]),
            float(t[int(np.argmin(separation))]),
        )
    error, formed = formation(fleet, positions, t, KINEMATIC_TOLERANCE)
    headings = np.zeros(positions.shape[:2])
    return FleetResult(
        fleet.names, t, positions, headings, trace.factors, tuple(robots), (),
        gap, pair, closest_t, error, formed, KINEMATIC_TOLERANCE,
    )  # fmt: skip
