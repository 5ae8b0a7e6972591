"""The closed loop (17) in C: the path program printed, the composition in a real C file.

``path_field(x, y, out)`` is printed from the path program's sub-expressions
(:func:`controllers.algebra.programs.cse_program`, the program the Python scalar
path field is printed from too) with sympy's C99 printer; the program functions it
calls (a star-shaped path's radius, :mod:`controllers.algebra.star_paths`) are
defined before it from their own C sources. ``field(fp, x, y, out)``
(``csrc/field_composition.c``, indices named by ``patrol_layout.h``) then adds the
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
from controllers.fields.path_program import PathProgram
from controllers.robots.c_layout import source_text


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
    """C source of ``static void field(const double *fp, double x, double y, double *out)``.

    The path program printed for ``program``, then ``csrc/field_composition.c``; the
    translation unit needs ``patrol_layout.h``
    (:func:`controllers.robots.c_layout.layout_header`) before it.
    """
    return (
        "#define PATROL_PATH_FIELD\n"
        + path_source(program)
        + "\n"
        + source_text("field_composition.c")
    )
