"""Benchmark: the kinematic paper-fig4 run (20 paper time units) at the documented accuracy."""

from __future__ import annotations

from bench.timing import median_seconds, table


def run(quick: bool) -> str:
    """Wall time of the Filippov simulation of (17), and its size."""
    from controllers.sim.filippov import IntegratorOptions
    from controllers.sim.kinematic import run_kinematic
    from patrolnav_mj.scenarios.files import load_builtin
    from patrolnav_mj.scenarios.validation import validated_problem

    problem = validated_problem(load_builtin("paper-fig4"))
    duration = 2.0 if quick else 20.0
    options = IntegratorOptions()
    result = run_kinematic(problem, duration=duration, options=options)
    seconds = median_seconds(
        lambda: run_kinematic(problem, duration=duration, options=options), 1 if quick else 7
    )
    trajectory = result.trajectory
    steps = sum(len(s.steps) - 1 for s in trajectory.segments)
    rows = [
        (
            f"paper-fig4, {duration:g} time units, rtol {options.rtol:g}",
            f"{seconds * 1e3:.0f} ms",
            str(steps),
            str(len(trajectory.segments)),
            str(len(trajectory.events)),
        )
    ]
    return "Kinematic closed loop (17), Filippov integrator (median wall time)\n" + table(
        rows, ("run", "wall", "solver steps", "segments", "events")
    )
