"""Semantic checks of a scenario, run once before any simulation.

Each failure is an :class:`~controllers.errors.InputError` with one line naming
the scenario source, the key and the value: the path is real and a curve,
obstacles are proper and uniquely named, Assumption 1 holds (no obstacle
meets the path; the start is outside every obstacle), the start is away from
the singular set, and the gains are in range.

Assumption 1 is checked on a dense sample of the real path: grid points of a
box around the scene are projected onto ``V`` by Newton's method (the box
and grid size are ``ASSUMPTION_GRID``); a sample with ``w_i <= 0`` names the
obstacle and the point.
"""

from __future__ import annotations

import math

import numpy as np

from controllers.errors import InputError
from controllers.kinematic import start_problems
from controllers.scenario import Problem, Scenario, resolve

ASSUMPTION_GRID = 161
"""Grid points per axis used to sample the path for Assumption 1."""

MAX_GAIN = 1e3
"""Largest accepted |u_p| and delta."""


def validated_problem(
    scenario: Scenario, *, avoidance: bool | None = None, source: str | None = None
) -> Problem:
    """Check a scenario and resolve it (synthesis, obstacles, closed loop).

    Args:
      scenario: the parsed configuration.
      avoidance: override the scenario's ``control.avoidance``.
      source: the file (or built-in name) named in messages; default the scenario name.

    Raises:
      InputError: the first problem found, as one line.
    """
    source = source or scenario.name
    _check_numbers(scenario, source)
    names = [o.name for o in scenario.obstacles]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise InputError(f"{source}: obstacles: name {duplicates[0]!r} is used twice")
    for index, obstacle in enumerate(scenario.obstacles):
        has_w = obstacle.w is not None
        has_axes = obstacle.center is not None or obstacle.semi_axes is not None
        if has_w == has_axes:
            raise InputError(
                f"{source}: obstacles[{index}] ({obstacle.name}): give either w or "
                "center and semi_axes"
            )
        if has_axes and (obstacle.center is None or obstacle.semi_axes is None):
            raise InputError(
                f"{source}: obstacles[{index}] ({obstacle.name}): center and semi_axes go together"
            )
        if obstacle.space not in ("cspace", "physical"):
            raise InputError(
                f"{source}: obstacles[{index}].space: expected 'cspace' or 'physical', "
                f"got {obstacle.space!r}"
            )
    if len(scenario.path.variables) != 2 or len(scenario.path.expressions) != 1:
        raise InputError(
            f"{source}: path: the closed loop needs one expression in two variables "
            f"(got {len(scenario.path.expressions)} in {len(scenario.path.variables)}); "
            "use 'patrolnav synth' for other inputs"
        )
    try:
        problem = resolve(scenario, avoidance=avoidance)
    except InputError as error:
        raise InputError(f"{source}: {error}") from None
    samples = path_samples(problem)
    if len(samples) == 0:
        raise InputError(
            f"{source}: path.expressions: {scenario.path.expressions[0]!r} has no real point "
            "near the scene (empty or non-real path)"
        )
    gradient = np.linalg.norm(problem.geometry.gradient(samples), axis=1)
    if np.all(gradient < 1e-8):
        raise InputError(
            f"{source}: path.expressions: the real part of {scenario.path.expressions[0]!r} "
            "is not a curve (dp/dx vanishes on it)"
        )
    for obstacle in problem.obstacles:
        values = obstacle.w(samples)
        worst = int(np.argmin(values))
        if values[worst] <= 0:
            x, y = samples[worst]
            raise InputError(
                f"{source}: Assumption 1 violated: obstacle {obstacle.name!r} meets the path "
                f"near ({x:.4g}, {y:.4g})"
            )
    reasons = start_problems(problem)
    if reasons:
        raise InputError(f"{source}: start: {reasons[0]}")
    _check_delta(problem, samples, source)
    return problem


