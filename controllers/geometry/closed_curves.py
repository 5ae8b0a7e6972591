"""Closed paths from points: a smooth star-shaped curve through waypoints, and its checks.

``[path] waypoints = [[x, y], ...]`` (path units) becomes the curve
``|x - c| = r(theta)`` of :class:`controllers.algebra.star_paths.FourierRadius`
about a centre ``c`` (given as ``[path] center``, or the area centroid of the
polygon through the points), patrolled through the radial map of Proposition 1
(``docs/paths.md``). ``[path] radius_fourier = [a0, a1, b1, ...]`` gives
``r(theta)`` directly.

**Construction.** The waypoints (in their order) are joined by the periodic
cubic spline of the plane with the centripetal parameter (``scipy``'s
``CubicSpline``, ``bc_type = "periodic"``, knots at cumulative ``|x_{j+1} - x_j|^(1/2)``:
no cusps or loops inside a segment), sampled densely; seen from ``c`` its angle
must increase monotonically (else: not star-shaped, naming the segment). Its
radius as a function of the angle, ``r_spline(theta)``, is then written as the
series of ``M = min(256, max(24, 2 N))`` harmonics that passes *exactly* through
every waypoint ``(theta_j, |x_j - c|)`` and minimises
``int (r - r_spline)^2 dtheta + mu int r''^2 dtheta`` (``mu = SMOOTHING``; the
bending term damps the harmonics above about ``mu^{-1/4}``, so the polar series
does not ring where the spline turns sharply): a linear least-squares problem with
equality constraints, solved through its KKT system. The curve is ``C^infinity``
and passes within :func:`waypoint_tolerance` of every waypoint (checked after the
solve).

**What is checked** (each an :class:`~controllers.support.errors.InputError` naming
the points, in this order):

1. at least ``MIN_WAYPOINTS`` (4) and at most ``MAX_WAYPOINTS`` points, finite, within 1e4;
2. no duplicates (two points closer than ``DUPLICATE_DISTANCE`` relative to the size);
3. the polygon through the points in order does not cross itself (every pair of
   non-adjacent edges, exactly in floating point orientation tests);
4. the centre is not a waypoint and the polygon encloses an area;
5. star-shaped about the centre: seen from it the points turn one way, each step
   by less than 180 degrees, once around (clockwise lists are reversed), and so
   does the spline between them;
6. the curve passes through the points (residual below the tolerance;
   otherwise two points lie too close to one ray from the centre);
7. ``r(theta) > 0`` for every angle, *certified*: on intervals of angle of width
   ``h``, ``r >= r(mid) - h/2 max|r'|`` (``max|r'| <= sum k (|a_k| + |b_k|)``), bisected
   where needed; ``r > 0`` makes the curve closed, simple (one point per ray) and
   regular (``|dx/dtheta|^2 = r^2 + r'^2 > 0``). The curve must also keep at least
   ``MIN_RADIUS_RATIO`` of its largest radius from the centre (the field vanishes there).

**Assumption 1** against the curve (:func:`curve_clearance`): a branch and bound on
intervals of angle. On ``[theta_a, theta_b]`` the curve stays within
``L (theta_b - theta_a) / 2`` of the point at the middle angle
(``L = sqrt(max r^2 + max r'^2)`` bounds ``|dx/dtheta|``), and the distance from a
point ``z`` to ``W = {(x - m)' E (x - m) <= rho^2}`` is at least
``(|z - m|_E - rho) / sqrt(lambda_max(E))`` (triangle inequality in the ``E``-norm).
An interval whose bound exceeds its radius (plus the rounding of ``r``) is
certified clear; a middle point inside ``W`` by more than the rounding proves a
point of the curve in ``W``; the rest is halved until ``ASSUMPTION_RESOLUTION``
in length (then: "touches or comes within").
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from controllers.algebra.star_paths import FourierRadius
from controllers.geometry.curve_certificates import (
    ASSUMPTION_RESOLUTION,
    MIN_RADIUS_RATIO,
    check_positive_radius,
    curve_clearance,
)
from controllers.geometry.polygon_checks import (
    centroid,
    check_duplicates,
    check_simple_polygon,
    check_star_shaped,
    named_point,
    point_text,
    segments_meet,
    signed_area,
)
from controllers.support.errors import InputError

__all__ = [
    "ASSUMPTION_RESOLUTION",
    "MAX_HARMONICS",
    "MAX_WAYPOINTS",
    "MIN_RADIUS_RATIO",
    "SAMPLES",
    "check_positive_radius",
    "curve_clearance",
    "curve_from_fourier",
    "curve_from_waypoints",
    "segments_meet",
    "waypoint_tolerance",
]

MIN_WAYPOINTS = 4
"""Fewest waypoints of a closed path."""

MAX_WAYPOINTS = 128
"""Most waypoints of a closed path."""

MIN_HARMONICS = 24
"""Fewest harmonics ``M`` of a waypoint curve: ``M = min(MAX_WAYPOINT_HARMONICS, max(24, 2 N))``."""

SMOOTHING = 2e-4
"""``mu`` (rad^4) of the waypoint fit ``int (r - r_spline)^2 + mu int r''^2`` (module docstring)."""

MAX_WAYPOINT_HARMONICS = 256
"""Most harmonics of a waypoint curve (the radius costs ``O(M)`` per evaluation)."""

MAX_HARMONICS = 256
"""Most harmonics of a ``radius_fourier`` path (``2 M + 1`` coefficients)."""

SAMPLES = 4096
"""Points of the curve kept as the path's samples (scene markers, buffer check, bounds)."""

