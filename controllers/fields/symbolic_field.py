"""The closed loop (17) as exact sympy expressions: the reference for the numeric field.

The field a controller evaluates is the path program plus the scenario's data
(:mod:`controllers.fields.field_composition`). This module writes the same field
symbolically, from ``beta = sum 1/w_i`` and ``sp.diff``, independently of that
composition: the tests evaluate it with 30 digits and compare, and
:class:`~controllers.fields.supervisory.SupervisoryField` expands ``phi`` exactly
here when a numeric screen says it vanishes everywhere.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import sympy as sp

from controllers.algebra.path_synthesis import PathSynthesis
from controllers.fields.path_program import F_SCALE
from controllers.geometry.obstacles import Ellipse, barrier_expression

if TYPE_CHECKING:
    from controllers.fields.supervisory import SupervisoryField


def symbolic_phi(synthesis: PathSynthesis, obstacles: Sequence[Ellipse]) -> sp.Expr:
    """``phi = grad beta . g`` of rule (14), exact."""
    x, y = synthesis.variables
    beta = barrier_expression(obstacles, synthesis.variables)
    g = synthesis.g[:, 0]
    return sp.diff(beta, x) * g[0] + sp.diff(beta, y) * g[1]


def speed_field(
    p: sp.Expr,
    f: Sequence[sp.Expr],
    g: Sequence[sp.Expr],
    delta: sp.Expr,
    variables: Sequence[sp.Symbol],
    speed: float,
    taper: float = 1.0,
) -> list[sp.Expr]:
    """``F0 = delta f_n + v omega g / |g|`` of the speed law, 2 entries (``docs/paths.md``).

    ``omega = |grad p|^2 / (|grad p|^2 + taper p^2)`` is 1 on the path and in ``[0, 1]``
    everywhere, so the patrol term has magnitude ``|v| omega <= |v|``.
    """
    x, y = variables
    gradient = [sp.diff(p, x), sp.diff(p, y)]
    gradient2 = gradient[0] ** 2 + gradient[1] ** 2
    length = sp.sqrt(g[0] ** 2 + g[1] ** 2)
    patrol = sp.Float(speed) * gradient2 / (length * (gradient2 + sp.Float(taper) * p**2))
    normal = (gradient[0] * f[0] + gradient[1] * f[1]) / gradient2
    return [delta * normal * gradient[k] + patrol * g[k] for k in range(2)]


def symbolic_outputs(
    synthesis: PathSynthesis,
    obstacles: Sequence[Ellipse],
    weights: Sequence[float],
    *,
    u_p: float = 1.0,
    speed: float | None = None,
    taper: float = 1.0,
    delta: sp.Expr | float = 1,
) -> list[sp.Expr]:
    """The 17 expressions of ``FIELD_OUTPUTS``, exact (obstacles empty: no avoidance)."""
    x, y = synthesis.variables
    p = synthesis.p[0]
    f = F_SCALE * synthesis.f
    g = synthesis.g[:, 0]
    delta = delta if isinstance(delta, sp.Basic) else sp.Float(float(delta))
    beta = barrier_expression(obstacles, synthesis.variables)
    grad_beta = [sp.diff(beta, x), sp.diff(beta, y)]
    phi = grad_beta[0] * g[0] + grad_beta[1] * g[1]
    if speed is None:
        F0 = [delta * f[k] + sp.Float(u_p) * g[k] for k in range(2)]
    else:
        F0 = speed_field(p, f, g, delta, synthesis.variables, speed, taper)
    shield = sp.Add(
        *[
            sp.Float(c) / obstacle.expression(synthesis.variables)
            for c, obstacle in zip(weights, obstacles, strict=True)
        ]
    )
    return [
        F0[0],
        F0[1],
        beta * p**2 * g[0],
        beta * p**2 * g[1],
        phi,
        sp.diff(phi, x),
        sp.diff(phi, y),
        beta,
        p,
        delta,
        grad_beta[0],
        grad_beta[1],
        sp.diff(p, x),
        sp.diff(p, y),
        shield,
        sp.diff(shield, x),
        sp.diff(shield, y),
    ]


def reference_outputs(field: SupervisoryField) -> list[sp.Expr]:
    """:func:`symbolic_outputs` of a built field (its obstacles, weights, gains, ``delta``)."""
    avoided = field.obstacles if field.shield_weights else ()
    return symbolic_outputs(
        field.synthesis,
        avoided,
        field.shield_weights,
        u_p=field.u_p,
        speed=field.speed,
        taper=float(field.data[4]),
        delta=field.delta_expression,
    )
