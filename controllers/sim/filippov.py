"""Filippov-correct simulation of the switched closed loop (17).

The right-hand side ``F0 + sigma K`` jumps across the switching curve
``phi = 0``. The integrator is hybrid: each *mode* is integrated with an
adaptive Dormand-Prince 8(5,3) method (``scipy.integrate.solve_ivp``,
``DOP853``) up to an *event* located on the dense output, where the next mode
is chosen from the two one-sided fields (``a+- = grad phi . F+-``):

* branch ``+1`` (``phi <= 0``) or ``-1`` (``phi > 0``): until ``phi`` reaches 0;
  there ``a+ > 0 > a-`` (both fields point at the curve) starts *sliding*,
  otherwise the trajectory *crosses* transversally into the other branch;
* *sliding*: the equivalent (Filippov) field ``F0 + sigma_eq K`` with
  ``sigma_eq = -(grad phi . F0 + k phi) / (grad phi . K)`` keeps the state on
  the curve (``k`` removes the integration drift, ``k phi = 0`` on the curve);
  sliding ends where ``sigma_eq`` reaches +1 or -1 (one field turns tangent)
  and the trajectory leaves into that branch.

No step ever straddles the discontinuity, so there is no chattering; the
number of transversal crossings is a property of the orbit, not of the
tolerance. The adaptive steps resolve the fast start (at the paper's
``x0 = (5, 0)`` the angular rate is about 4.6e3 rad/s, where fixed-step RK4 at
``dt = 1e-3`` is wrong). With the default ``rtol = 1e-10`` the orbit of every
paper scenario moves by less than 1e-6 path units when the tolerance is
halved (the tests check 1e-4).

Under the robust rule (:mod:`controllers.fields.switching_law`, ``docs/safety.md``)
both branch fields pass through the safety filter, the one-sided ``a+-`` are
those of the filtered fields, and two more modes exist: *committed* ``+1`` and
``-1`` (modes ``+2`` / ``-2``), entered instead of sliding where the sliding
motion meets the barrier constraint (an event along the sliding segment, or at
its start), and left where ``phi`` returns through 0 to the side on which rule
(14) agrees with the committed branch. A sliding segment is only kept while
its own (equivalent) field satisfies the constraint, so its field is the paper's.

An optional speed limit scales the whole command ``u`` to at most ``v_max``
(keeping its direction): a time reparametrisation that keeps the orbit and
the signs of ``a+-``, hence the switching and sliding logic.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from scipy.integrate import OdeSolution, solve_ivp

from controllers.fields.supervisory import SupervisoryField
from controllers.fields.switching_law import (
    BRANCH_OUTPUTS,
    Out,
    capped,
    equivalent_sigma,
    filtered,
    safety_excess,
)
from controllers.robots.kinematic_models import Lift
from controllers.support.errors import InputError

BRANCH_PLUS = 1
BRANCH_MINUS = -1
SLIDING = 0
COMMITTED_PLUS = 2
"""Robust rule: branch +1 held on the side ``phi > 0`` where rule (14) says -1."""
COMMITTED_MINUS = -2
"""Robust rule: branch -1 held on the side ``phi <= 0`` where rule (14) says +1."""


def branch_sign(mode: int) -> int:
    """The switching sign ``sigma`` of a branch or committed mode (+-1)."""
    return 1 if mode > 0 else -1


_NON_FINITE = (math.nan,) * 9 + (1.0, math.nan, math.nan)


class SimulationError(RuntimeError):
    """The simulation could not continue (Zeno switching, non-finite state, delta <= 0)."""


@dataclass(frozen=True)
class Event:
    """A mode change or an obstacle entry.

    ``kind``: ``"cross"`` (transversal crossing of ``phi = 0``), ``"slide_in"``,
    ``"slide_out"``, ``"commit"`` (robust rule: a committed branch entered instead of
    sliding into the barrier constraint), ``"release"`` (back to rule (14)), or
    ``"enter_obstacle"`` (with ``obstacle`` its index).
    """

    t: float
    kind: str
    position: tuple[float, float]
    obstacle: int | None = None


@dataclass
class Segment:
    """One mode interval with its dense output."""

    t0: float
    t1: float
    mode: int
    solution: OdeSolution
    steps: np.ndarray


class IvpResult(Protocol):
    """What :func:`simulate` reads of ``solve_ivp``'s result (scipy ships no types for it).

    ``status``: -1 failed, 0 reached the end of the interval, 1 a terminal event.
    """

    t: np.ndarray
    y: np.ndarray
    sol: OdeSolution
    t_events: list[np.ndarray]
    y_events: list[np.ndarray]
    status: int
    message: str


@dataclass
class HybridTrajectory:
    """A simulated run: mode segments, events and samples.

    Attributes:
      t: sample times ``(K,)``, paper time units (solver steps, a uniform grid of
        ``sample_dt`` and every event, merged and sorted).
      states: lift states ``(K, d)``.
      positions: the controlled point ``(K, 2)``.
      modes: ``(K,)``: +1, -1, 0 (sliding) or +-2 (committed, robust rule) in force right
        after each sample.
      velocities: the controlled point's velocity ``(K, 2)`` (the command ``u``; the
        feedback linearization makes it exact for the unicycle too).
      headings: ``(K,)`` rad (direction of motion for the point model).
    """

    segments: list[Segment]
    events: list[Event]
    t: np.ndarray = field(default_factory=lambda: np.empty(0))
    states: np.ndarray = field(default_factory=lambda: np.empty((0, 0)))
    positions: np.ndarray = field(default_factory=lambda: np.empty((0, 2)))
    modes: np.ndarray = field(default_factory=lambda: np.empty(0, dtype=int))
    velocities: np.ndarray = field(default_factory=lambda: np.empty((0, 2)))
    headings: np.ndarray = field(default_factory=lambda: np.empty(0))

    def count(self, kind: str) -> int:
        """Number of events of ``kind``."""
        return sum(1 for event in self.events if event.kind == kind)

    @property
    def sliding_time(self) -> float:
        """Total time spent sliding on ``phi = 0``."""
        return float(sum(s.t1 - s.t0 for s in self.segments if s.mode == SLIDING))

    def state_at(self, times: np.ndarray) -> np.ndarray:
        """Dense-output states at arbitrary times ``(M,)`` within the run -> ``(M, d)``."""
        times = np.asarray(times, float)
        dimension = self.segments[0].solution(self.segments[0].t0).shape[0]
        out = np.empty((len(times), dimension))
        starts = np.array([s.t0 for s in self.segments])
        index = np.clip(np.searchsorted(starts, times, side="right") - 1, 0, len(starts) - 1)
        for k in np.unique(index):
            mask = index == k
            segment = self.segments[k]
            out[mask] = segment.solution(np.clip(times[mask], segment.t0, segment.t1)).T
        return out


@dataclass(frozen=True)
class IntegratorOptions:
    """Accuracy and safety settings of :func:`simulate`.

    Attributes:
      rtol, atol: solve_ivp tolerances (relative; absolute in path units).
      speed_limit: ``v_max`` for the command (path units per time unit) or ``None``.
      sliding_gain: ``k`` of the drift correction while sliding (1 / time unit).
      sample_dt: spacing of the uniform output grid (time units).
      max_events: guard against Zeno behaviour.
      max_evaluations: the budget of one simulation, in right-hand-side evaluations: a
        run that needs more (a cusp, an obstacle a hair from the path: the steps
        collapse) stops with a :class:`SimulationError` saying so, which the command
        line reports as ``unstable`` (exit status 6), instead of running for minutes.
        It counts work, not seconds, so the verdict is the same on a loaded machine
        (an ordinary 20 s run takes 2 000 - 5 000 evaluations; the budget allows about
        100 s of a collapsing run on a quiet machine).
    """

    rtol: float = 1e-10
    atol: float = 1e-12
    speed_limit: float | None = None
    sliding_gain: float = 20.0
    sample_dt: float = 0.01
    max_events: int = 20000
    max_evaluations: int = 1_000_000

    def __post_init__(self) -> None:
        if not (0 < self.rtol < 1 and self.atol > 0):
            raise InputError(f"bad tolerances rtol={self.rtol}, atol={self.atol}")
        if self.speed_limit is not None and not (
            math.isfinite(self.speed_limit) and self.speed_limit > 0
        ):
            raise InputError(f"speed_limit must be > 0 (got {self.speed_limit})")
        if not self.sample_dt > 0:
            raise InputError(f"sample_dt must be > 0 (got {self.sample_dt})")


class _Dynamics:
    """Right-hand sides and event functions of each mode, on a lift."""

    def __init__(self, field: SupervisoryField, lift: Lift, options: IntegratorOptions) -> None:
        self.field = field
        self.lift = lift
        self.options = options
        self.evaluate = field.evaluate
        self.limit = options.speed_limit
        self.gain = options.sliding_gain
        self.safety = field.safety
        self.evaluations = 0

    def _check_budget(self, t: float) -> None:
        options = self.options
        if self.evaluations > options.max_evaluations:
            raise SimulationError(
                f"budget exhausted at t = {t:.6g}: more than {options.max_evaluations} field "
                "evaluations (the integrator's steps collapsed: a cusp or a near-contact?)"
            )

    def _values(self, state: np.ndarray) -> tuple[float, ...]:
        x, y = self.lift.position(state)
        try:
            values = self.evaluate(x, y)
        except (OverflowError, ZeroDivisionError):
            # a trial step far outside the scene: non-finite values make the solver
            # reject the step and shrink it
            return _NON_FINITE
        if values[Out.DELTA] <= 0:
            raise SimulationError(f"delta(x) = {values[Out.DELTA]:.6g} <= 0 at ({x:.6g}, {y:.6g})")
        return values

    def _scaled(self, ux: float, uy: float) -> tuple[float, float]:
        if self.limit is None:
            return ux, uy
        return capped(ux, uy, self.limit)

    def command(self, state: np.ndarray, mode: int) -> tuple[float, float]:
        """The (filtered, speed-limited) virtual command in ``mode``."""
        values = self._values(state)
        F0x, F0y, Kx, Ky, phi, dpx, dpy = values[BRANCH_OUTPUTS]
        if mode == SLIDING:
            sigma = self.sliding_sigma_from(F0x, F0y, Kx, Ky, phi, dpx, dpy)
            return self._scaled(F0x + sigma * Kx, F0y + sigma * Ky)
        sigma = branch_sign(mode) if self.field.has_switching else 1
        return self._scaled(*self._safe(values, F0x + sigma * Kx, F0y + sigma * Ky))

    def _safe(self, values: tuple[float, ...], ux: float, uy: float) -> tuple[float, float]:
        """The robust rule's safety filter (identity under the paper's rule)."""
        if self.safety is None:
            return ux, uy
        allowed = self.safety.bound(values[Out.SHIELD])
        return filtered(ux, uy, values[Out.DSHIELD_X], values[Out.DSHIELD_Y], allowed)

    def safety_excess(self, state: np.ndarray) -> float:
        """Robust rule: how far the sliding (equivalent) field breaks the barrier constraint."""
        values = self._values(state)
        F0x, F0y, Kx, Ky, phi, dpx, dpy = values[BRANCH_OUTPUTS]
        sigma = self.sliding_sigma_from(F0x, F0y, Kx, Ky, phi, dpx, dpy)
        allowed = self.safety.bound(values[Out.SHIELD]) if self.safety else math.inf
        ux, uy = F0x + sigma * Kx, F0y + sigma * Ky
        return safety_excess(ux, uy, values[Out.DSHIELD_X], values[Out.DSHIELD_Y], allowed)

    def sliding_sigma_from(
        self, F0x: float, F0y: float, Kx: float, Ky: float, phi: float, dpx: float, dpy: float
    ) -> float:
        """``sigma_eq`` of the equivalent field (with the drift correction ``k phi``).

        :func:`~controllers.fields.switching_law.equivalent_sigma`, the sampled
        controller's definition, with the correction that pulls back onto ``phi = 0``.
        """
        normal_F0 = dpx * F0x + dpy * F0y
        normal_K = dpx * Kx + dpy * Ky
        if normal_K == 0:
            return math.copysign(math.inf, -normal_F0)
        return equivalent_sigma(normal_F0, normal_K, self.gain * phi)

    def rates(self, t: float, state: np.ndarray, mode: int) -> np.ndarray:
        """``d state / dt`` in ``mode`` (and the budget check, every 256 evaluations)."""
        self.evaluations += 1
        if self.evaluations & 255 == 0:
            self._check_budget(t)
        ux, uy = self.command(state, mode)
        return self.lift.rates(state, ux, uy)

    def phi(self, state: np.ndarray) -> float:
        """The switching function ``dbeta/dx . g`` at the state's controlled point."""
        return self._values(state)[Out.PHI]

    def one_sided(self, state: np.ndarray) -> tuple[float, float]:
        """``(a+, a-) = (grad phi . F+, grad phi . F-)`` of the (filtered) branch fields."""
        values = self._values(state)
        F0x, F0y, Kx, Ky, _, dpx, dpy = values[BRANCH_OUTPUTS]
        plus = self._safe(values, F0x + Kx, F0y + Ky)
        minus = self._safe(values, F0x - Kx, F0y - Ky)
        return dpx * plus[0] + dpy * plus[1], dpx * minus[0] + dpy * minus[1]

    def sliding_sigma(self, state: np.ndarray) -> float:
        """``sigma_eq`` at a state."""
        F0x, F0y, Kx, Ky, phi, dpx, dpy = self._values(state)[BRANCH_OUTPUTS]
        return self.sliding_sigma_from(F0x, F0y, Kx, Ky, phi, dpx, dpy)


