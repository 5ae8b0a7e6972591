"""The Python API's safety assertion: ``patrolnav_mj.assert_safe(result)``.

Re-exported by :mod:`patrolnav_mj.api` (and used by the pytest plugin): a readable
failure for a user's test suite, for a single robot's run or a fleet's.
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

from controllers.support.errors import InputError
from patrolnav_mj.api_inputs import checked_flag, shown

if TYPE_CHECKING:
    from controllers.sim.kinematic import KinematicRun
    from controllers.sim.metrics import Metrics
    from patrolnav_mj.fleets.result import FleetResult
    from patrolnav_mj.mujoco.rollout import RolloutResult


def assert_safe(
    result: RolloutResult | KinematicRun | Metrics | FleetResult, *, require_path: bool = True
) -> None:
    """Fail (``AssertionError``) with a readable message unless the run was safe.

    Safe: no contact between the robot and an obstacle, the controlled point never
    inside a ``W_i``, not stuck, not unstable; with ``require_path`` also the path
    reached and patrolled. The message names the first contact's time, the geoms,
    the clearance, the entry into a ``W_i`` (obstacle, time, ``min w``).

    Args:
      result: a :class:`~patrolnav_mj.mujoco.rollout.RolloutResult`, a
        :class:`~controllers.sim.kinematic.KinematicRun` or their ``metrics``, or a
        :class:`~patrolnav_mj.fleets.result.FleetResult` (every robot safe; a robot-robot
        contact names the pair and the time).
      require_path: also fail a run that did not reach or patrol the path.

    Raises:
      AssertionError: the run was not safe (the message above).
      InputError: ``result`` is not a run or its metrics (named).
    """
    from controllers.sim.kinematic import KinematicRun
    from controllers.sim.metrics import Metrics
    from controllers.sim.outcome import outcome

    checked_flag(require_path, "require_path", "assert_safe")
    fleets = sys.modules.get("patrolnav_mj.fleets.result")
    if fleets is not None and isinstance(result, fleets.FleetResult):
        fleets.assert_fleet_safe(result, require_path=require_path)
        return
    # a RolloutResult exists only once its module is imported: recognised without importing mujoco
    simulated = sys.modules.get("patrolnav_mj.mujoco.rollout")
    runs = (KinematicRun,) if simulated is None else (KinematicRun, simulated.RolloutResult)
    if isinstance(result, Metrics):
        metrics = result
    elif isinstance(result, runs):
        metrics = result.metrics
    else:
        raise InputError(
            f"assert_safe(result={shown(result)}): expected a RolloutResult, a KinematicRun "
            f"or their metrics, not {type(result).__name__}"
        )
    verdict = outcome(metrics)
    lenient = {"path not reached", "not patrolling"}
    if verdict.ok or (not require_path and verdict.name in lenient):
        return
    lines = [f"scenario {metrics.scenario!r} ({metrics.mode}) is not safe: {verdict.message}"]
    # only a RolloutResult has contacts (checked without importing mujoco)
    contacts: list[tuple[float, str, str, float]] = getattr(result, "contacts", None) or []
    if contacts:
        t, robot_geom, obstacle_geom, distance = contacts[0]
        lines.append(
            f"  first contact: t = {t:.4g} s, {robot_geom} - {obstacle_geom}, "
            f"penetration {-distance * 1000:.3g} mm ({len(contacts)} contacts)"
        )
    if metrics.min_clearance_m is not None:
        lines.append(f"  min clearance: {metrics.min_clearance_m:.4g} m")
    if metrics.entered_obstacle:
        lines.append(
            f"  entered W_i: {metrics.first_entry_obstacle} at t = {metrics.first_entry_s:.4g}"
            f" (min w = {metrics.min_w:.4g})"
        )
    raise AssertionError("\n".join(lines))
