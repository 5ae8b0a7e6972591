"""Physical obstacles versus C-space obstacles for a robot of reach ``r = R + l``.

The body of the robot lies in the disk of radius ``R + l`` around the
controlled point ``P`` (``R``: footprint radius around the axle, ``l``:
offset). A physical obstacle ``O`` and its C-space ellipse ``W`` are
consistent when ``O (+) disk(r) subset W`` (Minkowski sum, ``r = R + l +
margin``): then ``P`` outside ``W`` keeps the body at least ``margin`` away
from ``O``.

The grown set ``O (+) disk(r)`` of an ellipse is bounded by its parallel curve,
which is *not* an ellipse and bulges out of the ellipse with semi-axes
``(a + r, b + r)`` between the vertices. Both directions therefore use a
coaxial ellipse with an extra ``e >= 0`` found by bisection on a dense sample
of the parallel curve (``PARALLEL_SAMPLES`` points, plus a relative safety of
``SAFETY``):

* :func:`physical_obstacle` (C-space -> physical): semi-axes ``(a - r - e, b - r - e)``;
* :func:`enclosing_cspace_ellipse` (physical -> C-space, the paper's "enclose
  the obstacle within an associated ellipse of minimal size"): ``(a + r + e, b + r + e)``.

For circles ``e = 0`` and both are exact.
"""

from __future__ import annotations

import functools
import math
from typing import Protocol

import numpy as np

from controllers.geometry.obstacles import Ellipse, ObstacleError

PARALLEL_SAMPLES = 8192
SAFETY = 1e-9

WHEEL_HALF_WIDTH = 0.0125
"""Half-width of a tyre (m), as in ``models/robot.xml``."""

CASTER_RADIUS = 0.015
"""Radius of the caster spheres (m)."""

CASTER_FRACTION = 0.7
"""The casters sit this fraction of the footprint radius ahead of / behind the axle."""


class RobotShape(Protocol):
    """The robot dimensions the footprint check reads (m).

    :class:`controllers.scenario.config.RobotConfig` is one; it is not imported here,
    since the scenario layer sits above the geometry layer (``tests/test_layers.py``).
    """

    @property
    def wheel_radius(self) -> float:
        """Wheel radius."""
        ...

    @property
    def track_width(self) -> float:
        """Distance between the wheel centres."""
        ...

    @property
    def footprint_radius(self) -> float:
        """``R``: every body point lies within ``R`` of the axle centre."""
        ...


def robot_fits_footprint(robot: RobotShape) -> bool:
    """Every robot geom lies within ``footprint_radius`` of the axle centre (in the plane).

    ``robot`` is a :class:`controllers.scenario.config.RobotConfig`.
    """
    wheel_corner = math.hypot(robot.track_width / 2 + WHEEL_HALF_WIDTH, robot.wheel_radius)
    caster = CASTER_FRACTION * robot.footprint_radius + CASTER_RADIUS
    return wheel_corner <= robot.footprint_radius and caster <= robot.footprint_radius


@functools.cache
def _angles(count: int) -> tuple[np.ndarray, np.ndarray]:
    """``(cos t, sin t)`` of ``count`` equally spaced angles from 0 (read-only, made once)."""
    t = np.linspace(0.0, 2.0 * np.pi, count, endpoint=False)
    c, s = np.cos(t), np.sin(t)
    c.setflags(write=False)
    s.setflags(write=False)
    return c, s


def _parallel_coordinates(
    a: float, b: float, r: float, count: int
) -> tuple[np.ndarray, np.ndarray]:
    """``x`` and ``y`` of :func:`parallel_curve`, ``(count,)`` each (the same arithmetic)."""
    c, s = _angles(count)
    nx, ny = b * c, a * s
    norm = np.sqrt(nx * nx + ny * ny)
    return a * c + r * (nx / norm), b * s + r * (ny / norm)


def parallel_curve(a: float, b: float, r: float, count: int = PARALLEL_SAMPLES) -> np.ndarray:
    """Outer parallel curve at distance ``r`` of ellipse ``(a, b)``: ``(count, 2)``."""
    return np.stack(_parallel_coordinates(a, b, r, count), axis=-1)


def _inside(a_outer: float, b_outer: float, a: float, b: float, r: float) -> bool:
    """Whether the r-parallel curve of ``(a, b)`` is strictly inside ``(a_outer, b_outer)``."""
    x, y = _parallel_coordinates(a, b, r, PARALLEL_SAMPLES)
    value = (x / a_outer) ** 2 + (y / b_outer) ** 2
    return bool(np.max(value) <= 1.0 - SAFETY)


