"""Benchmark: each test robot's closed loop against its own bare ``mj_step`` loop.

For each robot of ``tests/robots/`` (issue 25: ``sideways``, ``backwards``, ``skid4``,
``motorbot``) and
the shipped ``models/robot.xml`` through ``[robot] mjcf``, in ``paper-fig4``'s scene:

* bare: ``for _ in range(n): mujoco.mj_step(model, data)`` on the same compiled scene (the
  robot's own timestep and integrator), from the same start, constant wheel commands;
* closed loop: :func:`patrolnav_mj.mujoco.rollout.rollout` on that scene (controller,
  governor, contacts, log, clearance).

Repetitions are interleaved (bare, closed, bare, ...) and the medians compared: the ratio
is the closed loop's steps/s over the bare loop's, per robot (a robot's own physics cost
sets its bare loop: Euler at 5 ms is cheap per step, a four-wheel skid-steer at 1 ms costs
five times the steps per simulated second). The robot's set-up (inference, calibration,
scene, governor) is timed once, apart.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

from bench.timing import table

ROOT = Path(__file__).resolve().parents[1]
ROBOTS = {
    "sideways (-y, Euler 5 ms)": ("tests/robots/sideways.xml", "-y"),
    "backwards (+y, implicit 4 ms)": ("tests/robots/backwards.xml", None),
    "skid4 (4 wheels, implicitfast 1 ms)": ("tests/robots/skid4.xml", None),
    "motorbot (torque motors, implicitfast 2 ms)": ("tests/robots/motorbot.xml", None),
    "models/robot.xml via mjcf (2 ms)": ("models/robot.xml", None),
}


def _row(label: str, file: str, forward: str | None, duration: float, repeats: int) -> tuple:
    """One robot's table row: bare and closed steps/s, their ratio, the set-up time."""
    import dataclasses

    import mujoco

    from controllers.scenario.config import RobotConfig
    from patrolnav_mj.mujoco.controller_setup import set_initial_state
    from patrolnav_mj.mujoco.rollout import rollout
    from patrolnav_mj.mujoco.scene import build_scene
    from patrolnav_mj.robots.config import configured
    from patrolnav_mj.scenarios.files import load_builtin
    from patrolnav_mj.scenarios.validation import validated_problem

    begin = time.perf_counter()
    robot = configured(
        RobotConfig(mjcf=str(ROOT / file), forward=forward), folder=None, given=set()
    )
    problem = validated_problem(dataclasses.replace(load_builtin("paper-fig4"), robot=robot))
    scene = build_scene(problem)
    rollout(problem, duration=min(duration, 0.1), scene=scene)  # governor and C step built
    setup_s = time.perf_counter() - begin
    model = scene.model
    steps = round(duration / model.opt.timestep)
    data = mujoco.MjData(model)

    def bare() -> float:
        set_initial_state(scene, data, problem)
        data.ctrl[:] = 0.5 * robot.max_wheel_speed
        start = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(model, data)
        return (time.perf_counter() - start) / steps

    def closed() -> float:
        start = time.perf_counter()
        rollout(problem, duration=duration, scene=scene)
        return (time.perf_counter() - start) / steps

    samples: dict[str, list[float]] = {"bare": [], "closed": []}
    for _ in range(repeats):
        samples["bare"].append(bare())
        samples["closed"].append(closed())
    bare_s, closed_s = (statistics.median(samples[k]) for k in ("bare", "closed"))
    return (
        label,
        f"{1 / bare_s:,.0f}",
        f"{1 / closed_s:,.0f}",
        f"{bare_s / closed_s:.2f}",
        f"{setup_s:.2f}",
    )


def run(quick: bool) -> str:
    """Steps per second of each robot's bare and closed loops, and their ratio."""
    duration = 1.0 if quick else 20.0
    repeats = 1 if quick else 5
    rows = [_row(label, *robot, duration, repeats) for label, robot in ROBOTS.items()]
    return (
        f"Own robots in paper-fig4, {duration:g} s simulated (steps/s; ratio closed/bare)\n"
        + table(rows, ("robot", "bare steps/s", "closed steps/s", "ratio", "set-up s"))
    )


if __name__ == "__main__":
    print(run(quick=False))
