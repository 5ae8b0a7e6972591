"""Benchmark: the closed-loop MuJoCo rollout against a bare ``mj_step`` loop.

* bare: ``for _ in range(n): mujoco.mj_step(model, data)`` on the same compiled
  paper-fig4 model, constant wheel commands;
* closed loop: :func:`patrolnav_mj.mujoco.rollout.rollout` -- the paper's controller at
  every physics step, contact monitoring, trajectory logging, periodic clearance;
  with the robust rule (the default: barrier filter, commitment, braking) and with
  the paper's rule (14) alone;
* dm_control: the same controller as a policy through ``Environment.step``.

Repetitions are interleaved (bare, closed loop, dm_control, bare, ...) and the
medians compared: the ratio is steps/s of each loop over the bare loop.
"""

from __future__ import annotations

import statistics
import time

from bench.timing import table


def run(quick: bool) -> str:
    """Steps per second of each loop and their ratios to the bare loop."""
    import dataclasses

    import mujoco

    from patrolnav_mj.mujoco.controller_setup import set_initial_state
    from patrolnav_mj.mujoco.env import load, paper_policy
    from patrolnav_mj.mujoco.rollout import rollout
    from patrolnav_mj.mujoco.scene import build_scene
    from patrolnav_mj.scenarios.files import load_builtin
    from patrolnav_mj.scenarios.validation import validated_problem

    problem = validated_problem(load_builtin("paper-fig4"))
    paper = load_builtin("paper-fig4")
    paper_problem = validated_problem(
        dataclasses.replace(paper, control=dataclasses.replace(paper.control, rule="rule14"))
    )
    scene = build_scene(problem)
    model = scene.model
    duration = 1.0 if quick else 20.0
    steps = round(duration / model.opt.timestep)
    env_steps = min(steps, 500 if quick else 2500)
    repeats = 1 if quick else 5
    data = mujoco.MjData(model)

    def bare() -> float:
        set_initial_state(scene, data, problem)
        data.ctrl[:] = 20.0
        begin = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(model, data)
        return (time.perf_counter() - begin) / steps

    def closed_loop() -> float:
        begin = time.perf_counter()
        rollout(problem, duration=duration, scene=scene)
        return (time.perf_counter() - begin) / steps

    def closed_loop_paper_rule() -> float:
        begin = time.perf_counter()
        rollout(paper_problem, duration=duration, scene=scene)
        return (time.perf_counter() - begin) / steps

    environment = load(problem)

    def through_dm_control() -> float:
        policy = paper_policy(environment)
        time_step = environment.reset()
        begin = time.perf_counter()
        for _ in range(env_steps):
            time_step = environment.step(policy(time_step))
        return (time.perf_counter() - begin) / env_steps

    samples: dict[str, list[float]] = {"bare": [], "closed": [], "paper": [], "dm": []}
    for _ in range(repeats):
        samples["bare"].append(bare())
        samples["closed"].append(closed_loop())
        samples["paper"].append(closed_loop_paper_rule())
        samples["dm"].append(through_dm_control())
    bare_s, closed_s, paper_s, dm_s = (
        statistics.median(samples[k]) for k in ("bare", "closed", "paper", "dm")
    )
    rows = [
        (
            "bare mj_step loop (constant controls)",
            f"{1 / bare_s:,.0f}",
            f"{bare_s * 1e6:.1f}",
            "1.00",
        ),
        (
            "closed loop, robust rule: controller every step + contacts + log",
            f"{1 / closed_s:,.0f}",
            f"{closed_s * 1e6:.1f}",
            f"{bare_s / closed_s:.2f}",
        ),
        (
            "closed loop, paper rule (14) alone",
            f"{1 / paper_s:,.0f}",
            f"{paper_s * 1e6:.1f}",
            f"{bare_s / paper_s:.2f}",
        ),
        (
            "closed loop through dm_control Environment.step",
            f"{1 / dm_s:,.0f}",
            f"{dm_s * 1e6:.1f}",
            f"{bare_s / dm_s:.2f}",
        ),
    ]
    return "MuJoCo rollout of paper-fig4 (steps/s; ratio to the bare loop)\n" + table(
        rows, ("loop", "steps/s", "us/step", "ratio")
    )
