"""Semantic checks of a scenario, run once before any simulation.

Each failure is an :class:`~controllers.support.errors.InputError` with one line
naming the source (file or built-in name), the key and the value: the path
is real and a curve, obstacles are proper ellipses with unique names and fit
the robot, Assumption 1 holds (no obstacle meets the path; the start is
outside every obstacle), the start is away from the singular set, and the
gains, robot and render settings are in range.

The path must be what the law can patrol (smooth, bounded, one component) and
Assumption 1 is certified, not sampled: see :mod:`controllers.scenario.path_checks`
and ``docs/validation.md``; both run under one work budget (counted steps,
:mod:`controllers.support.budget`).
"""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np

from controllers.fields.supervisory import SPEED_TAPER
from controllers.fields.switching_law import Out
from controllers.scenario.config import LAWS, MAX_GAIN, ControlConfig, Scenario
from controllers.scenario.path_checks import (
    analyse_path,
    check_obstacles,
    check_path,
    star_path_analysis,
)
from controllers.scenario.resolved import ResolvedScenario, resolve
from controllers.scenario.schema import range_problems
from controllers.support.budget import CERTIFY_STEPS, Deadline
from controllers.support.errors import InputError
from patrolnav_mj.scenarios.buffer_bypass import buffer_crossing, bypass_or_refuse
from patrolnav_mj.scenarios.moving_checks import check_moving, note_moving, placed_entry
from patrolnav_mj.scenarios.render_settings import render_problem

MIN_CONTROL_RATE_HZ = 50.0
"""Slowest accepted ``[control] control_rate_hz`` (every 10th 2 ms physics step).

paper-fig4 in MuJoCo reaches and patrols the circle at 50 Hz (0.997 m/s); at 30 Hz
it does not reach the path within its 20 s, at 5-10 Hz it ends stuck.
"""


def validated_problem(
    scenario: Scenario, *, avoidance: bool | None = None, source: str | None = None
) -> ResolvedScenario:
    """Check a scenario and resolve it (synthesis, obstacles, closed loop).

    Args:
      scenario: the parsed configuration.
      avoidance: override the scenario's ``control.avoidance``.
      source: the file (or built-in name) named in messages; default the scenario name.

    Raises:
      InputError: the first problem found, as one line.
    """
    source = source or scenario.name
    if scenario.robot.mjcf is not None:  # the sizes from the model (a config built in Python)
        from patrolnav_mj.robots.config import configured

        robot = configured(scenario.robot, folder=None, given={"offset"}, where=f"{source}: robot")
        scenario = dataclasses.replace(scenario, robot=robot)
    _check_numbers(scenario, source)
    _check_obstacle_entries(scenario, source)
    try:
        problem = resolve(scenario, avoidance=avoidance)  # parses, builds, checks the start
    except InputError as error:
        raise InputError(f"{source}: {error}") from None
    # the path (smooth, bounded, one component) and Assumption 1, certified, in one budget
    deadline = Deadline(CERTIFY_STEPS, "the path and Assumption 1 checks")
    samples = check_path(problem, source, deadline).samples
    problem = problem.with_path_samples(samples)
    check_moving(problem, source)
    # Assumption 1 and the kept set along the path: for the obstacles that stand still
    standing = static_share(problem)
    check_obstacles(standing, samples, source, deadline)
    crossing = buffer_crossing(standing, samples)  # decided last, on the checked problem
    try:
        problem.physical_obstacles  # noqa: B018 (built once here; a too-thin W_i is refused)
    except InputError as error:
        raise InputError(f"{source}: {error}") from None
    if problem.start_problems:
        raise InputError(f"{source}: start: {problem.start_problems[0]}")
    _check_delta(problem, samples, source)
    if crossing is not None:
        bypass_or_refuse(problem, crossing, source)
    note_moving(problem, source)
    return problem


def static_share(problem: ResolvedScenario) -> ResolvedScenario:
    """The scenario with its static obstacles only (itself when nothing moves).

    Its field keeps the weights of the obstacles it keeps (the shield's check reads them).
    """
    if not problem.moving:
        return problem
    keep = [k for k, moving in enumerate(problem.motions) if not moving.moves]
    field = copy.copy(problem.field)
    field.obstacles = tuple(problem.obstacles[k] for k in keep)
    if field.safety is not None:
        weights = tuple(field.safety.weights[k] for k in keep)
        field.safety = dataclasses.replace(field.safety, weights=weights)
    return dataclasses.replace(
        problem, obstacles=tuple(problem.obstacles[k] for k in keep), field=field
    )