MAX_COORDINATE = 1e4
"""Largest accepted ``|x|``, ``|y|`` of a waypoint or centre (path units)."""


def waypoint_tolerance(radius: FourierRadius) -> float:
    """How close (path units) the curve passes to its waypoints: ``1e-9 (1 + max r)``."""
    return 1e-9 * (1.0 + radius.bound(0) + float(np.hypot(*radius.center)))


def curve_from_waypoints(
    waypoints: Sequence[Sequence[float]],
    center: Sequence[float] | None = None,
    *,
    key: str = "path.waypoints",
) -> FourierRadius:
    """The smooth star-shaped curve through ``waypoints`` ``(N, 2)`` (module docstring).

    Args:
      waypoints: the points, in patrol order (either orientation), path units.
      center: the centre ``c`` of the radial map; default the polygon's area centroid.
      key: the key named in messages.

    Raises:
      InputError: the first check of the module docstring that fails, naming the points.
    """
    points = np.asarray(waypoints, dtype=float)
    if points.ndim != 2 or points.shape[1] != 2:
        raise InputError(f"{key}: expected a list of [x, y] points")
    count = len(points)
    if count < MIN_WAYPOINTS:
        raise InputError(
            f"{key}: {count} point(s): a closed path needs at least {MIN_WAYPOINTS} waypoints"
        )
    if count > MAX_WAYPOINTS:
        raise InputError(f"{key}: {count} points: at most {MAX_WAYPOINTS} waypoints")
    for index, point in enumerate(points):
        if not (np.all(np.isfinite(point)) and np.all(np.abs(point) <= MAX_COORDINATE)):
            raise InputError(
                f"{key}[{index}]: coordinates must be finite and within {MAX_COORDINATE:g}, "
                f"got [{point[0]:g}, {point[1]:g}]"
            )
    check_duplicates(points, key)
    check_simple_polygon(points, key)
    area = signed_area(points)
    if center is None:
        centre = centroid(points, area)
        centre_key = "the polygon's centroid"
    else:
        centre = np.asarray(center, dtype=float)
        if not (np.all(np.isfinite(centre)) and np.all(np.abs(centre) <= MAX_COORDINATE)):
            raise InputError(
                f"path.center: must be finite and within {MAX_COORDINATE:g}, "
                f"got [{centre[0]:g}, {centre[1]:g}]"
            )
        centre_key = "path.center"
    # listed clockwise: the same curve, traversed counterclockwise
    order = np.arange(count)[::-1] if area < 0 else np.arange(count)
    check_star_shaped(points, order, centre, centre_key, key)
    angles = np.arctan2(points[:, 1] - centre[1], points[:, 0] - centre[0])
    radii = np.hypot(points[:, 0] - centre[0], points[:, 1] - centre[1])
    radius = _spline_radius(points, order, centre, centre_key, key)
    residual = np.abs(radius.radius(angles) - radii)
    worst = int(np.argmax(residual))
    if not residual[worst] <= waypoint_tolerance(radius):
        raise InputError(
            f"{key}: the smooth curve misses {named_point(key, worst, points)} by "
            f"{residual[worst]:.3g}: the points lie too close to one ray from the centre "
            f"{point_text(centre)} (spread them in angle or move path.center)"
        )
    check_positive_radius(radius, key, points=points, angles=angles)
    return radius


