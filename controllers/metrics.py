"""Run metrics (SPEC section 4), shared by the kinematic and the MuJoCo modes.

All lengths are path units (metres in MuJoCo scenes), times are the run's
time units (paper time units kinematically, seconds in MuJoCo).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from controllers.obstacles import Ellipse, min_w
from controllers.path_geometry import PathGeometry

REACH_TOLERANCE = 0.01
"""The path counts as reached when the distance to ``V`` first drops below this (path units)."""


@dataclass(frozen=True)
class Metrics:
    """The metrics record; ``to_json()`` gives the SPEC's keys plus a few extras.

    ``None`` marks what a mode cannot know (e.g. ``contact_steps`` kinematically).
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

    def to_json(self) -> dict[str, object]:
        """JSON-ready dict (floats rounded to 12 significant digits, NaN/inf -> null)."""
        return {key: _clean(value) for key, value in asdict(self).items()}

    def summary(self) -> str:
        """A human-readable multi-line summary."""
        lines = [f"scenario {self.scenario} ({self.mode}), {self.duration_s:g} s simulated"]
        if self.status != "ok":
            lines.append(f"  STOPPED: {self.status}: {self.message}")
        collision = "YES" if self.collided else "no"
        if self.collided and self.first_contact_s is not None:
            collision += f" (first at t = {self.first_contact_s:.4g})"
        lines.append(f"  collision:        {collision}")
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
                lines.append(f"  patrol speed:     {self.patrol_speed_mean:.4g} (mean, along g)")
        else:
            lines.append("  reached path:     no")
        if self.switches is not None:
            sliding = ""
            if self.sliding_entries is not None:
                sliding = (
                    f", sliding entered {self.sliding_entries}x / left {self.sliding_exits}x"
                    f" ({self.sliding_time_s:.3g} time units)"
                )
            lines.append(f"  switches:         {self.switches} transversal crossings{sliding}")
        x, y, theta = self.final_state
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
    return value


@dataclass(frozen=True)
class PathProgress:
    """Reaching and patrolling measures of a sampled run."""

    reached: bool
    time_to_path: float | None
    error_rms: float | None
    patrol_speed: float | None


def path_progress(
    t: np.ndarray,
    positions: np.ndarray,
    velocities: np.ndarray,
    geometry: PathGeometry,
    *,
    tolerance: float = REACH_TOLERANCE,
) -> PathProgress:
    """Time to path, RMS distance after reaching, mean patrol speed after reaching.

    Args:
      t: sample times ``(K,)`` (need not be uniform; means are time-weighted).
      positions: controlled point ``(K, 2)``.
      velocities: its velocity ``(K, 2)``.
      geometry: the path.
      tolerance: reaching distance.

    The patrol speed is the time average of ``v . g/|g|`` (positive when moving
    along ``g``, i.e. counterclockwise on the paper's circle).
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
    tangential = np.sum(velocities[after] * geometry.tangent(positions[after]), axis=1)
    patrol_speed = float(np.trapezoid(tangential, t[after])) / span
    return PathProgress(True, time_to_path, error_rms, patrol_speed)


def clearance(
    obstacles: Sequence[Ellipse], positions: np.ndarray
) -> tuple[float | None, float | None]:
    """``(min distance to any W_i, min_i w_i)`` over the samples (None without obstacles)."""
    if not obstacles:
        return None, None
    distances = np.min([o.distance(positions) for o in obstacles], axis=0)
    return float(distances.min()), float(min_w(obstacles, positions).min())
