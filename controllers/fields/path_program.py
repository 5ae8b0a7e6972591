"""The path's share of the closed loop (17), compiled once per path.

Everything in the field (17) that depends on the path alone is one sub-expression
program of the path's exact sympy expressions:

    out = (fx, fy, gx, gy, dgx/dx, dgx/dy, dgy/dx, dgy/dy, p, dp/dx, dp/dy, delta)

with ``f = F_SCALE f_alg`` (eq. (12) for the circle), ``g`` Algorithm 1's tangent
column, ``J_g`` its Jacobian (for ``grad phi = H_beta g + J_g' grad beta``), and
``delta`` a polynomial ``delta(x)`` of Remark 2, or ``1`` for a numeric ``delta``
(the number is data: :mod:`controllers.fields.field_composition`). The obstacles,
``u_p``, the speed law and the shield are not in it: they are data of the
composition, so a sweep over obstacles, gains, robots and starts builds the
program once per path (and the compiled controller compiles once per path).

Programs are kept in a bounded in-process cache keyed by the text of the
expressions (a star-shaped path's radius functions carry the curve's digest in
their names, so equal text is an equal path).
"""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp

from controllers.algebra.path_synthesis import PathSynthesis
from controllers.algebra.programs import CompiledArray

F_SCALE = 2
"""``f`` of the closed loop is ``F_SCALE`` times Algorithm 1's ``f`` (eq. (12) for the circle)."""

PATH_OUTPUTS = (
    "fx",
    "fy",
    "gx",
    "gy",
    "dgx_x",
    "dgx_y",
    "dgy_x",
    "dgy_y",
    "p",
    "dp_x",
    "dp_y",
    "delta",
)
"""The entries of a :class:`PathProgram`, in order."""

CACHE_SIZE = 64
"""Paths whose programs are kept in memory (least recently used first out)."""


@dataclass(frozen=True, eq=False)
class PathProgram:
    """The compiled path part of the field (17).

    Attributes:
      variables: the path symbols ``(x, y)``.
      expressions: the exact sympy expressions of :data:`PATH_OUTPUTS` (12 entries).
      compiled: their numeric program: ``compiled(points (N, 2)) -> (N, 12)`` and the
        scalar ``compiled.scalar(x, y) -> tuple of 12 floats`` (the same
        sub-expression program as the C of :mod:`controllers.robots.c_field`).
      key: SHA-256 of the expressions' text (the compiled library's cache key).
    """

    variables: tuple[sp.Symbol, ...]
    expressions: tuple[sp.Expr, ...]
    compiled: CompiledArray
    key: str


def path_expressions(synthesis: PathSynthesis, delta: sp.Expr) -> list[sp.Expr]:
    """The 12 exact expressions of :data:`PATH_OUTPUTS` for a path and a ``delta(x)``."""
    x, y = synthesis.variables
    f = F_SCALE * synthesis.f
    g = synthesis.g[:, 0]
    p = synthesis.p[0]
    return [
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
        delta,
    ]


_LOCK = threading.Lock()
_CACHE: OrderedDict[str, PathProgram] = OrderedDict()
"""Programs by the text of their expressions."""
_BY_OBJECT: OrderedDict[tuple[int, str], tuple[PathSynthesis, PathProgram]] = OrderedDict()
"""Programs by synthesis object (kept alive here, so its ``id`` is not reused) and ``delta``."""


def _key(expressions: Sequence[sp.Expr], variables: Sequence[sp.Symbol]) -> str:
    text = "|".join(sp.srepr(e) for e in (*expressions, *variables))
    return hashlib.sha256(text.encode()).hexdigest()


def path_program(synthesis: PathSynthesis, delta: sp.Expr | None = None) -> PathProgram:
    """The compiled path program (from the cache when the same path was built before).

    Args:
      synthesis: the path's fields (Algorithm 1, or a star-shaped path's).
      delta: a polynomial ``delta(x)`` (Remark 2); ``None`` or a number: ``1`` (the
        numeric ``delta`` is the composition's data).
    """
    if delta is None or not isinstance(delta, sp.Expr) or delta.is_number:
        delta = sp.Integer(1)  # a number is the composition's data (never text: no sympify)
    handle = (id(synthesis), sp.srepr(delta))
    with _LOCK:
        known = _BY_OBJECT.get(handle)
        if known is not None and known[0] is synthesis:
            _BY_OBJECT.move_to_end(handle)
            return known[1]
    expressions = path_expressions(synthesis, delta)
    variables = tuple(synthesis.variables)
    key = _key(expressions, variables)
    with _LOCK:
        program = _CACHE.get(key)
        if program is not None:
            _CACHE.move_to_end(key)
    if program is None:
        compiled = CompiledArray(expressions, variables)
        program = PathProgram(variables, tuple(expressions), compiled, key)
    with _LOCK:
        _CACHE[key] = program
        _BY_OBJECT[handle] = (synthesis, program)
        for cache in (_CACHE, _BY_OBJECT):
            while len(cache) > CACHE_SIZE:
                cache.popitem(last=False)
    return program