def _check_numbers(scenario: Scenario, source: str) -> None:
    control = scenario.control
    if not (0 < scenario.duration_s <= 3600):
        raise InputError(f"{source}: duration_s: must be in (0, 3600], got {scenario.duration_s}")
    if not (abs(control.u_p) <= MAX_GAIN):
        raise InputError(
            f"{source}: control.u_p: must satisfy |u_p| <= {MAX_GAIN:g}, got {control.u_p}"
        )
    if isinstance(control.delta, float | int) and not (0 < control.delta <= MAX_GAIN):
        raise InputError(
            f"{source}: control.delta: must be in (0, {MAX_GAIN:g}], got {control.delta}"
        )
    if control.speed_limit is not None and not control.speed_limit > 0:
        raise InputError(f"{source}: control.speed_limit: must be > 0, got {control.speed_limit}")
    if control.control_rate_hz is not None and not (0 < control.control_rate_hz <= 10000):
        raise InputError(
            f"{source}: control.control_rate_hz: must be in (0, 10000], "
            f"got {control.control_rate_hz}"
        )
    robot = scenario.robot
    for key in ("wheel_radius", "track_width", "footprint_radius", "offset", "max_wheel_speed"):
        value = getattr(robot, key)
        if not value > 0:
            raise InputError(f"{source}: robot.{key}: must be > 0, got {value}")
    if not robot.margin >= 0:
        raise InputError(f"{source}: robot.margin: must be >= 0, got {robot.margin}")
    render = scenario.render
    for key, low, high in (("width", 16, 4096), ("height", 16, 4096), ("fps", 1, 240)):
        value = getattr(render, key)
        if not low <= value <= high:
            raise InputError(f"{source}: render.{key}: must be in [{low}, {high}], got {value}")
    for key, value in (("start.x", scenario.start.x), ("start.y", scenario.start.y)):
        if abs(value) > 1e4:
            raise InputError(f"{source}: {key}: |value| must be <= 1e4, got {value}")


def scene_box(problem: Problem) -> tuple[float, float]:
    """Half-width and centre-free box ``[-L, L]^2`` holding the start and every obstacle."""
    extent = max(abs(problem.start_point[0]), abs(problem.start_point[1]), 2.0)
    for obstacle in problem.obstacles:
        a, _, _ = obstacle.semi_axes()
        extent = max(extent, abs(obstacle.center[0]) + a, abs(obstacle.center[1]) + a)
    return 1.5 * extent, extent


def path_samples(problem: Problem) -> np.ndarray:
    """Points of the real path ``V`` in the scene box, ``(M, 2)`` (Newton-projected grid)."""
    half, _ = scene_box(problem)
    axis = np.linspace(-half, half, ASSUMPTION_GRID)
    grid = np.stack(np.meshgrid(axis, axis), axis=-1).reshape(-1, 2)
    with np.errstate(all="ignore"):
        feet = problem.geometry.project(grid)
        values = np.abs(problem.geometry.p(feet))
    scale = 1.0 + np.max(np.abs(problem.geometry.p(grid)))
    ok = np.all(np.isfinite(feet), axis=1) & (values < 1e-9 * scale)
    ok &= np.all(np.abs(feet) <= half, axis=1)
    feet = feet[ok]
    if len(feet) == 0:
        return feet
    return np.unique(np.round(feet, 9), axis=0)


def _check_delta(problem: Problem, samples: np.ndarray, source: str) -> None:
    delta = problem.scenario.control.delta
    if not isinstance(delta, str):
        return
    half, _ = scene_box(problem)
    axis = np.linspace(-half, half, 81)
    grid = np.stack(np.meshgrid(axis, axis), axis=-1).reshape(-1, 2)
    points = np.concatenate([grid, samples, [problem.start_point]])
    values = problem.field.batch(points)[:, 9]
    worst = int(np.argmin(values))
    if not values[worst] > 0 or not math.isfinite(values[worst]):
        x, y = points[worst]
        raise InputError(
            f"{source}: control.delta: {delta!r} is not positive "
            f"(= {values[worst]:.4g} at ({x:.4g}, {y:.4g}))"
        )
