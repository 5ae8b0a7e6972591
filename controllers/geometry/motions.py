"""How an obstacle moves: the centre ``c(t)`` and the turn ``theta(t)`` of a rigid motion.

The four motions of a scenario's ``motion`` table (``docs/validation.md``, "Moving
obstacles"):

* ``linear``: ``c(t) = c0 + v t`` (constant velocity, for ever);
* ``circle``: ``c(t) = z + r (cos phi(t), sin phi(t))``, ``phi(t) = phase + 2 pi t / P``
  (``P > 0`` counter-clockwise, ``P < 0`` clockwise);
* ``polyline``: the centre runs round the closed polyline through the waypoints (the
  last back to the first) at constant speed, from the first waypoint;
* ``rotation``: ``c(t) = c0`` and ``theta(t) = omega t`` (positive: counter-clockwise).

Only ``rotation`` turns the ellipse; the others translate it (its orientation stays the
one at ``t = 0``). Each motion gives ``(c, theta)``, ``(c', theta')`` and the bounds the
safety argument uses: the largest translation speed ``|c'|``, the largest acceleration
``|c''|`` (0 for a linear or rotating obstacle, ``r (2 pi / P)^2`` on a circle; a
polyline's corners turn the velocity at once, which the bound reports as ``inf``) and
``|theta'|``. Units: m, s, rad.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from controllers.support.errors import InputError

KINDS = ("linear", "circle", "polyline", "rotation")
"""The motions a scenario can give an obstacle."""


@dataclass(frozen=True)
class Motion:
    """A rigid motion of an obstacle's centre and orientation (see the module docstring).

    Attributes:
      kind: one of :data:`KINDS`.
      origin: ``c(0)`` for ``linear`` and ``rotation`` (the obstacle's own centre).
      velocity: ``linear``: ``v`` (m/s).
      center, radius, period, phase: ``circle``: ``z`` (m), ``r`` (m), ``P`` (s, signed),
        the start angle (rad).
      waypoints, speed: ``polyline``: the corners (m) and the speed (m/s, > 0).
      rate: ``rotation``: ``omega`` (rad/s).
    """

    kind: str
    origin: tuple[float, float] = (0.0, 0.0)
    velocity: tuple[float, float] = (0.0, 0.0)
    center: tuple[float, float] = (0.0, 0.0)
    radius: float = 0.0
    period: float = 1.0
    phase: float = 0.0
    waypoints: tuple[tuple[float, float], ...] = ()
    speed: float = 0.0
    rate: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise InputError(f"motion.kind: expected one of {', '.join(KINDS)}, got {self.kind!r}")
        if self.kind == "circle":
            if not self.radius > 0:
                raise InputError(f"motion.radius: must be > 0, got {self.radius}")
            if self.period == 0:
                raise InputError("motion.period_s: must be nonzero (its sign is the direction)")
        if self.kind == "polyline":
            if len(self.waypoints) < 2:
                raise InputError("motion.waypoints: a closed polyline needs at least 2 points")
            if not self.speed > 0:
                raise InputError(f"motion.speed: must be > 0, got {self.speed}")
            if self.perimeter == 0:
                raise InputError("motion.waypoints: the polyline has zero length")
            for k in range(len(self.waypoints)):
                if self._leg(k)[2] == 0:
                    raise InputError(
                        f"motion.waypoints[{(k + 1) % len(self.waypoints)}]: repeats the "
                        "previous waypoint"
                    )

    # -- the polyline's legs ------------------------------------------------------------

    def _leg(self, k: int) -> tuple[tuple[float, float], tuple[float, float], float]:
        a = self.waypoints[k]
        b = self.waypoints[(k + 1) % len(self.waypoints)]
        return a, b, math.hypot(b[0] - a[0], b[1] - a[1])

    @property
    def perimeter(self) -> float:
        """The closed polyline's length (m; 0 for the other kinds)."""
        return sum(self._leg(k)[2] for k in range(len(self.waypoints)))

    def _on_polyline(self, t: float) -> tuple[float, float, float, float]:
        s = math.fmod(self.speed * t, self.perimeter)
        if s < 0:
            s += self.perimeter
        for k in range(len(self.waypoints)):
            a, b, length = self._leg(k)
            if s <= length or k == len(self.waypoints) - 1:
                u = min(1.0, s / length)
                ux, uy = (b[0] - a[0]) / length, (b[1] - a[1]) / length
                return a[0] + u * (b[0] - a[0]), a[1] + u * (b[1] - a[1]), ux, uy
            s -= length
        raise AssertionError("unreachable")  # pragma: no cover

    # -- the motion ---------------------------------------------------------------------

    @property
    def angular_frequency(self) -> float:
        """``circle``: ``2 pi / P`` (rad/s, signed)."""
        return 2.0 * math.pi / self.period

    def center_at(self, t: float) -> tuple[float, float]:
        """``c(t)`` (m)."""
        if self.kind == "linear":
            return self.origin[0] + self.velocity[0] * t, self.origin[1] + self.velocity[1] * t
        if self.kind == "circle":
            angle = self.phase + self.angular_frequency * t
            return (
                self.center[0] + self.radius * math.cos(angle),
                self.center[1] + self.radius * math.sin(angle),
            )
        if self.kind == "polyline":
            x, y, _, _ = self._on_polyline(t)
            return x, y
        return self.origin

    def centers(self, times: np.ndarray) -> np.ndarray:
        """``c(t_k)`` at times ``(K,)`` -> ``(K, 2)`` (m): :meth:`center_at` on arrays."""
        t = np.asarray(times, float)
        if self.kind == "linear":
            x, y = self.origin[0] + self.velocity[0] * t, self.origin[1] + self.velocity[1] * t
        elif self.kind == "circle":
            angle = self.phase + self.angular_frequency * t
            x = self.center[0] + self.radius * np.cos(angle)
            y = self.center[1] + self.radius * np.sin(angle)
        elif self.kind == "polyline":
            x, y = self._along_polyline(t)
        else:
            x, y = np.full(t.shape, self.origin[0]), np.full(t.shape, self.origin[1])
        return np.stack([x, y], axis=-1)

    def _along_polyline(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`_on_polyline`'s point at each time (the same steps, on arrays)."""
        perimeter = self.perimeter
        s = np.fmod(self.speed * t, perimeter)
        s = np.where(s < 0, s + perimeter, s)
        x, y = np.zeros(t.shape), np.zeros(t.shape)
        placed = np.zeros(t.shape, bool)
        for k in range(len(self.waypoints)):
            a, b, length = self._leg(k)
            here = ~placed & ((s <= length) | (k == len(self.waypoints) - 1))
            u = np.minimum(1.0, s[here] / length)
            x[here] = a[0] + u * (b[0] - a[0])
            y[here] = a[1] + u * (b[1] - a[1])
            placed |= here
            s = np.where(placed, s, s - length)
        return x, y

    def turns(self, times: np.ndarray) -> np.ndarray:
        """``theta(t_k)`` -> ``(K,)`` (rad): :meth:`turn_at` on arrays."""
        t = np.asarray(times, float)
        return self.rate * t if self.kind == "rotation" else np.zeros(t.shape)

    def turn_at(self, t: float) -> float:
        """``theta(t)`` (rad): the turn of the ellipse since ``t = 0``."""
        return self.rate * t if self.kind == "rotation" else 0.0

    def rates(self, t: float) -> tuple[float, float, float]:
        """``(c'_x, c'_y, theta')`` at ``t`` (m/s, rad/s; a polyline's corner: the next leg's)."""
        if self.kind == "linear":
            return self.velocity[0], self.velocity[1], 0.0
        if self.kind == "circle":
            angle = self.phase + self.angular_frequency * t
            rate = self.radius * self.angular_frequency
            return -rate * math.sin(angle), rate * math.cos(angle), 0.0
        if self.kind == "polyline":
            _, _, ux, uy = self._on_polyline(t)
            return self.speed * ux, self.speed * uy, 0.0
        return 0.0, 0.0, self.rate

    @property
    def max_speed(self) -> float:
        """The largest ``|c'|`` (m/s)."""
        if self.kind == "linear":
            return math.hypot(*self.velocity)
        if self.kind == "circle":
            return self.radius * abs(self.angular_frequency)
        if self.kind == "polyline":
            return self.speed
        return 0.0

    @property
    def max_turn_rate(self) -> float:
        """The largest ``|theta'|`` (rad/s)."""
        return abs(self.rate) if self.kind == "rotation" else 0.0


MOTION_KEYS: dict[str, tuple[str, ...]] = {
    "linear": ("velocity",),
    "circle": ("center", "radius", "period_s"),
    "polyline": ("waypoints", "speed"),
    "rotation": ("rate_deg_s",),
}
"""The keys each motion ``kind`` needs (the tagged forms of a scenario's ``motion``)."""

MOTION_OPTIONAL_KEYS: dict[str, tuple[str, ...]] = {"circle": ("phase_deg",)}
"""The keys a kind may add (``phase_deg``: 0 when not given)."""


def motion_from(
    kind: str,
    origin: Sequence[float] | None,
    *,
    velocity: Sequence[float] | None = None,
    center: Sequence[float] | None = None,
    radius: float | None = None,
    period_s: float | None = None,
    phase_deg: float | None = None,
    waypoints: Sequence[Sequence[float]] | None = None,
    speed: float | None = None,
    rate_deg_s: float | None = None,
) -> Motion:
    """The :class:`Motion` of a scenario's ``motion`` table (degrees in, radians out).

    Raises:
      InputError: a key the kind needs is missing (naming it), or a value is out of range.
    """
    needed = MOTION_KEYS
    if kind not in needed:
        raise InputError(f"motion.kind: expected one of {', '.join(KINDS)}, got {kind!r}")
    given = {
        "velocity": velocity,
        "center": center,
        "radius": radius,
        "period_s": period_s,
        "phase_deg": phase_deg,
        "waypoints": waypoints,
        "speed": speed,
        "rate_deg_s": rate_deg_s,
    }
    for key in needed[kind]:
        if given[key] is None:
            raise InputError(f"motion.{key}: missing key (a {kind!r} motion needs it)")
    allowed = {*needed[kind], *MOTION_OPTIONAL_KEYS.get(kind, ())}
    for key, value in given.items():
        if value is not None and key not in allowed:
            raise InputError(f"motion.{key}: not a key of a {kind!r} motion")
    start = (0.0, 0.0) if origin is None else (float(origin[0]), float(origin[1]))
    if kind == "linear":
        assert velocity is not None
        return Motion(kind, origin=start, velocity=(float(velocity[0]), float(velocity[1])))
    if kind == "circle":
        assert center is not None and radius is not None and period_s is not None
        return Motion(
            kind,
            center=(float(center[0]), float(center[1])),
            radius=float(radius),
            period=float(period_s),
            phase=math.radians(phase_deg or 0.0),
        )
    if kind == "polyline":
        assert waypoints is not None and speed is not None
        points = tuple((float(p[0]), float(p[1])) for p in waypoints)
        return Motion(kind, waypoints=points, speed=float(speed))
    assert rate_deg_s is not None
    return Motion(kind, origin=start, rate=math.radians(rate_deg_s))
