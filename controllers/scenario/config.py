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

from controllers.fields.supervisory import MAX_SPEED
from controllers.fields.switching_law import (
    DEFAULT_BUFFER_M,
    DEFAULT_SAFETY_RATE,
    RENAMED_RULES,
    RULES,
    canonical_rule,
)
from controllers.geometry.motions import KINDS
from controllers.scenario import law_registry as _law_registry
from controllers.scenario.fleet_config import FleetConfig
from controllers.scenario.schema import Key, key

MAX_GAIN = 1e3
"""Largest accepted ``|u_p|`` and ``delta``."""

MAX_COORDINATE = 1e4
"""Largest accepted ``|x|``, ``|y|`` of a start or a centre (path units)."""

_SIMULATED = "the MuJoCo model is simulated for {low:g} to {high:g} {unit}"
"""Why the built-in robot's sizes have a range: the MJCF model of ``models/`` was run at
each end (alone and all together) without warnings or non-finite states. Below 0.01 m
the wheel's inertia heads for MuJoCo's minimum (``wheel_radius = 1e-9`` stops model
compilation), the tyres (0.0125 m half width) need a track of at least 0.05 m, the
casters (at 0.7 R, radius 0.015 m) a footprint of at least 0.05 m; ``offset`` below
0.01 m makes the point-offset linearization's turn rate ``v / l`` unbounded in practice."""

_SIGNED = {"magnitude": True, "axis": "number"}
"""A signed number whose range bounds ``|value|``."""


def _simulated(help: str, within: str, unit: str = "m") -> dict[str, Key]:
    """A size of the built-in robot: the range it was simulated with, a sweep axis."""
    return key(help, unit, within, reason=_SIMULATED, axis="number")


def _coordinate(help: str) -> dict[str, Key]:
    return key(help, "m", f"[0, {MAX_COORDINATE:g}]", **_SIGNED)


def _video(help: str, unit: str, within: str) -> dict[str, Key]:
    return key(help, unit, within, checked_by="render_problem")


DEFAULT_PATH_EXPRESSIONS = ("x^2 + y^2 - 1",)
"""The path when a scenario gives none: the paper's unit circle."""


@dataclass(frozen=True)
class PathConfig:
    """The patrol path, in one of three forms (``docs/paths.md``).

    Each key's meaning, unit and default: its schema entry (the field's metadata,
    :mod:`controllers.scenario.schema`). ``waypoints`` (at least 4, in order, either
    orientation: patrolled through the radial map of Proposition 1) and
    ``radius_fourier`` (``(a0, a1, b1, ..)``) exclude each other and ``expressions``,
    which then keeps its default; ``center`` defaults to the polygon's area centroid
    (waypoints) or ``(0, 0)``.
    """

    expressions: tuple[str, ...] = field(
        default=DEFAULT_PATH_EXPRESSIONS,
        metadata=key("the path polynomials p_1 .. p_s: V = V(p) (Algorithm 1)"),
    )
    variables: tuple[str, ...] = field(
        default=("x", "y"), metadata=key("the variables of the path, obstacles and delta")
    )
    waypoints: tuple[tuple[float, float], ...] | None = field(
        default=None,
        metadata=key(
            "at least 4 points: the smooth star-shaped closed curve through them", unit="m"
        ),
    )
    radius_fourier: tuple[float, ...] | None = field(
        default=None,
        metadata=key(
            "r(theta) = a0 + a1 cos theta + b1 sin theta + ..: a star-shaped curve", unit="m"
        ),
    )
    center: tuple[float, float] | None = field(
        default=None,
        metadata=key("the centre of the radial map (waypoints, radius_fourier)", unit="m"),
    )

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

    kind: str = field(
        metadata=key("how it moves (the keys of each kind: MOTION_KEYS)", choices=KINDS)
    )
    velocity: tuple[float, float] | None = field(
        default=None, metadata=key("linear: the constant velocity", unit="m/s")
    )
    center: tuple[float, float] | None = field(
        default=None, metadata=key("circle: the centre of the circle run", unit="m")
    )
    radius: float | None = field(default=None, metadata=key("circle: its radius", unit="m"))
    period_s: float | None = field(
        default=None, metadata=key("circle: the period, > 0 counter-clockwise", unit="s")
    )
    phase_deg: float | None = field(
        default=None, metadata=key("circle: the starting angle", unit="deg")
    )
    waypoints: tuple[tuple[float, float], ...] | None = field(
        default=None, metadata=key("polyline: the closed polyline run round", unit="m")
    )
    speed: float | None = field(default=None, metadata=key("polyline: the speed", unit="m/s"))
    rate_deg_s: float | None = field(
        default=None, metadata=key("rotation: the spin about the fixed centre", unit="deg/s")
    )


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

    name: str = field(metadata=key("1 to 40 letters, digits, '_' or '-' (default W1, W2, ..)"))
    w: str | None = field(
        default=None, metadata=key("the paper's quadratic w(x, y): W = {w <= 0} (Definition 1)")
    )
    center: tuple[float, float] | None = field(
        default=None, metadata=key("the ellipse's centre (at t = 0 if it moves)", unit="m")
    )
    semi_axes: tuple[float, float] | None = field(
        default=None, metadata=key("the ellipse's semi-axes (with center)", unit="m")
    )
    angle_deg: float | None = field(
        default=None, metadata=key("the first axis' angle (with center)", unit="deg")
    )
    space: str = field(
        default="cspace",
        metadata=key(
            "the ellipse is the C-space obstacle, or the physical shape grown by the robot",
            choices=("cspace", "physical"),
        ),
    )
    motion: MotionConfig | None = field(
        default=None, metadata=key("a table: how the obstacle moves (below); none: static")
    )


