"""A scenario resolved once into the objects every consumer shares.

:func:`resolve` parses the path and the obstacles, runs Algorithm 1 (or, for a
path given by waypoints or ``radius_fourier``, builds the star-shaped curve and
its pulled-back circle fields: :mod:`controllers.geometry.closed_curves`,
:mod:`controllers.algebra.star_paths`), builds the C-space and the physical
ellipses, the supervisory closed loop (17) and the start checks, and returns one
frozen :class:`ResolvedScenario`. Validation
(:mod:`patrolnav_mj.scenarios.validation`) adds the certified path samples; the
MuJoCo scene, the rollout, the dm_control environment, the kinematic simulator,
the videos and the figures read it and recompute none of it.

Errors are :class:`~controllers.support.errors.InputError` lines that name the
key (``path.expressions[0]: ...``, ``obstacles[1] (W2): ...``); the caller
prefixes the source file.
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
import sympy as sp

from controllers.algebra.algorithm1 import synthesize
from controllers.algebra.expressions import parse_polynomial, parse_variables
from controllers.algebra.path_synthesis import PathSynthesis
from controllers.algebra.star_paths import FourierRadius, star_synthesis
from controllers.fields.moving_field import MovingField
from controllers.fields.supervisory import SupervisoryField
from controllers.geometry.closed_curves import curve_from_fourier, curve_from_waypoints
from controllers.geometry.footprint import (
    enclosing_cspace_ellipse,
    physical_obstacle,
    robot_fits_footprint,
)
from controllers.geometry.moving_obstacles import MovingEllipse, moved
from controllers.geometry.obstacles import Ellipse
from controllers.geometry.path import PathGeometry
from controllers.scenario.config import (
    DEFAULT_PATH_EXPRESSIONS,
    ObstacleConfig,
    PathConfig,
    RobotConfig,
    Scenario,
)
from controllers.scenario.motion_resolution import has_motion, obstacle_motion, placed_config
from controllers.support.errors import InputError

SINGULAR_START_DISTANCE = 0.01
"""A start closer than this (path units) to the singular set is rejected."""

PATH_CACHE_SIZE = 32
"""Paths whose synthesis and geometry are kept in memory (least recently used first out)."""

_PATH_LOCK = threading.Lock()
_PATHS: OrderedDict[str, tuple[PathSynthesis, PathGeometry]] = OrderedDict()


def path_fields(key: str, build: Callable[[], PathSynthesis]) -> tuple[PathSynthesis, PathGeometry]:
    """The path's synthesis and geometry, built once per path (``key``: the path's text).

    A sweep resolves thousands of scenarios on a few paths: Algorithm 1 (a forked,
    budgeted sympy computation), the star-shaped construction and the compiled
    geometry run once per path, and every scenario on it shares the objects (they
    are read-only). Errors are not cached: a path that fails fails again.
    """
    with _PATH_LOCK:
        known = _PATHS.get(key)
        if known is not None:
            _PATHS.move_to_end(key)
            return known
    synthesis = build()
    fields = (synthesis, PathGeometry(synthesis))
    with _PATH_LOCK:
        _PATHS[key] = fields
        while len(_PATHS) > PATH_CACHE_SIZE:
            _PATHS.popitem(last=False)
    return fields


@dataclass(frozen=True, eq=False)
class ResolvedScenario:
    """A scenario resolved into the math objects (built by :func:`resolve` only).

    Attributes:
      scenario: the configuration.
      variables: the path's symbols ``(x, y)``.
      polynomials: the parsed path polynomials ``p_i`` (one for the closed loop); for a
        star-shaped path, its (non-polynomial) ``p`` of :mod:`controllers.algebra.star_paths`.
      synthesis: Algorithm 1's output for the path, or the star-shaped path's fields.
      obstacles: the C-space ellipses ``W_i`` (``space = "physical"`` ones already grown).
      field: the supervisory closed loop (17).
      geometry: distance/tangent helpers for metrics.
      start_problems: why the start cannot be simulated (empty when it can):
        inside or too close to a ``W_i``, or next to the singular set.
      path_samples: points ``(M, 2)`` of the real path (m), certified by validation
        (:func:`controllers.scenario.path_checks.analyse_path`); ``None`` until then.
      curve: the star-shaped curve ``|x - c| = r(theta)`` of a path given by waypoints or
        ``radius_fourier`` (checked closed, simple, regular when built); ``None`` for a
        polynomial path.
      motions: ``()`` when no obstacle moves (every consumer's static path); else one
        :class:`~controllers.geometry.moving_obstacles.MovingEllipse` per ``W_i`` (a
        static one with zero velocity). ``obstacles`` are then the ``W_i`` at ``t = 0``.
    """

    scenario: Scenario
    variables: tuple[sp.Symbol, ...]
    polynomials: tuple[sp.Expr, ...]
    synthesis: PathSynthesis
    obstacles: tuple[Ellipse, ...]
    field: SupervisoryField
    geometry: PathGeometry
    start_problems: tuple[str, ...] = ()
    path_samples: np.ndarray | None = None
    curve: FourierRadius | None = None
    motions: tuple[MovingEllipse, ...] = ()

    @property
    def moving(self) -> bool:
        """Whether an obstacle moves (the time-varying barrier is then in force)."""
        return bool(self.motions)

    @cached_property
    def timed_field(self) -> MovingField:
        """The field with the obstacles' motions (time-varying barriers), built once."""
        if not self.motions:
            raise ValueError("no obstacle of this scenario moves")
        return MovingField(self.field, self.motions)

    @cached_property
    def physical_motions(self) -> tuple[MovingEllipse, ...]:
        """The physical obstacles, moving with their ``W_i`` (``()`` when none moves)."""
        return tuple(
            moved(shape, motion)
            for shape, motion in zip(self.physical_obstacles, self.motions, strict=True)
        )

    @property
    def start_point(self) -> tuple[float, float]:
        """The controlled point's start ``(x, y)``."""
        return self.scenario.start.x, self.scenario.start.y

    @property
    def start_heading(self) -> float:
        """The start heading (rad): given, or along the initial field (17) at the start."""
        if self.scenario.start.theta_deg is not None:
            return math.radians(self.scenario.start.theta_deg)
        ux, uy = self.field.rule_field(self.start_point)
        if ux == 0 and uy == 0:
            return 0.0
        return math.atan2(uy, ux)

    @cached_property
    def physical_obstacles(self) -> tuple[Ellipse, ...]:
        """The solid obstacles the MuJoCo scene places (computed once, on first use).

        Each ``W_i`` shrunk by the robot's reach ``R + l`` and margin
        (:func:`~controllers.geometry.footprint.physical_obstacle`). Validation reads
        it after Assumption 1, so an obstacle on the path is reported as such first.

        Raises:
          InputError: a ``W_i`` too thin to hold a solid obstacle, naming it.
        """
        robot = self.scenario.robot
        solids = []
        for index, ellipse in enumerate(self.obstacles):
            try:
                solids.append(physical_obstacle(ellipse, robot.reach + robot.margin))
            except InputError as error:
                name = self.scenario.obstacles[index].name
                raise InputError(f"obstacles[{index}] ({name}): {error}") from None
        return tuple(solids)

    def with_path_samples(self, samples: np.ndarray) -> ResolvedScenario:
        """The same scenario carrying the certified path samples ``(M, 2)``."""
        return replace(self, path_samples=np.asarray(samples, dtype=float))


def obstacle_ellipse(
    config: ObstacleConfig, variables: tuple[sp.Symbol, ...], robot: RobotConfig
) -> Ellipse:
    """The C-space ellipse ``W_i`` of one obstacle configuration."""
    if config.w is not None:
        shape = Ellipse.from_expression(config.name, config.w, variables)
    elif config.center is not None and config.semi_axes is not None:
        shape = Ellipse.from_axes(
            config.name, config.center, config.semi_axes, math.radians(config.angle_deg or 0.0)
        )
    else:
        raise InputError(f"obstacle {config.name!r}: give w, or center and semi_axes")
    if config.space == "cspace":
        return shape
    if config.space == "physical":
        return enclosing_cspace_ellipse(shape, robot.reach + robot.margin)
    raise InputError(f"obstacle {config.name!r}: space must be 'cspace' or 'physical'")


def path_variables(path: PathConfig) -> tuple[sp.Symbol, ...]:
    """The path's variables, parsed (errors name the key)."""
    try:
        return parse_variables(path.variables)
    except InputError as error:
        raise InputError(f"path.variables: {error}") from None


def check_path_form(path: PathConfig) -> None:
    """One form of path: expressions, waypoints or ``radius_fourier`` (``center``: the last two).

    Raises:
      InputError: two forms given, or ``center`` without a star-shaped form.
    """
    if path.waypoints is not None and path.radius_fourier is not None:
        raise InputError("path: give waypoints or radius_fourier, not both")
    if path.star_shaped and tuple(path.expressions) != DEFAULT_PATH_EXPRESSIONS:
        given = "waypoints" if path.waypoints is not None else "radius_fourier"
        raise InputError(f"path: give expressions or {given}, not both")
    if path.center is not None and not path.star_shaped:
        raise InputError("path.center: only applies to waypoints and radius_fourier paths")


def star_curve(path: PathConfig) -> FourierRadius:
    """The star-shaped curve of a waypoints or ``radius_fourier`` path (checked, keys named)."""
    if path.waypoints is not None:
        return curve_from_waypoints(path.waypoints, path.center)
    if path.radius_fourier is None:
        raise InputError("path: not a star-shaped path (no waypoints or radius_fourier)")
    return curve_from_fourier(path.radius_fourier, path.center)


def closed_loop_path(scenario: Scenario) -> tuple[tuple[sp.Symbol, ...], tuple[sp.Expr, ...]]:
    """The path's variables and polynomials, parsed once (errors name the key).

    The closed loop needs one polynomial in two variables (``patrolnav synth``
    takes other inputs).
    """
    path = scenario.path
    variables = path_variables(path)
    if len(variables) != 2 or len(path.expressions) != 1:
        raise InputError(
            f"path: the closed loop needs one expression in two variables "
            f"(got {len(path.expressions)} in {len(variables)}); use 'patrolnav synth' "
            "for other inputs"
        )
    polynomials = []
    for index, text in enumerate(path.expressions):
        try:
            polynomial = parse_polynomial(text, variables)
        except InputError as error:
            raise InputError(f"path.expressions[{index}]: {error}") from None
        if polynomial.is_number:
            raise InputError(
                f"path.expressions[{index}]: {text!r} is a constant: the path is empty"
            )
        polynomials.append(polynomial)
    return variables, tuple(polynomials)


def resolve(scenario: Scenario, *, avoidance: bool | None = None) -> ResolvedScenario:
    """Synthesise the fields, build the obstacles and the closed loop, check the start.

    Args:
      scenario: the configuration.
      avoidance: override ``scenario.control.avoidance`` (``False``: negative control).

    Raises:
      InputError: a path or obstacle that cannot be built, naming its key.
    """
    check_path_form(scenario.path)
    curve: FourierRadius | None = None
    synthesis: PathSynthesis
    if scenario.path.star_shaped:
        variables = path_variables(scenario.path)
        if len(variables) != 2:
            raise InputError(
                f"path.variables: a waypoint or radius_fourier path lives in the plane: two "
                f"variables (got {len(variables)})"
            )
        curve = star_curve(scenario.path)
    else:
        variables, polynomials = closed_loop_path(scenario)
    robot = scenario.robot
    if robot.mjcf is None and not robot_fits_footprint(robot):  # an own robot's R is measured
        raise InputError(
            f"robot: the wheels (track_width {robot.track_width}, wheel_radius "
            f"{robot.wheel_radius}) stick out of footprint_radius {robot.footprint_radius}"
        )
    if curve is not None:
        star = curve
        key = "star|" + repr(star) + "|" + sp.srepr(variables)
        synthesis, geometry = path_fields(key, lambda: star_synthesis(star, variables))
        polynomials = synthesis.p
    else:
        key = "polynomial|" + sp.srepr((tuple(polynomials), variables))
        synthesis, geometry = path_fields(key, lambda: synthesize(list(polynomials), variables))
    obstacles = []
    motions = []
    moving = has_motion(scenario)
    for index, config in enumerate(scenario.obstacles):
        try:
            config = placed_config(config)
            obstacles.append(obstacle_ellipse(config, variables, scenario.robot))
            if moving:
                motions.append(obstacle_motion(config, obstacles[-1]))
        except InputError as error:
            raise InputError(f"obstacles[{index}] ({config.name}): {error}") from None
    use_avoidance = scenario.control.avoidance if avoidance is None else avoidance
    closed_loop = SupervisoryField(
        synthesis,
        tuple(obstacles),
        u_p=scenario.control.u_p,
        speed=scenario.control.speed,
        delta=scenario.control.delta,
        avoidance=use_avoidance,
        rule=scenario.control.rule,
        safety_buffer=scenario.control.safety_buffer,
        safety_rate=scenario.control.safety_rate,
    )
    resolved = ResolvedScenario(
        scenario,
        variables,
        polynomials,
        synthesis,
        tuple(obstacles),
        closed_loop,
        geometry,
        curve=curve,
        motions=tuple(motions),
    )
    return replace(resolved, start_problems=tuple(start_problems(resolved)))


def start_room(problem: ResolvedScenario) -> float:
    """The least distance (m) from the start to every ``W_i``: the buffer, or the offset ``l``.

    Under the robust rule the start must lie outside the safety buffer (its guarantee
    of ``buffer`` metres holds from there); under the paper's rule it must be at least
    the offset ``l`` away, the distance the controlled point swings when the robot
    turns in place to its first heading.
    """
    if problem.field.safety is not None:
        return problem.field.safety.buffer
    return problem.scenario.robot.offset


def start_problems(problem: ResolvedScenario) -> list[str]:
    """Why the start cannot be simulated (empty when it can).

    Inside an obstacle, closer to one than :func:`start_room` (no room to stop and
    turn), or on or next to the singular set where the field vanishes.
    """
    x, y = problem.start_point
    reasons = []
    room = start_room(problem)
    for obstacle in problem.obstacles:
        if float(obstacle.w(np.array([x, y]))) <= 0:
            reasons.append(f"the start ({x:g}, {y:g}) is inside obstacle {obstacle.name!r}")
            continue
        if not problem.field.has_switching:
            continue
        # w >= rho^2 ((1 + room/b)^2 - 1) already proves the distance >= room (the
        # homothety bound of docs/safety.md): the exact distance only when needed
        smallest = obstacle.semi_axes()[1]
        level = obstacle.rho**2 * ((1.0 + room / smallest) ** 2 - 1.0)
        if float(obstacle.w(np.array([x, y]))) >= level:
            continue
        gap = float(obstacle.distance(np.array([[x, y]]))[0])
        if gap < room:
            reasons.append(
                f"the start ({x:g}, {y:g}) is {gap:.3g} m from obstacle {obstacle.name!r}, "
                f"closer than {room:g} m: the robot has no room to stop and turn there "
                + (
                    "(the robust rule's safety buffer; lower [control] safety_buffer or move the "
                    "start)"
                    if problem.field.safety is not None
                    else "(turning in place swings the controlled point by the offset l)"
                )
            )
    singular = problem.synthesis.singular
    distance = singular.distance((x, y))
    if distance is None:
        distance = float(np.linalg.norm(problem.geometry.gradient(np.array([[x, y]]))[0]))
    if distance < SINGULAR_START_DISTANCE:
        reasons.append(
            f"the start ({x:g}, {y:g}) is {distance:.3g} from the singular set "
            f"({singular.description}), where the field vanishes and the robot would stall"
        )
    return reasons
