"""The sampled controller among moving obstacles (the Python chain with the time-varying barrier).

:class:`MovingPatrolController` is :class:`~controllers.robots.differential_drive.PatrolController`
with the field of :class:`~controllers.fields.moving_field.MovingField` evaluated at
``time`` (set by the rollout before each physics step, with the obstacles' poses):

1. the chain of ``PatrolController`` on the field at ``time`` (rule (14), sampled
   sliding, the barrier filter, the braking cap, the speed cap);
2. the capped command passes the moving filter
   (:func:`~controllers.fields.switching_law.filtered_moving`): ``grad h . v + dh/dt <=
   kappa (1 - h) |v|``, the feed-forward that keeps ``{h <= 1}`` while the obstacles move
   (after the cap: the correction does not scale);
3. the braking governor gets the obstacles' rows at ``time`` and their speeds
   (``approach``): a command is certified only if the manoeuvre keeps clear of an
   obstacle that closes in at its top speed meanwhile.

Its compiled twin is :class:`~controllers.robots.c_moving.MovingNativeController`
(``csrc/motions.c``, ``csrc/moving_chain.c``): the same operations in the same order, the
same commands bit for bit. Units: m, s, rad.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from controllers.fields.moving_field import SHIELD_T, MovingField
from controllers.fields.switching_law import Out, filtered_moving
from controllers.robots.braking_governor import BrakingGovernor
from controllers.robots.differential_drive import PatrolController


@dataclass
class MovingPatrolController(PatrolController):
    """The paper's sampled controller with obstacles that move (module docstring).

    Args (besides ``PatrolController``'s):
      timed: the field with the obstacles' motions.
      time: the time (s) the next command is for (the rollout sets it).
    """

    timed: MovingField | None = None
    time: float = 0.0
    _last: tuple[float, ...] = field(default=(), repr=False)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.timed is None:
            raise ValueError("a MovingPatrolController needs the moving field")
        timed = self.timed
        self._base_governor = self.governor
        if self.governor is not None:
            speeds = tuple(m.edge_speed(0.0) for m in timed.motions)
            self._base_governor = dataclasses.replace(self.governor, approach=speeds)

        def evaluate(x: float, y: float) -> tuple[float, ...]:
            self._last = timed.evaluate(x, y, self.time)
            return self._last

        self._evaluate = evaluate
        self._switching = timed.has_switching

    def virtual_command(self, x: float, y: float) -> tuple[float, float, float]:
        """The chain's command at ``time``, then the moving filter (module docstring)."""
        ux, uy, sigma = super().virtual_command(x, y)
        safety = self._safety
        if safety is None:
            return ux, uy, sigma
        values = self._last
        allowed = safety.bound(values[Out.SHIELD])
        vx, vy = filtered_moving(
            ux, uy, values[Out.DSHIELD_X], values[Out.DSHIELD_Y], allowed, values[SHIELD_T]
        )
        return vx, vy, sigma

    def wheel_command(
        self,
        x: float,
        y: float,
        theta: float,
        wheels: tuple[float, float] = (0.0, 0.0),
    ) -> tuple[float, float, float]:
        """``PatrolController.wheel_command`` with the governor's rows at ``time``."""
        base = self._base_governor
        if base is not None and self.timed is not None:
            rows = tuple(m.geometry_row(self.time) for m in self.timed.motions)
            self.governor = governor_at(base, rows)
        return super().wheel_command(x, y, theta, wheels)


def governor_at(base: BrakingGovernor, rows: tuple[tuple[float, ...], ...]) -> BrakingGovernor:
    """``base`` with the obstacles' rows of one time."""
    return dataclasses.replace(base, obstacles=rows)
