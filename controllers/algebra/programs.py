"""Compiled numeric evaluation of sympy expression arrays.

sympy builds the expressions once (exact, rational); these classes turn them
into plain numpy code through :func:`sympy.lambdify`, and into a scalar
``math`` function through :func:`scalar_program`, both with common
sub-expression elimination. The input expressions are always trees that this
package built itself (from :mod:`controllers.algebra.expressions` or from sympy's own
algebra), never user text, so the generated code only contains numbers, the
declared variable names and arithmetic.

The scalar function is printed from the same sub-expression program as the C
of :mod:`controllers.robots.c_controller` (:func:`cse_program`), with floats printed
exactly (``repr``: 17 digits; sympy's Python printer keeps 15, which moves
constants by an ulp) and squares as products (``pow(x, 2)`` is not always the
correctly rounded ``x * x`` in libm; the C compiler emits the product): the
Python and the compiled controllers then evaluate the field bit for bit alike.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence

import numpy as np
import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

FloatArray = np.ndarray

INPUT_NAMES = ("x_in", "y_in", "z_in")
"""Names the variables take in generated code (C and Python alike)."""


def cse_program(
    expressions: Sequence[sp.Expr], variables: Sequence[sp.Symbol]
) -> tuple[tuple[sp.Symbol, ...], list[tuple[sp.Symbol, sp.Expr]], list[sp.Expr]]:
    """``(inputs, replacements, outputs)``: the common-sub-expression program of the list.

    The variables are renamed to :data:`INPUT_NAMES` first, so that the program does
    not depend on what the user called them; the C and Python printers both print it.
    """
    if len(variables) > len(INPUT_NAMES):
        names = tuple(f"v{k}_in" for k in range(len(variables)))
    else:
        names = INPUT_NAMES[: len(variables)]
    inputs = tuple(sp.Symbol(name, real=True) for name in names)
    mapping = dict(zip(variables, inputs, strict=True))
    renamed = [e.xreplace(mapping) for e in expressions]
    replacements, outputs = sp.cse(renamed, symbols=sp.numbered_symbols("t"))
    return inputs, replacements, outputs


class _ExactPythonPrinter(PythonCodePrinter):
    """Python printer with exact floats and squares as products (see the module docstring)."""

    def _print_Float(self, expr: sp.Float) -> str:
        return repr(float(expr))

    def _print_Pow(self, expr: sp.Pow, rational: bool = False) -> str:
        if expr.exp == 2:
            base = self.parenthesize(expr.base, 60)
            return f"({base}*{base})"
        return super()._print_Pow(expr, rational=rational)


def scalar_program(
    expressions: Sequence[sp.Expr], variables: Sequence[sp.Symbol]
) -> Callable[..., tuple[float, ...]]:
    """A ``math`` function ``f(*point) -> tuple`` of the expressions (same program as the C)."""
    inputs, replacements, outputs = cse_program(expressions, variables)
    printer = _ExactPythonPrinter({"fully_qualified_modules": False})
    lines = [f"def scalar({', '.join(map(str, inputs))}):"]
    for symbol, expression in replacements:
        lines.append(f"    {symbol} = {printer.doprint(expression)}")
    lines.append("    return (" + "".join(f"{printer.doprint(e)}, " for e in outputs) + ")")
    namespace: dict[str, object] = {"math": math, "sqrt": math.sqrt}
    code = compile("\n".join(lines), "<patrolnav scalar program>", "exec")
    exec(code, namespace)  # our own printed expression trees (numbers and arithmetic only)
    return namespace["scalar"]  # type: ignore[return-value]


class CompiledArray:
    """Evaluate an array of polynomial (or rational) expressions at points.

    Args:
      expressions: nested sequence or sympy Matrix/Array of expressions; its
        shape is kept (``()`` for a single expression).
      variables: the ``n`` symbols, in the order the point coordinates come.

    Calling with a point of shape ``(n,)`` returns an array of ``shape``;
    calling with points of shape ``(N, n)`` returns ``(N, *shape)``.
    """

    def __init__(self, expressions: object, variables: Sequence[sp.Symbol]) -> None:
        array = sp.Array(expressions) if not isinstance(expressions, sp.Expr) else None
        if array is None:
            self.shape: tuple[int, ...] = ()
            flat = [expressions]
        else:
            self.shape = tuple(array.shape)
            flat = [array[index] for index in itertools.product(*map(range, self.shape))]
        self.variables = tuple(variables)
        self.expressions = tuple(flat)
        self._vector = sp.lambdify(self.variables, flat, modules="numpy", cse=True)
        self._scalar = scalar_program(flat, self.variables)
        self._jacobian: CompiledArray | None = None

    @property
    def n(self) -> int:
        """Number of variables."""
        return len(self.variables)

    def __call__(self, points: np.typing.ArrayLike) -> FloatArray:
        """Values at a point ``(n,)`` -> ``shape`` or points ``(N, n)`` -> ``(N, *shape)``."""
        points = np.asarray(points, dtype=float)
        if points.ndim == 1:
            if points.shape[0] != self.n:
                raise ValueError(f"expected a point with {self.n} coordinates, got {points.shape}")
            values = self._vector(*points)
            return np.asarray(values, dtype=float).reshape(self.shape)
        if points.ndim != 2 or points.shape[1] != self.n:
            raise ValueError(f"expected points of shape (N, {self.n}), got {points.shape}")
        count = points.shape[0]
        values = self._vector(*points.T)
        out = np.empty((count, len(self.expressions)), dtype=float)
        for index, value in enumerate(values):
            out[:, index] = value  # broadcasts constant entries
        return out.reshape((count, *self.shape))

    @property
    def scalar(self) -> Callable[..., tuple[float, ...]]:
        """Fast scalar path: ``scalar(x1, ..., xn)`` -> flat tuple of floats (row-major)."""
        return self._scalar

    def jacobian(self) -> CompiledArray:
        """The derivative array, of shape ``(*shape, n)``: entry ``[..., k]`` is d/dx_k."""
        if self._jacobian is None:
            derivative = [[sp.diff(e, v) for v in self.variables] for e in self.expressions]
            nested = sp.Array(derivative).reshape(*self.shape, self.n)
            self._jacobian = CompiledArray(nested, self.variables)
        return self._jacobian
