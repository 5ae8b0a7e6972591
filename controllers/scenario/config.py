"""Scenario configuration: frozen dataclasses with defaults, resolved once into the math objects.

A :class:`Scenario` is the whole problem statement: the path, the obstacles,
the start, the gains of the closed loop, the robot and the render defaults.
Files (TOML) are parsed into it and validated at the edge
(:mod:`patrolnav_mj.scenarios.files`); :func:`resolve` turns it into the
synthesised fields, the C-space ellipses and the supervisory field.

Units: path units (metres in the MuJoCo scenes), seconds (MuJoCo) or the
paper's time units (kinematic), radians inside the code, degrees in files.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from controllers.algebra.algorithm1 import Synthesis, synthesize
from controllers.algebra.expressions import parse_polynomial, parse_variables
from controllers.fields.supervisory import SupervisoryField
from controllers.fields.switching_law import DEFAULT_BUFFER_M, DEFAULT_SAFETY_RATE
from controllers.geometry.obstacles import Ellipse
from controllers.geometry.path import PathGeometry
from controllers.support.errors import InputError


@dataclass(frozen=True)
class PathConfig:
    """The patrol path ``V = V(p_1, .., p_s)``: expressions and their variables (in order)."""

    expressions: tuple[str, ...] = ("x^2 + y^2 - 1",)
    variables: tuple[str, ...] = ("x", "y")


@dataclass(frozen=True)
class ObstacleConfig:
    """One obstacle, given either as the paper's quadratic ``w`` or by centre/semi-axes/angle.

    ``space = "cspace"``: the ellipse is the paper's C-space obstacle (Definition 1).
    ``space = "physical"``: the ellipse is the physical shape; its C-space
    obstacle is the smallest enclosing ellipse of the shape grown by the robot's
    footprint (``R + l`` plus the margin).
    """

    name: str
    w: str | None = None
    center: tuple[float, float] | None = None
    semi_axes: tuple[float, float] | None = None
    angle_deg: float | None = None
    space: str = "cspace"


@dataclass(frozen=True)
class StartConfig:
    """Initial pose: the controlled point ``(x, y)`` and the heading (degrees).

    ``theta_deg = None`` (the default) faces the robot along the closed loop's
    initial direction of motion (the paper's point model has no heading).
    """

    x: float = 5.0
    y: float = 0.0
    theta_deg: float | None = None


@dataclass(frozen=True)
class ControlConfig:
    """Gains of the closed loop (6)/(17) and the controller's rate.

    Attributes:
      u_p: patrol parameter of eq. (6).
      delta: ``delta > 0``: a number or a polynomial expression (Remark 2).
      avoidance: ``False`` sets ``beta = 0`` (negative control).
      speed_limit: kinematic mode only: scale the command to at most this speed
        (orbit-preserving); ``None`` integrates (17) as printed.
      control_rate_hz: MuJoCo mode: how often the controller runs (Hz); ``None``
        means every physics step.
      rule: the switching rule: ``"robust"`` (rule (14) with the safety filter and the
        commitment, ``docs/safety.md``) or ``"paper"`` (rule (14) alone).
      safety_buffer: robust rule: the distance (m) kept from every C-space ellipse.
      safety_rate: robust rule: ``kappa`` (1/m) of ``grad h . u <= kappa (1 - h) |u|``.
    """

    u_p: float = 1.0
    delta: float | str = 1.0
    avoidance: bool = True
    speed_limit: float | None = None
    control_rate_hz: float | None = None
    rule: str = "robust"
    safety_buffer: float = DEFAULT_BUFFER_M
    safety_rate: float = DEFAULT_SAFETY_RATE


@dataclass(frozen=True)
class RobotConfig:
    """The differential-drive robot (MuJoCo mode; ``offset`` also for the kinematic unicycle).

    Attributes (metres, rad/s):
      wheel_radius, track_width: wheel radius and distance between the wheel centres.
      footprint_radius: ``R``, every body point lies within ``R`` of the axle centre.
      offset: ``l``, distance of the controlled point ``P`` ahead of the axle.
      max_wheel_speed: actuator limit (rad/s); wheels are scaled together below it.
      margin: extra clearance between the physical obstacle grown by ``R + l`` and
        the C-space ellipse (m).
    """

    wheel_radius: float = 0.04
    track_width: float = 0.2
    footprint_radius: float = 0.12
    offset: float = 0.06
    max_wheel_speed: float = 50.0
    margin: float = 0.02

    @property
    def reach(self) -> float:
        """``R + l``: the body lies in the disk of this radius around ``P``."""
        return self.footprint_radius + self.offset

    @property
    def max_speed(self) -> float:
        """Top linear speed ``r * max_wheel_speed`` (m/s)."""
        return self.wheel_radius * self.max_wheel_speed


@dataclass(frozen=True)
class RenderConfig:
    """Video defaults."""

    width: int = 640
    height: int = 480
    fps: int = 30
    camera: str = "overview"


@dataclass(frozen=True)
class Scenario:
    """A complete, validated problem statement."""

    name: str
    description: str = ""
    path: PathConfig = field(default_factory=PathConfig)
    obstacles: tuple[ObstacleConfig, ...] = ()
    start: StartConfig = field(default_factory=StartConfig)
    control: ControlConfig = field(default_factory=ControlConfig)
    duration_s: float = 20.0
    robot: RobotConfig = field(default_factory=RobotConfig)
    render: RenderConfig = field(default_factory=RenderConfig)


@dataclass(frozen=True)
class ResolvedScenario:
    """A scenario resolved into the math objects.

    Attributes:
      scenario: the configuration.
      synthesis: Algorithm 1's output for the path.
      obstacles: the C-space ellipses (``space = "physical"`` ones already grown).
      field: the supervisory closed loop (17).
      geometry: distance/tangent helpers for metrics.
    """

    scenario: Scenario
    synthesis: Synthesis
    obstacles: tuple[Ellipse, ...]
    field: SupervisoryField
    geometry: PathGeometry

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


def obstacle_ellipse(config: ObstacleConfig, variables: tuple, robot: RobotConfig) -> Ellipse:
    """The C-space ellipse of one obstacle configuration."""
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
        from controllers.geometry.footprint import enclosing_cspace_ellipse

        return enclosing_cspace_ellipse(shape, robot.reach + robot.margin)
    raise InputError(f"obstacle {config.name!r}: space must be 'cspace' or 'physical'")


def resolve(scenario: Scenario, *, avoidance: bool | None = None) -> ResolvedScenario:
    """Synthesise the fields and build the closed loop of a scenario.

    Args:
      scenario: the configuration.
      avoidance: override ``scenario.control.avoidance`` (``False``: negative control).
    """
    variables = parse_variables(scenario.path.variables)
    polynomials = [parse_polynomial(text, variables) for text in scenario.path.expressions]
    synthesis = synthesize(polynomials, variables)
    obstacles = tuple(
        obstacle_ellipse(config, variables, scenario.robot) for config in scenario.obstacles
    )
    use_avoidance = scenario.control.avoidance if avoidance is None else avoidance
    closed_loop = SupervisoryField(
        synthesis,
        obstacles,
        u_p=scenario.control.u_p,
        delta=scenario.control.delta,
        avoidance=use_avoidance,
        rule=scenario.control.rule,
        safety_buffer=scenario.control.safety_buffer,
        safety_rate=scenario.control.safety_rate,
    )
    return ResolvedScenario(scenario, synthesis, obstacles, closed_loop, PathGeometry(synthesis))
