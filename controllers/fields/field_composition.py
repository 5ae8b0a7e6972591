"""The closed loop (17) from the path program and the scenario's data.

The path program (:mod:`controllers.fields.path_program`) gives, at a point, ``f``,
``g``, ``J_g``, ``p``, ``grad p`` and ``delta(x)``; this module adds what depends
on the scenario, as numbers:

* each ``W_i = {w_i <= 0}``, ``w_i = (x - m_i)' E_i (x - m_i) - rho_i^2``, with
  ``grad w_i = 2 E_i (x - m_i)`` and ``H w_i = 2 E_i``;
* the barrier ``beta = sum 1/w_i`` (Problem 2), ``grad beta = -sum grad w_i / w_i^2``,
  ``H beta = sum (2 grad w_i grad w_i' / w_i^3 - H w_i / w_i^2)``;
* the shield ``h = sum c_i / w_i`` of the robust rule and its gradient;
* ``F0 = delta f + u_p g`` (eq. (6)), or under the speed law ``F0 = delta f_n + v omega
  g / |g|`` with ``f_n = (grad p . f) grad p / |grad p|^2`` and ``omega = |grad p|^2 /
  (|grad p|^2 + taper p^2)`` (``docs/paths.md``);
* ``K = beta p^2 g`` (Theorem 2), ``phi = grad beta . g`` (rule (14)) and
  ``grad phi = H_beta g + J_g' grad beta``.

The outputs are :data:`FIELD_OUTPUTS` (named by
:class:`controllers.fields.switching_law.Out`). The scalar composition here and the
C one of :mod:`controllers.robots.c_field` perform the same floating-point
operations in the same order, so the Python and compiled controllers agree bit for
bit (tested); the vector composition uses the same formulas on arrays. The exact
sympy form of the same field (:mod:`controllers.fields.symbolic_field`) is the
independent reference the tests compare with.

Data layout (``(len(FIELD_HEADER) + len(OBSTACLE_DATA) n,)`` floats, the compiled
controller reads the same array): the header, then one row per obstacle.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from controllers.fields.path_program import PathProgram
from controllers.geometry.obstacles import Ellipse

FIELD_OUTPUTS = (
    "F0x",
    "F0y",
    "Kx",
    "Ky",
    "phi",
    "dphi_x",
    "dphi_y",
    "beta",
    "p",
    "delta",
    "dbeta_x",
    "dbeta_y",
    "dp_x",
    "dp_y",
    "shield",
    "dshield_x",
    "dshield_y",
)
"""The field's outputs, in order (:class:`controllers.fields.switching_law.Out` names them)."""

FIELD_HEADER = ("u_p", "delta", "speed_law", "speed", "taper", "barrier", "count")
"""The data before the obstacles: ``u_p``, the numeric ``delta`` (1 when ``delta`` is a
polynomial of the path program), the speed law on (1/0), its ``v``, its ``1/d_0^2``,
how many of the obstacles (the first) enter the paper's barrier ``beta`` (all of them for
a lone robot; a fleet's robot keeps the others' discs in the shield ``h`` only,
``docs/fleet.md``), the number of obstacles the controller avoids (0 without avoidance)."""

OBSTACLE_DATA = ("mx", "my", "e00", "e01", "e11", "rho2", "weight")
"""The data of each obstacle: centre, ``E`` (upper triangle), ``rho^2``, the shield weight."""

ScalarField = Callable[[float, float], tuple[float, ...]]


def field_data(
    u_p: float,
    delta: float,
    speed: float | None,
    taper: float,
    obstacles: Sequence[Ellipse],
    weights: Sequence[float],
    barrier: int | None = None,
) -> np.ndarray:
    """The data array of one scenario's field.

    Args:
      u_p: the patrol parameter of eq. (6) (ignored under the speed law).
      delta: the numeric ``delta > 0`` (1 for a polynomial ``delta(x)``).
      speed: the speed law's ``v`` (path units per time unit), or ``None``.
      taper: ``1 / d_0^2`` of the speed law.
      obstacles: the ellipses the controller avoids (empty: no avoidance).
      weights: the shield weight ``c_i`` of each (same length).
      barrier: how many (the first) enter ``beta``; default all.

    Returns:
      ``(7 + 7 n,)`` floats: :data:`FIELD_HEADER`, then :data:`OBSTACLE_DATA` per obstacle.
    """
    if len(weights) != len(obstacles):
        raise ValueError("one shield weight per obstacle")
    header = [
        float(u_p),
        float(delta),
        0.0 if speed is None else 1.0,
        0.0 if speed is None else float(speed),
        float(taper),
        float(len(obstacles) if barrier is None else barrier),
        float(len(obstacles)),
    ]
    rows = []
    for obstacle, weight in zip(obstacles, weights, strict=True):
        (e00, e01), (_, e11) = obstacle.E
        mx, my = obstacle.center
        rows += [mx, my, e00, e01, e11, obstacle.rho * obstacle.rho, float(weight)]
    return np.asarray(header + rows, dtype=float)


Number = Any
"""A float, or a numpy array of them (the composition is written once for both)."""


