"""The usual alternatives to the paper's law, as virtual-integrator commands ``u(x)``.

Each law maps the controlled point ``x = (x, y)`` (m) to a command ``u`` (m/s) of the
virtual integrator (4), like the supervisory field (17); the robot chain after it
(speed cap, point-offset feedback linearization, wheel saturation) is shared
(:class:`controllers.robots.law_controller.LawController`). They read the path
function ``p`` (the same polynomial the paper's law patrols) and the C-space
ellipses ``W_i = {w_i <= 0}``.

* :class:`GuidingVectorField`: Kapitanyuk, Proskurnikov & Cao, "A guiding vector
  field algorithm for path following control of nonholonomic mobile robots",
  IEEE TCST 2018, eq. (5): ``chi = E grad p - k_e p grad p`` with ``E`` the rotation
  by -90 deg (or +90: the patrol direction is the paper's ``g``), normalised to
  the requested speed ``v``. Optionally filtered by the CBF of :mod:`.cbf` with
  barriers ``h_i = w_i - c_i``: ``grad w_i . u >= -alpha h_i``; the level ``c_i`` keeps
  the same distance from ``W_i`` as the robust rule's safety buffer
  (``c_i = rho_i^2 ((1 + buffer / b_i)^2 - 1)``, ``docs/safety.md``).
* :class:`PotentialField`: an artificial potential field. Attraction to the path
  ``U_att = k_att p^2 / 2``, Khatib's repulsion ``U_rep,i = eta (1/d_i - 1/d0)^2 / 2``
  within the cut-off ``d0`` of ``W_i`` (``d_i = w_i / |grad w_i|``, the first-order
  distance to the ellipse), and, within ``band`` of the path, a tangential term
  ``v (1 - d/band) E grad p / |grad p|`` that makes it patrol. Away from the path
  the robot descends ``U_att + U_rep``: the well-known local minima of that sum
  (an obstacle between the start and the path) trap it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import sympy as sp

from controllers.algebra.programs import CompiledArray
from controllers.fields.cbf import barrier_filter
from controllers.geometry.obstacles import Ellipse


class VirtualLaw(Protocol):
    """A feedback law of the virtual integrator: ``command(x, y) -> (ux, uy)`` (m/s).

    A law with state (an integrator, a memory of its last branch) also defines
    ``reset()``, called when a rollout starts (the robot at rest at its start): the
    drive chain (:class:`~controllers.robots.law_controller.LawController`) calls it if
    the law has it, so a stateless law needs none.
    """

    name: str

    def command(self, x: float, y: float) -> tuple[float, float]:
        """The command at the controlled point ``(x, y)`` (m)."""
        ...


@dataclass(frozen=True)
class _Barrier:
    """``w(x) = (x - m)' E (x - m) - rho^2`` and its gradient ``2 E (x - m)``."""

    mx: float
    my: float
    e11: float
    e12: float
    e22: float
    rho2: float

    @classmethod
    def of(cls, ellipse: Ellipse) -> _Barrier:
        (e11, e12), (_, e22) = ellipse.E
        return cls(ellipse.center[0], ellipse.center[1], e11, e12, e22, ellipse.rho**2)

    def value_and_gradient(self, x: float, y: float) -> tuple[float, float, float]:
        dx, dy = x - self.mx, y - self.my
        ex = self.e11 * dx + self.e12 * dy
        ey = self.e12 * dx + self.e22 * dy
        return dx * ex + dy * ey - self.rho2, 2.0 * ex, 2.0 * ey


class _PathFunction:
    """``p`` and ``grad p`` of the path, compiled once (scalar fast path)."""

    def __init__(self, p: sp.Expr, variables: Sequence[sp.Symbol]) -> None:
        compiled = CompiledArray(p, variables)
        self._p = compiled.scalar
        self._grad = compiled.jacobian().scalar

    def __call__(self, x: float, y: float) -> tuple[float, float, float]:
        (value,) = self._p(x, y)
        gx, gy = self._grad(x, y)
        return value, gx, gy


