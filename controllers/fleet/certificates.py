"""The barrier-certificate baseline of a fleet (Wang, Ames & Egerstedt).

L. Wang, A. D. Ames, M. Egerstedt, "Safety barrier certificates for collisions-free
multirobot systems", IEEE T-RO 33(3), 2017; the decentralized form as in Borrmann et al.,
"Control barrier certificates for safe swarm behavior", ADHS 2015. Each robot ``j`` is a
single integrator ``P_j' = u_j`` at its controlled point (the point-offset robot's ``P``,
``docs/fleet.md``). At each control step, from one snapshot of the points ``P`` ``(N, 2)``:

1. the nominal command: the guiding vector field of robot ``j``'s own path
   (:class:`~controllers.fields.baseline_laws.GuidingVectorField`, the ``gvf`` law of
   ``docs/baselines.md``: the same speed and direction the single-robot baselines get),
   its patrol speed scaled by the paper's fleet's spacing factor on the shared path
   (:func:`controllers.fleet.controller.spacing_factors`);
2. robot ``j``'s certificate, the 2-variable QP::

       u_j = argmin |u - u_nom,j|^2  subject to
         2 (P_j - P_k) . u   >= -(gamma / 2) (|P_j - P_k|^2 - D_jk^2)   every other robot k
         grad w_i(P_j) . u   >= -gamma (w_i(P_j) - c_i)                  every W_i of robot j
         |u| <= cap_j

   with ``D_jk = rho_jk + buffer`` (:meth:`~controllers.fleet.members.Fleet.pair_radius`,
   the scenario's ``[control] safety_buffer``), ``c_i`` the robust rule's shield level
   (:func:`~controllers.fields.baseline_laws.buffer_levels`: ``w_i >= c_i`` is ``buffer``
   metres from ``W_i``) and ``cap_j`` the fleet's command cap
   (:func:`~controllers.fleet.controller.speed_cap`). The pairwise certificate
   ``2 (P_j - P_k) . (u_j - u_k) >= -gamma h_jk`` is split half-half between the two robots
   (the decentralized certificate): each robot solves its own QP from the others' points
   alone, and the two halves add up to the pair's certificate.

The QP is solved exactly by :func:`certificate_qp` (an incremental active-set method over the
half-planes inside the speed disc; a fixed number of arithmetic operations for a given
input, no iteration to a tolerance), within a work budget of counted row operations. When
it has no solution (a barrier is already negative, possible only after the robots left
the certified set) or the budget runs out, the robot stops (``u_j = 0``) and the step is
counted (:class:`CertificateStats`).

What it guarantees (sampled, zero-order hold, period ``T``): with every barrier non-negative
at a control step and ``gamma T <= 1``, every barrier stays non-negative until the next
one (``h(t + s) >= (1 - gamma s) h(t)``: the barriers are convex quadratics of ``P``, so the
hold's second-order term only helps). ``u = 0`` satisfies every row then, so the QP is
feasible and no fallback happens. What it does not: progress (two robots head-on, or a
robot behind a stopped one, can come to rest at ``D_jk``: the known deadlocks of barrier
certificates), nor the physical robot's tracking of ``u``. Units: m, s.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from controllers.fields.baseline_laws import VirtualLaw, buffer_levels
from controllers.fleet.controller import spacing_factors, speed_cap
from controllers.fleet.kinematic import CONTROL_RATE_HZ, FleetTrace
from controllers.fleet.members import Fleet
from controllers.scenario.laws import baseline_law

GAMMA = 1.0
"""The certificates' rate ``gamma`` (1/s), the pairwise and the obstacle ones (as the
single-robot ``gvf-cbf``'s ``alpha``)."""

WORK_BUDGET = 4096
"""Row operations one QP may take (:func:`certificate_qp`); ``m`` rows take at most
``m (m + 1) / 2``, so it binds only beyond 90 rows (a fleet of 32 has at most 31 pairs)."""

ROUNDING = 1e-12
"""Relative slack on a row for round-off (a feasibility test, not a solver tolerance)."""

OK, INFEASIBLE, OVER_BUDGET = "ok", "infeasible", "budget"
""":attr:`QPSolution.status`: solved; no command satisfies every row; the budget ran out."""

Row = tuple[float, float, float]
"""``(ax, ay, b)``: the half-plane ``ax ux + ay uy >= b``."""


