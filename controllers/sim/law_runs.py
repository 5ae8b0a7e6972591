"""Kinematic runs of a smooth feedback law ``xdot = u(x)`` (the baselines of ``bench compare``).

The paper's law is switched and needs the Filippov integrator
(:mod:`controllers.sim.filippov`); the baselines are continuous (the CBF filter and
the potential field's cut-off are Lipschitz), so an adaptive Runge-Kutta method
with a bounded step is exact enough. Entries into a ``W_i`` are located as events
of ``w_i = 0``. The result is sampled on a uniform grid, like
:func:`sampled_paper_run` samples the paper's law, so both go through the same
metrics (:mod:`controllers.sim.comparison`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from controllers.fields.baseline_laws import VirtualLaw
from controllers.fields.switching_law import capped
from controllers.geometry.obstacles import Ellipse
from controllers.robots.kinematic_models import PointLift, UnicycleLift
from controllers.scenario.resolved import ResolvedScenario
from controllers.sim.filippov import Event, HybridTrajectory, Segment, SimulationError
from controllers.sim.kinematic import MODELS, run_kinematic
from controllers.support.errors import InputError

SAMPLE_DT = 0.01
"""Spacing of the uniform output grid (s)."""

MAX_STEP = 0.02
"""Largest integrator step (s): the law is evaluated at least this often."""


@dataclass(frozen=True)
class SampledRun:
    """A kinematic run on a uniform grid.

    Attributes:
      law: the law's name.
      t: times ``(K,)`` (s).
      positions: the controlled point ``(K, 2)`` (m).
      velocities: its velocity ``(K, 2)`` (m/s): the virtual command ``u``.
      first_entry_s: when the point first entered a ``W_i`` (located exactly), or ``None``.
    """

    law: str
    t: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    first_entry_s: float | None


def law_trajectory(
    problem: ResolvedScenario,
    law: VirtualLaw,
    *,
    model: str = "integrator",
    duration: float | None = None,
    speed_cap: float | None = None,
) -> HybridTrajectory:
    """A smooth law's run as a :class:`HybridTrajectory` (one segment, mode +1).

    What ``patrolnav run --kinematic`` does with ``[control] law`` set to a baseline:
    the same metrics and trajectory files as the paper's law (no switching events;
    entries into a ``W_i`` located as events).
    """
    solution, lift, command = _integrate(problem, law, model, duration, speed_cap)
    states = solution.y.T
    positions = np.array([lift.position(s) for s in states])
    velocities = np.array([command(s) for s in states])
    if model == "unicycle":
        headings = states[:, 2]
    else:
        headings = np.arctan2(velocities[:, 1], velocities[:, 0])
    end = float(solution.t[-1])
    segment = Segment(0.0, end, 1, solution.sol, np.asarray(solution.t))
    events = [
        Event(float(times[0]), "enter_obstacle", lift.position(points[0]), index)
        for index, (times, points) in enumerate(
            zip(solution.t_events or [], solution.y_events or [], strict=False)
        )
        if len(times)
    ]
    events.sort(key=lambda event: event.t)
    return HybridTrajectory(
        [segment],
        events,
        np.asarray(solution.t),
        states,
        positions,
        np.ones(len(solution.t), dtype=int),
        velocities,
        headings,
    )


def _integrate(
    problem: ResolvedScenario,
    law: VirtualLaw,
    model: str,
    duration: float | None,
    speed_cap: float | None,
) -> tuple[Any, PointLift | UnicycleLift, Callable[[np.ndarray], tuple[float, float]]]:
    """``solve_ivp`` of the law from the start: the result, the lift, the command function."""
    if model not in MODELS:
        raise InputError(f"unknown kinematic model {model!r} (choose from {', '.join(MODELS)})")
    if problem.start_problems:
        raise InputError("; ".join(problem.start_problems))
    duration = problem.scenario.duration_s if duration is None else float(duration)
    lift = PointLift() if model == "integrator" else UnicycleLift(problem.scenario.robot.offset)
    x0, y0 = problem.start_point
    state0 = lift.initial_state(x0, y0, problem.start_heading)

    def command(state: np.ndarray) -> tuple[float, float]:
        x, y = lift.position(state)
        ux, uy = law.command(x, y)
        return capped(ux, uy, speed_cap) if speed_cap is not None else (ux, uy)

    def rates(_t: float, state: np.ndarray) -> np.ndarray:
        return lift.rates(state, *command(state))

    events = [_entry_event(obstacle, lift) for obstacle in problem.obstacles]
    grid = np.arange(0.0, duration + 0.5 * SAMPLE_DT, SAMPLE_DT)
    solution = solve_ivp(
        rates,
        (0.0, float(grid[-1])),
        state0,
        method="RK45",
        t_eval=grid,
        rtol=1e-8,
        atol=1e-10,
        max_step=MAX_STEP,
        events=events or None,
        dense_output=True,
    )
    if solution.status < 0:
        raise SimulationError(f"{law.name}: the integrator failed ({solution.message})")
    return solution, lift, command


def simulate_law(
    problem: ResolvedScenario,
    law: VirtualLaw,
    *,
    model: str = "integrator",
    duration: float | None = None,
    speed_cap: float | None = None,
) -> SampledRun:
    """Integrate ``xdot = u(x)`` (integrator) or the unicycle driven by ``u`` from the start.

    Args:
      problem: the resolved scenario (start, obstacles, duration).
      law: the feedback law.
      model: ``"integrator"`` or ``"unicycle"`` (point-offset, offset ``robot.offset``).
      duration: simulated seconds; default the scenario's.
      speed_cap: largest ``|u|`` (m/s), as the MuJoCo chain caps it; ``None``: none.
    """
    solution, lift, command = _integrate(problem, law, model, duration, speed_cap)
    states = solution.y.T
    positions = np.array([lift.position(s) for s in states])
    velocities = np.array([command(s) for s in states])
    entries = [float(times[0]) for times in (solution.t_events or []) if len(times)]
    return SampledRun(law.name, solution.t, positions, velocities, min(entries, default=None))


class _EntryEvent:
    """``w_i`` at the controlled point, falling through zero (an entry into ``W_i``)."""

    terminal = False
    direction = -1.0

    def __init__(self, obstacle: Ellipse, lift: PointLift | UnicycleLift) -> None:
        self.obstacle = obstacle
        self.lift = lift

    def __call__(self, _t: float, state: np.ndarray) -> float:
        return float(self.obstacle.w(np.array(self.lift.position(state))))


def _entry_event(obstacle: Ellipse, lift: PointLift | UnicycleLift) -> _EntryEvent:
    return _EntryEvent(obstacle, lift)


def sampled_paper_run(
    problem: ResolvedScenario, *, model: str = "integrator", duration: float | None = None
) -> SampledRun:
    """The paper's law (Filippov integrator, :func:`run_kinematic`) on the same uniform grid."""
    run = run_kinematic(problem, duration=duration, model=model)
    trajectory = run.trajectory
    end = float(trajectory.t[-1])
    grid = np.arange(0.0, end + 0.5 * SAMPLE_DT, SAMPLE_DT)
    grid = grid[grid <= end]
    lift = PointLift() if model == "integrator" else UnicycleLift(problem.scenario.robot.offset)
    states = trajectory.state_at(grid)
    positions = np.array([lift.position(s) for s in states])
    velocities = np.gradient(positions, grid, axis=0) if len(grid) > 1 else np.zeros_like(positions)
    entry = run.metrics.first_entry_s if run.metrics.entered_obstacle else None
    return SampledRun("paper", grid, positions, velocities, entry)
