"""Certificates of a star-shaped closed curve: a positive radius, and Assumption 1.

* :func:`check_positive_radius`: ``r(theta) > 0`` on every interval of angle (a
  bound from the middle value and ``max |r'|``, bisected where needed): the curve is
  closed, simple and regular;
* :func:`curve_clearance`: Assumption 1 against an ellipse ``W`` by branch and bound
  on intervals of angle (the module docstring of
  :mod:`controllers.geometry.closed_curves` gives the bounds).
"""

from __future__ import annotations

import math

import numpy as np

from controllers.algebra.obstacle_certificate import Clearance
from controllers.algebra.star_paths import FourierRadius
from controllers.geometry.obstacles import Ellipse
from controllers.geometry.polygon_checks import named_point, point_text
from controllers.support.budget import Deadline, TooHardError
from controllers.support.errors import InputError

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
            f", between {named_point(key, before, points)} and {named_point(key, after, points)}"
            "; add waypoints there or move path.center"
        )
    raise InputError(
        f"{key}: the smooth curve is not star-shaped about its centre "
        f"{point_text(radius.center)}: r(theta) <= {floor:.3g} near theta = "
        f"{math.degrees(angle):.1f} degrees (at {point_text(here)}){between}"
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