def _check_numbers(scenario: Scenario, source: str) -> None:
    """The ranges of the schema, then what no single key says.

    The ranges: :func:`~controllers.scenario.schema.range_problems`; beyond them a known
    law, ``u_p`` or ``speed``, the robot's slowest control rate, the video settings.
    """
    control = scenario.control
    if control.law not in LAWS:
        raise InputError(
            f"{source}: control.law: unknown law {control.law!r} (choose from {', '.join(LAWS)})"
        )
    if control.speed is not None and control.u_p != ControlConfig.u_p:
        raise InputError(f"{source}: control: give u_p (the paper's gain) or speed (m/s), not both")
    for config, prefix in (
        (scenario, ""),
        (control, "control."),
        (scenario.robot, "robot."),
        (scenario.start, "start."),
    ):
        for problem in range_problems(config, prefix):
            raise InputError(f"{source}: {problem}")
    if control.control_rate_hz is not None and control.control_rate_hz < MIN_CONTROL_RATE_HZ:
        raise InputError(
            f"{source}: control.control_rate_hz: {control.control_rate_hz:g} Hz is too slow for "
            f"the robot: must be >= {MIN_CONTROL_RATE_HZ:g} Hz (at the 1.5 m/s command cap the "
            "controlled point moves at most 3 cm between commands, within the 5 cm band of the "
            "switching curve) and <= 10000 Hz"
        )
    render = scenario.render
    render_error = render_problem(
        render.width, render.height, render.fps, render.camera, key=f"{source}: render."
    )
    if render_error:
        raise InputError(render_error)


def _check_obstacle_entries(scenario: Scenario, source: str) -> None:
    """The obstacle entries as written: unique names, one shape form each, known space."""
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
        obstacle = placed_entry(obstacle, where)  # a circle or polyline motion sets the centre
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
        center = obstacle.center
        if center is not None and not all(math.isfinite(v) and abs(v) <= 1e4 for v in center):
            raise InputError(f"{where}: center out of range, got {list(center)}")


def scene_box(problem: ResolvedScenario) -> tuple[float, float]:
    """Half-width ``L`` of the box ``[-L, L]^2`` searched for the path, and the scene extent."""
    extent = max(abs(problem.start_point[0]), abs(problem.start_point[1]), 2.0)
    for obstacle in problem.obstacles:
        a, _, _ = obstacle.semi_axes()
        extent = max(extent, abs(obstacle.center[0]) + a, abs(obstacle.center[1]) + a)
    return 1.5 * extent, extent


def path_samples(problem: ResolvedScenario) -> np.ndarray:
    """Points of the real path ``V``, ``(M, 2)``: its crossings with a grid of lines.

    The samples validation certified (:attr:`ResolvedScenario.path_samples`); for a
    scenario resolved without validation, :func:`controllers.scenario.path_checks.analyse_path`
    (roots of ``p`` on each line, so the accuracy does not depend on the degree).
    """
    if problem.path_samples is not None:
        return problem.path_samples
    if problem.curve is not None:
        return star_path_analysis(problem).samples
    return analyse_path(problem).samples


def _check_delta(problem: ResolvedScenario, samples: np.ndarray, source: str) -> None:
    delta = problem.scenario.control.delta
    if not isinstance(delta, str):
        return
    half, _ = scene_box(problem)
    axis = np.linspace(-half, half, 81)
    grid = np.stack(np.meshgrid(axis, axis), axis=-1).reshape(-1, 2)
    points = np.concatenate([grid, samples, [problem.start_point]])
    values = problem.field.batch(points)[:, Out.DELTA]
    worst = int(np.argmin(values))
    if not values[worst] > 0 or not math.isfinite(values[worst]):
        x, y = points[worst]
        raise InputError(
            f"{source}: control.delta: {delta!r} is not positive "
            f"(= {values[worst]:.4g} at ({x:.4g}, {y:.4g}))"
        )
    if float(np.max(values)) > MAX_GAIN:
        raise InputError(f"{source}: control.delta: {delta!r} exceeds {MAX_GAIN:g} in the scene")


