"""The compiled controller with the obstacles and the gains as data: one library per path.

:mod:`controllers.robots.c_controller` prints the whole closed-loop field (17) of a
scenario, obstacles included, from its sympy expressions, so each new set of
obstacles (or gains) costs a code generation and a C compile (0.1-0.3 s). Here
the C program is generated from the *path* alone: a sub-expression program
(:func:`controllers.algebra.programs.cse_program`) prints

    out = (fx, fy, gx, gy, dgx/dx, dgx/dy, dgy/dx, dgy/dy, p, dp/dx, dp/dy)

with ``f = F_SCALE f_alg`` and ``g`` of Algorithm 1, and a fixed C function adds the
rest of the field from data (``prm[NPARAM + ...]``, after the controller's own
parameters): ``F0 = delta f + u_p g``; for each ``W_i = {(x - m)' E (x - m) -
rho^2 <= 0}`` its ``w_i``, gradient and Hessian; ``beta = sum 1/w_i`` with its
gradient and Hessian; ``K = beta p^2 g``; ``phi = grad beta . g`` and its
gradient ``H_beta g + J_g' grad beta``; the shield ``sum c_i / w_i`` and its
gradient. The controller chain is ``c_controller``'s, unchanged but for the field
call, which passes the data. A sweep over obstacles, ``u_p``, a numeric ``delta``,
the robot and the start therefore compiles once per path.

The values agree with the sympy-printed field to rounding (about 1e-15 relative;
tested), not bit for bit: rollouts with it follow ``patrolnav run``'s to rounding.
What it does not cover (the speed law ``[control] speed``, a polynomial ``delta``,
a path that is not one polynomial of Algorithm 1) :func:`parametric_controller`
returns ``None`` for, and the caller uses :func:`~controllers.robots.c_controller.
native_controller`. This module never imports mujoco.
"""

from __future__ import annotations

import ctypes
import hashlib
import threading
from pathlib import Path

import numpy as np
import sympy as sp
from sympy.printing.c import C99CodePrinter

from controllers.algebra.algorithm1 import Synthesis
from controllers.algebra.programs import cse_program
from controllers.fields.supervisory import F_SCALE, FIELD_OUTPUTS
from controllers.fields.switching_law import BRAKE_DISTANCE_M, MIN_SPEED_FRACTION, NORMAL_RATE
from controllers.robots import c_controller
from controllers.robots.c_build import compile_library
from controllers.robots.c_controller import NativeController, native_enabled
from controllers.robots.differential_drive import PatrolController

_DOUBLE_P = ctypes.POINTER(ctypes.c_double)

FIELD_HEADER = ("u_p", "delta", "avoid", "shield", "count")
"""The field data before the obstacles: ``u_p``, ``delta``, beta on (1/0), shield on, count."""

OBSTACLE_DATA = ("mx", "my", "e00", "e01", "e11", "rho2", "weight")
"""The data of each obstacle: centre, ``E`` (upper triangle), ``rho^2``, the shield weight."""

