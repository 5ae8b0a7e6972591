"""A fleet run's verdicts: each robot's, the pairs that touched, the spacing and the formation.

Each robot gets the single-robot metrics record
(:func:`~patrolnav_mj.mujoco.rollout_metrics.rollout_metrics`) of its own log, with as
contacts the pairs it was in (an obstacle or another robot: a robot-robot contact is a
collision of both) and as status ``stuck`` when its controlled point moved less than
``STUCK_DISTANCE`` over :data:`WAIT_TIME_S` (the single robot's test, on its log, with a
longer window: a robot of a fleet may wait for others to pass; the message names the
nearest other robot then, the pair of a deadlock). The fleet's own figures:

* ``min_pair_gap_m``: the least ``|c_j - c_k| - R_j - R_k`` over the run (``c``: the axle
  centres, ``R``: the footprint radii; every body point lies within ``R`` of ``c``, so it
  is a lower bound of the bodies' gap), with the pair and the time (kinematic: the least
  ``|P_j - P_k| - rho_jk``, the C-space gap);
* ``spacing_error``: the largest spacing error (:func:`controllers.fleet.phase.spacing_error`)
  over the last :data:`TAIL_SHARE` of the run, and ``time_to_formation_s``: the first time
  after which it stays below ``tolerance`` (``None``: never);
* ``outcome``: ``ok`` only when every robot's is; else the first failure of the exit table
  among the robots, naming the robot (and the pair of a robot-robot contact).

Units: m, s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from controllers.fleet.members import Fleet, FleetMember
from controllers.fleet.phase import spacing_error
from controllers.robots.c_layout import LOG_HEADING, LOG_POSITION, LOG_SIGMA
from controllers.sim.metrics import (
    Metrics,
)
from controllers.sim.outcome import EXIT_TABLE, Outcome, outcome
from patrolnav_mj.fleets.rollout import FleetLog
from patrolnav_mj.fleets.scene import FleetScene
from patrolnav_mj.mujoco.rollout_metrics import rollout_metrics
from patrolnav_mj.mujoco.run_checks import STUCK_DISTANCE

MUJOCO_TOLERANCE = 0.05
"""The spacing error (a share of ``L / N``) a MuJoCo fleet's formation must stay below."""

KINEMATIC_TOLERANCE = 0.01
"""The same for the kinematic model."""

WAIT_TIME_S = 10.0
"""A robot of a fleet is stuck once its point moved less than ``STUCK_DISTANCE`` over this
long (s): a lone robot's 3 s (``STUCK_TIME_S``) called 20 robots that waited for each
other while they spread out "stuck" though they all formed up (measured)."""

TAIL_SHARE = 0.1
"""The share of the run (at its end) over which ``spacing_error`` is the largest."""


@dataclass(frozen=True)
class PairContact:
    """Two robots that touched: when (s), which robots, which geoms, MuJoCo's ``dist`` (m)."""

    t: float
    robots: tuple[str, str]
    geoms: tuple[str, str]
    dist: float


@dataclass(frozen=True)
class FleetResult:
    """A finished fleet run (module docstring).

    Attributes:
      names: the robots ``(N,)``; t: ``(K,)`` s; positions: ``(K, N, 2)`` the controlled
        points; headings: ``(K, N)`` rad; factors: ``(K, N)``.
      robots: each robot's metrics record.
      pair_contacts: every robot-robot contact pair, in time order.
      min_pair_gap_m, min_pair, min_pair_t: the least bodies' gap bound, its pair, its time.
      spacing_error, time_to_formation_s, tolerance: the formation (``None``: no shared loop).
    """

    names: tuple[str, ...]
    t: np.ndarray
    positions: np.ndarray
    headings: np.ndarray
    factors: np.ndarray
    robots: tuple[Metrics, ...]
    pair_contacts: tuple[PairContact, ...]
    min_pair_gap_m: float | None
    min_pair: tuple[str, str] | None
    min_pair_t: float | None
    spacing_error: float | None
    time_to_formation_s: float | None
    tolerance: float
    status: str = "ok"
    message: str = ""

    @property
    def outcomes(self) -> tuple[Outcome, ...]:
        """Each robot's verdict."""
        return tuple(outcome(m) for m in self.robots)

    @property
    def outcome(self) -> Outcome:
        """The fleet's verdict: ``ok`` when every robot's is, else the first failure (named)."""
        order = {name: rank for rank, (_, name, _) in enumerate(EXIT_TABLE)}
        failures = [(order.get(o.name, len(order)), j, o) for j, o in enumerate(self.outcomes)]
        failures = [f for f in failures if not f[2].ok]
        if not failures:
            return Outcome("ok", 0, "")
        _, j, worst = min(failures)
        return replace(worst, message=f"{self.names[j]}: {worst.message}")

    def to_dict(self) -> dict[str, Any]:
        """The JSON record (``patrolnav run --json`` of a fleet)."""
        verdict = self.outcome
        return {
            "fleet": True,
            "status": self.status,
            "status_message": self.message,
            "outcome": verdict.name,
            "exit_status": verdict.exit_status,
            "message": verdict.message,
            "robots": {
                name: {**m.to_dict(), "outcome": o.name, "outcome_message": o.message}
                for name, m, o in zip(self.names, self.robots, self.outcomes, strict=True)
            },
            "pair_contacts": [
                {"t": c.t, "robots": list(c.robots), "geoms": list(c.geoms), "dist": c.dist}
                for c in self.pair_contacts
            ],
            "min_pair_gap_m": self.min_pair_gap_m,
            "min_pair": list(self.min_pair) if self.min_pair else None,
            "min_pair_t": self.min_pair_t,
            "spacing_error": self.spacing_error,
            "time_to_formation_s": self.time_to_formation_s,
            "spacing_tolerance": self.tolerance,
        }


