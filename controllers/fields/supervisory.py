"""The closed loop of Theorems 1 and 2 with the supervisory rule (14)/(17).

For a planar path ``V = V(p)`` (``s = 1``, ``n = 2``) with Algorithm 1's
``f`` and ``g`` (one tangent column), obstacles ``W_i`` and ``beta = sum 1/w_i``:

    xdot = F_sigma(x) = F0(x) + sigma K(x)
    F0 = delta(x) f(x) + u_p g(x)            (Theorem 1 family, eq. (6))
    f  = F_SCALE * f_alg                     (see below)
    K  = beta(x) p(x)^2 g(x)                 (Theorem 2's switching term)
    sigma = +1 where phi(x) = dbeta/dx . g <= 0, else -1   (rule (14), (17))

For the unit circle ``phi = X dbeta/dY - Y dbeta/dX``: ``{phi <= 0}`` is the
set Lambda of eq. (16). (Eq. (14) prints ``<= 0`` on both branches; the
second one is ``> 0``: docs/paper.md, "Errata and readings".)

Scaling of ``f``: Algorithm 1's representative ``f_alg`` of the unit circle
is half of the paper's eq. (12), ``f = -(X, Y) p``, which the paper simulates
with ``delta = 1``. The closed loop therefore uses ``f = F_SCALE f_alg`` with
``F_SCALE = 2`` for every path, so that the paper's scenarios read exactly as
printed (``delta = 1``, ``u_p = 1``) and ``f`` is eq. (12) for the circle.

Along every branch ``dp/dt = dp/dx . F0 = -F_SCALE delta Lambda p`` because
``g`` is tangent: the switching never changes how fast the path is approached.

Speed (``[control] speed = v``, ``docs/paths.md``): a state-dependent patrol
parameter ``u_p(x)`` of eq. (6) that makes

    F0 = delta f_n + v omega g / |g|,
    f_n   = (dp/dx . f) grad p / |grad p|^2 = -Lambda p grad p / |grad p|^2   (f's normal part)
    omega = |grad p|^2 / (|grad p|^2 + (p / SPEED_TAPER)^2)                   (1 on the path)

i.e. ``u_p(x) = (v omega - delta f . g / |g|) / |g|`` (``f`` is only defined modulo
``g``: the family (6) is the same). Along the path ``f = K = 0`` and ``omega = 1``: the
controlled point runs at exactly ``|v|`` (along ``g`` for ``v > 0``), and near it the
tangential speed is ``|v| omega``, whatever the representative ``f``. Since
``dp/dx . g = 0`` and ``dp/dx . f_n = dp/dx . f``, the law ``dp/dt = -F_SCALE delta
Lambda p`` is unchanged. Everywhere ``|F0 - delta f_n| = |v| omega <= |v|`` and
``|f_n| <= |f|``; near a singular point ``x*`` off the path (``grad p = 0``, ``p != 0``)
``|v| omega <= |v| SPEED_TAPER^2 |grad p|^2 / p^2 -> 0`` and ``f_n -> 0``, so the field
is continuous there and ``x*`` stays an equilibrium.

The path's fields come from a :class:`~controllers.algebra.path_synthesis.PathSynthesis`:
Algorithm 1 for a polynomial, or the radial map of a star-shaped curve
(:mod:`controllers.algebra.star_paths`).

Evaluation: the path's share (``f``, ``g``, ``J_g``, ``p``, ``grad p``, ``delta(x)``) is
one sub-expression program compiled once per path
(:mod:`controllers.fields.path_program`); the obstacles, ``u_p``, the speed law and
the shield are data, composed with it in closed form
(:mod:`controllers.fields.field_composition`). A new set of obstacles or gains on a
known path therefore costs no sympy work, and the compiled controller reads the
same data (one library per path). :mod:`controllers.fields.symbolic_field` writes
the same field exactly, the reference of the tests.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import sympy as sp

from controllers.algebra.expressions import parse_polynomial
from controllers.algebra.path_synthesis import PathSynthesis
from controllers.fields.field_composition import (
    FIELD_OUTPUTS,
    ScalarField,
    field_data,
    scalar_field,
    vector_field,
)
from controllers.fields.path_program import F_SCALE, PathProgram, path_program
from controllers.fields.switching_law import (
    DEFAULT_BUFFER_M,
    DEFAULT_SAFETY_RATE,
    RULES,
    Out,
    SafetyFilter,
    canonical_rule,
    commit_sign,
    rule_sigma,
)
from controllers.fields.symbolic_field import symbolic_phi
from controllers.geometry.obstacles import Ellipse
from controllers.support.errors import InputError

__all__ = [
    "FIELD_OUTPUTS",
    "F_SCALE",
    "MAX_SPEED",
    "SPEED_TAPER",
    "FieldValues",
    "SupervisoryField",
]

SPEED_TAPER = 1.0
"""``d_0`` (path units) of the speed law: the patrol term is ``v / (1 + (d / d_0)^2)`` at a
first-order distance ``d = |p| / |grad p|`` from the path (exactly ``v`` on it)."""

MAX_SPEED = 1e3
"""Largest accepted ``|speed|`` (path units per time unit)."""


@dataclass(frozen=True)
class FieldValues:
    """One evaluation of the closed loop at a point (path units, paper time units)."""

    F0: np.ndarray
    K: np.ndarray
    phi: float
    grad_phi: np.ndarray
    beta: float
    p: float
    delta: float
    grad_beta: np.ndarray

    def field(self, sigma: float) -> np.ndarray:
        """``F0 + sigma K`` (``sigma`` = +-1 on the branches, ``|sigma| <= 1`` when sliding)."""
        return self.F0 + sigma * self.K

    @property
    def rule_sigma(self) -> int:
        """The branch chosen by rule (14): +1 where ``phi <= 0``, else -1 (:func:`rule_sigma`)."""
        return int(rule_sigma(self.phi))


class SupervisoryField:
    """The switched vector field (17) for one path, obstacle set and gains.

    Args:
      synthesis: Algorithm 1 output for a planar curve (``n = 2``, ``s = 1``, one ``g`` column).
      obstacles: the C-space ellipses.
      u_p: patrol speed parameter of eq. (6) (path units per time unit on the unit circle).
      speed: ``None`` (default: the paper's constant ``u_p``), or the patrol speed ``v``
        (path units per time unit; m/s in MuJoCo): ``u_p`` is replaced by the
        state-dependent ``u_p(x) = (v omega - delta f . g / |g|) / |g|``, i.e.
        ``F0 = delta f_n + v omega g / |g|`` (module docstring,
        :func:`controllers.fields.symbolic_field.speed_field`), and the path is
        patrolled at exactly ``|v|``, along ``g`` for ``v > 0``.
      delta: ``delta(x) > 0`` of eq. (6): a positive number or a polynomial expression text
        in the path variables (Remark 2); checked positive wherever it is evaluated.
      avoidance: ``False`` forces ``beta = 0`` (a negative control: the obstacles are
        then ignored by the controller but still checked by the metrics).
      rule: ``"robust"`` (default: rule (14) with the safety filter and the commitment of
        :mod:`controllers.fields.switching_law`) or ``"paper"`` (rule (14) alone).
      safety_buffer: distance (path units) the robust rule keeps from every ``W_i``.
      safety_rate: ``kappa`` (1 / path unit) of the robust rule's barrier constraint.
    """

    def __init__(
        self,
        synthesis: PathSynthesis,
        obstacles: Sequence[Ellipse],
        *,
        u_p: float = 1.0,
        speed: float | None = None,
        delta: float | str = 1.0,
        avoidance: bool = True,
        rule: str = "robust",
        safety_buffer: float = DEFAULT_BUFFER_M,
        safety_rate: float = DEFAULT_SAFETY_RATE,
    ) -> None:
        if synthesis.n != 2 or synthesis.s != 1:
            raise InputError(
                "the supervisory closed loop needs one polynomial in two variables "
                f"(got s = {synthesis.s}, n = {synthesis.n})"
            )
        if synthesis.g.cols != 1:
            raise InputError("the path has no single tangent direction g (Syz(dp/dx) rank != 1)")
        if not np.isfinite(u_p):
            raise InputError(f"u_p must be finite (got {u_p})")
        if speed is not None and not (math.isfinite(speed) and 0 < abs(speed) <= MAX_SPEED):
            raise InputError(f"speed must be nonzero with |speed| <= {MAX_SPEED:g} (got {speed})")
        if rule not in RULES:
            rule = canonical_rule(rule, "rule")
        if not (math.isfinite(safety_buffer) and 0 < safety_buffer <= 10):
            raise InputError(f"safety_buffer must be in (0, 10] m (got {safety_buffer})")
        if not (math.isfinite(safety_rate) and 0 < safety_rate <= 1e6):
            raise InputError(f"safety_rate must be in (0, 1e6] 1/m (got {safety_rate})")
        self.synthesis = synthesis
        self.obstacles = tuple(obstacles)
        self.u_p = float(u_p)
        self.speed = None if speed is None else float(speed)
        """The patrol speed ``v`` of the speed law, or ``None`` (the constant ``u_p``)."""
        self.avoidance = avoidance
        self.delta_expression = self._delta_expression(delta, synthesis.variables)
        self.delta = delta
        numeric_delta = bool(self.delta_expression.is_number)
        delta_value = 1.0
        if numeric_delta:
            delta_value = (
                float(delta) if not isinstance(delta, str) else float(self.delta_expression)
            )
            if not (math.isfinite(delta_value) and delta_value > 0):
                raise InputError(f"control.delta: must be positive (got {delta!r})")
        self.program: PathProgram = path_program(
            synthesis, None if numeric_delta else self.delta_expression
        )
        """The path's compiled share of the field (shared by every field on this path)."""
        avoiding = avoidance and bool(self.obstacles)
        shielding = SafetyFilter.for_obstacles(self.obstacles, safety_buffer, safety_rate)
        self.safety: SafetyFilter | None = shielding if rule == "robust" and avoiding else None
        """The robust rule's barrier constraint (``None``: paper rule, or nothing to avoid)."""
        self.shield_weights: tuple[float, ...] = tuple(shielding.weights) if avoiding else ()
        """The shield weights ``c_i`` of the obstacles avoided (``()``: no avoidance)."""
        # the shield is an output under both rules (idle under rule14)
        self.data: np.ndarray = field_data(
            self.u_p,
            delta_value if numeric_delta else 1.0,
            self.speed,
            1.0 / SPEED_TAPER**2,
            self.obstacles if avoiding else (),
            self.shield_weights,
        )
        """The scenario's data of the field (:mod:`controllers.fields.field_composition`)."""
        self.data.setflags(write=False)
        self.evaluate: ScalarField = scalar_field(self.program, self.data)
        """Fast scalar path: ``evaluate(x, y)`` -> the tuple named by ``FIELD_OUTPUTS``."""
        self.phi_vanishes = avoiding and self._phi_vanishes_identically()
        """``phi = 0`` everywhere (e.g. a circle path around a concentric circular obstacle:
        ``g`` is tangent to every level set of ``beta``). Rule (14) then takes ``sigma = +1``
        everywhere and there is no switching curve to locate."""
        self.has_switching = avoiding and not self.phi_vanishes
        self.rule = rule
        self.commit_sign = commit_sign(self.u_p if self.speed is None else self.speed)

    @staticmethod
    def _delta_expression(delta: float | str, variables: Sequence[sp.Symbol]) -> sp.Expr:
        if isinstance(delta, str):
            try:
                return parse_polynomial(delta, variables)
            except InputError as error:
                raise InputError(f"control.delta: {error}") from None
        value = float(delta)
        if not (np.isfinite(value) and value > 0):
            raise InputError(f"delta must be a positive number or expression (got {delta!r})")
        return sp.Integer(int(value)) if value == int(value) else sp.Float(value)

    def _phi_vanishes_identically(self) -> bool:
        """Whether ``phi`` is identically zero: a numeric screen, then an exact check.

        At 40 random points outside the obstacles ``|phi|`` is compared with
        ``|grad beta| |g|`` (its natural size); only if it is round-off everywhere is the
        numerator of ``phi`` expanded exactly (rare: the screen rejects any real switching).
        """
        rng = np.random.default_rng(0)
        points = rng.uniform(-10.0, 10.0, size=(400, 2))
        outside = np.all([o.w(points) > 1e-3 for o in self.obstacles], axis=0)
        points = points[outside][:40]
        if len(points) == 0:
            return False
        values = self.batch(points)
        phi_values = np.abs(values[:, Out.PHI])
        scale = np.hypot(values[:, Out.DBETA_X], values[:, Out.DBETA_Y]) * (
            np.hypot(values[:, Out.KX], values[:, Out.KY]) + 1.0
        )
        if np.any(phi_values > 1e-9 * (scale + 1e-300)):
            return False
        numerator, _ = sp.fraction(sp.together(symbolic_phi(self.synthesis, self.obstacles)))
        return sp.expand(numerator) == 0

    def values(self, point: Sequence[float]) -> FieldValues:
        """All closed-loop quantities at one point."""
        out = self.evaluate(float(point[0]), float(point[1]))
        return FieldValues(
            F0=np.array(out[0:2]),
            K=np.array(out[2:4]),
            phi=out[4],
            grad_phi=np.array(out[5:7]),
            beta=out[7],
            p=out[8],
            delta=out[9],
            grad_beta=np.array(out[10:12]),
        )

    def batch(self, points: np.ndarray) -> np.ndarray:
        """Vectorised evaluation at ``(N, 2)`` points -> ``(N, len(FIELD_OUTPUTS))``."""
        return vector_field(self.program, self.data, points)

    def rule_field(self, point: Sequence[float]) -> np.ndarray:
        """The right-hand side of (17) with the sign of rule (14) (no sliding, no filter)."""
        values = self.values(point)
        return values.field(values.rule_sigma if self.has_switching else 1)
