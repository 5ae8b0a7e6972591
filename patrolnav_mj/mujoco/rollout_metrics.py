"""The metrics record of a MuJoCo rollout, from its log and MuJoCo's contacts."""

from __future__ import annotations

import numpy as np

from controllers.scenario.resolved import ResolvedScenario
from controllers.sim.metrics import (
    SETTLE_TIME,
    Metrics,
    expected_patrol_speed,
    obstacle_entry,
    path_progress,
    reach_tolerance,
)
from controllers.sim.moving_metrics import moving_clearance, moving_w_values
from patrolnav_mj.mujoco.controller_setup import python_controller


def rollout_metrics(
    problem: ResolvedScenario,
    t: np.ndarray,
    positions: np.ndarray,
    headings: np.ndarray,
    sigma: np.ndarray,
    contacts: list[tuple[float, str, str, float]],
    contact_steps: int,
    clearance: float | None,
    status: str,
    message: str,
) -> Metrics:
    """The metrics (docs/paper.md, "Contracts") of a logged MuJoCo run."""
    velocities = np.gradient(positions, t, axis=0) if len(t) > 1 else np.zeros_like(positions)
    progress = path_progress(
        t,
        positions,
        velocities,
        problem.geometry,
        tolerance=reach_tolerance(problem.scenario.robot.footprint_radius),
        settle=SETTLE_TIME,
    )
    asked = None
    if progress.patrol_from is not None:
        window = positions[progress.patrol_from :: 10]
        cap = python_controller(problem).speed_cap
        asked = expected_patrol_speed(problem.field.batch(window), cap)
    approach = None
    w_values: np.ndarray | None = None
    if problem.moving:  # w_i(x(t), t) and the closest approach to each moving W_i
        w_values = moving_w_values(problem.motions, t, positions)
        _, _, approaches = moving_clearance(problem.motions, t, positions, w_values)
        approach = tuple(a.to_dict() for a in approaches)
    else:
        w_values = (
            np.array([o.w(positions) for o in problem.obstacles]) if problem.obstacles else None
        )
    entered, entry_time, entry_name = obstacle_entry(problem.obstacles, t, positions, w_values)
    sliding = np.abs(sigma) < 1.0 - 1e-12
    sign = np.sign(sigma)
    crossings = int(np.sum((sign[1:] != sign[:-1]) & ~sliding[1:] & ~sliding[:-1]))
    entries = int(np.sum(sliding[1:] & ~sliding[:-1]))
    exits = int(np.sum(~sliding[1:] & sliding[:-1]))
    sliding_time = float(np.sum(np.diff(t)[sliding[:-1]])) if len(t) > 1 else 0.0
    smallest_w = float(w_values.min()) if w_values is not None else None
    return Metrics(
        scenario=problem.scenario.name,
        mode="mujoco",
        duration_s=float(t[-1]),
        collided=bool(contacts),
        first_contact_s=contacts[0][0] if contacts else None,
        contact_steps=contact_steps,
        min_clearance_m=clearance,
        reached_path=progress.reached,
        time_to_path_s=progress.time_to_path,
        path_error_rms_m=progress.error_rms,
        patrol_speed_mean=progress.patrol_speed,
        switches=crossings,
        final_state=(float(positions[-1, 0]), float(positions[-1, 1]), float(headings[-1])),
        min_w=smallest_w,
        model="differential-drive",
        sliding_entries=entries,
        sliding_exits=exits,
        sliding_time_s=sliding_time,
        status=status,
        message=message,
        entered_obstacle=entered,
        first_entry_s=entry_time,
        first_entry_obstacle=entry_name,
        first_contact_geoms=(contacts[0][1], contacts[0][2]) if contacts else None,
        patrol_speed_expected=asked,
        rule=problem.field.rule,
        closest_approach=approach,
    )
