"""A path through the robust rule's buffer: bypassed or refused, as the point model says.

The robust rule keeps the shield ``h = sum_i c_i / w_i <= 1`` (``docs/safety.md``). Its
edge is a level set of each ``w_i``, so round an elongated ellipse it lies farther than
``buffer`` from the tips (``(k - 1) a_i`` with ``k = 1 + buffer / b_i``): a path 6-12 cm
from a tip can cross it although it is clear of the obstacle by more than ``buffer``.
Safety does not depend on where the path runs (the filter keeps ``h <= 1`` whatever the
field asks), only liveness does: the robot leaves the path there and follows the edge
round, or, where the edge turns too sharply against the patrol direction, it stops on
it (the filter's equilibrium). Which one is a property of the closed loop, not of the
geometry alone, so the point model decides: the scenario's own kinematic run
(``controllers.sim.kinematic``, its work budget counted in field evaluations, so the
verdict is a function of the input) for the scenario's duration, at most
:data:`BYPASS_HORIZON_S`. Only a run that reaches the path and patrols it (verdict ok)
accepts the scenario, with a :class:`BufferBypassNote` (one ``patrolnav: note:`` line on
the command line) naming the point and the shield; any other verdict (stuck at the
edge, not patrolling, the path never reached because the whole path lies in the
buffer) refuses it with the point and the verdict.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np

from controllers.scenario.resolved import ResolvedScenario
from controllers.support.errors import InputError

BYPASS_HORIZON_S = 120.0
"""Longest point-model run (s, or the path's time units) that decides a bypass."""


class BufferBypassNote(UserWarning):
    """The path crosses the robust rule's buffer; the point model bypasses it (accepted)."""


@dataclasses.dataclass(frozen=True)
class BufferCrossing:
    """Where the path leaves the set the robust rule keeps.

    Attributes:
      point: the path sample of largest shield ``h`` (m).
      shield: ``h`` there (``> 1``).
      nearest: the nearest obstacles' names and distances (m) from ``point``, text.
      share: the fraction of the path's samples with ``h > 1``.
    """

    point: tuple[float, float]
    shield: float
    nearest: str
    share: float


def buffer_crossing(problem: ResolvedScenario, samples: np.ndarray) -> BufferCrossing | None:
    """The path's crossing of the robust rule's buffer, or ``None`` when it stays inside.

    ``samples``: the certified path samples, shape ``(K, 2)`` (m).
    """
    safety = problem.field.safety
    if safety is None or len(samples) == 0 or not problem.obstacles:
        return None
    w = np.array([obstacle.w(samples) for obstacle in problem.obstacles])  # (M, K)
    shield = np.sum(np.asarray(safety.weights)[:, None] / w, axis=0)
    worst = int(np.argmax(shield))
    if shield[worst] <= safety.level:
        return None
    distances = [float(o.distance(samples[worst : worst + 1])[0]) for o in problem.obstacles]
    order = np.argsort(distances)
    near = ", ".join(
        f"{problem.obstacles[k].name!r} {distances[k]:.3g} m" for k in order[:2] if k < len(order)
    )
    x, y = samples[worst]
    share = float(np.mean(shield > safety.level))
    return BufferCrossing((float(x), float(y)), float(shield[worst]), near, share)


def bypass_or_refuse(problem: ResolvedScenario, crossing: BufferCrossing, source: str) -> None:
    """Accept a crossing the point model gets round (a note), refuse any other.

    Raises:
      InputError: the point model's run is not ok; the message names the point of the
        crossing, the shield there and the verdict.
    """
    from controllers.sim.kinematic import kinematic_outcome_metrics
    from controllers.sim.outcome import outcome

    horizon = min(problem.scenario.duration_s, BYPASS_HORIZON_S)
    verdict = outcome(kinematic_outcome_metrics(problem, duration=horizon))
    x, y = crossing.point
    where = (
        f"the path at ({x:.4g}, {y:.4g}) lies inside the robust rule's safety buffer "
        f"(shield sum c_i/w_i = {crossing.shield:.4g} > 1 on {100 * crossing.share:.2g} % "
        f"of it; nearest: {crossing.nearest})"
    )
    if not verdict.ok:
        raise InputError(
            f"{source}: {where}, and the point model does not patrol it "
            f"({verdict.name}: {verdict.message}): lower [control] safety_buffer, or use "
            'rule = "rule14"'
        )
    warnings.warn(
        BufferBypassNote(
            f"{source}: {where}: the robot leaves the path there and follows the buffer's "
            f"edge round (the point model's run of {horizon:g} s: {verdict.name})"
        ),
        stacklevel=3,
    )