def _rebuild(like: Ellipse, a: float, b: float, angle: float, name: str) -> Ellipse:
    return Ellipse.from_axes(name, like.center, (a, b), angle)


def physical_obstacle(cspace: Ellipse, reach: float) -> Ellipse:
    """The physical ellipse whose ``reach``-grown set lies inside the C-space ellipse.

    Raises:
      ObstacleError: the C-space ellipse is too thin for a robot of this reach.
    """
    a, b, angle = cspace.semi_axes()
    if b - reach <= 0:
        raise ObstacleError(
            f"obstacle {cspace.name!r}: C-space ellipse (semi-axes {a:.3g}, {b:.3g}) is too thin "
            f"for a robot of reach R + l + margin = {reach:.3g}"
        )
    low, high = 0.0, b - reach
    if _inside(a, b, a - reach, b - reach, reach):
        high = 0.0
    for _ in range(60):
        if high - low < 1e-12:
            break
        middle = (low + high) / 2
        if _inside(a, b, a - reach - middle, b - reach - middle, reach):
            high = middle
        else:
            low = middle
    extra = high
    if b - reach - extra >= MIN_PHYSICAL_SEMI_AXIS:
        return _rebuild(cspace, a - reach - extra, b - reach - extra, angle, cspace.name)
    slender = _slender_physical(a, b, reach)
    if slender is None:
        raise ObstacleError(
            f"obstacle {cspace.name!r}: C-space ellipse (semi-axes {a:.3g}, {b:.3g}) is too thin "
            f"for a robot of reach R + l + margin = {reach:.3g}: no physical ellipse "
            f"{2 * MIN_PHYSICAL_SEMI_AXIS:g} m thick or more grows by the reach into it"
        )
    return _rebuild(cspace, slender[0], slender[1], angle, cspace.name)


MIN_PHYSICAL_SEMI_AXIS = 0.005
"""The thinnest physical obstacle (m, its smaller semi-axis): a 1 cm thick ellipse."""

SLENDER_STEPS = 20
"""How many minor semi-axes :func:`_slender_physical` tries (a fixed count of work)."""


def _slender_physical(a: float, b: float, reach: float) -> tuple[float, float] | None:
    """``(a', b')``: a physical ellipse whose ``reach``-grown set fits in ``(a, b)``, or None.

    Where shrinking both axes alike leaves nothing (an elongated C-space ellipse: the
    grown set's flanks stick out near the tips), the minor semi-axis ``b'`` is tried
    from ``b - reach`` down in :data:`SLENDER_STEPS` steps, each with the longest ``a'``
    that fits (bisection); the first ``b' >= MIN_PHYSICAL_SEMI_AXIS`` that admits some
    ``a' >= b'`` is kept.
    """
    top = b - reach
    if top < MIN_PHYSICAL_SEMI_AXIS:
        return None
    for step in range(1, SLENDER_STEPS + 1):
        minor = top * (1.0 - step / (SLENDER_STEPS + 1))
        if minor < MIN_PHYSICAL_SEMI_AXIS:
            return None
        if not _inside(a, b, minor, minor, reach):
            continue
        low, high = minor, a - reach
        if _inside(a, b, high, minor, reach):
            return high, minor
        for _ in range(60):
            if high - low < 1e-12:
                break
            middle = (low + high) / 2
            if _inside(a, b, middle, minor, reach):
                low = middle
            else:
                high = middle
        return low, minor
    return None


def enclosing_cspace_ellipse(physical: Ellipse, reach: float) -> Ellipse:
    """The coaxial C-space ellipse enclosing the physical ellipse grown by ``reach``."""
    a, b, angle = physical.semi_axes()
    if not (math.isfinite(reach) and reach >= 0):
        raise ObstacleError(f"obstacle {physical.name!r}: bad robot reach {reach}")
    low, high = 0.0, max(a, reach) + 1.0
    if _inside(a + reach, b + reach, a, b, reach):
        high = 0.0
    for _ in range(80):
        if high - low < 1e-12:
            break
        middle = (low + high) / 2
        if _inside(a + reach + middle, b + reach + middle, a, b, reach):
            high = middle
        else:
            low = middle
    return _rebuild(physical, a + reach + high, b + reach + high, angle, physical.name)