def axle_centres(fleet: Fleet, positions: np.ndarray, headings: np.ndarray) -> np.ndarray:
    """``(K, N, 2)``: each robot's axle centre ``c = P - l (cos theta, sin theta)``."""
    offsets = np.array([m.problem.scenario.robot.offset for m in fleet.members])
    return positions - offsets[None, :, None] * np.stack([np.cos(headings), np.sin(headings)], -1)


def spaced_speed(metrics: Metrics, t: np.ndarray, factors: np.ndarray) -> float | None:
    """The patrol speed the fleet's law asks of a robot: the lone law's times its mean factor.

    The spacing term scales the patrol speed (a robot ahead of its slot slows down to let
    the formation form); the verdict's "not patrolling" compares the robot with what it
    was asked, so the single robot's expected speed is scaled by the mean of the robot's
    factors over its patrol (from the time it reached the path on).
    """
    asked = metrics.patrol_speed_expected
    if asked is None or metrics.time_to_path_s is None or len(t) == 0:
        return asked
    window = factors[t >= metrics.time_to_path_s]
    return asked * float(window.mean()) if len(window) else asked


def obstacle_clearance(member: FleetMember, centres: np.ndarray) -> float | None:
    """A lower bound (m) of the robot's least gap to the physical obstacles over the run.

    ``min_k dist(c_k, O_i) - R``: the chassis lies within ``R`` of its axle centre ``c``
    (``centres``: ``(K, 2)``); ``None`` without obstacles. A single robot's rollout
    measures the exact gap (``mj_geomDistance``); a fleet's reports this bound.
    """
    shapes = member.problem.physical_obstacles
    if not shapes or len(centres) == 0:
        return None
    radius = member.problem.scenario.robot.footprint_radius
    return float(min(np.min(shape.distance(centres)) for shape in shapes) - radius)


def closest_pair(
    fleet: Fleet, t: np.ndarray, positions: np.ndarray, headings: np.ndarray
) -> tuple[float | None, tuple[str, str] | None, float | None]:
    """The least bodies' gap bound ``|c_j - c_k| - R_j - R_k`` (m), its pair and its time."""
    if fleet.size < 2 or len(t) == 0:
        return None, None, None
    centres = axle_centres(fleet, positions, headings)
    radii = np.array([m.problem.scenario.robot.footprint_radius for m in fleet.members])
    best, pair, when = math.inf, None, None
    for j in range(fleet.size):
        for k in range(j + 1, fleet.size):
            gap = np.hypot(*(centres[:, j] - centres[:, k]).T) - radii[j] - radii[k]
            index = int(np.argmin(gap))
            if gap[index] < best:
                best, pair, when = (
                    float(gap[index]),
                    (fleet.names[j], fleet.names[k]),
                    float(t[index]),
                )
    return best, pair, when


