"""Compiled numeric evaluation of sympy expression arrays.

sympy builds the expressions once (exact, rational); these classes turn them
into plain numpy code through :func:`sympy.lambdify`, and into a scalar
``math`` function through :func:`scalar_program`, both with common
sub-expression elimination. The input expressions are always trees that this
package built itself (from :mod:`controllers.algebra.expressions` or from sympy's own
algebra), never user text, so the generated code only contains numbers, the
declared variable names and arithmetic.

Besides arithmetic and ``sqrt``, the expressions of a star-shaped path
(:mod:`controllers.algebra.star_paths`) hold ``atan2`` and *program functions*
(:class:`ProgramFunction`: its radius ``r(theta)`` and derivatives, opaque to
sympy, which differentiates them by ``fdiff``): each carries a Python, a numpy
and a C implementation written as the same sequence of floating-point operations,
so that the scalar program and the C still agree bit for bit (``atan2``, ``cos``,
``sin`` are ``libm``'s in both).

The scalar function is printed from the same sub-expression program as the C
of :mod:`controllers.robots.c_field` (:func:`cse_program`), with floats printed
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


class ProgramFunction(sp.Function):
    """A function of one real argument that generated programs call by name.

    Subclasses (made per use, e.g. :func:`controllers.algebra.star_paths.radius_function`)
    set the class attributes below; sympy treats an application as an opaque
    function (``fdiff`` gives its derivative) and common sub-expression elimination
    shares it. The three implementations must perform the same floating-point
    operations in the same order (the Python and C programs then agree bit for bit).

    Attributes:
      python: ``float -> float`` (the scalar program).
      vector: ``ndarray -> ndarray`` elementwise (numpy programs).
      c_source: the C definition ``static double NAME(double t) { ... }`` (``libm`` only).
    """

    python: Callable[[float], float]
    vector: Callable[[np.ndarray], np.ndarray]
    c_source: str = ""

    @classmethod
    def eval(cls, argument: sp.Expr) -> sp.Expr | None:
        """Never evaluated symbolically (numbers are left to :meth:`_eval_evalf`)."""
        return None


def program_functions(expressions: Sequence[sp.Expr]) -> dict[str, type[ProgramFunction]]:
    """The :class:`ProgramFunction` classes applied in ``expressions``, by name (sorted).

    Only sympy objects and plain numbers are accepted: nothing is parsed (a string
    would be code to ``sympify``), so a text can never reach an evaluator here.
    """
    found: dict[str, type[ProgramFunction]] = {}
    for expression in expressions:
        if isinstance(expression, bool) or not isinstance(expression, sp.Basic | int | float):
            raise TypeError(f"expected a sympy expression, got {type(expression).__name__}")
        if not isinstance(expression, sp.Basic):
            continue  # a number applies no function
        for application in expression.atoms(ProgramFunction):
            found[type(application).__name__] = type(application)
    return dict(sorted(found.items()))


SAFE_INTEGER = 2**53
"""Integers up to this size are doubles exactly; larger ones are printed as their double."""


def number_literal(expression: sp.Expr) -> str | None:
    """The double a rational (or large integer) constant denotes, as a literal; else ``None``.

    A rational ``p/q`` is printed as the correctly rounded double of ``p/q`` (``float`` of
    a sympy ``Rational`` rounds once), not as a division: the Python ``p/q`` of integers
    rounds once but C's ``p.0/q.0`` rounds ``p``, ``q`` and the quotient, so with ``p`` or
    ``q`` above 2^53 (a coefficient of 17 or more digits) the two programs would differ.
    Printed this way, the C and the Python programs read the same double. Parenthesised
    when negative.
    """
    if isinstance(expression, sp.Integer):
        if abs(int(expression)) <= SAFE_INTEGER:
            return None
    elif not isinstance(expression, sp.Rational):
        return None
    try:
        value = float(expression)
    except OverflowError:
        return None  # beyond the doubles: left to the printer (the C will not compile)
    text = repr(value)
    return f"({text})" if value < 0 else text


class _ExactPythonPrinter(PythonCodePrinter):
    """Python printer with exact floats and squares as products (see the module docstring)."""

    def _print_Rational(self, expr: sp.Rational) -> str:
        return number_literal(expr) or super()._print_Rational(expr)

    def _print_Integer(self, expr: sp.Integer) -> str:
        return number_literal(expr) or super()._print_Integer(expr)

    def _print_Function(self, expr: sp.Expr) -> str:
        if isinstance(expr, ProgramFunction):
            return f"{type(expr).__name__}({self._print(expr.args[0])})"
        return super()._print_Function(expr)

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
    namespace: dict[str, object] = {
        "math": math,
        "sqrt": math.sqrt,
        # star-shaped paths (controllers.algebra.star_paths): libm's, as the C program's
        "atan2": math.atan2,
        "cos": math.cos,
        "sin": math.sin,
    }
    for name, function in program_functions(outputs + [e for _, e in replacements]).items():
        namespace[name] = function.python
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
        functions = {name: f.vector for name, f in program_functions(flat).items()}
        modules: object = [functions, "numpy"] if functions else "numpy"
        self._vector = sp.lambdify(self.variables, flat, modules=modules, cse=True)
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