_PARAMETRIC_FIELD = r"""
/* the closed loop (17) of controllers.fields.supervisory, obstacles and gains as data */
enum { FU_P, FDELTA, FAVOID, FSHIELD, FCOUNT, FHEAD };
static void field(const double *fp, double x, double y, double *out) {
  double pv[11];
  path_field(x, y, pv);
  double fx = pv[0], fy = pv[1], gx = pv[2], gy = pv[3];
  double gxx = pv[4], gxy = pv[5], gyx = pv[6], gyy = pv[7];
  double p = pv[8], dpx = pv[9], dpy = pv[10];
  double beta = 0, bx = 0, by = 0, hxx = 0, hxy = 0, hyy = 0, sh = 0, shx = 0, shy = 0;
  long count = (long)fp[FCOUNT];
  if (fp[FAVOID] != 0.0) {
    for (long i = 0; i < count; i++) {
      const double *o = fp + FHEAD + 7 * i;
      double dx = x - o[0], dy = y - o[1];
      double e00 = o[2], e01 = o[3], e11 = o[4];
      double w = e00 * dx * dx + 2.0 * e01 * dx * dy + e11 * dy * dy - o[5];
      double wx = 2.0 * (e00 * dx + e01 * dy), wy = 2.0 * (e01 * dx + e11 * dy);
      double inv = 1.0 / w, inv2 = inv * inv, inv3 = inv2 * inv;
      beta += inv;
      bx -= wx * inv2; by -= wy * inv2;
      hxx += 2.0 * wx * wx * inv3 - 2.0 * e00 * inv2;
      hxy += 2.0 * wx * wy * inv3 - 2.0 * e01 * inv2;
      hyy += 2.0 * wy * wy * inv3 - 2.0 * e11 * inv2;
      if (fp[FSHIELD] != 0.0) {
        double c = o[6];
        sh += c * inv; shx -= c * wx * inv2; shy -= c * wy * inv2;
      }
    }
  }
  double k = beta * p * p;
  out[0] = fp[FDELTA] * fx + fp[FU_P] * gx;
  out[1] = fp[FDELTA] * fy + fp[FU_P] * gy;
  out[2] = k * gx; out[3] = k * gy;
  out[4] = bx * gx + by * gy;
  out[5] = hxx * gx + hxy * gy + bx * gxx + by * gyx;
  out[6] = hxy * gx + hyy * gy + bx * gxy + by * gyy;
  out[7] = beta; out[8] = p; out[9] = fp[FDELTA];
  out[10] = bx; out[11] = by; out[12] = dpx; out[13] = dpy;
  out[14] = sh; out[15] = shx; out[16] = shy;
}
"""

_FIELD_CALL = "  field(x, y, v);\n"
_TEST_ENTRY = "void patrol_field(double x, double y, double *out) { field(x, y, out); }"


def path_source(synthesis: Synthesis) -> str:
    """C source of ``static void path_field(double x, double y, double *out)`` (11 outputs)."""
    x, y = synthesis.variables
    f = F_SCALE * synthesis.f
    g = synthesis.g[:, 0]
    p = synthesis.p[0]
    expressions = [
        f[0],
        f[1],
        g[0],
        g[1],
        sp.diff(g[0], x),
        sp.diff(g[0], y),
        sp.diff(g[1], x),
        sp.diff(g[1], y),
        p,
        sp.diff(p, x),
        sp.diff(p, y),
    ]
    inputs, replacements, reduced = cse_program(expressions, synthesis.variables)
    printer = C99CodePrinter()
    arguments = ", ".join(f"double {symbol}" for symbol in inputs)
    lines = [f"static void path_field({arguments}, double *out) {{"]
    for symbol, expression in replacements:
        lines.append(f"  const double {symbol} = {printer.doprint(expression)};")
    for index, expression in enumerate(reduced):
        lines.append(f"  out[{index}] = {printer.doprint(expression)};")
    lines.append("}")
    return "\n".join(lines)


def parametric_source(synthesis: Synthesis) -> str | None:
    """The whole C translation unit for one path (``None``: the chain did not fit)."""
    chain = c_controller._CHAIN
    if chain.count(_FIELD_CALL) != 1 or chain.count(_TEST_ENTRY) != 1:
        return None  # c_controller's chain changed shape: use the per-scenario compile
    chain = chain.replace(_FIELD_CALL, "  field(prm + NPARAM, x, y, v);\n").replace(
        _TEST_ENTRY,
        "void patrol_field(const double *prm, double x, double y, double *out) "
        "{ field(prm + NPARAM, x, y, out); }",
    )
    # the chain's enum defines NPARAM after the field; declare the field first, define it after
    constants = (
        f"#define BRAKE_DISTANCE_M {BRAKE_DISTANCE_M!r}\n"
        f"#define MIN_SPEED_FRACTION {MIN_SPEED_FRACTION!r}\n"
        f"#define NORMAL_RATE {NORMAL_RATE!r}\n"
    )
    return (
        "#include <math.h>\n"
        + constants
        + "\n"
        + path_source(synthesis)
        + "\n"
        + _PARAMETRIC_FIELD
        + "\n"
        + chain
    )


