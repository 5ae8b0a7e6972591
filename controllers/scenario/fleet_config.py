"""The ``[fleet]`` table: how the robots of ``[[robots]]`` keep their spacing (``docs/fleet.md``).

(The ``[[robots]]`` tables themselves are :class:`controllers.scenario.config.FleetRobotConfig`.)
"""

from __future__ import annotations

from dataclasses import dataclass, field

from controllers.scenario.schema import key


@dataclass(frozen=True)
class FleetConfig:
    """How the robots of ``[[robots]]`` coordinate (``docs/fleet.md``)."""

    spacing_gain: float = field(
        default=0.5,
        metadata=key(
            "k of the spacing term: the patrol speed changes by -k e (e: the arc to its slot)",
            "1/s",
            "[0, 100]",
            axis="number",
        ),
    )
    speed_share: float = field(
        default=0.5,
        metadata=key(
            "the spacing term changes the patrol speed by at most this share of it",
            "",
            "[0, 0.9]",
            axis="number",
        ),
    )
