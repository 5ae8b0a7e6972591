"""The path and Assumption 1 checks of ``validate``, as the control law needs them.

The law of Possieri & Sassano patrols one bounded, smooth closed curve ``V``
and keeps away from obstacles that do not meet it. For a planar path
``p(x, y) = 0`` these checks refuse, each with one line naming what was
found and a point where:

* an empty (non-real) path, or one on which ``dp/dx`` vanishes everywhere
  (``x^2 + y^2``, ``(x^2 + y^2 - 1)^2``);
* a singular point on the path (``dp/dx = 0``: crossings, cusps, tangencies,
  isolated points): from the exact singular set of Algorithm 1 when it is
  finite, else where ``|grad p|`` is below ``SINGULAR_RATIO`` times its rounding scale
  at a sample;
* an unbounded path: certified bounded when the top-degree form of ``p`` has no
  real zero on the unit circle (:func:`controllers.algebra.curve_bounds.bounding_radius`);
  otherwise ``V`` must stay off the edge of a square, checked exactly
  (Sturm counts), grown by 4 up to ``MAX_HALF``;
* several components (cells of the sampling grid joined through the crossings);
* Assumption 1: an obstacle ``W_i`` meeting the path (a sample of ``V`` inside
  ``W_i``, or a sign change of ``p`` inside ``W_i``), or one that cannot be
  certified clear down to ``ASSUMPTION_RESOLUTION`` (a touch or a smaller gap).

The samples of ``V`` are the crossings of the curve with ``PATH_LINES``
horizontal and vertical lines (:func:`controllers.algebra.curve_sampling.sample_curve`): a
coarse pass over the search box, then a fine pass over the bounding box of what
it found. All of it runs under one :class:`~controllers.support.budget.Deadline` of
:data:`~controllers.support.budget.CERTIFY_STEPS` and a box budget.

A star-shaped path (``[path] waypoints`` or ``radius_fourier``) was checked closed,
simple and regular when it was built (``r(theta) > 0`` certified:
:mod:`controllers.geometry.closed_curves`); here it is sampled along its angle
(:func:`star_path_analysis`) and Assumption 1 is certified against the curve
itself by a branch and bound on intervals of angle
(:func:`controllers.geometry.closed_curves.curve_clearance`), under the same
deadline and budget.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
import sympy as sp

from controllers.algebra.curve_bounds import bounding_radius, edge_point
from controllers.algebra.curve_sampling import CurveSample, sample_curve
from controllers.algebra.obstacle_certificate import obstacle_clearance
from controllers.algebra.polynomial_numerics import NumericPolynomial
from controllers.algebra.star_paths import FourierRadius
from controllers.geometry.closed_curves import (
    SAMPLES,
    check_positive_radius,
    curve_clearance,
    waypoint_tolerance,
)
from controllers.scenario.resolved import ResolvedScenario
from controllers.support.budget import CERTIFY_STEPS, Deadline, TooHardError
from controllers.support.errors import InputError

COARSE_LINES = 128
"""Lines per direction of the first sampling pass (over the whole search box) and the zoom."""

ZOOM_STEPS = 8
"""Sampling passes that may grow the box around the path before falling back to the whole box."""

PATH_LINES = 400
"""Lines per direction of the second pass (over the bounding box of the path)."""

MAX_HALF = 1e6
"""Largest half-width of the square searched for the path (path units)."""

SINGULAR_RATIO = 1e-6
"""A sample is singular when ``|grad p| <= SINGULAR_RATIO * sum |terms of grad p|``."""

ASSUMPTION_RESOLUTION = 1e-6
"""Smallest box (path units) of the Assumption 1 certificate: closer is refused."""

ASSUMPTION_MAX_BOXES = 200_000
"""Boxes the Assumption 1 certificate may examine per obstacle."""


@dataclass(frozen=True)
class PathAnalysis:
    """What the checks found about ``V`` (see the module docstring).

    Attributes:
      samples: ``(M, 2)`` points of ``V`` (unique, sorted).
      sample: the fine pass (lines, crossings, components).
      half: half-width of the square searched.
      radius: certified radius of ``V`` (``p != 0`` beyond it) or ``None``.
      unbounded_at: a point where ``V`` reaches the edge of the largest square searched,
        ``None`` when bounded.
      edge_half: the half-width of that square.
    """

    samples: np.ndarray
    sample: CurveSample
    half: float
    radius: float | None
    unbounded_at: tuple[float, float] | None
    edge_half: float | None = None


@dataclass(frozen=True)
class StarPathAnalysis:
    """What the checks found about a star-shaped path ``|x - c| = r(theta)``.

    Attributes:
      samples: ``(SAMPLES, 2)`` points of the curve at equally spaced angles (in order).
      curve: the curve.
      least_radius: the least ``r`` found by the certificate (> 0).
      largest_radius: the largest ``r`` over the samples.
      tolerance: how close the curve passes to its waypoints (path units).
      key: the ``[path]`` key that gave it (``path.waypoints`` or ``path.radius_fourier``).
    """

    samples: np.ndarray
    curve: FourierRadius
    least_radius: float
    largest_radius: float
    tolerance: float
    key: str


def star_path_analysis(problem: ResolvedScenario) -> StarPathAnalysis:
    """Samples and radii of a star-shaped path (``problem.curve`` must be set)."""
    curve = problem.curve
    if curve is None:
        raise ValueError("star_path_analysis: not a star-shaped path")
    key = "path.waypoints" if problem.scenario.path.waypoints is not None else "path.radius_fourier"
    least = check_positive_radius(curve, key)
    samples = curve.samples(SAMPLES)
    radii = np.hypot(samples[:, 0] - curve.center[0], samples[:, 1] - curve.center[1])
    return StarPathAnalysis(
        samples, curve, least, float(radii.max()), waypoint_tolerance(curve), key
    )


def scene_half(problem: ResolvedScenario) -> float:
    """Half-width of the square around the scene (start, obstacles; at least 3)."""
    extent = max(abs(problem.start_point[0]), abs(problem.start_point[1]), 2.0)
    for obstacle in problem.obstacles:
        a, _, _ = obstacle.semi_axes()
        extent = max(extent, abs(obstacle.center[0]) + a, abs(obstacle.center[1]) + a)
    return 1.5 * extent


def analyse_path(problem: ResolvedScenario, deadline: Deadline | None = None) -> PathAnalysis:
    """Sample and bound the planar path of ``problem`` (cached per path).

    A path with a certified bounding radius ``R`` lies in the square of half-width
    ``1.05 R``, whatever the scene, so it is sampled there and once per path (a sweep
    of many scenes on one path analyses it once); a path without one is searched in
    the scene's square (:func:`scene_half`), so its analysis depends on the scene.
    """
    synthesis = problem.synthesis
    singular = synthesis.singular
    # the critical points of p (its singular set, for one polynomial in the plane)
    critical = tuple(singular.real_points or ()) if singular.zero_dimensional else ()
    expression, variables = synthesis.p[0], tuple(synthesis.variables)
    deadline = deadline or Deadline(CERTIFY_STEPS, "sampling and bounding the path")
    radius_key = (expression, variables)
    if radius_key not in _RADII:
        if len(_RADII) >= _CACHE_SIZE:
            _RADII.pop(next(iter(_RADII)))
        _RADII[radius_key] = bounding_radius(expression, variables, deadline)
    radius = _RADII[radius_key]
    bounded = radius is not None and radius <= MAX_HALF
    half = _nice(1.05 * radius + 1e-3) if radius is not None and bounded else None
    key = (expression, variables, half or _nice(scene_half(problem)), critical)
    if key not in _CACHE:
        if len(_CACHE) >= _CACHE_SIZE:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = _compute(*key, deadline, radius if bounded else None)
    return _CACHE[key]


_CACHE: dict[tuple, PathAnalysis] = {}
_RADII: dict[tuple, float | None] = {}
_CACHE_SIZE = 16


def _nice(value: float) -> Fraction:
    """``value`` rounded up to two significant digits, as an exact fraction."""
    exponent = math.floor(math.log10(value)) - 1
    step = Fraction(10) ** exponent
    return math.ceil(Fraction(value) / step) * step


def _compute(
    expression: sp.Expr,
    variables: tuple,
    half: Fraction,
    critical: tuple,
    deadline: Deadline,
    radius: float | None,
) -> PathAnalysis:
    """The analysis in ``[-half, half]^2`` (``radius``: the certified bound, or ``None``)."""
    p = NumericPolynomial.from_expression(expression, variables)
    unbounded_at = None
    edge_half = None
    if radius is None:
        search = half
        while True:
            unbounded_at = edge_point(expression, variables, search, deadline)
            if unbounded_at is None:
                half = search
                break
            if search * 4 > MAX_HALF:
                edge_half = float(search)
                break
            search *= 4
    L = float(half)
    coarse = sample_curve(p, (-L, L, -L, L), COARSE_LINES, deadline, critical)
    if len(coarse.points) == 0:
        return PathAnalysis(np.empty((0, 2)), coarse, L, radius, unbounded_at, edge_half)
    box, points = _zoom(p, coarse.points, L, critical, deadline)
    fine = sample_curve(p, box, PATH_LINES, deadline, critical)
    samples = np.unique(np.round(np.concatenate([fine.points, points]), 12), axis=0)
    return PathAnalysis(samples, fine, L, radius, unbounded_at, edge_half)


def _zoom(
    p: NumericPolynomial, points: np.ndarray, L: float, critical: tuple, deadline: Deadline
) -> tuple[tuple[float, float, float, float], np.ndarray]:
    """A box around the samples that the curve stays clear of, and the samples found on the way.

    The bounding box of the samples, doubled, is sampled again until every
    crossing lies at least one cell inside it (the curve between two crossings
    stays in one cell, so it does not leave the box); ``[-L, L]^2`` when that does
    not settle in ``ZOOM_STEPS``.
    """
    for _ in range(ZOOM_STEPS):
        low, high = points.min(axis=0), points.max(axis=0)
        size = np.maximum(high - low, 1e-6 * L)
        low, high = np.maximum(low - size / 2, -L), np.minimum(high + size / 2, L)
        box = (float(low[0]), float(high[0]), float(low[1]), float(high[1]))
        probe = sample_curve(p, box, COARSE_LINES, deadline, critical)
        points = np.concatenate([points, probe.points])
        cell = (high - low) / COARSE_LINES
        inside_low = (points.min(axis=0) >= low + cell) | (low <= -L)
        inside_high = (points.max(axis=0) <= high - cell) | (high >= L)
        if np.all(inside_low) and np.all(inside_high):
            return box, points
    return (-L, L, -L, L), points


def check_path(
    problem: ResolvedScenario, source: str, deadline: Deadline
) -> PathAnalysis | StarPathAnalysis:
    """The path checks of the module docstring, in that order; the analysis when they pass.

    Raises:
      InputError: one line naming the problem and a point.
    """
    if problem.curve is not None:
        deadline.check("sampling the star-shaped path")
        return star_path_analysis(problem)
    expression = problem.scenario.path.expressions[0]
    where = f"{source}: path.expressions[0]: {expression!r}"
    try:
        analysis = analyse_path(problem, deadline)
    except TooHardError as error:
        raise TooHardError(f"{where}: {error}") from None
    samples = analysis.samples
    if len(samples) == 0:
        raise InputError(
            f"{where} has no real point near the scene (empty or non-real path) in "
            f"[-{analysis.half:g}, {analysis.half:g}]^2"
        )
    synthesis = problem.synthesis
    p = NumericPolynomial.from_expression(synthesis.p[0], synthesis.variables)
    ratio = _gradient_ratio(p, samples)
    if np.all(ratio <= SINGULAR_RATIO):
        x, y = samples[int(np.argmin(ratio))]
        raise InputError(
            f"{where}: the real part is not a curve the law can follow: dp/dx vanishes at "
            f"every point of it (e.g. at ({x:.4g}, {y:.4g}): a repeated factor or isolated "
            "points)"
        )
    singular = _singular_point_on_path(problem, p, samples, ratio)
    if singular is not None:
        x, y = singular
        raise InputError(
            f"{where}: singular point on the path at ({x:.4g}, {y:.4g}) (dp/dx = 0 there: a "
            "crossing, cusp, tangency or isolated point), where the field vanishes; the law "
            "needs a smooth closed curve"
        )
    if analysis.unbounded_at is not None:
        x, y = analysis.unbounded_at
        h = analysis.edge_half
        raise InputError(
            f"{where}: the path is unbounded: it reaches ({x:.4g}, {y:.4g}) on the edge of "
            f"[-{h:g}, {h:g}]^2; the law patrols a bounded closed curve"
        )
    components = analysis.sample.components()
    if len(components) > 1:
        points = analysis.sample.points
        named = " and ".join(
            f"({points[c[0], 0]:.4g}, {points[c[0], 1]:.4g})" for c in components[:2]
        )
        raise InputError(
            f"{where}: the path has {len(components)} separate components (one near "
            f"{named}); the law patrols one closed curve"
        )
    return analysis


def _gradient_ratio(p: NumericPolynomial, points: np.ndarray) -> np.ndarray:
    """``|grad p| / sum |terms of grad p|`` at points (0 where both vanish)."""
    gx, gy = p.derivative(0), p.derivative(1)
    norm = np.hypot(gx(points), gy(points))
    scale = np.hypot(gx.magnitude(points), gy.magnitude(points))
    return np.where(scale > 0, norm / np.where(scale > 0, scale, 1.0), 0.0)


def _singular_point_on_path(
    problem: ResolvedScenario, p: NumericPolynomial, samples: np.ndarray, ratio: np.ndarray
) -> tuple[float, float] | None:
    singular = problem.synthesis.singular
    if singular.empty:
        return None
    if singular.zero_dimensional and singular.real_points is not None:
        for point in singular.real_points:
            here = np.array([point], dtype=float)
            if abs(float(p(here)[0])) <= 1e-9 * (1.0 + float(p.magnitude(here)[0])):
                return float(point[0]), float(point[1])
        return None
    worst = int(np.argmin(ratio))
    if ratio[worst] <= SINGULAR_RATIO:
        return float(samples[worst, 0]), float(samples[worst, 1])
    return None


def check_obstacles(
    problem: ResolvedScenario, samples: np.ndarray, source: str, deadline: Deadline
) -> None:
    """Assumption 1 for every obstacle: refuse one that meets the path or is not certified clear.

    For a star-shaped path the certificate runs on the curve's angle
    (:func:`controllers.geometry.closed_curves.curve_clearance`), with the same
    resolution and budget (intervals for boxes).

    Raises:
      InputError: naming the obstacle and a point.
    """
    synthesis = problem.synthesis
    curve = problem.curve
    p = (
        NumericPolynomial.from_expression(synthesis.p[0], synthesis.variables)
        if curve is None
        else None
    )
    for index, obstacle in enumerate(problem.obstacles):
        where = f"{source}: obstacles[{index}] ({obstacle.name}): Assumption 1"
        values = obstacle.w(samples)
        worst = int(np.argmin(values))
        if values[worst] <= 0:
            x, y = samples[worst]
            raise InputError(
                f"{where} violated: the obstacle meets the path near ({x:.4g}, {y:.4g})"
            )
        what = "the certificate that the obstacle does not meet the path"
        try:
            if p is not None:
                verdict = obstacle_clearance(
                    p,
                    obstacle.center,
                    obstacle.matrix,
                    obstacle.rho,
                    resolution=ASSUMPTION_RESOLUTION,
                    max_boxes=ASSUMPTION_MAX_BOXES,
                    deadline=deadline,
                    what=what,
                )
            else:
                assert curve is not None
                verdict = curve_clearance(
                    curve,
                    obstacle,
                    resolution=ASSUMPTION_RESOLUTION,
                    max_intervals=ASSUMPTION_MAX_BOXES,
                    deadline=deadline,
                    what=what,
                )
        except TooHardError as error:
            raise TooHardError(f"{where}: {error}") from None
        if verdict.status == "meets" and verdict.point is not None:
            x, y = verdict.point
            raise InputError(
                f"{where} violated: the obstacle meets the path near ({x:.4g}, {y:.4g})"
            )
        if verdict.status == "close" and verdict.point is not None:
            x, y = verdict.point
            raise InputError(
                f"{where} not certified: the obstacle touches the path or comes within "
                f"{ASSUMPTION_RESOLUTION:g} of it near ({x:.4g}, {y:.4g})"
            )
