"""Scenario configuration: frozen dataclasses with defaults (what a scenario file says).

A :class:`Scenario` is the whole problem statement: the path, the obstacles,
the start, the gains of the closed loop, the robot and the render defaults.
Files (TOML) are parsed into it and validated at the edge
(:mod:`patrolnav_mj.scenarios.files`); :func:`controllers.scenario.resolved.resolve`
turns it, once, into the math objects every consumer shares.

Units: path units (metres in the MuJoCo scenes), seconds (MuJoCo) or the
paper's time units (kinematic), radians inside the code, degrees in files.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from controllers.fields.switching_law import (
    DEFAULT_BUFFER_M,
    DEFAULT_SAFETY_RATE,
    RENAMED_RULES,
    canonical_rule,
)
from controllers.scenario import law_registry as _law_registry

DEFAULT_PATH_EXPRESSIONS = ("x^2 + y^2 - 1",)
"""The path when a scenario gives none: the paper's unit circle."""


@dataclass(frozen=True)
class PathConfig:
    """The patrol path, in one of three forms (``docs/paths.md``).

    Attributes:
      expressions: ``V = V(p_1, .., p_s)``: polynomial texts (Algorithm 1).
      variables: the path variables, in order (also the variables of the obstacles'
        ``w`` and of ``delta``).
      waypoints: ``((x, y), ...)`` (path units), at least 4: the smooth star-shaped
        closed curve through them in this order (either orientation), patrolled through
        the radial map of Proposition 1; ``None`` for a polynomial path.
      radius_fourier: ``(a0, a1, b1, a2, b2, ...)`` (path units): the star-shaped curve
        ``|x - c| = a0 + sum_k a_k cos k theta + b_k sin k theta``; ``None`` otherwise.
      center: ``c`` of the radial map (path units) for ``waypoints`` (default: the
        polygon's area centroid) or ``radius_fourier`` (default ``(0, 0)``).

    ``waypoints`` and ``radius_fourier`` exclude each other and ``expressions`` (which
    then keeps its default).
    """

    expressions: tuple[str, ...] = DEFAULT_PATH_EXPRESSIONS
    variables: tuple[str, ...] = ("x", "y")
    waypoints: tuple[tuple[float, float], ...] | None = None
    radius_fourier: tuple[float, ...] | None = None
    center: tuple[float, float] | None = None

    @property
    def star_shaped(self) -> bool:
        """Whether the path is a star-shaped curve (waypoints or ``radius_fourier``)."""
        return self.waypoints is not None or self.radius_fourier is not None


@dataclass(frozen=True)
class MotionConfig:
    """How an obstacle moves (``docs/validation.md``, "Moving obstacles"); units m, s, degrees.

    ``kind``: ``"linear"`` (``velocity``, m/s, for ever), ``"circle"`` (the centre runs on
    the circle ``center``, ``radius`` with period ``period_s``, > 0 counter-clockwise,
    starting at the angle ``phase_deg``), ``"polyline"`` (the centre runs round the
    closed polyline ``waypoints`` at ``speed`` m/s from the first waypoint) or
    ``"rotation"`` (the ellipse spins about its fixed centre at ``rate_deg_s``).
    Only the keys of the kind are given.
    """

    kind: str
    velocity: tuple[float, float] | None = None
    center: tuple[float, float] | None = None
    radius: float | None = None
    period_s: float | None = None
    phase_deg: float | None = None
    waypoints: tuple[tuple[float, float], ...] | None = None
    speed: float | None = None
    rate_deg_s: float | None = None


