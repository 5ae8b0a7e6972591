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

import numpy as np
from scipy.integrate import solve_ivp

from controllers.fields.moving_field import MovingField
from controllers.fields.supervisory import SupervisoryField
from controllers.fields.switching_law import (
    Out,
)
from controllers.geometry.moving_obstacles import MovingEllipse
from controllers.robots.kinematic_models import Lift
from controllers.sim.filippov_dynamics import ModeDynamics
from controllers.sim.hybrid_trajectory import (
    BRANCH_MINUS,
    BRANCH_PLUS,
    COMMITTED_MINUS,
    COMMITTED_PLUS,
    SLIDING,
    Event,
    HybridTrajectory,
    IntegratorOptions,
    IvpResult,
    Segment,
    SimulationError,
    branch_sign,
)

__all__ = [
    "SLIDING",
    "Event",
    "HybridTrajectory",
    "IntegratorOptions",
    "Segment",
    "SimulationError",
    "simulate",
]
from controllers.support.errors import InputError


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
    field: SupervisoryField | MovingField,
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
    dynamics = ModeDynamics(field, lift, options)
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
        a_plus, a_minus = dynamics.one_sided(state, t)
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
        self,
        value: Callable[..., float],
        *,
        terminal: bool,
        direction: int,
        timed: bool = False,
    ) -> None:
        self.value = value
        self.terminal = terminal
        self.direction = direction
        self.timed = timed
        """``value(state, t)`` (moving obstacles) instead of ``value(state)``."""

    def __call__(self, t: float, state: np.ndarray, mode: int) -> float:
        """``value(state)`` (``mode``, passed by ``solve_ivp``, is not used; ``t`` when timed)."""
        if self.timed:
            return self.value(state, t)
        return self.value(state)


def _switch_events(dynamics: ModeDynamics, mode: int) -> list[EventFunction]:
    """Terminal event functions of a mode (see the module docstring)."""
    timed = dynamics.timed
    if mode == SLIDING:

        def leave_plus(state: np.ndarray, t: float = 0.0) -> float:
            return dynamics.sliding_sigma(state, t) - 1.0

        def leave_minus(state: np.ndarray, t: float = 0.0) -> float:
            return dynamics.sliding_sigma(state, t) + 1.0

        leaving = [
            EventFunction(leave_plus, terminal=True, direction=1, timed=timed),
            EventFunction(leave_minus, terminal=True, direction=-1, timed=timed),
        ]
        if dynamics.safety is None:
            return leaving

        def meet_constraint(state: np.ndarray, t: float = 0.0) -> float:
            # divided by beta^2 > 0: the same sign outside the obstacles, and smooth
            # through their boundaries (beta jumps from +inf to -inf there, 1/beta does
            # not), so a solver step cannot skip the crossing by landing inside
            position = dynamics.lift.position(state)
            if timed:
                beta = dynamics.evaluate(*position, t)[Out.SHIELD]
            else:
                beta = dynamics.evaluate(*position)[Out.SHIELD]
            return dynamics.safety_excess(state, t) / (beta * beta)

        return [
            *leaving,
            EventFunction(meet_constraint, terminal=True, direction=1, timed=timed),
        ]

    # a branch ends where phi crosses into the other side; a committed branch (robust
    # rule, held where rule (14) disagrees) ends where phi comes back
    direction = {
        BRANCH_PLUS: 1,
        BRANCH_MINUS: -1,
        COMMITTED_PLUS: -1,
        COMMITTED_MINUS: 1,
    }[mode]
    return [EventFunction(dynamics.phi, terminal=True, direction=direction, timed=timed)]


def _integrate_mode(
    dynamics: ModeDynamics,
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
    dynamics: ModeDynamics,
    state: np.ndarray,
    t: float,
    position: tuple[float, float],
    events: list[Event],
) -> int:
    """Enter sliding, or (robust rule) commit where sliding would break the barrier constraint."""
    if dynamics.safety is not None and dynamics.safety_excess(state, t) >= 0:
        events.append(Event(t, "commit", position))
        return 2 * int(dynamics.field.commit_sign)
    events.append(Event(t, "slide_in", position))
    return SLIDING


def _obstacle_events(field: SupervisoryField | MovingField, lift: Lift) -> list[EventFunction]:
    """Non-terminal events: the controlled point enters an obstacle (``w_i`` falls through 0)."""
    functions = []
    motions = getattr(field, "motions", None)
    if getattr(field, "timed", False) and motions is not None:
        for moving in motions:

            def enter_moving(state: np.ndarray, t: float, moving: MovingEllipse = moving) -> float:
                return float(moving.w(np.asarray(lift.position(state)), t))

            functions.append(EventFunction(enter_moving, terminal=False, direction=-1, timed=True))
        return functions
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
    trajectory: HybridTrajectory, dynamics: ModeDynamics, duration: float, sample_dt: float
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
    if dynamics.timed:
        commands = np.array(
            [
                dynamics.command(z, int(m), float(time))
                for z, m, time in zip(states, trajectory.modes, times, strict=True)
            ]
        )
    else:
        commands = np.array(
            [dynamics.command(z, int(m)) for z, m in zip(states, trajectory.modes, strict=True)]
        )
    trajectory.velocities = commands
    trajectory.headings = np.array(
        [dynamics.lift.heading(z, *u) for z, u in zip(states, commands, strict=True)]
    )
