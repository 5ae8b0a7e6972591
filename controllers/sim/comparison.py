"""The metrics by which ``bench compare`` ranks feedback laws, from a uniformly sampled run.

Every law (the paper's and the baselines) is sampled on the same grid
(:mod:`controllers.sim.law_runs`, or a MuJoCo log) and measured the same way:

* ``success``: reached the path, never inside a ``W_i``, not stuck (and, in MuJoCo,
  no robot-obstacle contact);
* ``min_clearance_m``: the least distance from the controlled point to a ``W_i``
  (negative: the depth inside one);
* ``entries``: how many times the point entered a ``W_i``;
* ``time_to_path_s``: first time within the reach tolerance of the path;
* ``path_error_rms_m`` / ``path_error_max_m``: distance to the path from
  ``SETTLE_TIME`` after reaching it to the end;
* ``speed_error``: mean ``| |v_t| - v | / v`` over the same window (``v_t`` the
  velocity along the path's tangent, ``v`` the requested patrol speed);
* ``control_effort``: ``integral |u|^2 dt`` of the virtual command (m^2/s);
* ``stuck``: somewhere the point moved less than ``STUCK_DISTANCE_M`` in
  ``STUCK_TIME_S`` (a deadlock: a patrolling robot never stops).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from controllers.geometry.obstacles import min_w
from controllers.geometry.path import PathGeometry
from controllers.scenario.resolved import ResolvedScenario
from controllers.sim.law_runs import SampledRun
from controllers.sim.metrics import SETTLE_TIME

STUCK_TIME_S = 3.0
STUCK_DISTANCE_M = 0.02


@dataclass(frozen=True)
class LawMetrics:
    """One law on one scenario (see the module docstring for each measure)."""

    law: str
    scenario: str
    mode: str
    success: bool
    reached_path: bool
    time_to_path_s: float | None
    entries: int
    min_clearance_m: float | None
    path_error_rms_m: float | None
    path_error_max_m: float | None
    speed_error: float | None
    control_effort: float
    stuck: bool
    contacts: int | None = None
    step_time_us: float | None = None
    failure: str | None = None
    """Why the run could not be completed (the integrator's budget, an invalid start)."""

    def to_json(self) -> dict[str, object]:
        """A JSON-ready dict (non-finite floats -> ``None``)."""
        return {
            key: (None if isinstance(value, float) and not math.isfinite(value) else value)
            for key, value in asdict(self).items()
        }


def law_metrics(
    problem: ResolvedScenario,
    run: SampledRun,
    *,
    requested_speed: float,
    tolerance: float,
    mode: str = "kinematic",
    contacts: int | None = None,
    step_time_us: float | None = None,
) -> LawMetrics:
    """Measure a sampled run.

    Args:
      problem: the scenario.
      run: the run on a uniform grid.
      requested_speed: ``v`` (m/s) the patrol should run at.
      tolerance: the reach distance to the path (m).
      mode: ``"kinematic"`` or ``"mujoco"``.
      contacts: MuJoCo robot-obstacle contact steps (``None`` kinematically).
      step_time_us: measured compute time of one control step (microseconds).
    """
    t, positions, velocities = run.t, run.positions, run.velocities
    geometry: PathGeometry = problem.geometry
    distance = geometry.distance(positions)
    inside = _inside_mask(problem, positions)
    entries = int(np.sum(inside[1:] & ~inside[:-1]) + (1 if len(inside) and inside[0] else 0))
    if run.first_entry_s is not None and entries == 0:
        entries = 1  # an entry shorter than the grid spacing, located by the event
    clearance = _signed_clearance(problem, positions)
    reached_at = np.flatnonzero(distance < tolerance)
    reached = len(reached_at) > 0
    time_to_path = float(t[reached_at[0]]) if reached else None
    rms = worst = speed_error = None
    if time_to_path is not None:
        window = t >= time_to_path + SETTLE_TIME
        if np.count_nonzero(window) >= 2:
            rms = float(np.sqrt(np.mean(distance[window] ** 2)))
            worst = float(np.max(distance[window]))
            tangent = geometry.tangent(positions[window])
            along = np.abs(np.sum(velocities[window] * tangent, axis=1))
            speed_error = float(np.mean(np.abs(along - requested_speed)) / requested_speed)
    speeds2 = np.sum(velocities**2, axis=1)
    effort = float(np.trapezoid(speeds2, t)) if len(t) > 1 else 0.0
    stuck = _stuck(t, positions)
    success = reached and entries == 0 and not stuck and not contacts
    return LawMetrics(
        law=run.law,
        scenario=problem.scenario.name,
        mode=mode,
        success=bool(success),
        reached_path=reached,
        time_to_path_s=time_to_path,
        entries=entries,
        min_clearance_m=clearance,
        path_error_rms_m=rms,
        path_error_max_m=worst,
        speed_error=speed_error,
        control_effort=effort,
        stuck=stuck,
        contacts=contacts,
        step_time_us=step_time_us,
    )


def failed_law_metrics(law: str, scenario: str, mode: str, failure: str) -> LawMetrics:
    """The record of a run that could not be completed: a failure, counted as such."""
    return LawMetrics(
        law=law,
        scenario=scenario,
        mode=mode,
        success=False,
        reached_path=False,
        time_to_path_s=None,
        entries=0,
        min_clearance_m=None,
        path_error_rms_m=None,
        path_error_max_m=None,
        speed_error=None,
        control_effort=0.0,
        stuck=False,
        failure=failure,
    )


def _inside_mask(problem: ResolvedScenario, positions: np.ndarray) -> np.ndarray:
    if not problem.obstacles:
        return np.zeros(len(positions), dtype=bool)
    return min_w(problem.obstacles, positions) < 0


def _signed_clearance(problem: ResolvedScenario, positions: np.ndarray) -> float | None:
    if not problem.obstacles:
        return None
    best = math.inf
    for obstacle in problem.obstacles:
        d = obstacle.distance(positions)
        signed = np.where(obstacle.w(positions) < 0, -d, d)
        best = min(best, float(np.min(signed)))
    return best


def _stuck(t: np.ndarray, positions: np.ndarray) -> bool:
    """Whether some window of ``STUCK_TIME_S`` has less than ``STUCK_DISTANCE_M`` of motion.

    A patrolling robot never stops, so a stop anywhere (before the path, or on it) is a
    deadlock.
    """
    if len(t) < 2:
        return False
    window = max(1, round(STUCK_TIME_S / float(t[1] - t[0])))
    if len(t) <= window:
        return False
    moved = np.linalg.norm(positions[window:] - positions[:-window], axis=1)
    return bool(np.any(moved < STUCK_DISTANCE_M))