@dataclass(frozen=True)
class ObstacleConfig:
    """One obstacle, given either as the paper's quadratic ``w`` or by centre/semi-axes/angle.

    ``space = "cspace"``: the ellipse is the paper's C-space obstacle (Definition 1).
    ``space = "physical"``: the ellipse is the physical shape; its C-space
    obstacle is the smallest enclosing ellipse of the shape grown by the robot's
    footprint (``R + l`` plus the margin).

    ``motion``: ``None`` (static) or how the obstacle moves; ``center`` is then its
    centre at ``t = 0`` (omitted for ``"circle"`` and ``"polyline"``, whose motion
    places it).
    """

    name: str
    w: str | None = None
    center: tuple[float, float] | None = None
    semi_axes: tuple[float, float] | None = None
    angle_deg: float | None = None
    space: str = "cspace"
    motion: MotionConfig | None = None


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
      speed: ``None`` (the paper's constant ``u_p``), or the patrol speed ``v`` (path units
        per time unit: m/s in MuJoCo): the path is patrolled at exactly ``|v|`` (along
        ``g``, counterclockwise, for ``v > 0``) with a state-dependent ``u_p(x)``:
        ``F0 = delta f_n + v omega g / |g|`` (``docs/paths.md``). Excludes ``u_p``, which
        then keeps its default.
      delta: ``delta > 0``: a number or a polynomial expression (Remark 2).
      avoidance: ``False`` sets ``beta = 0`` (negative control).
      speed_limit: kinematic mode only: scale the command to at most this speed
        (orbit-preserving); ``None`` integrates (17) as printed.
      control_rate_hz: MuJoCo mode: how often the controller runs (Hz); ``None``
        means every physics step.
      rule: the switching rule: ``"robust"`` (rule (14) with the safety filter and the
        commitment, ``docs/safety.md``) or ``"rule14"`` (rule (14) alone; the old
        spelling ``"paper"`` still works, with a ``RenamedWarning``).
      safety_buffer: robust rule: the distance (m) kept from every C-space ellipse.
      safety_rate: robust rule: ``kappa`` (1/m) of ``grad h . u <= kappa (1 - h) |u|``.
      law: the feedback law: ``"paper"`` (the closed loop (17) with ``rule``) or a
        baseline of :data:`LAWS` (``docs/baselines.md``): ``"gvf"``, ``"gvf-cbf"``,
        ``"potential"``; they drive the same robot chain.
    """

    u_p: float = 1.0
    speed: float | None = None
    delta: float | str = 1.0
    avoidance: bool = True
    speed_limit: float | None = None
    control_rate_hz: float | None = None
    rule: str = "robust"
    safety_buffer: float = DEFAULT_BUFFER_M
    safety_rate: float = DEFAULT_SAFETY_RATE
    law: str = "paper"

    def __post_init__(self) -> None:
        if self.rule in RENAMED_RULES:  # an old spelling: stored under its new name
            object.__setattr__(self, "rule", canonical_rule(self.rule))


LAWS = _law_registry.LAWS
"""The feedback laws a scenario can select (``[control] law``): the live registry of
:mod:`controllers.scenario.law_registry` (``"paper"``, ``"gvf"``, ``"gvf-cbf"``,
``"potential"`` and any registered later)."""


@dataclass(frozen=True)
class RobotConfig:
    """The differential-drive robot (MuJoCo mode; ``offset`` also for the kinematic unicycle).

    Attributes (metres, rad/s):
      wheel_radius, track_width: wheel radius and distance between the wheel centres
        (a skid-steer's: between the two sides' mean wheel centres).
      footprint_radius: ``R``, every body point lies within ``R`` of the axle centre.
      offset: ``l``, distance of the controlled point ``P`` ahead of the axle.
      max_wheel_speed: actuator limit (rad/s); wheels are scaled together below it.
      margin: extra clearance between the physical obstacle grown by ``R + l`` and
        the C-space ellipse (m).
      mjcf: the user's own robot (``docs/robots.md``): the absolute path of its MJCF file
        (relative to the scenario file in TOML), or ``None`` for ``models/robot.xml``. With
        it, ``wheel_radius``, ``track_width``, ``footprint_radius`` and ``max_wheel_speed``
        are read from the model (:mod:`patrolnav_mj.robots.inference`), and ``offset``
        defaults to ``R / 2``.
      base_body: hint: the robot's base body (the body of its free joint).
      left_wheels, right_wheels: hints: the wheel joints (or their actuators) of each side,
        several for a skid-steer.
      forward: hint: the heading in the base body's frame, ``"+x"``, ``"-x"``, ``"+y"`` or
        ``"-y"``.
    """

    wheel_radius: float = 0.04
    track_width: float = 0.2
    footprint_radius: float = 0.12
    offset: float = 0.06
    max_wheel_speed: float = 50.0
    margin: float = 0.02
    mjcf: str | None = None
    base_body: str | None = None
    left_wheels: tuple[str, ...] | None = None
    right_wheels: tuple[str, ...] | None = None
    forward: str | None = None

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