def _mode_at_curve(a_plus: float, a_minus: float) -> int:
    """Mode to continue in from a point on ``phi = 0``, given the one-sided ``a+-``."""
    if a_plus > 0 > a_minus:
        return SLIDING
    if a_plus >= 0 and a_minus >= 0:
        return BRANCH_MINUS  # both fields push phi up: into {phi > 0}
    if a_plus <= 0 and a_minus <= 0:
        return BRANCH_PLUS
    return BRANCH_PLUS  # repulsive (a+ < 0 < a-): rule (14) takes sigma = +1 at phi = 0


def simulate(
    field: SupervisoryField,
    lift: Lift,
    initial_state: Sequence[float] | np.ndarray,
    duration: float,
    options: IntegratorOptions | None = None,
) -> HybridTrajectory:
    """Integrate the closed loop (17) in the Filippov sense for ``duration`` time units.

    Args:
      field: the switched field.
      lift: robot model (:class:`~controllers.robots.kinematic_models.PointLift` or
        ``UnicycleLift``).
      initial_state: the lift's initial state.
      duration: simulated time (paper time units; seconds in MuJoCo scenes).
      options: tolerances, speed limit, sampling.

    Returns:
      The hybrid trajectory with its events (crossings, sliding entries and exits,
      obstacle entries of the controlled point).

    Raises:
      SimulationError: Zeno switching, a non-finite state, or ``delta <= 0``.
    """
    options = options or IntegratorOptions()
    if not (math.isfinite(duration) and duration > 0):
        raise InputError(f"duration must be > 0 (got {duration})")
    dynamics = _Dynamics(field, lift, options)
    state = np.asarray(initial_state, dtype=float)
    t = 0.0
    segments: list[Segment] = []
    events: list[Event] = []
    obstacle_events = _obstacle_events(field, lift)

    if field.has_switching:
        phi0 = dynamics.phi(state)
        if phi0 < 0:
            mode = BRANCH_PLUS
        elif phi0 > 0:
            mode = BRANCH_MINUS
        else:
            mode = _mode_at_curve(*dynamics.one_sided(state))
            if mode == SLIDING:
                mode = _slide_or_commit(dynamics, state, 0.0, lift.position(state), events)
    else:
        mode = BRANCH_PLUS

    while t < duration:
        if len(events) > options.max_events:
            raise SimulationError(
                f"more than {options.max_events} switching events by t = {t:.6g}: "
                "Zeno behaviour (the switching does not settle)"
            )
        switch_events = _switch_events(dynamics, mode) if field.has_switching else []
        solution = _integrate_mode(
            dynamics, mode, t, duration, state, switch_events, obstacle_events, options
        )
        if solution.status == -1:
            raise SimulationError(
                f"integration failed at t = {solution.t[-1]:.6g}: {solution.message}"
            )
        if not np.all(np.isfinite(solution.y)):
            raise SimulationError(f"non-finite state near t = {solution.t[-1]:.6g}")
        t_end = float(solution.t[-1])
        segments.append(Segment(t, t_end, mode, solution.sol, solution.t.copy()))
        for index in range(len(switch_events), len(switch_events) + len(obstacle_events)):
            for te, ye in zip(solution.t_events[index], solution.y_events[index], strict=True):
                events.append(
                    Event(
                        float(te), "enter_obstacle", lift.position(ye), index - len(switch_events)
                    )
                )
        state = solution.y[:, -1].copy()
        t = t_end
        if solution.status != 1:
            break  # reached the end of the run
        fired = [k for k in range(len(switch_events)) if len(solution.t_events[k])]
        if not fired:
            continue  # only obstacle events (non-terminal) - cannot happen with status 1
        position = lift.position(state)
        if mode == SLIDING:
            events.append(Event(t, "slide_out", position))
            if fired[0] == 2:  # the sliding motion met the barrier constraint
                events.append(Event(t, "commit", position))
                mode = 2 * int(field.commit_sign)
            else:
                mode = BRANCH_PLUS if fired[0] == 0 else BRANCH_MINUS
            continue
        if abs(mode) == 2:
            # phi has come back, under the committed field, to the side where rule (14)
            # agrees with the committed branch: go on in that branch, now the rule's own
            events.append(Event(t, "release", position))
            mode = branch_sign(mode)
            continue
        a_plus, a_minus = dynamics.one_sided(state)
        next_mode = _mode_at_curve(a_plus, a_minus)
        if next_mode == mode:  # tangential touch: continue, the other branch is not entered
            next_mode = -mode
        if next_mode == SLIDING:
            mode = _slide_or_commit(dynamics, state, t, position, events)
        else:
            events.append(Event(t, "cross", position))
            mode = next_mode

    trajectory = HybridTrajectory(segments=segments, events=sorted(events, key=lambda e: e.t))
    _sample(trajectory, dynamics, duration, options.sample_dt)
    return trajectory


