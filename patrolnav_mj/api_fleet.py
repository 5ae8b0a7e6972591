"""The Python API's fleet function: ``patrolnav_mj.fleet(...)`` (``docs/fleet.md``).

Re-exported by :mod:`patrolnav_mj.api`, with its argument checks
(:mod:`patrolnav_mj.api_inputs`) and the scenario forms of
:func:`patrolnav_mj.api.scenario`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from controllers.support.errors import InputError
from patrolnav_mj.api_inputs import checked_duration, checked_flag, shown

if TYPE_CHECKING:
    from patrolnav_mj.api import ScenarioLike
    from patrolnav_mj.fleets.result import FleetResult


def fleet(
    source: ScenarioLike,
    *,
    duration: float | None = None,
    kinematic: bool = False,
    progress: bool = False,
) -> FleetResult:
    """A fleet scenario's run (``[[robots]]``, ``docs/fleet.md``): every robot in one rollout.

    Args:
      source: the scenario (with ``[[robots]]``).
      duration: simulated seconds (default: the scenario's ``duration_s``).
      kinematic: the kinematic model (every robot's point, sampled at 100 Hz) instead of
        MuJoCo.
      progress: a progress bar on stderr.

    Raises:
      InputError: a bad scenario (naming the robot), not a fleet, or a bad argument.

    Returns:
      :class:`patrolnav_mj.fleets.result.FleetResult`: ``t (K,)`` s, ``positions (K, N, 2)``,
      ``headings (K, N)``, per robot ``robots`` (metrics) and ``outcomes``,
      ``pair_contacts`` (which robots touched and when), ``min_pair_gap_m``,
      ``spacing_error``, ``time_to_formation_s`` and the fleet's ``outcome``.
    """
    seconds = checked_duration(duration, "fleet")
    model = checked_flag(kinematic, "kinematic", "fleet")
    bar = checked_flag(progress, "progress", "fleet")
    from patrolnav_mj.api import scenario

    config = scenario(source)
    if not config.robots:
        raise InputError(
            f"fleet(source={shown(source)}): {config.name} has no [[robots]]: use rollout()"
        )
    from patrolnav_mj.fleets.run import run_fleet_scenario
    from patrolnav_mj.fleets.validation import validated_fleet

    members = validated_fleet(config, source=config.name)
    return run_fleet_scenario(members, duration=seconds, kinematic=model, progress=bar)
