"""Benchmark: the Gymnasium environment patrolnav/Patrol-v0 against a bare ``mj_step`` loop.

* bare: ``mujoco.mj_step(model, data)`` in a Python loop on the environment's own
  compiled paper-fig4 model, constant wheel commands;
* ``PatrolEnv.step``: constant actions, ``frame_skip = 10`` physics steps per
  environment step (50 Hz control): observation, reward, the contact sensor after
  every physics step and the ``W_i`` check of every state the step could bring near
  one; plain, with the shield, and through
  ``gymnasium.make``'s wrappers (order enforcing, the passive checker);
* the vector form: ``gymnasium.make_vec`` with 4 copies in one process (``sync``) and
  2 worker processes (``async``, one per core of a 2-core machine).

The ratio is physics steps/s of each loop over the bare loop's (the target of issue
28 is >= 0.5 for the plain environment). Repetitions are interleaved (bare, env,
shield, make, bare, ...) and the medians compared.
"""

from __future__ import annotations

import statistics
import time

from bench.timing import table


def run(quick: bool) -> str:
    """Physics and environment steps per second of each loop, and their ratios to the bare loop."""
    import gymnasium
    import mujoco
    import numpy as np

    import patrolnav_mj.learning as learning
    from patrolnav_mj.learning.gym_env import PatrolEnv
    from patrolnav_mj.learning.registration import make_vector

    env_steps = 50 if quick else 1000
    repeats = 1 if quick else 5
    duration = 3600.0  # no truncation inside a measurement
    plain = PatrolEnv("paper-fig4", duration=duration, start_noise=0.0)
    shielded = PatrolEnv("paper-fig4", duration=duration, start_noise=0.0, shield=True)
    made = gymnasium.make(
        learning.ENV_ID, scenario="paper-fig4", duration=duration, start_noise=0.0
    )
    frame_skip = plain.frame_skip
    model = plain.model
    data = mujoco.MjData(model)
    action = np.array([0.3, 0.32], np.float32)

    def bare() -> float:
        mujoco.mj_resetData(model, data)
        mujoco.mj_forward(model, data)
        data.ctrl[:] = 0.3 * plain.wheel_unit
        steps = env_steps * frame_skip
        begin = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(model, data)
        return (time.perf_counter() - begin) / steps

    def stepping(env: gymnasium.Env) -> float:
        env.reset(seed=0)
        begin = time.perf_counter()
        for _ in range(env_steps):
            env.step(action)
        return (time.perf_counter() - begin) / (env_steps * frame_skip)

    samples: dict[str, list[float]] = {"bare": [], "plain": [], "shield": [], "make": []}
    for _ in range(repeats):
        samples["bare"].append(bare())
        samples["plain"].append(stepping(plain))
        samples["shield"].append(stepping(shielded))
        samples["make"].append(stepping(made))
    medians = {key: statistics.median(values) for key, values in samples.items()}
    bare_s = medians["bare"]
    labels = {
        "bare": "bare mj_step loop (constant controls)",
        "plain": "PatrolEnv.step (obs, reward, contact and W_i checks)",
        "shield": "PatrolEnv.step with the shield",
        "make": "gymnasium.make (order enforcing + passive checker)",
    }
    rows = []
    for key, label in labels.items():
        seconds = medians[key]
        env_rate = "-" if key == "bare" else f"{1 / (seconds * frame_skip):,.0f}"
        rows.append((label, f"{1 / seconds:,.0f}", env_rate, f"{bare_s / seconds:.2f}"))
    vector_rows = []
    copies = {"sync": 4, "async": 2}
    for mode, count in copies.items():
        vector = make_vector(
            count,
            vectorization_mode=mode,
            scenario="paper-fig4",
            duration=duration,
            start_noise=0.0,
        )
        vector.reset(seed=0)
        actions = np.tile(action, (count, 1))
        times = []
        for _ in range(repeats):
            begin = time.perf_counter()
            for _ in range(env_steps):
                vector.step(actions)
            times.append((time.perf_counter() - begin) / (env_steps * count))  # per env step
        vector.close()
        seconds = statistics.median(times)
        vector_rows.append(
            (
                f"make_vec {mode}, {count} copies",
                f"{frame_skip / seconds:,.0f}",
                f"{1 / seconds:,.0f}",
                f"{bare_s * frame_skip / seconds:.2f}",
            )
        )
    for env in (plain, shielded, made):
        env.close()
    header = ("loop", "physics steps/s", "env steps/s", "ratio")
    return (
        f"Gymnasium env patrolnav/Patrol-v0 on paper-fig4, frame_skip {frame_skip} "
        "(ratio: physics steps/s over the bare loop's; vector rows: all copies together)\n"
        + table(rows + vector_rows, header)
    )
