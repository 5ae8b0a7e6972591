"""Semantic checks of a scenario, run once before any simulation.

Each failure is an :class:`~controllers.errors.InputError` with one line
naming the source (file or built-in name), the key and the value: the path
is real and a curve, obstacles are proper ellipses with unique names and fit
the robot, Assumption 1 holds (no obstacle meets the path; the start is
outside every obstacle), the start is away from the singular set, and the
gains, robot and render settings are in range.

Assumption 1 is checked on a dense sample of the real path: grid points of a
box around the scene (``ASSUMPTION_GRID`` per axis) are projected onto ``V``
by Newton's method; a sample with ``w_i <= 0`` names the obstacle and the
point.
"""

from __future__ import annotations

import math

import numpy as np

from controllers.errors import InputError
from controllers.expressions import parse_polynomial, parse_variables
from controllers.footprint import physical_obstacle, robot_fits_footprint
from controllers.kinematic import start_problems
from controllers.scenario import Problem, Scenario, obstacle_ellipse, resolve
from patrolnav_mj.names import CAMERA_CHOICES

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
    variables = _check_path(scenario, source)
    _check_obstacles(scenario, source, variables)
    _check_robot(scenario, source)
    try:
        problem = resolve(scenario, avoidance=avoidance)
    except InputError as error:
        raise InputError(f"{source}: {error}") from None
    samples = path_samples(problem)
    expression = scenario.path.expressions[0]
    if len(samples) == 0:
        raise InputError(
            f"{source}: path.expressions[0]: {expression!r} has no real point near the scene "
            "(empty or non-real path)"
        )
    gradient = np.linalg.norm(problem.geometry.gradient(samples), axis=1)
    if np.all(gradient < 1e-6):
        raise InputError(
            f"{source}: path.expressions[0]: the real part of {expression!r} is not a curve "
            "(dp/dx vanishes on it)"
        )
    for index, obstacle in enumerate(problem.obstacles):
        values = obstacle.w(samples)
        worst = int(np.argmin(values))
        if values[worst] <= 0:
            x, y = samples[worst]
            raise InputError(
                f"{source}: obstacles[{index}] ({obstacle.name}): Assumption 1 violated: the "
                f"obstacle meets the path near ({x:.4g}, {y:.4g})"
            )
        physical_reach = scenario.robot.reach + scenario.robot.margin
        try:
            physical_obstacle(obstacle, physical_reach)
        except InputError as error:
            raise InputError(f"{source}: obstacles[{index}]: {error}") from None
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
        if not 0 < value <= (1000 if key == "max_wheel_speed" else 10):
            raise InputError(f"{source}: robot.{key}: out of range, got {value}")
    if not 0 <= robot.margin <= 1:
        raise InputError(f"{source}: robot.margin: must be in [0, 1], got {robot.margin}")
    render = scenario.render
    for key, low, high in (("width", 16, 4096), ("height", 16, 4096), ("fps", 1, 120)):
        value = getattr(render, key)
        if not low <= value <= high:
            raise InputError(f"{source}: render.{key}: must be in [{low}, {high}], got {value}")
    if render.width % 2 or render.height % 2:
        raise InputError(f"{source}: render: width and height must be even (h264 video)")
    if render.camera not in CAMERA_CHOICES:
        raise InputError(
            f"{source}: render.camera: unknown camera {render.camera!r} "
            f"(choose from {', '.join(CAMERA_CHOICES)})"
        )
    start = scenario.start
    for key, value in (("start.x", start.x), ("start.y", start.y)):
        if abs(value) > 1e4:
            raise InputError(f"{source}: {key}: |value| must be <= 1e4, got {value}")


def _check_path(scenario: Scenario, source: str) -> tuple:
    path = scenario.path
    try:
        variables = parse_variables(path.variables)
    except InputError as error:
        raise InputError(f"{source}: path.variables: {error}") from None
    if len(variables) != 2 or len(path.expressions) != 1:
        raise InputError(
            f"{source}: path: the closed loop needs one expression in two variables "
            f"(got {len(path.expressions)} in {len(variables)}); use 'patrolnav synth' "
            "for other inputs"
        )
    for index, text in enumerate(path.expressions):
        try:
            polynomial = parse_polynomial(text, variables)
        except InputError as error:
            raise InputError(f"{source}: path.expressions[{index}]: {error}") from None
        if polynomial.is_number:
            raise InputError(
                f"{source}: path.expressions[{index}]: {text!r} is a constant: the path is empty"
            )
    return variables