class EventFunction:
    """An event of ``solve_ivp``: ``event(t, state, mode)``, zero where the event happens.

    ``terminal`` and ``direction`` are the attributes ``solve_ivp`` reads: a terminal
    event ends the integration; ``direction`` +1 / -1 / 0 keeps only upward, downward
    or all zero crossings of ``value(state)``.
    """

    def __init__(
        self, value: Callable[[np.ndarray], float], *, terminal: bool, direction: int
    ) -> None:
        self.value = value
        self.terminal = terminal
        self.direction = direction

    def __call__(self, t: float, state: np.ndarray, mode: int) -> float:
        """``value(state)`` (``t`` and ``mode``, passed by ``solve_ivp``, are not used)."""
        return self.value(state)


def _switch_events(dynamics: _Dynamics, mode: int) -> list[EventFunction]:
    """Terminal event functions of a mode (see the module docstring)."""
    if mode == SLIDING:

        def leave_plus(state: np.ndarray) -> float:
            return dynamics.sliding_sigma(state) - 1.0

        def leave_minus(state: np.ndarray) -> float:
            return dynamics.sliding_sigma(state) + 1.0

        leaving = [
            EventFunction(leave_plus, terminal=True, direction=1),
            EventFunction(leave_minus, terminal=True, direction=-1),
        ]
        if dynamics.safety is None:
            return leaving

        def meet_constraint(state: np.ndarray) -> float:
            # divided by beta^2 > 0: the same sign outside the obstacles, and smooth
            # through their boundaries (beta jumps from +inf to -inf there, 1/beta does
            # not), so a solver step cannot skip the crossing by landing inside
            beta = dynamics.field.evaluate(*dynamics.lift.position(state))[Out.SHIELD]
            return dynamics.safety_excess(state) / (beta * beta)

        return [*leaving, EventFunction(meet_constraint, terminal=True, direction=1)]

    # a branch ends where phi crosses into the other side; a committed branch (robust
    # rule, held where rule (14) disagrees) ends where phi comes back
    direction = {
        BRANCH_PLUS: 1,
        BRANCH_MINUS: -1,
        COMMITTED_PLUS: -1,
        COMMITTED_MINUS: 1,
    }[mode]
    return [EventFunction(dynamics.phi, terminal=True, direction=direction)]