@dataclass(frozen=True)
class StartConfig:
    """Initial pose: the controlled point ``(x, y)`` and the heading (degrees).

    ``theta_deg = None`` (the default) faces the robot along the closed loop's
    initial direction of motion (the paper's point model has no heading).
    """

    x: float = field(default=5.0, metadata=_coordinate("the controlled point's start"))
    y: float = field(default=0.0, metadata=_coordinate("the controlled point's start"))
    theta_deg: float | None = field(
        default=None,
        metadata=key("the heading; none: along the loop's first direction", "deg", axis="number"),
    )


@dataclass(frozen=True)
class ControlConfig:
    """Gains of the closed loop (6)/(17) and the controller's rate (the schema has each key).

    ``speed = v``: the path is patrolled at exactly ``|v|`` with a state-dependent
    ``u_p(x)``, ``F0 = delta f_n + v omega g / |g|`` (``docs/paths.md``); it excludes
    ``u_p``, which then keeps its default. ``rule``: ``"robust"`` (rule (14) with the
    safety filter and the commitment, ``docs/safety.md``) or ``"rule14"`` (the old
    spelling ``"paper"`` still works, with a ``RenamedWarning``). ``law``: ``"paper"``
    or a baseline of :data:`LAWS`, all driving the same robot chain.
    """

    u_p: float = field(
        default=1.0,
        metadata=key("the patrol parameter of eq. (6)", "", f"[0, {MAX_GAIN:g}]", **_SIGNED),
    )
    speed: float | None = field(
        default=None,
        metadata=key(
            "the exact patrol speed on any closed path (> 0 along g); excludes u_p",
            "m/s",
            f"(0, {MAX_SPEED:g}]",
            **_SIGNED,
        ),
    )
    delta: float | str = field(
        default=1.0,
        metadata=key(
            "delta > 0 of eq. (6): a number or a polynomial (Remark 2)",
            within=f"(0, {MAX_GAIN:g}]",
            axis="number",
        ),
    )
    avoidance: bool = field(
        default=True, metadata=key("false: beta = 0, the negative control", axis="bool")
    )
    speed_limit: float | None = field(
        default=None,
        metadata=key(
            "kinematic: scale the command to at most this speed", "m/s", "> 0", axis="number"
        ),
    )
    control_rate_hz: float | None = field(
        default=None,
        metadata=key(
            "MuJoCo: how often the controller runs (>= 50 Hz); none: every physics step",
            "Hz",
            "(0, 10000]",
            axis="number",
        ),
    )
    rule: str = field(
        default="robust",
        metadata=key("the switching rule (docs/safety.md)", choices=RULES, axis="rule"),
    )
    safety_buffer: float = field(
        default=DEFAULT_BUFFER_M,
        metadata=key(
            "robust rule: the distance kept from every C-space ellipse",
            "m",
            "(0, 10]",
            axis="number",
            checked_by="SupervisoryField",
        ),
    )
    safety_rate: float = field(
        default=DEFAULT_SAFETY_RATE,
        metadata=key(
            "robust rule: kappa of grad h . u <= kappa (1 - h) |u|",
            "1/m",
            "> 0",
            axis="number",
            checked_by="SafetyFilter",
        ),
    )
    law: str = field(
        default="paper",
        metadata=key(
            "the feedback law: paper or a registered baseline (docs/baselines.md)", axis="law"
        ),
    )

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

    Each key: its schema entry (metres, rad/s). A skid-steer's track is between the two
    sides' mean wheel centres. ``mjcf`` (``docs/robots.md``) is stored as an absolute
    path; with it ``wheel_radius``, ``track_width``, ``footprint_radius`` and
    ``max_wheel_speed`` are read from the model (:mod:`patrolnav_mj.robots.inference`) and
    ``offset`` defaults to ``R / 2``; ``base_body``, ``left_wheels``, ``right_wheels`` and
    ``forward`` are hints where inference cannot decide.
    """

    wheel_radius: float = field(
        default=0.04, metadata=_simulated("the wheel radius r", "[0.01, 0.5]")
    )
    track_width: float = field(
        default=0.2, metadata=_simulated("the distance between the wheel centres", "[0.05, 2]")
    )
    footprint_radius: float = field(
        default=0.12, metadata=_simulated("R: every body point within R of the axle", "[0.05, 2.5]")
    )
    offset: float = field(
        default=0.06, metadata=_simulated("l: the controlled point ahead of the axle", "[0.01, 1]")
    )
    max_wheel_speed: float = field(
        default=50.0, metadata=_simulated("the actuator limit", "[1, 1000]", "rad/s")
    )
    margin: float = field(
        default=0.02,
        metadata=key("extra clearance of the C-space ellipse", "m", "[0, 1]", axis="number"),
    )
    mjcf: str | None = field(
        default=None,
        metadata=key(
            "your own robot's MJCF, relative to the scenario file (docs/robots.md)", axis="mjcf"
        ),
    )
    base_body: str | None = field(
        default=None, metadata=key("hint: the base body (of the free joint)")
    )
    left_wheels: tuple[str, ...] | None = field(
        default=None, metadata=key("hint: the left wheel joints or actuators")
    )
    right_wheels: tuple[str, ...] | None = field(
        default=None, metadata=key("hint: the right wheel joints or actuators")
    )
    forward: str | None = field(
        default=None,
        metadata=key("hint: the heading in the base frame", choices=("+x", "-x", "+y", "-y")),
    )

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

    width: int = field(default=640, metadata=_video("video width, even", "px", "[16, 4096]"))
    height: int = field(default=480, metadata=_video("video height, even", "px", "[16, 4096]"))
    fps: int = field(default=30, metadata=_video("frames per simulated second", "", "[1, 120]"))
    camera: str = field(
        default="overview",
        metadata=key("the video's camera", choices=("overview", "chase", "follow")),
    )


@dataclass(frozen=True)
class FleetRobotConfig:
    """One robot of a fleet (``[[robots]]``): its start, optionally its own path and robot.

    ``path``: the robot patrols its own path (no spacing with the others); ``None``: the
    scenario's ``[path]``, shared with every robot that has none (they spread out along
    it). ``robot``: its own sizes or MJCF (``None``: the scenario's ``[robot]``).
    """

    x: float = field(metadata=_coordinate("the robot's controlled point's start"))
    y: float = field(metadata=_coordinate("the robot's controlled point's start"))
    theta_deg: float | None = field(
        default=None,
        metadata=key("the heading; none: along the loop's first direction", "deg", axis="number"),
    )
    name: str | None = field(
        default=None, metadata=key("the robot's name (default r0, r1, ...): letters, digits, _")
    )
    path: PathConfig | None = field(
        default=None, metadata=key("its own path (a [path] table); none: the shared [path]")
    )
    robot: RobotConfig | None = field(
        default=None, metadata=key("its own robot (a [robot] table); none: the scenario's")
    )


@dataclass(frozen=True)
class Scenario:
    """A complete, validated problem statement."""

    name: str = field(metadata=key("1 to 80 characters: letters, digits, '.', '_', '-'"))
    description: str = field(default="", metadata=key("one line shown by patrolnav scenarios"))
    path: PathConfig = field(default_factory=PathConfig)
    obstacles: tuple[ObstacleConfig, ...] = ()
    start: StartConfig = field(default_factory=StartConfig)
    control: ControlConfig = field(default_factory=ControlConfig)
    duration_s: float = field(
        default=20.0, metadata=key("the simulated time", "s", "(0, 3600]", axis="number")
    )
    robot: RobotConfig = field(default_factory=RobotConfig)
    render: RenderConfig = field(default_factory=RenderConfig)
    robots: tuple[FleetRobotConfig, ...] = ()
    fleet: FleetConfig = field(default_factory=FleetConfig)
