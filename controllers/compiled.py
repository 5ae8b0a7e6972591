"""Compiled numeric evaluation of sympy expression arrays.

sympy builds the expressions once (exact, rational); these classes turn them
into plain numpy / ``math`` code through :func:`sympy.lambdify` with common
sub-expression elimination. The input expressions are always trees that this
package built itself (from :mod:`controllers.expressions` or from sympy's own
algebra), never user text, so the code that lambdify generates only contains
numbers, the declared variable names and arithmetic.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence

import numpy as np
import sympy as sp

FloatArray = np.ndarray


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
        self._scalar = sp.lambdify(self.variables, tuple(flat), modules="math", cse=True)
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
