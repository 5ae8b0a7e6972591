"""The kinematic mode: the closed loop (17) on the virtual integrator (4) or the unicycle (2).

Collisions here are the controlled point entering a C-space obstacle ``W_i``
(Definition 2), found exactly by event location; MuJoCo runs use contacts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controllers.robots.kinematic_models import PointLift, UnicycleLift
from controllers.scenario.law_registry import PAPER_LAW
from controllers.scenario.resolved import ResolvedScenario
from controllers.sim.filippov import HybridTrajectory, IntegratorOptions, simulate
from controllers.sim.metrics import (
    SETTLE_TIME,
    Metrics,
    clearance,
    expected_patrol_speed,
    obstacle_entry,
    path_progress,
)
from controllers.sim.moving_metrics import moving_clearance, moving_w_values
from controllers.sim.outcome import Outcome, outcome
from controllers.support.errors import InputError

MODELS = ("integrator", "unicycle")


@dataclass(frozen=True)
class KinematicRun:
    """A finished kinematic run.

    It has the accessors of a MuJoCo ``RolloutResult`` (``t``, ``positions``,
    ``headings``, ``outcome``), read from :attr:`trajectory`, which keeps the rest
    (``modes``, ``velocities``, ``events``, the dense output ``state_at``).
    """

    problem: ResolvedScenario
    model: str
    trajectory: HybridTrajectory
    metrics: Metrics

    @property
    def t(self) -> np.ndarray:
        """Sample times ``(K,)`` (paper time units), ``trajectory.t``."""
        return self.trajectory.t

    @property
    def positions(self) -> np.ndarray:
        """The controlled point ``(K, 2)`` (path units), ``trajectory.positions``."""
        return self.trajectory.positions

    @property
    def headings(self) -> np.ndarray:
        """``(K,)`` rad: direction of motion (the unicycle's heading), ``trajectory.headings``."""
        return self.trajectory.headings

    @property
    def outcome(self) -> Outcome:
        """The verdict and exit status of the run (:func:`controllers.sim.outcome.outcome`)."""
        return outcome(self.metrics)


def run_kinematic(
    problem: ResolvedScenario,
    *,
    duration: float | None = None,
    model: str = "integrator",
    options: IntegratorOptions | None = None,
) -> KinematicRun:
    """Simulate a resolved scenario kinematically and compute its metrics.

    Args:
      problem: the resolved scenario.
      duration: simulated time (paper time units); default the scenario's.
      model: ``"integrator"`` (eq. (4)) or ``"unicycle"`` (eq. (2) with point-offset
        feedback linearization, offset ``robot.offset``).
      options: integrator settings; default: tolerances of ``IntegratorOptions`` and
        the scenario's ``control.speed_limit``.

    Raises:
      InputError: unknown model, or a start inside an obstacle / on the singular set.
    """
    if model not in MODELS:
        raise InputError(f"unknown kinematic model {model!r} (choose from {', '.join(MODELS)})")
    if problem.start_problems:
        raise InputError("; ".join(problem.start_problems))
    scenario = problem.scenario
    duration = scenario.duration_s if duration is None else float(duration)
    if options is None:
        options = IntegratorOptions(speed_limit=scenario.control.speed_limit)
    if scenario.control.law != PAPER_LAW and problem.moving:
        raise InputError(
            f"control.law: a kinematic run of {scenario.control.law!r} among moving obstacles "
            "is not supported (its time-varying barrier runs in MuJoCo only)"
        )
    if scenario.control.law != PAPER_LAW:
        # a baseline law (smooth): adaptive Runge-Kutta, the same metrics and files
        from controllers.scenario.laws import baseline_law
        from controllers.sim.law_runs import law_trajectory

        law = baseline_law(problem, scenario.control.law, options.speed_limit)
        trajectory = law_trajectory(
            problem, law, model=model, duration=duration, speed_cap=options.speed_limit
        )
        return KinematicRun(
            problem, model, trajectory, kinematic_metrics(problem, trajectory, model=model)
        )
    lift = PointLift() if model == "integrator" else UnicycleLift(scenario.robot.offset)
    x, y = problem.start_point
    initial = lift.initial_state(x, y, problem.start_heading)
    field = problem.timed_field if problem.moving else problem.field
    trajectory = simulate(field, lift, initial, duration, options)
    metrics = kinematic_metrics(problem, trajectory, model=model)
    return KinematicRun(problem, model, trajectory, metrics)


def kinematic_metrics(
    problem: ResolvedScenario, trajectory: HybridTrajectory, *, model: str
) -> Metrics:
    """The metrics (docs/paper.md, "Contracts") of a kinematic trajectory."""
    positions = trajectory.positions
    values = None
    if problem.moving:
        values = moving_w_values(problem.motions, trajectory.t, positions)
    # the first entry: located exactly by an event, or seen in a sample (whichever is first)
    entered, entry_time, entry_name = obstacle_entry(
        problem.obstacles, trajectory.t, positions, values
    )
    entries = [
        (e.t, e.obstacle)
        for e in trajectory.events
        if e.kind == "enter_obstacle" and e.obstacle is not None
    ]
    if entries and (entry_time is None or entries[0][0] < entry_time):
        entered, entry_time = True, entries[0][0]
        entry_name = problem.obstacles[entries[0][1]].name
    first_contact = entry_time
    approach = None
    if problem.moving:
        distance, smallest_w, approaches = moving_clearance(
            problem.motions, trajectory.t, positions, values
        )
        approach = tuple(a.to_dict() for a in approaches)
    else:
        distance, smallest_w = clearance(problem.obstacles, positions)
    progress = path_progress(
        trajectory.t, positions, trajectory.velocities, problem.geometry, settle=SETTLE_TIME
    )
    asked = None
    if progress.patrol_from is not None:
        window = positions[progress.patrol_from :: 10]
        asked = expected_patrol_speed(
            problem.field.batch(window), problem.scenario.control.speed_limit
        )
    final = positions[-1]
    return Metrics(
        scenario=problem.scenario.name,
        mode="kinematic",
        model=model,
        duration_s=float(trajectory.t[-1]),
        collided=first_contact is not None,
        first_contact_s=first_contact,
        contact_steps=None,
        min_clearance_m=distance,
        reached_path=progress.reached,
        time_to_path_s=progress.time_to_path,
        path_error_rms_m=progress.error_rms,
        patrol_speed_mean=progress.patrol_speed,
        switches=trajectory.count("cross"),
        final_state=(float(final[0]), float(final[1]), float(trajectory.headings[-1])),
        min_w=smallest_w,
        sliding_entries=trajectory.count("slide_in"),
        sliding_exits=trajectory.count("slide_out"),
        sliding_time_s=trajectory.sliding_time,
        entered_obstacle=entered,
        first_entry_s=entry_time,
        first_entry_obstacle=entry_name,
        patrol_speed_expected=asked,
        rule=problem.field.rule,
        closest_approach=approach,
    )


def kinematic_outcome_metrics(
    problem: ResolvedScenario,
    *,
    duration: float | None = None,
    model: str = "integrator",
    options: IntegratorOptions | None = None,
) -> Metrics:
    """:func:`run_kinematic`'s metrics; a run the integrator cannot finish is ``unstable``.

    (Zeno switching, a solver failure, a non-finite state: the record holds the
    start and the reason, and :func:`controllers.sim.outcome.outcome` gives exit status 6.)
    """
    from controllers.sim.filippov import SimulationError
    from controllers.sim.metrics import failed_run_metrics

    try:
        return run_kinematic(problem, duration=duration, model=model, options=options).metrics
    except SimulationError as error:
        return failed_run_metrics(problem, "unstable", str(error))
