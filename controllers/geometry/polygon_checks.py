"""Checks of a closed polygon of waypoints: distinct points, simple, star-shaped about a centre.

Used by :func:`controllers.geometry.closed_curves.curve_from_waypoints`; each failure
is one :class:`~controllers.support.errors.InputError` line naming the waypoints.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from controllers.support.errors import InputError

DUPLICATE_DISTANCE = 1e-6
"""Two waypoints closer than this times the set's size (at least 1 path unit) are duplicates."""


def point_text(values: Sequence[float] | np.ndarray) -> str:
    """``(x, y)`` of a point, six significant digits (messages)."""
    return f"({values[0] + 0.0:.6g}, {values[1] + 0.0:.6g})"


def named_point(key: str, index: int, points: np.ndarray) -> str:
    """``key[index] (x, y)``: a waypoint as a message names it."""
    return f"{key}[{index}] {point_text(points[index])}"


def check_duplicates(points: np.ndarray, key: str) -> None:
    """No two waypoints ``(N, 2)`` closer than ``DUPLICATE_DISTANCE`` of the polygon's size."""
    size = max(1.0, float(np.max(np.ptp(points, axis=0))))
    gaps = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
    np.fill_diagonal(gaps, np.inf)
    first, second = np.unravel_index(int(np.argmin(gaps)), gaps.shape)
    if gaps[first, second] <= DUPLICATE_DISTANCE * size:
        low, high = sorted((int(first), int(second)))
        if (low, high) == (0, len(points) - 1):
            raise InputError(
                f"{key}: the last waypoint, {named_point(key, high, points)}, repeats the first: "
                "leave it out (the path closes by itself)"
            )
        raise InputError(
            f"{key}: duplicate waypoints: {named_point(key, low, points)} and "
            f"{named_point(key, high, points)} (a closed path visits each point once)"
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


def check_simple_polygon(points: np.ndarray, key: str) -> None:
    """The closed polygon through the points in order has no self-intersection."""
    count = len(points)
    for i in range(count):
        # adjacent edges share a vertex; collinear and turning back, they overlap
        a, b, d = points[i], points[(i + 1) % count], points[(i + 2) % count]
        if _orientation(a, b, d) == 0 and float(np.dot(a - b, d - b)) > 0:
            raise InputError(
                f"{key}: the polygon through the points crosses itself: it turns back on "
                f"itself at {named_point(key, (i + 1) % count, points)}"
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
                    f"{named_point(key, i, points)} -> "
                    f"{named_point(key, (i + 1) % count, points)} meets the edge "
                    f"{named_point(key, j, points)} -> {named_point(key, (j + 1) % count, points)} "
                    "(list the points in their order along the path)"
                )


def signed_area(points: np.ndarray) -> float:
    """The polygon's signed area (> 0 counterclockwise)."""
    x, y = points[:, 0], points[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def centroid(points: np.ndarray, area: float) -> np.ndarray:
    """The polygon's centroid ``(2,)`` (its signed ``area`` given)."""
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


def check_star_shaped(
    points: np.ndarray, order: np.ndarray, centre: np.ndarray, centre_key: str, key: str
) -> None:
    """Seen from the centre, the points (in ``order``) turn counterclockwise once around."""
    size = max(1.0, float(np.max(np.ptp(points, axis=0))))
    gaps = np.hypot(points[:, 0] - centre[0], points[:, 1] - centre[1])
    nearest = int(np.argmin(gaps))
    if gaps[nearest] <= DUPLICATE_DISTANCE * size:
        raise InputError(
            f"{key}: {named_point(key, nearest, points)} is the centre of the radial map "
            f"({centre_key} {point_text(centre)}): move path.center inside the path"
        )
    if abs(signed_area(points)) <= 1e-12 * size**2:
        raise InputError(f"{key}: the waypoints enclose no area (they lie on one line)")
    angles = np.arctan2(points[order, 1] - centre[1], points[order, 0] - centre[0])
    steps = np.mod(np.roll(angles, -1) - angles, 2 * math.pi)  # each in [0, 2 pi)
    for position, step in enumerate(steps):
        if step <= 0 or step >= math.pi:
            here = int(order[position])
            there = int(order[(position + 1) % len(order)])
            turn = math.degrees(step if step < math.pi else step - 2 * math.pi)
            raise InputError(
                f"{key}: the waypoints are not star-shaped about {centre_key} "
                f"{point_text(centre)}: "
                f"seen from it, {named_point(key, there, points)} is {turn:+.1f} degrees from "
                f"{named_point(key, here, points)} (each step must turn the same way by less than "
                "180 degrees); give a path.center from which every point of the path is seen "
                "along its own ray"
            )
    if abs(float(np.sum(steps)) - 2 * math.pi) > 1e-9:
        raise InputError(
            f"{key}: the waypoints wind {float(np.sum(steps)) / (2 * math.pi):.0f} times about "
            f"{centre_key} {point_text(centre)}: a star-shaped path winds once"
        )
