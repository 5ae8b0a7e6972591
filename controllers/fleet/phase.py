"""Where a robot is along a shared path: its phase (arc length, m) and its slot.

A fleet on one path spreads out at equal spacing ``L / N`` of arc length and keeps it
(``docs/fleet.md``). The phase of a point is the arc length, from a fixed point of the
loop and in the patrol direction, of the loop's point that belongs to it:

* a star-shaped path ``|x - c| = r(theta)`` (waypoints, ``radius_fourier``): the loop's
  point on the same ray from ``c`` (the radial map of Proposition 1: the angle of the
  point about the centre), the arc length interpolated in the angle between
  :data:`SAMPLES` samples at equal angles;
* a polynomial path: the nearest point of the loop traced from a certified sample
  along ``g`` (:func:`traced_loop`: steps of ``g / |g|`` projected back onto ``p = 0``
  by Newton's method, until the loop closes), with the arc length of its projection
  on the nearest segment.

The loop is oriented along the patrol direction (``g`` for a positive patrol speed), so
phases grow as the robots patrol. Units: m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.algebra.star_paths import FourierRadius
from controllers.geometry.path import PathGeometry
from controllers.support.errors import InputError

SAMPLES = 2048
"""Samples of the loop the phase is interpolated on."""

TRACE_STEPS = 20000
"""Most steps of :func:`traced_loop` (a work budget: a loop that does not close within
it is refused)."""

G = "the path's g at points (N, 2) -> (N, 2)"


@dataclass(frozen=True)
class LoopTable:
    """A closed loop sampled in the patrol direction, with its arc length.

    Attributes:
      points: ``(K, 2)`` the loop's samples in the patrol direction (the first not repeated).
      arc: ``(K,)`` the arc length (m) from ``points[0]`` to each sample along the loop.
      length: the loop's length ``L`` (m).
      curve: the star-shaped curve (``None``: a polynomial path, nearest-point phases).
      reversed: a star path's samples run against the angle (the patrol is clockwise).
    """

    points: np.ndarray
    arc: np.ndarray
    length: float
    curve: FourierRadius | None = None
    reversed: bool = False

    def phase(self, points: np.typing.ArrayLike) -> np.ndarray:
        """The phases (m, in ``[0, L)``) of points ``(N, 2)`` -> ``(N,)`` (:meth:`phase_of`)."""
        points = np.atleast_2d(np.asarray(points, float))
        return np.array([self.phase_of(float(x), float(y)) for x, y in points])

    def phase_of(self, x: float, y: float) -> float:
        """The phase (m, in ``[0, L)``) of the point ``(x, y)``.

        Scalar arithmetic in a fixed order: ``csrc/fleet_chain.c`` computes the same
        numbers bit for bit (star: the angle's share of the samples, the arc interpolated;
        polynomial: the nearest sample, then the nearer of its two segments).
        """
        length = self.length
        arc = self.arc
        count = len(self.points)
        if self.curve is not None:
            cx, cy = self.curve.center
            angle = math.atan2(y - cy, x - cx)
            turn = positive_mod(angle, TWO_PI) / TWO_PI * count
            if self.reversed:
                turn = positive_mod(count - turn, float(count))
            index = min(math.floor(turn), count - 1)
            share = turn - index
            after = arc[index + 1] if index + 1 < count else length
            return positive_mod(
                float(arc[index]) + share * (float(after) - float(arc[index])), length
            )
        points = self.points
        dx = points[:, 0] - x
        dy = points[:, 1] - y
        nearest = int(np.argmin(dx * dx + dy * dy))
        best = math.inf
        phase = 0.0
        for first in ((nearest - 1) % count, nearest):
            second = (first + 1) % count
            ax, ay = float(points[first, 0]), float(points[first, 1])
            lx, ly = float(points[second, 0]) - ax, float(points[second, 1]) - ay
            leg2 = lx * lx + ly * ly
            share = ((x - ax) * lx + (y - ay) * ly) / leg2 if leg2 > 0 else 0.0
            share = min(1.0, max(0.0, share))
            mx, my = x - (ax + share * lx), y - (ay + share * ly)
            miss = mx * mx + my * my
            if miss < best:
                best = miss
                phase = float(arc[first]) + share * math.sqrt(leg2)
        return positive_mod(phase, length)


TWO_PI = 2.0 * math.pi


def positive_mod(value: float, period: float) -> float:
    """``value`` modulo ``period`` in ``[0, period)`` (``fmod``, then one correction, as the C)."""
    out = math.fmod(value, period)
    if out < 0:
        out += period
    if out >= period:
        out = 0.0
    return out


def _arc(points: np.ndarray) -> tuple[np.ndarray, float]:
    legs = np.hypot(*(np.roll(points, -1, axis=0) - points).T)
    return np.concatenate([[0.0], np.cumsum(legs[:-1])]), float(legs.sum())


def star_loop(curve: FourierRadius, g: object, count: int = SAMPLES) -> LoopTable:
    """The loop of a star-shaped path, oriented by ``g`` (a callable, :data:`G`)."""
    points = curve.samples(count)
    reversed_ = _against(points, g)
    if reversed_:
        points = np.concatenate([points[:1], points[1:][::-1]])
    arc, length = _arc(points)
    return LoopTable(points, arc, length, curve, reversed_)


def _against(points: np.ndarray, g: object) -> bool:
    """Whether ``g`` points against the order of ``points`` (most samples say so)."""
    ahead = np.roll(points, -1, axis=0) - points
    along = np.sum(np.asarray(g(points)) * ahead, axis=1)  # type: ignore[operator]
    return bool(np.sum(along < 0) > np.sum(along > 0))


def traced_loop(
    geometry: PathGeometry,
    g: object,
    start: tuple[float, float],
    step: float,
    *,
    steps: int = TRACE_STEPS,
) -> LoopTable:
    """The loop of ``p = 0`` through the projection of ``start``, traced along ``g``.

    Each step moves ``step`` (m) along ``g / |g|`` (the midpoint rule) and projects back
    onto ``p = 0``; the loop closes when the point comes back within ``step`` of where it
    started after going at least ``4 step`` away. ``steps``: the budget.

    Raises:
      InputError: ``g`` vanishes on the way, or the loop does not close within the budget.
    """
    here = geometry.project(np.array([start]))[0]
    if not np.all(np.isfinite(here)):
        raise InputError("fleet: the shared path's loop cannot be found (grad p = 0 there)")
    first = here.copy()
    points = [here]
    far = False

    def unit(point: np.ndarray) -> np.ndarray:
        value = np.asarray(g(point[None, :]))[0]  # type: ignore[operator]
        norm = math.hypot(float(value[0]), float(value[1]))
        if not norm > 0:
            raise InputError(f"fleet: g vanishes on the shared path at {tuple(point.round(3))}")
        return value / norm

    for _ in range(steps):
        middle = here + 0.5 * step * unit(here)
        here = geometry.project((here + step * unit(middle))[None, :])[0]
        if not np.all(np.isfinite(here)):
            raise InputError("fleet: the shared path's loop cannot be traced (grad p = 0)")
        gone = math.hypot(*(here - first))
        far = far or gone > 4 * step
        if far and gone < step:
            break
        points.append(here)
    else:
        raise InputError(
            f"fleet: the shared path's loop does not close within {steps} steps of {step:g} m"
        )
    table = np.array(points)
    arc, length = _arc(table)
    return LoopTable(table, arc, length)


def slot_errors(phases: np.typing.ArrayLike, length: float) -> np.ndarray:
    """Each robot's signed arc (m) ahead of its slot: ``(N,)`` from phases ``(N,)``.

    The robots, in their order along the loop, take the slots ``ref + k L / N``; ``ref``
    is the circular mean of ``phase_j - rank_j L / N`` (period ``L``), so the errors sum
    to about zero and do not jump when a robot passes the loop's first point. Scalar
    arithmetic in a fixed order (``csrc/fleet_chain.c``: the same numbers bit for bit;
    ties in the order go to the lower index).
    """
    values = [float(v) for v in np.asarray(phases, float).ravel()]
    count = len(values)
    spacing = length / count
    offsets = []
    for j, phase in enumerate(values):
        rank = sum(
            1 for i, other in enumerate(values) if other < phase or (other == phase and i < j)
        )
        offsets.append(phase - rank * spacing)
    sines = cosines = 0.0
    for offset in offsets:
        angle = TWO_PI * offset / length
        sines += math.sin(angle)
        cosines += math.cos(angle)
    reference = math.atan2(sines, cosines) * length / TWO_PI
    half = length / 2
    return np.array([positive_mod(o - reference + half, length) - half for o in offsets])


def spacing_error(phases: np.ndarray, length: float) -> float:
    """The largest ``|gap - L/N| / (L/N)`` between robots next to each other on the loop."""
    count = len(phases)
    if count < 2:
        return 0.0
    ordered = np.sort(np.mod(phases, length))
    gaps = np.diff(np.append(ordered, ordered[0] + length))
    spacing = length / count
    return float(np.max(np.abs(gaps - spacing)) / spacing)


def speed_factors(
    errors: np.typing.ArrayLike, speed: float, gain: float, share: float
) -> np.ndarray:
    """The patrol-speed factors ``1 - clip(gain e / |v|, -share, share)`` -> ``(N,)``.

    ``errors``: :func:`slot_errors` (m); ``speed``: the patrol speed ``v`` (m/s); ``gain``
    (1/s): a robot ``e`` ahead of its slot patrols ``gain e`` slower; ``share``: the most
    the factor moves from 1.
    """
    out = []
    for error in np.asarray(errors, float).ravel():
        correction = gain * float(error) / abs(speed)
        out.append(1.0 - min(share, max(-share, correction)))
    return np.array(out)