@dataclass
class GuidingVectorField:
    """Guiding-vector-field path following, optionally behind a CBF filter.

    Args:
      p: the path polynomial.
      variables: its symbols ``(x, y)``.
      obstacles: the ellipses ``W_i`` (used only when ``alpha`` is set).
      speed: ``v`` (m/s), the norm of every command (before the filter).
      k_e: the convergence gain ``k_e`` of eq. (5) (1/(m s) scaled by ``p``'s units).
      direction: ``+1``: ``E = [[0, 1], [-1, 0]]`` (clockwise about a positive ``grad p``
        of a closed curve); ``-1``: the other way; pick the paper's ``g``.
      alpha: CBF rate (1/s); ``None``: no filter (pure GVF).
      levels: ``c_i`` per obstacle (``w_i`` units); default 0 (the barrier is ``w_i``).
    """

    p: sp.Expr
    variables: Sequence[sp.Symbol]
    obstacles: Sequence[Ellipse] = ()
    speed: float = 1.0
    k_e: float = 1.0
    direction: int = 1
    alpha: float | None = 1.0
    levels: Sequence[float] = ()
    name: str = "gvf-cbf"
    infeasible_steps: int = field(default=0, init=False)

    def __post_init__(self) -> None:
        self._path = _PathFunction(self.p, self.variables)
        self._barriers = [_Barrier.of(o) for o in self.obstacles]

    def reference(self, x: float, y: float) -> tuple[float, float]:
        """The GVF command ``v chi / |chi|`` (zero on the singular set ``grad p = 0``)."""
        value, gx, gy = self._path(x, y)
        s = self.direction
        cx = s * gy - self.k_e * value * gx
        cy = -s * gx - self.k_e * value * gy
        norm = math.hypot(cx, cy)
        if norm == 0.0:
            return 0.0, 0.0
        return self.speed * cx / norm, self.speed * cy / norm

    def command(self, x: float, y: float) -> tuple[float, float]:
        """The filtered command (m/s)."""
        ux, uy = self.reference(x, y)
        if self.alpha is None or not self._barriers:
            return ux, uy
        rows = []
        levels = self.levels or (0.0,) * len(self._barriers)
        for barrier, level in zip(self._barriers, levels, strict=True):
            w, wx, wy = barrier.value_and_gradient(x, y)
            rows.append((wx, wy, -self.alpha * (w - level)))
        fx, fy, feasible = barrier_filter(ux, uy, rows)
        if not feasible:
            self.infeasible_steps += 1
        return fx, fy


def buffer_levels(obstacles: Sequence[Ellipse], buffer: float) -> tuple[float, ...]:
    """Levels ``c_i = rho_i^2 ((1 + buffer / b_i)^2 - 1)``: ``w_i >= c_i`` is ``buffer`` m off."""
    return tuple(o.rho**2 * ((1.0 + buffer / o.semi_axes()[1]) ** 2 - 1.0) for o in obstacles)


@dataclass
class PotentialField:
    """An artificial potential field with a tangential patrol term near the path.

    Args:
      p: the path polynomial.
      variables: its symbols ``(x, y)``.
      obstacles: the ellipses ``W_i``.
      speed: ``v`` (m/s) of the tangential term on the path.
      k_att: attraction gain (``u = -k_att p grad p`` far from the path).
      eta: repulsion gain (m^3/s).
      cutoff: ``d0`` (m), the repulsion's range from each ellipse.
      band: distance (m) from the path within which the tangential term acts.
      direction: as for :class:`GuidingVectorField`.
    """

    p: sp.Expr
    variables: Sequence[sp.Symbol]
    obstacles: Sequence[Ellipse] = ()
    speed: float = 1.0
    k_att: float = 1.0
    eta: float = 0.05
    cutoff: float = 0.5
    band: float = 0.3
    direction: int = 1
    name: str = "potential"

    def __post_init__(self) -> None:
        self._path = _PathFunction(self.p, self.variables)
        self._barriers = [_Barrier.of(o) for o in self.obstacles]

    def command(self, x: float, y: float) -> tuple[float, float]:
        """``-grad (U_att + U_rep)`` plus the tangential term near the path (m/s)."""
        value, gx, gy = self._path(x, y)
        ux, uy = -self.k_att * value * gx, -self.k_att * value * gy
        norm = math.hypot(gx, gy)
        if norm > 0.0:
            distance = abs(value) / norm
            weight = max(0.0, 1.0 - distance / self.band)
            s = self.direction
            ux += weight * self.speed * s * gy / norm
            uy += -weight * self.speed * s * gx / norm
        for barrier in self._barriers:
            w, wx, wy = barrier.value_and_gradient(x, y)
            gradient = math.hypot(wx, wy)
            if gradient == 0.0:
                continue
            d = max(w / gradient, 1e-6)  # first-order distance to the ellipse (m)
            if d < self.cutoff:
                push = self.eta * (1.0 / d - 1.0 / self.cutoff) / (d * d)
                ux += push * wx / gradient
                uy += push * wy / gradient
        return ux, uy