@dataclass(frozen=True)
class QPSolution:
    """One certificate QP's answer.

    Attributes:
      ux, uy: the command (m/s): the optimum, or ``(0, 0)`` (stop) when not ``ok``.
      status: :data:`OK`, :data:`INFEASIBLE` or :data:`OVER_BUDGET`.
      work: the row operations spent (checks and the re-solves' bounds).
    """

    ux: float
    uy: float
    status: str
    work: int


def _satisfied(x: float, y: float, row: Row, cap: float) -> bool:
    ax, ay, b = row
    slack = ROUNDING * (math.hypot(ax, ay) * (math.hypot(x, y) + cap) + abs(b)) + 1e-300
    return ax * x + ay * y >= b - slack


def _on_line(
    rx: float, ry: float, row: Row, previous: Sequence[Row], cap: float
) -> tuple[float, float] | None:
    """The point of ``row``'s boundary line nearest ``r`` inside the disc and ``previous``.

    ``None``: that part of the line is empty (the QP up to ``row`` is infeasible).
    """
    ax, ay, b = row
    norm = math.hypot(ax, ay)
    if norm == 0.0:
        return None  # 0 >= b fails (the caller found the row violated)
    nx, ny, c = ax / norm, ay / norm, b / norm  # the line n . u = c
    if abs(c) > cap * (1.0 + ROUNDING):
        return None  # the line misses the disc: the row wants more than the cap
    half = math.sqrt(max(cap * cap - c * c, 0.0))
    px, py = c * nx, c * ny  # the line's point nearest the origin
    dx, dy = -ny, nx  # its direction
    lo, hi = -half, half
    for bx, by, bb in previous:
        along = bx * dx + by * dy
        rest = bb - (bx * px + by * py)  # the row: along * t >= rest
        size = math.hypot(bx, by)
        if abs(along) <= ROUNDING * size:  # parallel: the whole line or none of it
            if rest > ROUNDING * (size * cap + abs(bb)) + 1e-300:
                return None
        elif along > 0.0:
            lo = max(lo, rest / along)
        else:
            hi = min(hi, rest / along)
    if lo > hi:
        if lo - hi > ROUNDING * (cap + 1.0):
            return None
        lo = hi = 0.5 * (lo + hi)
    t = min(max((rx - px) * dx + (ry - py) * dy, lo), hi)
    return px + t * dx, py + t * dy


def certificate_qp(
    rx: float, ry: float, rows: Sequence[Row], cap: float, budget: int = WORK_BUDGET
) -> QPSolution:
    """``argmin |u - r|^2`` s.t. ``a . u >= b`` for every row and ``|u| <= cap``, exactly.

    The incremental method (Seidel's, for a strictly convex objective): the optimum of the
    disc alone is ``r`` scaled into it; each row in turn either holds at the optimum so far
    (it stays optimal) or is violated, and then the new optimum lies on the row's boundary
    line: the nearest point to ``r`` of the line's chord of the disc, clipped to the
    interval the earlier rows leave (a 1-D problem solved in closed form). Deterministic: the
    rows in their given order, ``m (m + 1) / 2`` row operations at most for ``m`` rows.

    Returns the optimum (``ok``), or ``(0, 0)`` with :data:`INFEASIBLE` (no command meets every
    row within the cap) or :data:`OVER_BUDGET` (more than ``budget`` row operations).
    """
    speed = math.hypot(rx, ry)
    x, y = (rx, ry) if speed <= cap else (rx * cap / speed, ry * cap / speed)
    work = 0
    for index, row in enumerate(rows):
        work += 1
        if work > budget:
            return QPSolution(0.0, 0.0, OVER_BUDGET, work)
        if _satisfied(x, y, row, cap):
            continue
        work += index
        if work > budget:
            return QPSolution(0.0, 0.0, OVER_BUDGET, work)
        point = _on_line(rx, ry, row, rows[:index], cap)
        if point is None:
            return QPSolution(0.0, 0.0, INFEASIBLE, work)
        x, y = point
    return QPSolution(x, y, OK, work)


@dataclass(frozen=True)
class CertificateSettings:
    """The baseline's parameters.

    Attributes:
      gamma: the certificates' rate (1/s); ``gamma T <= 1`` keeps the sampled guarantee.
      pairwise: ``False`` leaves the robot-robot certificates out (the negative control).
      budget: the QP's work budget (row operations, :func:`certificate_qp`).
      buffer: the distance kept beyond the discs and ``W_i`` (m); ``None``: the scenario's
        ``[control] safety_buffer``.
    """

    gamma: float = GAMMA
    pairwise: bool = True
    budget: int = WORK_BUDGET
    buffer: float | None = None


