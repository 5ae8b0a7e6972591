"""Run metrics (docs/paper.md, "Contracts"), shared by the kinematic and the MuJoCo modes.

All lengths are path units (metres in MuJoCo scenes), times are the run's
time units (paper time units kinematically, seconds in MuJoCo).
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np

from controllers.fields.switching_law import Out
from controllers.geometry.obstacles import Ellipse, min_w
from controllers.geometry.path import PathGeometry

if TYPE_CHECKING:
    from controllers.scenario.resolved import ResolvedScenario

REACH_TOLERANCE = 0.01
"""The path counts as reached when the distance to ``V`` first drops below this (path units)."""


@dataclass(frozen=True)
class Metrics:
    """The metrics record; ``to_dict()`` gives the documented keys (README, "Metrics").

    ``to_json_text()`` is that dict as the JSON text ``patrolnav run --json`` writes.

    ``None`` marks what a mode cannot know (e.g. ``contact_steps`` kinematically).
    ``entered_obstacle`` / ``first_entry_s`` / ``first_entry_obstacle``: whether, when
    and into which C-space ellipse ``W_i`` the controlled point first entered
    (``min_i w_i < 0``); ``patrol_speed_expected``: the mean speed the law asks for
    over the same window as ``patrol_speed_mean`` (``|u|`` capped as the controller
    caps it); :func:`controllers.sim.outcome.outcome` turns the record into a verdict.
    """

    scenario: str
    mode: str
    duration_s: float
    collided: bool
    first_contact_s: float | None
    contact_steps: int | None
    min_clearance_m: float | None
    reached_path: bool
    time_to_path_s: float | None
    path_error_rms_m: float | None
    patrol_speed_mean: float | None
    switches: int | None
    final_state: tuple[float, float, float]
    min_w: float | None = None
    model: str | None = None
    sliding_entries: int | None = None
    sliding_exits: int | None = None
    sliding_time_s: float | None = None
    status: str = "ok"
    message: str = ""
    entered_obstacle: bool | None = None
    first_entry_s: float | None = None
    first_entry_obstacle: str | None = None
    first_contact_geoms: tuple[str, str] | None = None
    patrol_speed_expected: float | None = None
    rule: str | None = None
    closest_approach: tuple[dict[str, object], ...] | None = None
    """Moving obstacles only: per moving ``W_i``, ``{"obstacle", "distance_m", "t_s"}``: the
    controlled point's closest approach and its time (the key is absent in static scenes)."""

    def to_dict(self) -> dict[str, object]:
        """JSON-ready dict (floats rounded to 12 significant digits, NaN/inf -> null)."""
        values = asdict(self)
        if values["closest_approach"] is None:
            del values["closest_approach"]  # a static scene's record is unchanged
        return {key: _clean(value) for key, value in values.items()}

    def to_json_text(self, *, indent: int | None = 2) -> str:
        """The JSON text of :meth:`to_dict` (what ``patrolnav run --json`` writes), no newline."""
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)

    def to_json(self) -> dict[str, object]:
        """Deprecated: the dict of :meth:`to_dict` (despite the name, not JSON text).

        Use :meth:`to_dict` for the dict and :meth:`to_json_text` for the text.
        """
        warnings.warn(
            "Metrics.to_json() returns a dict and is deprecated: use Metrics.to_dict() "
            "(the dict) or Metrics.to_json_text() (the JSON text)",
            DeprecationWarning,
            stacklevel=2,
        )
        return self.to_dict()

    def summary(self) -> str:
        """A human-readable multi-line summary."""
        lines = [f"scenario {self.scenario} ({self.mode}), {self.duration_s:g} s simulated"]
        if self.status != "ok":
            lines.append(f"  STOPPED: {self.status}: {self.message}")
        collision = "YES" if self.collided else "no"
        if self.collided and self.first_contact_s is not None:
            collision += f" (first at t = {self.first_contact_s:.4g})"
        lines.append(f"  collision:        {collision}")
        if self.entered_obstacle is not None and self.mode != "kinematic":
            entry = "no"
            if self.entered_obstacle:
                entry = f"YES ({self.first_entry_obstacle} at t = {self.first_entry_s:.4g})"
            lines.append(f"  entered a W_i:    {entry}")
        if self.contact_steps is not None:
            lines.append(f"  contact steps:    {self.contact_steps}")
        if self.min_clearance_m is not None:
            extra = f" (min w = {self.min_w:.4g})" if self.min_w is not None else ""
            lines.append(f"  min clearance:    {self.min_clearance_m:.4g} m{extra}")
        if self.reached_path:
            lines.append(f"  reached path:     yes, at t = {self.time_to_path_s:.4g}")
            if self.path_error_rms_m is not None:
                lines.append(f"  path error (rms): {self.path_error_rms_m:.3g} m")
            if self.patrol_speed_mean is not None:
                asked = ""
                if self.patrol_speed_expected is not None:
                    asked = f", law asks {self.patrol_speed_expected:.4g}"
                lines.append(
                    f"  patrol speed:     {self.patrol_speed_mean:.4g} (mean, along g{asked})"
                )
        else:
            lines.append("  reached path:     no")
        if self.switches is not None:
            sliding = ""
            if self.sliding_entries is not None:
                unit = "time units" if self.mode == "kinematic" else "s"
                sliding = (
                    f", sliding entered {self.sliding_entries}x / left {self.sliding_exits}x"
                    f" ({self.sliding_time_s:.3g} {unit})"
                )
            lines.append(f"  switches:         {self.switches} transversal crossings{sliding}")
        for approach in self.closest_approach or ():
            lines.append(
                f"  closest approach: {approach['distance_m']:.4g} m to moving "
                f"{approach['obstacle']} at t = {approach['t_s']:.4g}"
            )
        x, y, theta = self.final_state
        theta = math.remainder(theta, 2 * math.pi)  # shown in [-pi, pi]
        lines.append(f"  final state:      x = {x:.4f}, y = {y:.4f}, theta = {theta:.4f} rad")
        return "\n".join(lines)


