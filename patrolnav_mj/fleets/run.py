"""A fleet scenario run end to end: the checks, the rollout (MuJoCo or kinematic), the verdicts.

:func:`run_fleet_scenario` is what ``patrolnav run`` and :func:`patrolnav_mj.api.fleet` call:
:func:`~patrolnav_mj.fleets.validation.validated_fleet`, then
:func:`~patrolnav_mj.fleets.rollout.run_fleet` and :func:`~patrolnav_mj.fleets.result.fleet_result`
(MuJoCo), or :func:`~controllers.fleet.kinematic.run_fleet_kinematic` and
:func:`~patrolnav_mj.fleets.kinematic_result.kinematic_fleet_result`.
"""

from __future__ import annotations

from controllers.fleet.kinematic import run_fleet_kinematic
from controllers.fleet.members import Fleet
from patrolnav_mj.fleets.kinematic_result import kinematic_fleet_result
from patrolnav_mj.fleets.result import FleetResult, fleet_result
from patrolnav_mj.fleets.rollout import run_fleet
from patrolnav_mj.mujoco.run_checks import shared_progress_bar


def run_fleet_scenario(
    fleet: Fleet,
    *,
    duration: float | None = None,
    kinematic: bool = False,
    progress: bool = False,
) -> FleetResult:
    """Simulate a validated fleet; ``progress``: a bar over the physics steps on stderr."""
    if kinematic:
        return kinematic_fleet_result(fleet, run_fleet_kinematic(fleet, duration=duration))
    seconds = fleet.scenario.duration_s if duration is None else duration
    bar = shared_progress_bar(
        1, unit="step", label=f"simulating {fleet.size} robots, {seconds:g} s", enabled=progress,
        leave=False,
    )  # fmt: skip
    shown = [0]

    def on_progress(done: int, total: int) -> None:
        if bar is not None:
            bar.total = total
            bar.update(done - shown[0])
            shown[0] = done

    try:
        log, scene, _ = run_fleet(fleet, duration=duration, progress=on_progress)
    finally:
        if bar is not None:
            bar.close()
    return fleet_result(fleet, log, scene)