def _check_obstacles(scenario: Scenario, source: str, variables: tuple) -> None:
    names = [o.name for o in scenario.obstacles]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise InputError(f"{source}: obstacles: name {duplicates[0]!r} is used twice")
    for index, obstacle in enumerate(scenario.obstacles):
        where = f"{source}: obstacles[{index}] ({obstacle.name})"
        if not obstacle.name.strip() or len(obstacle.name) > 40:
            raise InputError(f"{where}: name must be 1 to 40 characters")
        if not all(c.isalnum() or c in "_-" for c in obstacle.name):
            raise InputError(f"{where}: name may only use letters, digits, '_' and '-'")
        has_w = obstacle.w is not None
        has_axes = obstacle.center is not None or obstacle.semi_axes is not None
        if has_w and has_axes:
            raise InputError(f"{where}: give either w or center and semi_axes, not both")
        if not has_w and not has_axes:
            raise InputError(f"{where}: give w, or center and semi_axes")
        if has_axes and (obstacle.center is None or obstacle.semi_axes is None):
            missing = "semi_axes" if obstacle.semi_axes is None else "center"
            raise InputError(f"{where}: missing {missing} (center and semi_axes go together)")
        if has_w and obstacle.angle_deg is not None:
            raise InputError(f"{where}: angle_deg only applies to center and semi_axes")
        if obstacle.space not in ("cspace", "physical"):
            raise InputError(
                f"{where}: space: expected 'cspace' or 'physical', got {obstacle.space!r}"
            )
        if has_axes and not all(math.isfinite(v) and abs(v) <= 1e4 for v in obstacle.center):
            raise InputError(f"{where}: center out of range, got {list(obstacle.center)}")
        try:
            obstacle_ellipse(obstacle, variables, scenario.robot)
        except InputError as error:
            raise InputError(f"{where}: {error}") from None


def _check_robot(scenario: Scenario, source: str) -> None:
    if not robot_fits_footprint(scenario.robot):
        raise InputError(
            f"{source}: robot: the wheels (track_width {scenario.robot.track_width}, "
            f"wheel_radius {scenario.robot.wheel_radius}) stick out of footprint_radius "
            f"{scenario.robot.footprint_radius}"
        )


def scene_box(problem: Problem) -> tuple[float, float]:
    """Half-width ``L`` of the box ``[-L, L]^2`` searched for the path, and the scene extent."""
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
    if float(np.max(values)) > MAX_GAIN:
        raise InputError(f"{source}: control.delta: {delta!r} exceeds {MAX_GAIN:g} in the scene")


def describe(problem: Problem, source: str) -> str:
    """What a validated scenario contains, for ``patrolnav validate``."""
    scenario = problem.scenario
    control = scenario.control
    robot = scenario.robot
    lines = [
        f"{source}: OK",
        f"  name:        {scenario.name}"
        + (f" - {scenario.description}" if scenario.description else ""),
        f"  path:        {', '.join(scenario.path.expressions)} = 0 in "
        f"({', '.join(scenario.path.variables)}); "
        f"singular set: {problem.synthesis.singular.description}",
        f"  start:       ({scenario.start.x:g}, {scenario.start.y:g}), heading "
        f"{math.degrees(problem.start_heading):.1f} deg"
        + (" (along the initial field)" if scenario.start.theta_deg is None else ""),
        f"  control:     u_p = {control.u_p:g}, delta = {control.delta}, avoidance "
        f"{'on' if control.avoidance else 'off'}, speed limit "
        f"{control.speed_limit if control.speed_limit is not None else 'none'} (kinematic), "
        f"control rate {control.control_rate_hz or 'every physics step'}",
        f"  duration:    {scenario.duration_s:g} s",
        f"  robot:       wheels r = {robot.wheel_radius:g} m, track {robot.track_width:g} m, "
        f"footprint R = {robot.footprint_radius:g} m, offset l = {robot.offset:g} m, "
        f"margin {robot.margin:g} m, wheel limit {robot.max_wheel_speed:g} rad/s",
        f"  obstacles:   {len(problem.obstacles)}",
    ]
    for config, ellipse in zip(scenario.obstacles, problem.obstacles, strict=True):
        a, b, angle = ellipse.semi_axes()
        given = (
            f"w = {config.w}"
            if config.w
            else (f"center {list(config.center)}, semi-axes {list(config.semi_axes)}")
        )
        lines.append(
            f"    {ellipse.name}: {given} [{config.space}] -> C-space centre "
            f"({ellipse.center[0]:.4g}, {ellipse.center[1]:.4g}), semi-axes "
            f"({a:.4g}, {b:.4g}), angle {math.degrees(angle):.1f} deg"
        )
    lines.append(
        f"  render:      {scenario.render.width}x{scenario.render.height}, "
        f"{scenario.render.fps} fps, camera {scenario.render.camera}"
    )
    return "\n".join(lines)