def _clean(value: object) -> object:
    if isinstance(value, float):
        return (
            round(value, 11 - math.floor(math.log10(abs(value))))
            if (math.isfinite(value) and value != 0)
            else (value if math.isfinite(value) else None)
        )
    if isinstance(value, tuple | list):
        return [_clean(v) for v in value]
    if isinstance(value, dict):
        return {key: _clean(v) for key, v in value.items()}
    return value


@dataclass(frozen=True)
class PathProgress:
    """Reaching and patrolling measures of a sampled run."""

    reached: bool
    time_to_path: float | None
    error_rms: float | None
    patrol_speed: float | None
    patrol_from: int | None = None
    """Index of the first sample of the patrol window (after reaching and settling)."""


def path_progress(
    t: np.ndarray,
    positions: np.ndarray,
    velocities: np.ndarray,
    geometry: PathGeometry,
    *,
    tolerance: float = REACH_TOLERANCE,
    settle: float = 0.0,
) -> PathProgress:
    """Time to path, RMS distance after reaching, mean patrol speed after reaching.

    Args:
      t: sample times ``(K,)`` (need not be uniform; means are time-weighted).
      positions: controlled point ``(K, 2)``.
      velocities: its velocity ``(K, 2)``.
      geometry: the path.
      tolerance: reaching distance.
      settle: time after reaching that the patrol speed leaves out (the transient).

    The patrol speed is the time average of ``v . g/|g|`` (positive when moving
    along ``g``, i.e. counterclockwise on the paper's circle) from ``settle`` after
    reaching (or from reaching, when the run ends before).
    """
    distance = geometry.distance(positions)
    reached = np.flatnonzero(distance < tolerance)
    if len(reached) == 0:
        return PathProgress(False, None, None, None)
    first = int(reached[0])
    time_to_path = float(t[first])
    after = slice(first, None)
    if len(t[after]) < 2 or t[-1] - t[first] <= 0:
        return PathProgress(True, time_to_path, None, None)
    span = float(t[-1] - t[first])
    error_rms = math.sqrt(float(np.trapezoid(distance[after] ** 2, t[after])) / span)
    start = int(np.searchsorted(t, time_to_path + settle))
    if len(t) - start < 2 or t[-1] - t[min(start, len(t) - 1)] <= 0:
        start = first
    window = slice(start, None)
    tangential = np.sum(velocities[window] * geometry.tangent(positions[window]), axis=1)
    patrol_speed = float(np.trapezoid(tangential, t[window])) / float(t[-1] - t[start])
    return PathProgress(True, time_to_path, error_rms, patrol_speed, start)


