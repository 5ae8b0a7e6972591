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

from controllers.algebra.obstacle_certificate import Clearance
from controllers.algebra.star_paths import FourierRadius
from controllers.geometry.obstacles import Ellipse
from controllers.support.budget import Deadline, TooHardError
from controllers.support.errors import InputError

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

DUPLICATE_DISTANCE = 1e-6
"""Two waypoints closer than this times the set's size (at least 1 path unit) are duplicates."""

MIN_RADIUS_RATIO = 1e-3
"""The curve must keep ``r >= MIN_RADIUS_RATIO max r`` from its centre (the singular point)."""

POSITIVITY_INTERVALS = 4096
"""Intervals of angle of the first pass of the ``r > 0`` certificate."""

POSITIVITY_MAX_INTERVALS = 200_000
"""Intervals the ``r > 0`` certificate may examine."""

ASSUMPTION_RESOLUTION = 1e-6
"""Shortest piece of curve (path units) of the Assumption 1 certificate: closer is refused."""

ASSUMPTION_INTERVALS = 1024
"""Intervals of angle of the first pass of the Assumption 1 certificate."""

SAMPLES = 4096
"""Points of the curve kept as the path's samples (scene markers, buffer check, bounds)."""

MAX_COORDINATE = 1e4
"""Largest accepted ``|x|``, ``|y|`` of a waypoint or centre (path units)."""


def waypoint_tolerance(radius: FourierRadius) -> float:
    """How close (path units) the curve passes to its waypoints: ``1e-9 (1 + max r)``."""
    return 1e-9 * (1.0 + radius.bound(0) + float(np.hypot(*radius.center)))


def _point(values: Sequence[float] | np.ndarray) -> str:
    return f"({values[0] + 0.0:.6g}, {values[1] + 0.0:.6g})"