def _integrate_mode(
    dynamics: _Dynamics,
    mode: int,
    t: float,
    duration: float,
    state: np.ndarray,
    switch_events: list[EventFunction],
    obstacle_events: list[EventFunction],
    options: IntegratorOptions,
) -> IvpResult:
    """One mode from ``t`` until a terminal event or ``duration`` (``solve_ivp``'s result).

    Under the robust rule no trajectory may enter an obstacle, but the sliding field
    of the paper is smooth *through* an obstacle (``sigma_eq K`` does not depend on
    ``beta``), so an adaptive step can jump over the short stretch where the barrier
    constraint is broken and land inside. Where an entry shows up before the mode's
    own events, the mode is integrated again with steps of at most an eighth of the
    time to that entry (and so on, up to ``REFINEMENTS`` times), so that the constraint
    event that precedes any entry is found.
    """
    max_step = math.inf
    for _ in range(REFINEMENTS):
        solution = solve_ivp(
            dynamics.rates,
            (t, duration),
            state,
            method="DOP853",
            rtol=options.rtol,
            atol=options.atol,
            events=switch_events + obstacle_events,
            dense_output=True,
            args=(mode,),
            max_step=max_step,
        )
        if dynamics.safety is None or solution.status == -1:
            return solution
        entries = [
            float(times[0]) for times in solution.t_events[len(switch_events) :] if len(times)
        ]
        if not entries:
            return solution
        max_step = (min(entries) - t) / 8.0
        if not max_step > 0:
            return solution
    return solution