def _path_checks_line(problem: ResolvedScenario) -> str:
    """What the path and Assumption 1 checks established (for ``describe``)."""
    if problem.curve is not None:
        star = star_path_analysis(problem)
        centre = star.curve.center
        through = (
            f", passes its waypoints within {star.tolerance:.1g}"
            if problem.scenario.path.waypoints is not None
            else ""
        )
        return (
            f"path star-shaped about ({centre[0]:.4g}, {centre[1]:.4g}): r(theta) in "
            f"[{star.least_radius:.4g}, {star.largest_radius:.4g}], certified > 0 (closed, "
            f"simple, regular; {len(star.samples)} samples){through}; Assumption 1 certified "
            f"for {len(problem.obstacles)} obstacle(s) against the curve"
        )
    analysis = analyse_path(problem)
    if analysis.radius is not None:
        bound = f"bounded (certified: p != 0 beyond radius {analysis.radius:.4g})"
    else:
        bound = f"bounded in [-{analysis.half:g}, {analysis.half:g}]^2 (exact edge check)"
    return (
        f"path smooth, {bound}, one component ({len(analysis.samples)} samples); "
        f"Assumption 1 certified for {len(problem.obstacles)} obstacle(s)"
    )


def _path_line(problem: ResolvedScenario) -> str:
    """The path as given, for ``describe``."""
    path = problem.scenario.path
    curve = problem.curve
    if curve is None:
        return f"{', '.join(path.expressions)} = 0 in ({', '.join(path.variables)})"
    cx, cy = curve.center
    if path.waypoints is not None:
        given = f"{len(path.waypoints)} waypoints -> the smooth closed curve r(theta) through them"
    else:
        given = "r(theta) = radius_fourier"
    return (
        f"{given} ({curve.harmonics} harmonics) about ({cx:.4g}, {cy:.4g}), patrolled through "
        f"the radial map of Proposition 1, p = |x - c|^2 / r(theta)^2 - 1"
    )


def _patrol_line(problem: ResolvedScenario) -> str:
    """The patrol term, for ``describe``: ``u_p = ...`` or the speed law."""
    control = problem.scenario.control
    if control.speed is None:
        return f"u_p = {control.u_p:g}"
    return (
        f"speed = {control.speed:g} (state-dependent u_p: F0 = delta f_n + v omega g/|g|, "
        f"exactly |v| on the path; taper {SPEED_TAPER:g})"
    )


def describe(problem: ResolvedScenario, source: str) -> str:
    """What a validated scenario contains, for ``patrolnav validate``."""
    scenario = problem.scenario
    control = scenario.control
    robot = scenario.robot
    lines = [
        f"{source}: OK",
        f"  name:        {scenario.name}"
        + (f" - {scenario.description}" if scenario.description else ""),
        f"  path:        {_path_line(problem)}; "
        f"singular set: {problem.synthesis.singular.description}",
        f"  start:       ({scenario.start.x:g}, {scenario.start.y:g}), heading "
        f"{math.degrees(problem.start_heading):.1f} deg"
        + (" (along the initial field)" if scenario.start.theta_deg is None else ""),
        f"  control:     {_patrol_line(problem)}, delta = {control.delta}, avoidance "
        f"{'on' if control.avoidance else 'off'}, speed limit "
        f"{control.speed_limit if control.speed_limit is not None else 'none'} (kinematic), "
        f"control rate {control.control_rate_hz or 'every physics step'}",
        f"  duration:    {scenario.duration_s:g} s",
        f"  robot:       wheels r = {robot.wheel_radius:g} m, track {robot.track_width:g} m, "
        f"footprint R = {robot.footprint_radius:g} m, offset l = {robot.offset:g} m, "
        f"margin {robot.margin:g} m, wheel limit {robot.max_wheel_speed:g} rad/s"
        + (f" (read from {robot.mjcf}: docs/robots.md)" if robot.mjcf else ""),
        f"  checks:      {_path_checks_line(problem)}",
        f"  obstacles:   {len(problem.obstacles)}",
    ]
    for config, ellipse in zip(scenario.obstacles, problem.obstacles, strict=True):
        a, b, angle = ellipse.semi_axes()
        given = (
            f"w = {config.w}"
            if config.w
            else (f"center {list(config.center or ())}, semi-axes {list(config.semi_axes or ())}")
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
