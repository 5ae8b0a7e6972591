"""The one layout the Python chain and its C twin share: printed, never restated by hand.

The C sources of the compiled controller live in real files
(``controllers/robots/csrc/*.c``, shipped as package data) and name every index they
read through ``patrol_layout.h``, which :func:`layout_header` prints from the Python
definitions:

* ``CHAIN_PARAMETERS`` (below): the chain's parameters, ``enum { CAP, ..., NPARAM }``;
* :class:`~controllers.fields.switching_law.Out`: the field's outputs,
  ``enum { F0X, ..., NFIELD }``;
* :data:`~controllers.fields.path_program.PATH_OUTPUTS`: the path program's outputs,
  ``enum { PATH_FX, ..., NPATH }``;
* :data:`~controllers.fields.field_composition.FIELD_HEADER` and
  :data:`~controllers.fields.field_composition.OBSTACLE_DATA`: the field's data,
  ``enum { FU_P, ..., FHEAD }`` and ``enum { O_MX, ..., NOBSTACLE }``;
* :data:`~controllers.robots.braking_governor.ELLIPSE_GEOMETRY`: the governor's rows
  (``NGEOMETRY``);
* ``LOG_COLUMNS``, ``COMMAND_OUTPUTS``, ``CONTROLLER_STATE`` (below): the rollout log's
  row, one command's outputs and the controller's state (``LOG_X``, ``CMD_LEFT``,
  ``STATE_BRANCH`` ...);
* :data:`MOTION_RECORD`, :data:`~controllers.geometry.motions.KINDS`,
  :data:`~controllers.geometry.moving_obstacles.RATE_ROW` and
  :data:`~controllers.fields.moving_field.TIME_OUTPUTS`: the moving obstacles' table
  (``M_KIND ... NMOTION``, ``MOTION_LINEAR ...``), their rates (``R_DMX ... NRATE``) and
  the time terms (``T_DSHIELD_DT ... NTIME``); ``G_MX ... NGEOMETRY`` names the governor's
  row;
* the numbers the chain uses (``BISECTION_STEPS``, ``SCALE_STEPS``, ``REFINE_STEPS``,
  ``BRAKE_DISTANCE_M``, ``MIN_SPEED_FRACTION``, ``NORMAL_RATE``, ``APPROACH_SHARE``, and the
  fleet's ``PASSING_ONSET``, ``REAR_SPEED``).

A C source that reads a name the Python definitions no longer have does not compile
(tested, with ``-Wall -Wextra -Werror``). ``python -m controllers.robots.c_layout``
prints the header (to compile a source file on its own: ``cc -include`` it).
"""

from __future__ import annotations

from importlib import resources

from controllers.fields.field_composition import FIELD_HEADER, OBSTACLE_DATA
from controllers.fields.moving_field import TIME_OUTPUTS
from controllers.fields.passing import PASSING_ONSET, REAR_SPEED
from controllers.fields.path_program import PATH_OUTPUTS
from controllers.fields.switching_law import (
    APPROACH_SHARE,
    BRAKE_DISTANCE_M,
    MIN_SPEED_FRACTION,
    NORMAL_RATE,
    Out,
)
from controllers.geometry.motions import KINDS
from controllers.geometry.moving_obstacles import RATE_ROW
from controllers.robots.braking_governor import (
    BISECTION_STEPS,
    ELLIPSE_GEOMETRY,
    REFINE_STEPS,
    SCALE_STEPS,
)

CHAIN_PARAMETERS = (
    "CAP",
    "GAIN",
    "BAND",
    "HYST",
    "OFFSET",
    "RADIUS",
    "HALF_TRACK",
    "WMAX",
    "SWITCHING",
    "SAFETY",
    "LEVEL",
    "KAPPA",
    "COMMIT",
    "APPROACH_RATE",
    "GOVERNOR",
    "ALPHA",
    "YAW_MAX",
    "LATERAL_MAX",
    "WHEEL_TOP",
    "PERIOD",
    "SERVO_ERROR",
    "SPEED_ERROR",
    "ERROR_DISTANCE",
    "HEADING_DRIFT",
    "TAIL",
    "PASS_SHARE",
    "PASS_NX",
    "PASS_NY",
    "PASS_VX",
    "PASS_VY",
    "PASS_TX",
    "PASS_TY",
    "PASS_PACE",
    "PASS_SIDE",
)
"""The chain's own parameters, in order (``PASS_SHARE ... PASS_PACE``: a fleet's keep-right
view of the command at hand, :func:`~controllers.fields.passing.passing_filtered`'s, written
before each command, and ``PASS_SIDE`` its path's patrol side; 0 for a lone robot); the field's data
follows them, then (with the braking governor) one
:data:`~controllers.robots.braking_governor.ELLIPSE_GEOMETRY` row per obstacle."""

NPARAM_CHAIN = len(CHAIN_PARAMETERS)
"""Index of the field's data in the controller's parameters (``NPARAM`` of the C)."""

LOG_COLUMNS = ("x", "y", "theta", "sigma", "left", "right")
"""Columns of the trajectory log the control step fills (one row per physics step)."""

LOG_POSITION = slice(LOG_COLUMNS.index("x"), LOG_COLUMNS.index("y") + 1)
"""The log's controlled point ``(x, y)`` (m): ``log[:, LOG_POSITION]`` is ``(K, 2)``."""

LOG_HEADING = LOG_COLUMNS.index("theta")
"""The log's base heading (rad)."""

LOG_SIGMA = LOG_COLUMNS.index("sigma")
"""The log's branch ``sigma`` of rule (14) in force."""