REFINEMENTS = 40
"""Robust rule: how many times a mode is re-integrated with smaller steps (see above)."""


def _slide_or_commit(
    dynamics: _Dynamics,
    state: np.ndarray,
    t: float,
    position: tuple[float, float],
    events: list[Event],
) -> int:
    """Enter sliding, or (robust rule) commit where sliding would break the barrier constraint."""
    if dynamics.safety is not None and dynamics.safety_excess(state) >= 0:
        events.append(Event(t, "commit", position))
        return 2 * int(dynamics.field.commit_sign)
    events.append(Event(t, "slide_in", position))
    return SLIDING


def _obstacle_events(field: SupervisoryField, lift: Lift) -> list[EventFunction]:
    """Non-terminal events: the controlled point enters an obstacle (``w_i`` falls through 0)."""
    functions = []
    for obstacle in field.obstacles:
        center = np.asarray(obstacle.center)
        matrix = obstacle.matrix
        rho2 = obstacle.rho**2

        def enter(
            state: np.ndarray,
            center: np.ndarray = center,
            matrix: np.ndarray = matrix,
            rho2: float = rho2,
        ) -> float:
            d = np.asarray(lift.position(state)) - center
            return float(d @ matrix @ d - rho2)

        functions.append(EventFunction(enter, terminal=False, direction=-1))
    return functions