@dataclass(frozen=True)
class CertificateStats:
    """What the certificates did over a run.

    Attributes:
      qps: QPs solved (robots x control steps).
      modified: of them, those whose answer differs from the nominal command.
      infeasible: of them, those without a solution (the robot stopped).
      over_budget: of them, those past the work budget (the robot stopped).
      max_work: the most row operations one QP took.
      first_fallback: ``(t, robot, status)`` of the first stop, or ``None``.
    """

    qps: int
    modified: int
    infeasible: int
    over_budget: int
    max_work: int
    first_fallback: tuple[float, str, str] | None

    @property
    def fallbacks(self) -> int:
        """QPs answered by the stop (infeasible or over the budget)."""
        return self.infeasible + self.over_budget

    def summary(self) -> str:
        """One line: ``""`` when no QP fell back, else how many and the first."""
        if self.first_fallback is None:
            return ""
        t, robot, status = self.first_fallback
        return (
            f"barrier certificates: {self.fallbacks} of {self.qps} QPs fell back to a stop "
            f"({self.infeasible} infeasible, {self.over_budget} over the work budget); the "
            f"first: {robot} at t = {t:.3f} s ({status})"
        )


class CertificateFleet:
    """The fleet's barrier-certificate controller (module docstring).

    Args:
      fleet: the resolved fleet.
      period: the control period ``T`` (s) it runs at (:attr:`sampled_safe`).
      settings: the parameters (default :class:`CertificateSettings`).
    """

    def __init__(
        self, fleet: Fleet, period: float, settings: CertificateSettings | None = None
    ) -> None:
        self.fleet = fleet
        self.period = float(period)
        self.settings = settings or CertificateSettings()
        n = fleet.size
        self.caps = np.array([speed_cap(fleet, j) for j in range(n)])
        self.laws: list[VirtualLaw] = [
            baseline_law(m.problem, "gvf", float(self.caps[j])) for j, m in enumerate(fleet.members)
        ]
        buffers = [
            m.problem.scenario.control.safety_buffer
            if self.settings.buffer is None
            else self.settings.buffer
            for m in fleet.members
        ]
        self.avoids = [bool(m.problem.field.avoidance) for m in fleet.members]
        self.distances = np.zeros((n, n))
        """``D_jk = rho_jk + buffer`` (m), symmetric (the larger of the two buffers)."""
        for j in range(n):
            for k in range(n):
                if j != k:
                    self.distances[j, k] = fleet.pair_radius(j, k) + max(buffers[j], buffers[k])
        self.obstacles: list[list[tuple[np.ndarray, np.ndarray, float, float]]] = []
        """Per robot its ``W_i`` as ``(centre, E, rho^2, c_i)`` (none without avoidance)."""
        for j, member in enumerate(fleet.members):
            ellipses = member.problem.obstacles if self.avoids[j] else ()
            levels = buffer_levels(ellipses, buffers[j])
            self.obstacles.append(
                [
                    (np.asarray(e.center, float), np.asarray(e.E, float), e.rho**2, level)
                    for e, level in zip(ellipses, levels, strict=True)
                ]
            )
        self.reset()

    @property
    def sampled_safe(self) -> bool:
        """``gamma T <= 1``: the sampled certificates keep every barrier non-negative."""
        return self.settings.gamma * self.period <= 1.0

    def reset(self) -> None:
        """Forget the counters (the start of a run)."""
        n = self.fleet.size
        self.factors = np.ones(n)
        self.nominal = np.zeros((n, 2))
        self.statuses: tuple[str, ...] = (OK,) * n
        self._qps = self._modified = self._infeasible = self._over = self._max_work = 0
        self._first: tuple[float, str, str] | None = None

    def stats(self) -> CertificateStats:
        """The counters so far."""
        return CertificateStats(
            self._qps, self._modified, self._infeasible, self._over, self._max_work, self._first
        )

    def rows(self, j: int, positions: np.ndarray) -> list[Row]:
        """Robot ``j``'s certificate rows at points ``(N, 2)``: its pairs, then its ``W_i``."""
        gamma = self.settings.gamma
        px, py = float(positions[j, 0]), float(positions[j, 1])
        out: list[Row] = []
        if self.settings.pairwise and self.avoids[j]:
            for k in range(self.fleet.size):
                if k == j:
                    continue
                dx, dy = px - float(positions[k, 0]), py - float(positions[k, 1])
                h = dx * dx + dy * dy - float(self.distances[j, k]) ** 2
                out.append((2.0 * dx, 2.0 * dy, -0.5 * gamma * h))
        for centre, E, rho2, level in self.obstacles[j]:
            dx, dy = px - float(centre[0]), py - float(centre[1])
            ex = float(E[0, 0]) * dx + float(E[0, 1]) * dy
            ey = float(E[1, 0]) * dx + float(E[1, 1]) * dy
            w = dx * ex + dy * ey - rho2
            out.append((2.0 * ex, 2.0 * ey, -gamma * (w - level)))
        return out

    def virtual_commands(self, positions: np.ndarray, t: float) -> np.ndarray:
        """``(N, 2)``: every robot's certified command ``u_j`` (m/s) at points ``(N, 2)``."""
        positions = np.asarray(positions, float)
        self.factors = spacing_factors(self.fleet, positions)
        out = np.zeros((self.fleet.size, 2))
        statuses = []
        for j, law in enumerate(self.laws):
            x, y = float(positions[j, 0]), float(positions[j, 1])
            ux, uy = law.command(x, y)
            factor = float(self.factors[j])
            ux, uy = factor * ux, factor * uy
            self.nominal[j] = ux, uy
            solution = certificate_qp(
                ux, uy, self.rows(j, positions), float(self.caps[j]), self.settings.budget
            )
            self._qps += 1
            self._max_work = max(self._max_work, solution.work)
            if solution.status == INFEASIBLE:
                self._infeasible += 1
            elif solution.status == OVER_BUDGET:
                self._over += 1
            if solution.status != OK and self._first is None:
                self._first = (float(t), self.fleet.names[j], solution.status)
            if (solution.ux, solution.uy) != (ux, uy):
                self._modified += 1
            out[j] = solution.ux, solution.uy
            statuses.append(solution.status)
        self.statuses = tuple(statuses)
        return out