def field_data(controller: PatrolController) -> np.ndarray | None:
    """The field data ``(5 + 7 n,)`` of a controller's field, or ``None`` if not covered."""
    field = controller.field
    if getattr(field, "speed", None) is not None or isinstance(field.delta, str):
        return None
    if not isinstance(field.synthesis, Synthesis):
        return None
    avoiding = bool(field.avoidance and field.obstacles)
    # the shield only acts under the robust rule (field.safety); idle, it is left at 0
    weights = tuple(field.safety.weights) if field.safety is not None else ()
    shielding = bool(weights)
    header = [field.u_p, float(field.delta), 1.0 if field.avoidance else 0.0]
    header += [1.0 if shielding else 0.0, float(len(field.obstacles)) if avoiding else 0.0]
    rows = []
    for index, obstacle in enumerate(field.obstacles if avoiding else ()):
        (e00, e01), (_, e11) = obstacle.E
        rows.append(
            [
                obstacle.center[0],
                obstacle.center[1],
                e00,
                e01,
                e11,
                obstacle.rho * obstacle.rho,
                weights[index] if shielding else 0.0,
            ]
        )
    return np.concatenate([np.asarray(header, float), np.asarray(rows, float).ravel()])


class ParametricController(NativeController):
    """A :class:`NativeController` on the path's library, its obstacles and gains as data."""

    def __init__(self, controller: PatrolController, library_path: Path, data: np.ndarray) -> None:
        super().__init__(controller, library_path)
        self.params = np.concatenate([self.params, data])
        self._params_p = self.params.ctypes.data_as(_DOUBLE_P)

    def field_values(self, x: float, y: float) -> np.ndarray:
        """The compiled field (the entries of ``FIELD_OUTPUTS``) at one point."""
        out = np.zeros(len(FIELD_OUTPUTS))
        function = self.library.patrol_field
        function.argtypes = [_DOUBLE_P, ctypes.c_double, ctypes.c_double, _DOUBLE_P]
        function.restype = None
        function(self._params_p, x, y, out.ctypes.data_as(_DOUBLE_P))
        return out


_LOCK = threading.Lock()
_LIBRARIES: dict[str, Path | None] = {}
"""Compiled library per path (the SHA-256 of its source)."""


def _path_key(synthesis: Synthesis) -> str:
    text = "|".join(
        str(e) for e in (*synthesis.p, *synthesis.f, *synthesis.g, *synthesis.variables)
    )
    return hashlib.sha256(text.encode()).hexdigest()


_SOURCES: dict[str, str | None] = {}
"""Generated source per path key (code generation costs about 20-50 ms)."""


def parametric_controller(controller: PatrolController) -> ParametricController | None:
    """The compiled controller on the path's shared library, or ``None`` (not covered).

    ``None`` when the compiled controllers are off or cannot be built, or the field
    is outside what the parametric program covers (see the module docstring).
    """
    if not native_enabled():
        return None
    data = field_data(controller)
    if data is None:
        return None
    synthesis = controller.field.synthesis
    assert isinstance(synthesis, Synthesis)
    key = _path_key(synthesis)
    with _LOCK:
        if key not in _SOURCES:
            _SOURCES[key] = parametric_source(synthesis)
        source = _SOURCES[key]
        if source is None:
            return None
        digest = hashlib.sha256(source.encode()).hexdigest()
        if digest not in _LIBRARIES:
            _LIBRARIES[digest] = compile_library(source)
        library = _LIBRARIES[digest]
    if library is None:
        return None
    return ParametricController(controller, library, data)