def _sample(
    trajectory: HybridTrajectory, dynamics: _Dynamics, duration: float, sample_dt: float
) -> None:
    """Fill ``t``, ``states``, ``positions``, ``modes``: solver steps, a uniform grid, events."""
    grid = np.arange(0.0, duration + 0.5 * sample_dt, sample_dt)
    grid = grid[grid <= duration]
    times_list = [grid, [e.t for e in trajectory.events]]
    for segment in trajectory.segments:
        times_list.append(segment.steps)
    times = np.unique(np.concatenate([np.asarray(x, float) for x in times_list]))
    times = times[(times >= 0) & (times <= trajectory.segments[-1].t1)]
    states = trajectory.state_at(times)
    starts = np.array([s.t0 for s in trajectory.segments])
    index = np.clip(np.searchsorted(starts, times, side="right") - 1, 0, len(starts) - 1)
    trajectory.t = times
    trajectory.states = states
    trajectory.positions = np.array([dynamics.lift.position(z) for z in states])
    trajectory.modes = np.array([trajectory.segments[k].mode for k in index], dtype=int)
    commands = np.array(
        [dynamics.command(z, int(m)) for z, m in zip(states, trajectory.modes, strict=True)]
    )
    trajectory.velocities = commands
    trajectory.headings = np.array(
        [dynamics.lift.heading(z, *u) for z, u in zip(states, commands, strict=True)]
    )