LOG_WHEELS = slice(LOG_COLUMNS.index("left"), LOG_COLUMNS.index("right") + 1)
"""The log's wheel commands (rad/s): ``log[:, LOG_WHEELS]`` is ``(K, 2)``."""

LOG_POSE = slice(0, LOG_HEADING + 1)
"""What the state fills (point and heading); the columns after it come from the command."""

COMMAND_OUTPUTS = ("left", "right", "sigma", "braking")
"""What one command returns (``patrol_command``'s ``out``): the wheel commands (rad/s), the
branch ``sigma`` and whether the governor braked (1 or 0)."""

CONTROLLER_STATE = ("branch", "committed", "left", "right")
"""The controller's state between commands: the branch in force, whether the robust rule
committed to it, the governor's last wheel commands (rad/s)."""

MOTION_HEADER = ("count", "feed_forward")
"""The motion table's first entries: how many obstacles, the rates fed forward (1) or not (0)."""

MOTION_RECORD = (
    "kind",
    "ox",
    "oy",
    "vx",
    "vy",
    "cx",
    "cy",
    "radius",
    "frequency",
    "phase",
    "speed",
    "perimeter",
    "rate",
    "npoints",
    "points",
    "e00",
    "e01",
    "e11",
    "rho",
    "weight",
    "a",
    "b",
    "angle",
    "approach",
)
"""One moving obstacle in the C's motion table (:mod:`controllers.robots.c_moving`): the
kind (index in :data:`~controllers.geometry.motions.KINDS`), the
:class:`~controllers.geometry.motions.Motion`'s numbers (``frequency``: ``2 pi / P``;
``perimeter``; ``points``: where its waypoints start in the table), the ellipse at
``t = 0`` (``E``, ``rho``), its shield weight, ``(a, b, angle)`` and its edge speed."""

WAYPOINT = ("x", "y", "length")
"""A polyline's waypoint in the table: the corner (m) and the length (m) of the leg from it."""

SOURCES = (
    "field_composition.c",
    "braking_governor.c",
    "patrol_chain.c",
    "motions.c",
    "moving_chain.c",
    "fleet_chain.c",
    "dispatch.c",
)
"""The C files (``controllers/robots/csrc``): the controller's six, in the order of its
translation unit (after the path), and the control-callback dispatcher's."""


def _enum(names: list[str], count: str) -> str:
    return "enum { " + ", ".join([*names, count]) + " };"


def layout_header(
    parameters: tuple[str, ...] = CHAIN_PARAMETERS,
    log_columns: tuple[str, ...] = LOG_COLUMNS,
) -> str:
    """The text of ``patrol_layout.h`` (the arguments: only for the tests' mismatches)."""
    lines = [
        "/* patrol_layout.h: printed by controllers.robots.c_layout; do not edit */",
        "#ifndef PATROL_LAYOUT_H",
        "#define PATROL_LAYOUT_H",
        _enum(list(parameters), "NPARAM"),
        _enum([name.name for name in Out], "NFIELD"),
        _enum([f"PATH_{name.upper()}" for name in PATH_OUTPUTS], "NPATH"),
        _enum([f"F{name.upper()}" for name in FIELD_HEADER], "FHEAD"),
        _enum([f"O_{name.upper()}" for name in OBSTACLE_DATA], "NOBSTACLE"),
        _enum([f"LOG_{name.upper()}" for name in log_columns], "NLOG"),
        _enum([f"CMD_{name.upper()}" for name in COMMAND_OUTPUTS], "NCMD"),
        _enum([f"STATE_{name.upper()}" for name in CONTROLLER_STATE], "NSTATE"),
        _enum([f"G_{name.upper()}" for name in ELLIPSE_GEOMETRY], "NGEOMETRY_ROW"),
        _enum([f"MT_{name.upper()}" for name in MOTION_HEADER], "MT_HEAD"),
        _enum([f"M_{name.upper()}" for name in MOTION_RECORD], "NMOTION"),
        _enum([f"W_{name.upper()}" for name in WAYPOINT], "NWAYPOINT"),
        _enum([f"MOTION_{name.upper()}" for name in KINDS], "NKINDS"),
        _enum([f"R_{name.upper()}" for name in RATE_ROW], "NRATE"),
        _enum([f"T_{name.upper()}" for name in TIME_OUTPUTS], "NTIME"),
        f"#define NHEADER {len(FIELD_HEADER)}",
        f"#define NROW {len(OBSTACLE_DATA)}",
        f"#define NGEOMETRY {len(ELLIPSE_GEOMETRY)}",
        f"#define BISECTION_STEPS {BISECTION_STEPS}",
        f"#define SCALE_STEPS {SCALE_STEPS}",
        f"#define REFINE_STEPS {REFINE_STEPS}",
        f"#define BRAKE_DISTANCE_M {BRAKE_DISTANCE_M!r}",
        f"#define MIN_SPEED_FRACTION {MIN_SPEED_FRACTION!r}",
        f"#define NORMAL_RATE {NORMAL_RATE!r}",
        f"#define APPROACH_SHARE {APPROACH_SHARE!r}",
        f"#define PASSING_ONSET {PASSING_ONSET!r}",
        f"#define REAR_SPEED {REAR_SPEED!r}",
        "#endif",
    ]
    return "\n".join(lines) + "\n"


def source_text(name: str) -> str:
    """The text of one of :data:`SOURCES` (package data)."""
    if name not in SOURCES:
        raise ValueError(f"no C source {name!r} (the sources: {', '.join(SOURCES)})")
    return resources.files("controllers.robots").joinpath("csrc", name).read_text()


if __name__ == "__main__":
    print(layout_header(), end="")