def curve_from_fourier(
    coefficients: Sequence[float],
    center: Sequence[float] | None = None,
    *,
    key: str = "path.radius_fourier",
) -> FourierRadius:
    """The curve ``r(theta) = a0 + sum a_k cos k theta + b_k sin k theta`` about ``center``.

    Args:
      coefficients: ``[a0, a1, b1, a2, b2, ...]`` (path units): an odd count.
      center: ``c``; default ``(0, 0)``.
      key: the key named in messages.

    Raises:
      InputError: an even count, too many harmonics, non-finite values, or ``r`` not
        certified positive (naming the angle and the point).
    """
    values = [float(v) for v in coefficients]
    if len(values) % 2 != 1:
        raise InputError(
            f"{key}: expected an odd number of coefficients [a0, a1, b1, a2, b2, ...], "
            f"got {len(values)}"
        )
    if (len(values) - 1) // 2 > MAX_HARMONICS:
        raise InputError(f"{key}: at most {MAX_HARMONICS} harmonics")
    if not all(math.isfinite(v) and abs(v) <= MAX_COORDINATE for v in values):
        raise InputError(f"{key}: coefficients must be finite and within {MAX_COORDINATE:g}")
    centre = (0.0, 0.0) if center is None else (float(center[0]), float(center[1]))
    if not all(math.isfinite(v) and abs(v) <= MAX_COORDINATE for v in centre):
        raise InputError(
            f"path.center: must be finite and within {MAX_COORDINATE:g}, got {list(centre)}"
        )
    radius = FourierRadius(centre, values[0], tuple(values[1::2]), tuple(values[2::2]))
    check_positive_radius(radius, key)
    return radius


def _spline_radius(
    points: np.ndarray,
    order: np.ndarray,
    centre: np.ndarray,
    centre_key: str,
    key: str,
) -> FourierRadius:
    """The curve through the waypoints (module docstring, "Construction").

    ``order``: the waypoints' indices counterclockwise around ``centre``.
    """
    from scipy.interpolate import CubicSpline  # here: 0.3 s to import, for waypoint paths only

    ordered = points[order]
    count = len(ordered)
    closed = np.vstack([ordered, ordered[:1]])
    steps = np.sqrt(np.hypot(*np.diff(closed, axis=0).T))  # centripetal parameter
    knots = np.concatenate([[0.0], np.cumsum(steps)])
    spline = CubicSpline(knots, closed, bc_type="periodic")
    harmonics = min(MAX_WAYPOINT_HARMONICS, max(MIN_HARMONICS, 2 * count))
    angles = np.arctan2(ordered[:, 1] - centre[1], ordered[:, 0] - centre[0])
    spans = np.mod(np.roll(angles, -1) - angles, 2 * math.pi)
    parameters, segments = [], []
    for index in range(count):
        # dense enough that the fit sees every harmonic: gaps of at most pi / (8 M)
        many = max(16, math.ceil(8 * harmonics * spans[index] / math.pi))
        parameters.append(np.linspace(knots[index], knots[index + 1], many, endpoint=False))
        segments.append(np.full(many, index))
    s = np.concatenate(parameters)
    segment = np.concatenate(segments)
    dense = spline(s)
    theta = np.arctan2(dense[:, 1] - centre[1], dense[:, 0] - centre[0])
    turn = np.mod(np.roll(theta, -1) - theta + math.pi, 2 * math.pi) - math.pi
    backwards = np.flatnonzero(turn <= 0)
    if len(backwards) or abs(float(np.sum(turn)) - 2 * math.pi) > 1e-6:
        where = int(backwards[0]) if len(backwards) else int(np.argmin(turn))
        first = int(order[segment[where]])
        second = int(order[(segment[where] + 1) % count])
        raise InputError(
            f"{key}: the smooth curve through the waypoints is not star-shaped about "
            f"{centre_key} {point_text(centre)}: between {named_point(key, first, points)} and "
            f"{named_point(key, second, points)}, at {point_text(dense[where])}, it turns back "
            "around the centre; add waypoints there or move path.center"
        )
    radii = np.hypot(dense[:, 0] - centre[0], dense[:, 1] - centre[1])
    weights = 0.5 * (turn + np.roll(turn, 1))  # the angle each sample stands for
    k = np.arange(1, harmonics + 1, dtype=float)

    def design(at: np.ndarray) -> np.ndarray:
        phases = np.outer(at, k)
        return np.hstack([np.ones((len(at), 1)), np.cos(phases), np.sin(phases)])

    A = design(theta)
    B = design(angles)
    H = A.T @ (weights[:, None] * A)
    H += SMOOTHING * math.pi * np.diag(np.concatenate([[0.0], k**4, k**4]))
    size = 2 * harmonics + 1
    system = np.zeros((size + count, size + count))
    system[:size, :size] = H
    system[:size, size:] = B.T
    system[size:, :size] = B
    right = np.concatenate([A.T @ (weights * radii), np.hypot(*(ordered - centre).T)])
    solution = np.linalg.lstsq(system, right, rcond=None)[0]
    coefficients = solution[:size]
    return FourierRadius(
        (float(centre[0]), float(centre[1])),
        float(coefficients[0]),
        tuple(float(v) for v in coefficients[1 : harmonics + 1]),
        tuple(float(v) for v in coefficients[harmonics + 1 :]),
    )