def _layout(data: np.ndarray) -> tuple[tuple[float, ...], tuple[tuple[float, ...], ...]]:
    """The header (all but ``count``) and the obstacle rows, as Python floats."""
    head = len(FIELD_HEADER)
    header = tuple(float(v) for v in data[: head - 1])
    count = int(data[head - 1])
    width = len(OBSTACLE_DATA)
    rows = tuple(
        tuple(float(v) for v in data[head + width * i : head + width * (i + 1)])
        for i in range(count)
    )
    return header, rows


def compose(
    x: Number,
    y: Number,
    path: Sequence[Number],
    header: tuple[float, ...],
    rows: tuple[tuple[float, ...], ...],
    sqrt: Callable[[Number], Number],
) -> tuple[Number, ...]:
    """The outputs of :data:`FIELD_OUTPUTS` at ``(x, y)`` from the path program's values.

    Written once for floats (the scalar field: the C's order of operations, bit for
    bit; ``math.sqrt``) and for arrays ``(N,)`` (the vector field; ``numpy.sqrt``).

    Args:
      x: the point's first coordinate (path units; a float or an array ``(N,)``).
      y: its second coordinate (the same kind).
      path: the 12 values of :data:`~controllers.fields.path_program.PATH_OUTPUTS`.
      header: ``(u_p, delta, speed_law, speed, taper, barrier)`` (:data:`FIELD_HEADER`):
        the rows from ``barrier`` on enter the shield only.
      rows: per obstacle, :data:`OBSTACLE_DATA`.
      sqrt: the square root for the kind of number.
    """
    fx, fy, gx, gy, gxx, gxy, gyx, gyy, p, dpx, dpy, dl = path
    u_p, delta_scale, speed_law, speed, taper, barrier = header
    delta = delta_scale * dl
    beta = bx = by = hxx = hxy = hyy = sh = shx = shy = 0.0
    for index, (mx, my, e00, e01, e11, rho2, c) in enumerate(rows):
        dx = x - mx
        dy = y - my
        w = e00 * dx * dx + 2.0 * e01 * dx * dy + e11 * dy * dy - rho2
        wx = 2.0 * (e00 * dx + e01 * dy)
        wy = 2.0 * (e01 * dx + e11 * dy)
        inv = 1.0 / w
        inv2 = inv * inv
        inv3 = inv2 * inv
        if index < barrier:
            beta = beta + inv
            bx = bx - wx * inv2
            by = by - wy * inv2
            hxx = hxx + (2.0 * wx * wx * inv3 - 2.0 * e00 * inv2)
            hxy = hxy + (2.0 * wx * wy * inv3 - 2.0 * e01 * inv2)
            hyy = hyy + (2.0 * wy * wy * inv3 - 2.0 * e11 * inv2)
        sh = sh + c * inv
        shx = shx - c * wx * inv2
        shy = shy - c * wy * inv2
    if speed_law != 0.0:
        grad2 = dpx * dpx + dpy * dpy
        length = sqrt(gx * gx + gy * gy)
        patrol = speed * grad2 / (length * (grad2 + taper * p * p))
        normal = delta * (dpx * fx + dpy * fy) / grad2
        f0x = normal * dpx + patrol * gx
        f0y = normal * dpy + patrol * gy
    else:
        f0x = delta * fx + u_p * gx
        f0y = delta * fy + u_p * gy
    k = beta * p * p
    return (
        f0x,
        f0y,
        k * gx,
        k * gy,
        bx * gx + by * gy,
        hxx * gx + hxy * gy + bx * gxx + by * gyx,
        hxy * gx + hyy * gy + bx * gxy + by * gyy,
        beta,
        p,
        delta,
        bx,
        by,
        dpx,
        dpy,
        sh,
        shx,
        shy,
    )


def scalar_field(program: PathProgram, data: np.ndarray) -> ScalarField:
    """``evaluate(x, y) -> tuple`` of :data:`FIELD_OUTPUTS` (the order of operations of the C)."""
    path = program.compiled.scalar
    header, rows = _layout(data)
    sqrt = math.sqrt

    def evaluate(x: float, y: float) -> tuple[float, ...]:
        try:
            return compose(x, y, path(x, y), header, rows, sqrt)
        except (ZeroDivisionError, OverflowError, ValueError):
            # on a boundary w_i = 0, at a singular point under the speed law, or far out:
            # Python raises where IEEE arithmetic (the C) gives inf or nan; so does this
            return tuple(float(v) for v in vector_field(program, data, np.array([[x, y]]))[0])

    return evaluate


def vector_field(program: PathProgram, data: np.ndarray, points: np.ndarray) -> np.ndarray:
    """The outputs at points ``(N, 2)`` -> ``(N, len(FIELD_OUTPUTS))`` (same formulas, numpy)."""
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 2:
        raise ValueError(f"expected points of shape (N, 2), got {points.shape}")
    header, rows = _layout(data)
    x, y = points[:, 0], points[:, 1]
    with np.errstate(all="ignore"):  # IEEE results (inf, nan) where Python would raise
        values = program.compiled(points)
        columns = compose(x, y, tuple(values.T), header, rows, np.sqrt)
    return np.stack([np.broadcast_to(column, x.shape) for column in columns], axis=1)