def _named(key: str, index: int, points: np.ndarray) -> str:
    return f"{key}[{index}] {_point(points[index])}"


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
    _check_duplicates(points, key)
    _check_simple_polygon(points, key)
    area = _signed_area(points)
    if center is None:
        centre = _centroid(points, area)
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
    _check_star_shaped(points, order, centre, centre_key, key)
    angles = np.arctan2(points[:, 1] - centre[1], points[:, 0] - centre[0])
    radii = np.hypot(points[:, 0] - centre[0], points[:, 1] - centre[1])
    radius = _spline_radius(points, order, centre, centre_key, key)
    residual = np.abs(radius.radius(angles) - radii)
    worst = int(np.argmax(residual))
    if not residual[worst] <= waypoint_tolerance(radius):
        raise InputError(
            f"{key}: the smooth curve misses {_named(key, worst, points)} by "
            f"{residual[worst]:.3g}: the points lie too close to one ray from the centre "
            f"{_point(centre)} (spread them in angle or move path.center)"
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


def _check_duplicates(points: np.ndarray, key: str) -> None:
    size = max(1.0, float(np.max(np.ptp(points, axis=0))))
    gaps = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
    np.fill_diagonal(gaps, np.inf)
    first, second = np.unravel_index(int(np.argmin(gaps)), gaps.shape)
    if gaps[first, second] <= DUPLICATE_DISTANCE * size:
        low, high = sorted((int(first), int(second)))
        if (low, high) == (0, len(points) - 1):
            raise InputError(
                f"{key}: the last waypoint, {_named(key, high, points)}, repeats the first: "
                "leave it out (the path closes by itself)"
            )
        raise InputError(
            f"{key}: duplicate waypoints: {_named(key, low, points)} and "
            f"{_named(key, high, points)} (a closed path visits each point once)"
        )


def _orientation(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    return float((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))


def _on_segment(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> bool:
    """``c`` (collinear with ``a``, ``b``) lies on the segment ``ab``."""
    return bool(
        min(a[0], b[0]) <= c[0] <= max(a[0], b[0]) and min(a[1], b[1]) <= c[1] <= max(a[1], b[1])
    )


def segments_meet(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> bool:
    """Whether the closed segments ``ab`` and ``cd`` share a point (orientation tests)."""
    o1, o2 = _orientation(a, b, c), _orientation(a, b, d)
    o3, o4 = _orientation(c, d, a), _orientation(c, d, b)
    if ((o1 > 0 and o2 < 0) or (o1 < 0 and o2 > 0)) and (
        (o3 > 0 and o4 < 0) or (o3 < 0 and o4 > 0)
    ):
        return True
    return (
        (o1 == 0 and _on_segment(a, b, c))
        or (o2 == 0 and _on_segment(a, b, d))
        or (o3 == 0 and _on_segment(c, d, a))
        or (o4 == 0 and _on_segment(c, d, b))
    )


def _check_simple_polygon(points: np.ndarray, key: str) -> None:
    """The closed polygon through the points in order has no self-intersection."""
    count = len(points)
    for i in range(count):
        # adjacent edges share a vertex; collinear and turning back, they overlap
        a, b, d = points[i], points[(i + 1) % count], points[(i + 2) % count]
        if _orientation(a, b, d) == 0 and float(np.dot(a - b, d - b)) > 0:
            raise InputError(
                f"{key}: the polygon through the points crosses itself: it turns back on "
                f"itself at {_named(key, (i + 1) % count, points)}"
            )
    for i in range(count):
        a, b = points[i], points[(i + 1) % count]
        for j in range(i + 2, count):
            if i == 0 and j == count - 1:
                continue  # adjacent through the closing edge
            c, d = points[j], points[(j + 1) % count]
            if segments_meet(a, b, c, d):
                raise InputError(
                    f"{key}: the polygon through the points crosses itself: the edge "
                    f"{_named(key, i, points)} -> {_named(key, (i + 1) % count, points)} meets "
                    f"the edge {_named(key, j, points)} -> {_named(key, (j + 1) % count, points)} "
                    "(list the points in their order along the path)"
                )


def _signed_area(points: np.ndarray) -> float:
    x, y = points[:, 0], points[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _centroid(points: np.ndarray, area: float) -> np.ndarray:
    x, y = points[:, 0], points[:, 1]
    cross = x * np.roll(y, -1) - np.roll(x, -1) * y
    if area == 0:
        return points.mean(axis=0)
    return np.array(
        [
            float(np.sum((x + np.roll(x, -1)) * cross)) / (6.0 * area),
            float(np.sum((y + np.roll(y, -1)) * cross)) / (6.0 * area),
        ]
    )


def _check_star_shaped(
    points: np.ndarray, order: np.ndarray, centre: np.ndarray, centre_key: str, key: str
) -> None:
    """Seen from the centre, the points (in ``order``) turn counterclockwise once around."""
    size = max(1.0, float(np.max(np.ptp(points, axis=0))))
    gaps = np.hypot(points[:, 0] - centre[0], points[:, 1] - centre[1])
    nearest = int(np.argmin(gaps))
    if gaps[nearest] <= DUPLICATE_DISTANCE * size:
        raise InputError(
            f"{key}: {_named(key, nearest, points)} is the centre of the radial map "
            f"({centre_key} {_point(centre)}): move path.center inside the path"
        )
    if abs(_signed_area(points)) <= 1e-12 * size**2:
        raise InputError(f"{key}: the waypoints enclose no area (they lie on one line)")
    angles = np.arctan2(points[order, 1] - centre[1], points[order, 0] - centre[0])
    steps = np.mod(np.roll(angles, -1) - angles, 2 * math.pi)  # each in [0, 2 pi)
    for position, step in enumerate(steps):
        if step <= 0 or step >= math.pi:
            here = int(order[position])
            there = int(order[(position + 1) % len(order)])
            turn = math.degrees(step if step < math.pi else step - 2 * math.pi)
            raise InputError(
                f"{key}: the waypoints are not star-shaped about {centre_key} {_point(centre)}: "
                f"seen from it, {_named(key, there, points)} is {turn:+.1f} degrees from "
                f"{_named(key, here, points)} (each step must turn the same way by less than "
                "180 degrees); give a path.center from which every point of the path is seen "
                "along its own ray"
            )
    if abs(float(np.sum(steps)) - 2 * math.pi) > 1e-9:
        raise InputError(
            f"{key}: the waypoints wind {float(np.sum(steps)) / (2 * math.pi):.0f} times about "
            f"{centre_key} {_point(centre)}: a star-shaped path winds once"
        )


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
            f"{centre_key} {_point(centre)}: between {_named(key, first, points)} and "
            f"{_named(key, second, points)}, at {_point(dense[where])}, it turns back around "
            "the centre; add waypoints there or move path.center"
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


def check_positive_radius(
    radius: FourierRadius,
    key: str,
    *,
    points: np.ndarray | None = None,
    angles: np.ndarray | None = None,
) -> float:
    """Certify ``r(theta) >= MIN_RADIUS_RATIO max r > 0`` for every angle; the least ``r`` found.

    Raises:
      InputError: naming the angle, the point of the curve and (for waypoints) the two
        waypoints around it.
    """
    largest = float(np.max(radius.radius(np.linspace(0, 2 * math.pi, 512, endpoint=False))))
    floor = MIN_RADIUS_RATIO * max(largest, 0.0)
    slope = radius.bound(1)
    rounding = 1e-12 * (1.0 + radius.bound(0))
    low = np.linspace(0.0, 2 * math.pi, POSITIVITY_INTERVALS, endpoint=False)
    width = 2 * math.pi / POSITIVITY_INTERVALS
    examined = 0
    least = math.inf
    while len(low):
        examined += len(low)
        middle = low + width / 2
        values = radius.radius(middle)
        least = min(least, float(values.min()))
        bad = values <= floor
        if largest <= 0 or np.any(bad):
            where = float(middle[int(np.argmax(bad))]) if largest > 0 else 0.0
            _refuse_radius(radius, where, floor, key, points, angles)
        open_ = values - slope * width / 2 - rounding <= floor
        if not np.any(open_):
            break
        if examined > POSITIVITY_MAX_INTERVALS or width < 1e-9:
            where = float(middle[int(np.argmax(open_))])
            _refuse_radius(radius, where, floor, key, points, angles)
        low = low[open_]
        low = np.concatenate([low, low + width / 2])
        width /= 2
    return least


def _refuse_radius(
    radius: FourierRadius,
    angle: float,
    floor: float,
    key: str,
    points: np.ndarray | None,
    angles: np.ndarray | None,
) -> None:
    here = radius.points(np.array([angle]))[0]
    between = ""
    if points is not None and angles is not None:
        ahead = np.mod(angles - angle, 2 * math.pi)
        after = int(np.argmin(ahead))
        before = int(np.argmax(ahead))
        between = (
            f", between {_named(key, before, points)} and {_named(key, after, points)}"
            "; add waypoints there or move path.center"
        )
    raise InputError(
        f"{key}: the smooth curve is not star-shaped about its centre "
        f"{_point(radius.center)}: r(theta) <= {floor:.3g} near theta = "
        f"{math.degrees(angle):.1f} degrees (at {_point(here)}){between}"
    )


def curve_clearance(
    radius: FourierRadius,
    obstacle: Ellipse,
    *,
    resolution: float = ASSUMPTION_RESOLUTION,
    max_intervals: int,
    deadline: Deadline,
    what: str,
) -> Clearance:
    """Assumption 1 for one ellipse against the curve (module docstring): clear, meets or close.

    Raises:
      TooHardError: more than ``max_intervals`` intervals, or the deadline passed.
    """
    E = obstacle.matrix
    m = np.asarray(obstacle.center, dtype=float)
    rho = obstacle.rho
    stretch = math.sqrt(float(np.linalg.eigvalsh(E)[-1]))
    speed = radius.speed_bound()
    rounding = 1e-12 * (1.0 + radius.bound(0) + float(np.hypot(*radius.center)))
    low = np.linspace(0.0, 2 * math.pi, ASSUMPTION_INTERVALS, endpoint=False)
    width = 2 * math.pi / ASSUMPTION_INTERVALS
    examined = 0
    while len(low):
        deadline.check(what)
        examined += len(low)
        if examined > max_intervals:
            raise TooHardError(
                f"too hard to check within {max_intervals} intervals: {what} (the path runs "
                f"within about {speed * width:.2g} of the obstacle)"
            )
        middle = radius.points(low + width / 2)
        d = middle - m
        norm = np.sqrt(np.einsum("ni,ij,nj->n", d, E, d))
        inside = norm < rho - stretch * rounding
        if np.any(inside):
            x, y = middle[int(np.argmax(inside))]
            return Clearance("meets", (float(x), float(y)), examined)
        gap = (norm - rho) / stretch
        open_ = gap <= speed * width / 2 + rounding
        if not np.any(open_):
            break
        if speed * width <= resolution:
            index = int(np.argmin(np.where(open_, gap, np.inf)))
            x, y = middle[index]
            return Clearance("close", (float(x), float(y)), examined)
        low = low[open_]
        low = np.concatenate([low, low + width / 2])
        width /= 2
    return Clearance("clear", None, examined)