def formation(
    fleet: Fleet, positions: np.ndarray, t: np.ndarray, tolerance: float
) -> tuple[float | None, float | None]:
    """``(spacing_error, time_to_formation_s)`` of the shared loop (``(None, None)``: none)."""
    loop = fleet.loop
    if loop is None or len(t) == 0:
        return None, None
    shared = fleet.shared
    every = max(1, len(t) // 400)
    rows = range(0, len(t), every)
    errors = np.array([spacing_error(loop.phase(positions[k][shared]), loop.length) for k in rows])
    times = t[::every][: len(errors)]
    tail = times >= t[-1] * (1.0 - TAIL_SHARE)
    final = float(errors[tail].max()) if tail.any() else float(errors[-1])
    above = np.flatnonzero(errors >= tolerance)
    if len(above) == 0:
        return final, float(times[0])
    if above[-1] == len(errors) - 1:
        return final, None
    return final, float(times[above[-1] + 1])


def stuck_status(
    fleet: Fleet, j: int, t: np.ndarray, positions: np.ndarray, period: float
) -> tuple[str, str]:
    """``("stuck", why)`` at the first window robot ``j`` stayed put in, else ``("ok", "")``.

    A window of :data:`WAIT_TIME_S` from every whole second on: stuck when the point never
    got ``STUCK_DISTANCE`` away from where the window began (its greatest distance from
    there, not where it ends: a robot that runs round a loop in about that time ends where
    it began; measured, a 7.6 m loop at 0.79 m/s).
    """
    window = max(1, round(WAIT_TIME_S / period))
    if len(t) <= window:
        return "ok", ""
    every = max(1, round(1.0 / period))
    points = positions[:, j]
    for start in range(0, len(t) - window, every):
        span = points[start : start + window + 1]
        farthest = float(np.max(np.hypot(*(span - points[start]).T)))
        if farthest >= STUCK_DISTANCE:
            continue
        k = start + window
        here = points[k]
        near = ""
        if fleet.size > 1:
            distances = [
                (math.hypot(*(positions[k, i] - here)), fleet.names[i])
                for i in range(fleet.size)
                if i != j
            ]
            distance, name = min(distances)
            near = f"; nearest robot {name} at {distance:.3g} m (the pair {fleet.names[j]}-{name})"
        return "stuck", (
            f"t = {t[k]:.3f} s: the controlled point stayed within {farthest:.3g} m for "
            f"{WAIT_TIME_S:g} s (at {here[0]:.3f}, {here[1]:.3f}){near}"
        )
    return "ok", ""


def fleet_result(fleet: Fleet, log: FleetLog, scene: FleetScene) -> FleetResult:
    """The verdicts of a logged fleet rollout (module docstring)."""
    import mujoco

    model = scene.model
    t = log.t
    positions = log.log[:, :, LOG_POSITION]
    headings = log.log[:, :, LOG_HEADING]
    owners = scene.owners()

    def geom_name(geom: int) -> str:
        return mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, geom) or str(geom)

    touched: list[list[tuple[float, str, str, float]]] = [[] for _ in range(fleet.size)]
    pair_contacts = []
    for step, g1, g2, dist in log.pairs:
        a, b = int(owners[int(g1)]), int(owners[int(g2)])
        when = float(step) * log.timestep
        names = geom_name(int(g1)), geom_name(int(g2))
        for owner in (a, b):
            if owner >= 0:
                touched[owner].append((when, *names, float(dist)))
        if a >= 0 and b >= 0:
            pair_contacts.append(
                PairContact(when, (fleet.names[a], fleet.names[b]), names, float(dist))
            )
    robots = []
    for j, member in enumerate(fleet.members):
        status, message = log.status, log.message
        if status == "ok":
            status, message = stuck_status(fleet, j, t, positions, log.period)
        contacts = touched[j]
        steps = len({round(c[0] / log.timestep) for c in contacts})
        robots.append(
            rollout_metrics(
                member.problem,
                t,
                positions[:, j],
                headings[:, j],
                log.log[:, j, LOG_SIGMA],
                contacts,
                steps,
                None,
                status,
                message,
            )
        )
    centres = axle_centres(fleet, positions, headings)
    robots = [
        replace(
            metrics,
            min_clearance_m=obstacle_clearance(member, centres[:, j]),
            patrol_speed_expected=spaced_speed(metrics, t, log.factors[:, j]),
        )
        for j, (member, metrics) in enumerate(zip(fleet.members, robots, strict=True))
    ]
    gap, pair, closest_t = closest_pair(fleet, t, positions, headings)
    error, formed = formation(fleet, positions, t, MUJOCO_TOLERANCE)
    return FleetResult(
        fleet.names, t, positions, headings, log.factors, tuple(robots), tuple(pair_contacts),
        gap, pair, closest_t, error, formed, MUJOCO_TOLERANCE, log.status, log.message,
    )  # fmt: skip


def assert_fleet_safe(result: FleetResult, *, require_path: bool = True) -> None:
    """Fail (``AssertionError``) unless every robot was safe (:func:`patrolnav_mj.api.assert_safe`).

    The message names each robot that failed and why, the first robot-robot contact (the
    pair, the time, the geoms) and the least gap between two robots.
    """
    lenient = {"path not reached", "not patrolling"}
    failed = [
        (name, o)
        for name, o in zip(result.names, result.outcomes, strict=True)
        if not (o.ok or (not require_path and o.name in lenient))
    ]
    if not failed:
        return
    lines = [f"fleet of {len(result.names)} robots is not safe:"]
    lines += [f"  {name}: {o.message}" for name, o in failed]
    if result.pair_contacts:
        first = result.pair_contacts[0]
        lines.append(
            f"  first robot-robot contact: {first.robots[0]} - {first.robots[1]} at "
            f"t = {first.t:.4g} s ({first.geoms[0]} - {first.geoms[1]}, "
            f"{len(result.pair_contacts)} contacts)"
        )
    if result.min_pair_gap_m is not None and result.min_pair is not None:
        lines.append(
            f"  least gap between robots: {result.min_pair_gap_m:.4g} m "
            f"({result.min_pair[0]} - {result.min_pair[1]} at t = {result.min_pair_t:.4g} s)"
        )
    raise AssertionError("\n".join(lines))
