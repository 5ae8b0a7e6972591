"""The closed loop (17) in C: the path program printed, the composition written once.

``path_field(x, y, out)`` is printed from the path program's sub-expressions
(:func:`controllers.algebra.programs.cse_program`, the program the Python scalar
path field is printed from too) with sympy's C99 printer; the program functions it
calls (a star-shaped path's radius, :mod:`controllers.algebra.star_paths`) are
defined before it from their own C sources. ``field(fp, x, y, out)`` then adds the
scenario's data ``fp`` (:mod:`controllers.fields.field_composition`: the header,
then one row per obstacle) in the same order of operations as the Python
composition, so the two agree bit for bit (compiled with ``-ffp-contract=off``).

The source depends on the path (and a polynomial ``delta(x)``) only: one library
serves every scenario on the path. It contains only numbers, arithmetic and
``libm`` calls, nothing a user typed. This module never imports mujoco.
"""

from __future__ import annotations

from sympy.printing.c import C99CodePrinter

from controllers.algebra.programs import (
    ProgramFunction,
    cse_program,
    number_literal,
    program_functions,
)
from controllers.fields.field_composition import FIELD_HEADER, OBSTACLE_DATA
from controllers.fields.path_program import PATH_OUTPUTS, PathProgram

_COMPOSITION = r"""
/* controllers.fields.field_composition.scalar_field, in the same order of operations */
enum { FU_P, FDELTA, FSPEED_LAW, FSPEED, FTAPER, FCOUNT, FHEAD };
static void field(const double *fp, double x, double y, double *out) {
  double pv[NPATH];
  path_field(x, y, pv);
  double fx = pv[0], fy = pv[1], gx = pv[2], gy = pv[3];
  double gxx = pv[4], gxy = pv[5], gyx = pv[6], gyy = pv[7];
  double p = pv[8], dpx = pv[9], dpy = pv[10];
  double delta = fp[FDELTA] * pv[11];
  double beta = 0.0, bx = 0.0, by = 0.0, hxx = 0.0, hxy = 0.0, hyy = 0.0;
  double sh = 0.0, shx = 0.0, shy = 0.0;
  long count = (long)fp[FCOUNT];
  for (long i = 0; i < count; i++) {
    const double *o = fp + FHEAD + NOBSTACLE * i;
    double dx = x - o[0], dy = y - o[1];
    double e00 = o[2], e01 = o[3], e11 = o[4], c = o[6];
    double w = e00 * dx * dx + 2.0 * e01 * dx * dy + e11 * dy * dy - o[5];
    double wx = 2.0 * (e00 * dx + e01 * dy), wy = 2.0 * (e01 * dx + e11 * dy);
    double inv = 1.0 / w, inv2 = inv * inv, inv3 = inv2 * inv;
    beta += inv;
    bx -= wx * inv2; by -= wy * inv2;
    hxx += 2.0 * wx * wx * inv3 - 2.0 * e00 * inv2;
    hxy += 2.0 * wx * wy * inv3 - 2.0 * e01 * inv2;
    hyy += 2.0 * wy * wy * inv3 - 2.0 * e11 * inv2;
    sh += c * inv; shx -= c * wx * inv2; shy -= c * wy * inv2;
  }
  double f0x, f0y;
  if (fp[FSPEED_LAW] != 0.0) {
    double grad2 = dpx * dpx + dpy * dpy;
    double length = sqrt(gx * gx + gy * gy);
    double patrol = fp[FSPEED] * grad2 / (length * (grad2 + fp[FTAPER] * p * p));
    double normal = delta * (dpx * fx + dpy * fy) / grad2;
    f0x = normal * dpx + patrol * gx;
    f0y = normal * dpy + patrol * gy;
  } else {
    f0x = delta * fx + fp[FU_P] * gx;
    f0y = delta * fy + fp[FU_P] * gy;
  }
  double k = beta * p * p;
  out[0] = f0x; out[1] = f0y; out[2] = k * gx; out[3] = k * gy;
  out[4] = bx * gx + by * gy;
  out[5] = hxx * gx + hxy * gy + bx * gxx + by * gyx;
  out[6] = hxy * gx + hyy * gy + bx * gxy + by * gyy;
  out[7] = beta; out[8] = p; out[9] = delta;
  out[10] = bx; out[11] = by; out[12] = dpx; out[13] = dpy;
  out[14] = sh; out[15] = shx; out[16] = shy;
}
"""

if FIELD_HEADER[-1] != "count" or len(FIELD_HEADER) != 6 or len(OBSTACLE_DATA) != 7:
    raise ImportError("controllers.robots.c_field: the C composition reads another data layout")


class _FieldPrinter(C99CodePrinter):
    """sympy's C99 printer; a :class:`~controllers.algebra.programs.ProgramFunction` by name.

    Rational and large integer constants are printed as the double the Python program
    reads (:func:`~controllers.algebra.programs.number_literal`).
    """

    def _print_Rational(self, expr: object) -> str:
        return number_literal(expr) or super()._print_Rational(expr)

    def _print_Integer(self, expr: object) -> str:
        return number_literal(expr) or super()._print_Integer(expr)

    def _print_Function(self, expr: object) -> str:
        if isinstance(expr, ProgramFunction):
            return f"{type(expr).__name__}({self._print(expr.args[0])})"
        return super()._print_Function(expr)


def path_source(program: PathProgram) -> str:
    """C source of ``static void path_field(double x, double y, double *out)`` (12 outputs)."""
    inputs, replacements, reduced = cse_program(list(program.expressions), program.variables)
    printer = _FieldPrinter()
    arguments = ", ".join(f"double {symbol}" for symbol in inputs)
    functions = program_functions([*reduced, *(e for _, e in replacements)])
    lines = [function.c_source for function in functions.values()]
    lines.append(f"static void path_field({arguments}, double *out) {{")
    for symbol, expression in replacements:
        lines.append(f"  const double {symbol} = {printer.doprint(expression)};")
    for index, expression in enumerate(reduced):
        lines.append(f"  out[{index}] = {printer.doprint(expression)};")
    lines.append("}")
    return "\n".join(lines)


def field_source(program: PathProgram) -> str:
    """C source of ``static void field(const double *fp, double x, double y, double *out)``."""
    sizes = f"enum {{ NPATH = {len(PATH_OUTPUTS)}, NOBSTACLE = {len(OBSTACLE_DATA)} }};\n"
    return sizes + path_source(program) + "\n" + _COMPOSITION