@dataclass(frozen=True)
class CertificateTrace:
    """A kinematic run of the baseline.

    Attributes:
      trace: the points (:class:`~controllers.fleet.kinematic.FleetTrace`, for
        ``kinematic_fleet_result``).
      commands: ``(K, N, 2)`` each step's certified command (m/s).
      nominal: ``(K, N, 2)`` each step's nominal command (m/s).
      stats: the certificates' counters.
      distances: ``(N, N)`` the certificates' ``D_jk`` (m).
      gamma: the rate (1/s) the run used.
    """

    trace: FleetTrace
    commands: np.ndarray
    nominal: np.ndarray
    stats: CertificateStats
    distances: np.ndarray
    gamma: float


def run_certificate_kinematic(
    fleet: Fleet,
    *,
    duration: float | None = None,
    rate_hz: float = CONTROL_RATE_HZ,
    settings: CertificateSettings | None = None,
    stopped: tuple[int, ...] = (),
) -> CertificateTrace:
    """The baseline on the fleet's points, as the paper's fleet's kinematic run.

    At each control step (period ``1 / rate_hz``) every robot's certified command from the
    same snapshot, then ``P_j += u_j T`` (the integrator under a zero-order hold). ``stopped``:
    robots held still (the others see them; a held robot breaks its half of a pair's
    certificate, the other's half alone still keeps the pair's barrier non-negative).
    """
    duration = fleet.scenario.duration_s if duration is None else duration
    dt = 1.0 / rate_hz
    steps = math.ceil(duration * rate_hz - 1e-9)
    controller = CertificateFleet(fleet, dt, settings)
    n = fleet.size
    positions = np.zeros((steps + 1, n, 2))
    factors = np.ones((steps + 1, n))
    commands = np.zeros((steps, n, 2))
    nominal = np.zeros((steps, n, 2))
    here = fleet.starts()
    positions[0] = here
    moving = np.array([j not in stopped for j in range(n)])
    for k in range(steps):
        u = np.where(moving[:, None], controller.virtual_commands(here, k * dt), 0.0)
        commands[k] = u
        nominal[k] = controller.nominal
        factors[k] = controller.factors
        here = here + u * dt
        positions[k + 1] = here
    factors[steps] = factors[steps - 1] if steps else 1.0
    t = np.arange(steps + 1) * dt
    trace = FleetTrace(fleet.names, t, positions, factors, fleet.radii())
    return CertificateTrace(
        trace,
        commands,
        nominal,
        controller.stats(),
        controller.distances.copy(),
        controller.settings.gamma,
    )
