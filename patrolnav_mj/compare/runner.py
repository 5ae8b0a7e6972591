"""One law on one scenario, kinematic or MuJoCo, measured by :mod:`controllers.sim.comparison`."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from controllers.robots.differential_drive import PatrolController
from controllers.robots.kinematic_models import UnicycleLift
from controllers.robots.law_controller import LawController
from controllers.scenario.resolved import ResolvedScenario
from controllers.sim.comparison import LawMetrics, failed_law_metrics, law_metrics
from controllers.sim.filippov import IntegratorOptions, SimulationError
from controllers.sim.kinematic import run_kinematic
from controllers.sim.law_runs import SAMPLE_DT, SampledRun, simulate_law
from controllers.sim.metrics import reach_tolerance
from controllers.support.errors import InputError
from patrolnav_mj.compare.laws import (
    PAPER_LAWS,
    baseline_law,
    law_controller,
    paper_problem,
    requested_speed,
    speed_cap,
)
from patrolnav_mj.mujoco.controller_setup import python_controller
from patrolnav_mj.mujoco.rollout import rollout

MODES = ("kinematic", "mujoco")
KINEMATIC_BUDGET_EVALUATIONS = 300_000
"""Budget of one kinematic run of the paper's law, in field evaluations (a collapse is a
failure; work, not seconds, so the comparison's verdicts do not depend on the load)."""

STEP_TIMING_CALLS = 2000
"""Control steps timed to measure the compute time per step."""


@dataclass(frozen=True)
class LawResult:
    """A law's run on one scenario: its samples and its metrics."""

    run: SampledRun
    metrics: LawMetrics


def run_law(
    problem: ResolvedScenario, name: str, *, mode: str = "kinematic", duration: float | None = None
) -> LawResult:
    """Run law ``name`` on ``problem`` and measure it.

    Args:
      problem: a validated scenario.
      name: a law of :data:`patrolnav_mj.compare.laws.LAWS`.
      mode: ``"kinematic"`` (the unicycle with point-offset feedback linearization,
        every law capped at the MuJoCo chain's speed) or ``"mujoco"``.
      duration: simulated seconds; default the scenario's.
    """
    speed = requested_speed(problem)
    tolerance = reach_tolerance(problem.scenario.robot.footprint_radius)
    cap = speed_cap(problem)
    contacts: int | None = None
    try:
        if mode == "kinematic":
            run = _kinematic_run(problem, name, duration, cap)
        else:
            run, contacts = _mujoco_run(problem, name, duration)
    except (SimulationError, InputError) as error:
        empty = SampledRun(
            name, np.zeros(1), np.array([problem.start_point]), np.zeros((1, 2)), None
        )
        return LawResult(empty, failed_law_metrics(name, problem.scenario.name, mode, str(error)))
    metrics = law_metrics(
        problem,
        run,
        requested_speed=speed,
        tolerance=tolerance,
        mode=mode,
        contacts=contacts,
        step_time_us=step_time_us(problem, name),
    )
    return LawResult(run, metrics)


def _kinematic_run(
    problem: ResolvedScenario, name: str, duration: float | None, cap: float
) -> SampledRun:
    if name in PAPER_LAWS:
        paper = paper_problem(problem, name)
        options = IntegratorOptions(speed_limit=cap, max_evaluations=KINEMATIC_BUDGET_EVALUATIONS)
        run = run_kinematic(paper, duration=duration, model="unicycle", options=options)
        trajectory = run.trajectory
        end = float(trajectory.t[-1])
        grid = np.arange(0.0, end + 0.5 * SAMPLE_DT, SAMPLE_DT)
        grid = grid[grid <= end]
        lift = UnicycleLift(problem.scenario.robot.offset)
        positions = np.array([lift.position(s) for s in trajectory.state_at(grid)])
        velocities = _velocities(grid, positions)
        entry = run.metrics.first_entry_s if run.metrics.entered_obstacle else None
        return SampledRun(name, grid, positions, velocities, entry)
    return simulate_law(
        problem, baseline_law(problem, name), model="unicycle", duration=duration, speed_cap=cap
    )


def _mujoco_run(
    problem: ResolvedScenario, name: str, duration: float | None
) -> tuple[SampledRun, int]:
    if name in PAPER_LAWS:
        result = rollout(paper_problem(problem, name), duration=duration)
    else:
        controller = law_controller(problem, baseline_law(problem, name))
        result = rollout(problem, duration=duration, controller=controller)
    metrics = result.metrics
    entry = metrics.first_entry_s if metrics.entered_obstacle else None
    stride = max(1, round(SAMPLE_DT / float(result.t[1] - result.t[0]))) if len(result.t) > 1 else 1
    t, positions = result.t[::stride], result.positions[::stride]
    run = SampledRun(name, t, positions, _velocities(t, positions), entry)
    return run, int(metrics.contact_steps or 0)


def _velocities(t: np.ndarray, positions: np.ndarray) -> np.ndarray:
    if len(t) < 2:
        return np.zeros_like(positions)
    return np.gradient(positions, t, axis=0)


def step_time_us(problem: ResolvedScenario, name: str) -> float:
    """Median compute time (microseconds) of one control step ``wheel_command`` in Python.

    Every law runs in Python here (the paper's law also has a compiled controller,
    measured by ``python -m bench rollout``), on the same points around the path.
    """
    controller: PatrolController | LawController
    if name in PAPER_LAWS:
        controller = python_controller(paper_problem(problem, name))
    else:
        controller = law_controller(problem, baseline_law(problem, name))
    rng = np.random.default_rng(0)
    x0, y0 = problem.start_point
    points = np.array([x0, y0]) + rng.normal(scale=0.5, size=(STEP_TIMING_CALLS, 2))
    headings = rng.uniform(-np.pi, np.pi, STEP_TIMING_CALLS)
    controller.reset()
    timings = np.empty(10)
    chunk = STEP_TIMING_CALLS // len(timings)
    for k in range(len(timings)):
        begin = time.perf_counter()
        for (x, y), theta in zip(
            points[k * chunk : (k + 1) * chunk], headings[k * chunk : (k + 1) * chunk], strict=True
        ):
            controller.wheel_command(float(x), float(y), float(theta))
        timings[k] = (time.perf_counter() - begin) / chunk
    return float(np.median(timings) * 1e6)