def clearance(
    obstacles: Sequence[Ellipse], positions: np.ndarray
) -> tuple[float | None, float | None]:
    """``(min distance to any W_i, min_i w_i)`` over the samples (None without obstacles)."""
    if not obstacles:
        return None, None
    distances = np.min([o.distance(positions) for o in obstacles], axis=0)
    return float(distances.min()), float(min_w(obstacles, positions).min())


SETTLE_TIME = 1.0
"""Time after reaching the path that the patrol speed leaves out (s, or time units)."""


def reach_tolerance(footprint_radius: float | None) -> float:
    """The reaching distance: ``REACH_TOLERANCE``, or a quarter of the robot's footprint radius.

    A physical robot settles onto the path within a few centimetres (its
    acceleration limits round the approach), so for MuJoCo runs "reached" means
    closer than ``max(REACH_TOLERANCE, R / 4)`` (3 cm for the default robot).
    """
    if footprint_radius is None:
        return REACH_TOLERANCE
    return max(REACH_TOLERANCE, 0.25 * footprint_radius)


def obstacle_entry(
    obstacles: Sequence[Ellipse],
    t: np.ndarray,
    positions: np.ndarray,
    values: np.ndarray | None = None,
) -> tuple[bool, float | None, str | None]:
    """``(entered, first time, obstacle name)``: the first sample with some ``w_i < 0``.

    ``values``: the ``w_i`` at the positions, ``(M, K)``, when already computed.
    """
    if not obstacles:
        return False, None, None
    if values is None:
        values = np.array([o.w(positions) for o in obstacles])  # (M, K)
    inside = np.flatnonzero(values.min(axis=0) < 0)
    if len(inside) == 0:
        return False, None, None
    first = int(inside[0])
    which = int(np.argmin(values[:, first]))
    return True, float(t[first]), obstacles[which].name


def expected_patrol_speed(field_values: np.ndarray, cap: float | None) -> float | None:
    """Mean ``|F0 + K|`` (capped at ``cap``) of field values ``(N, >= 4)``: the speed asked."""
    if len(field_values) == 0:
        return None
    speed = np.hypot(
        field_values[:, Out.F0X] + field_values[:, Out.KX],
        field_values[:, Out.F0Y] + field_values[:, Out.KY],
    )
    if cap is not None:
        speed = np.minimum(speed, cap)
    finite = speed[np.isfinite(speed)]
    return float(finite.mean()) if len(finite) else None


def failed_run_metrics(
    problem: ResolvedScenario,
    status: str,
    message: str,
    *,
    mode: str = "kinematic",
    model: str | None = None,
) -> Metrics:
    """The record of a run that did not get going: the start pose, ``status`` and why.

    For a kinematic run the integrator could not finish (``unstable``) and for a
    MuJoCo start that cannot be simulated (``invalid_start``).
    """
    scenario = problem.scenario
    mujoco = mode == "mujoco"
    return Metrics(
        scenario=scenario.name,
        mode=mode,
        duration_s=0.0,
        collided=False,
        first_contact_s=None,
        contact_steps=0 if mujoco else None,
        min_clearance_m=None,
        reached_path=False,
        time_to_path_s=None,
        path_error_rms_m=None,
        patrol_speed_mean=None,
        switches=0 if mujoco else None,
        final_state=(*problem.start_point, problem.start_heading if mujoco else 0.0),
        model=model,
        status=status,
        message=message,
        rule=problem.field.rule,
    )
