"""Benchmark: a sweep of different MuJoCo scenarios, today's loop against the sweep engines.

The sweep: ``random_scenario(seed)`` for 256 seeds (1 to 5 obstacles on a circle,
ellipse or superellipse; 20 s each, 10 000 physics steps), the scenarios that
pass validation. Each configuration starts from an empty controller cache (a
fresh ``XDG_CACHE_HOME``), as a first sweep does:

* today: one scenario after the other, ``validated_problem`` then ``rollout`` (the
  single-rollout loop of ``patrolnav run``, without its process start);
* the local engine (:func:`patrolnav_mj.sweeps.engine.run_local`), 1 and 2 threads,
  2 processes; the Ray engine on a local Ray with 2 CPUs (when Ray is installed);
* physics alone: the same scenarios validated and their scenes built beforehand,
  ``rollout`` and ``fast_rollout`` in 1 and 2 threads (what the GIL allows);
* the per-scenario overhead after the first scenario: the scene build and the
  controller set-up (code generation and C compile), and the validation apart.

Throughput is physics steps per second of wall time (``steps`` = simulated steps
of every run). The machine is shared: absolute numbers are for context, the
ratios were measured in one process, one configuration after the other.
"""

from __future__ import annotations

import contextlib
import os
import statistics
import tempfile
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from bench.timing import table

FULL_COUNT = 256
QUICK_COUNT = 2


@contextlib.contextmanager
def fresh_cache() -> Iterator[None]:
    """A new, empty compiled-controller cache for the block (``XDG_CACHE_HOME``)."""
    previous = os.environ.get("XDG_CACHE_HOME")
    with tempfile.TemporaryDirectory(prefix="patrolnav-bench-") as folder:
        os.environ["XDG_CACHE_HOME"] = folder
        try:
            yield
        finally:
            if previous is None:
                os.environ.pop("XDG_CACHE_HOME", None)
            else:
                os.environ["XDG_CACHE_HOME"] = previous


def _scenarios(count: int, duration: float) -> list[Any]:
    from controllers.support.errors import InputError
    from patrolnav_mj.scenarios.random_scenarios import random_scenario
    from patrolnav_mj.scenarios.validation import validated_problem

    scenes, problems = [], []
    seed = 0
    while len(scenes) < count:
        scene = random_scenario(seed, duration_s=duration)
        seed += 1
        try:
            problems.append(validated_problem(scene))
        except InputError:
            continue
        scenes.append(scene)
    return list(zip(scenes, problems, strict=True))


def _plan(scenes: list[Any]) -> Any:
    from patrolnav_mj.sweeps.expand import Plan, Run, canonical_hash
    from patrolnav_mj.sweeps.spec import SweepSpec

    spec = SweepSpec(
        name="bench", source="<bench>", folder=__import__("pathlib").Path("."), base=None,
        scenarios=None, chunk_size=8,
    )  # fmt: skip
    runs = tuple(
        Run(index, scene, {}, canonical_hash(scene, "mujoco")) for index, scene in enumerate(scenes)
    )
    return Plan(spec, runs, ())


def _timed(function: Callable[[], int]) -> tuple[float, int]:
    with fresh_cache():
        begin = time.perf_counter()
        steps = function()
        return time.perf_counter() - begin, steps


def run(quick: bool) -> str:
    """Steps/s of each way to run the sweep, their ratios, and the per-scenario overhead."""
    from controllers.robots.c_controller import native_controller
    from patrolnav_mj.mujoco.controller_setup import python_controller
    from patrolnav_mj.mujoco.rollout import rollout
    from patrolnav_mj.mujoco.scene import build_scene
    from patrolnav_mj.scenarios.validation import validated_problem
    from patrolnav_mj.sweeps.engine import run_local
    from patrolnav_mj.sweeps.fast_rollout import fast_rollout, sweep_library
    from patrolnav_mj.sweeps.ray_engine import ray_available, run_ray

    count = QUICK_COUNT if quick else FULL_COUNT
    duration = 0.5 if quick else 20.0
    cases = _scenarios(count, duration)
    scenes = [scene for scene, _ in cases]
    plan = _plan(scenes)
    sweep_library()  # built once per machine, outside the timings
    rows: list[tuple[str, ...]] = []
    results: dict[str, float] = {}

    def steps_of(row: dict[str, Any]) -> int:
        return round(float(row.get("duration_s") or 0.0) / 0.002)

    def record(label: str, seconds: float, steps: int) -> None:
        results[label] = steps / seconds
        rows.append((label, f"{steps / seconds:,.0f}", f"{seconds:.1f}"))

    def today() -> int:
        total = 0
        for scene in scenes:
            result = rollout(validated_problem(scene, source=scene.name))
            total += len(result.t) - 1
        return total

    seconds, steps = _timed(today)
    record("today: validate + rollout, one after the other", seconds, steps)

    def engine(workers: int, backend: str) -> Callable[[], int]:
        def go() -> int:
            collected: list[dict[str, Any]] = []
            pending = list(range(len(plan.chunks())))
            run_local(
                plan,
                pending,
                lambda _, chunk_rows: collected.extend(chunk_rows),
                workers=workers,
                backend=backend,
                progress=False,
            )
            return sum(steps_of(row) for row in collected)

        return go

    configurations = [(1, "threads"), (2, "threads")] + ([] if quick else [(2, "processes")])
    for workers, backend in configurations:
        seconds, steps = _timed(engine(workers, backend))
        record(f"sweep engine, {workers} {backend}", seconds, steps)
    if ray_available() and not quick:
        import ray

        def on_ray() -> int:
            collected: list[dict[str, Any]] = []
            ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
            try:
                run_ray(
                    plan,
                    list(range(len(plan.chunks()))),
                    lambda _, chunk_rows: collected.extend(chunk_rows),
                    progress=False,
                )
            finally:
                ray.shutdown()
            return sum(steps_of(row) for row in collected)

        seconds, steps = _timed(on_ray)
        record("sweep engine, Ray local (2 CPUs, start included)", seconds, steps)

    # physics alone: validated problems, built scenes, compiled controllers (warm cache)
    problems = [problem for _, problem in cases]
    built = [build_scene(problem) for problem in problems]
    for problem in problems:
        native_controller(python_controller(problem))
    physics: dict[str, float] = {}
    for name, function in (("rollout", rollout), ("fast_rollout", fast_rollout)):
        for workers in (1, 2):

            def simulate(index: int, function: Any = function) -> int:
                return len(function(problems[index], scene=built[index]).t) - 1

            begin = time.perf_counter()
            with ThreadPoolExecutor(workers) as pool:
                steps = sum(pool.map(simulate, range(len(problems))))
            seconds = time.perf_counter() - begin
            physics[f"{name} x{workers}"] = steps / seconds
            rows.append(
                (
                    f"physics only: {name}, {workers} thread(s)",
                    f"{steps / seconds:,.0f}",
                    f"{seconds:.1f}",
                )
            )

    # per-scenario overhead after the first: scene build + controller set-up (fresh cache)
    scene_ms, controller_ms, validation_ms = [], [], []
    with fresh_cache():
        for scene in scenes:
            begin = time.perf_counter()
            problem = validated_problem(scene, source=scene.name)
            middle = time.perf_counter()
            build_scene(problem)
            built_at = time.perf_counter()
            native_controller(python_controller(problem))
            end = time.perf_counter()
            validation_ms.append((middle - begin) * 1e3)
            scene_ms.append((built_at - middle) * 1e3)
            controller_ms.append((end - built_at) * 1e3)
    later = slice(1, None) if len(scenes) > 1 else slice(None)
    overhead = [s + c for s, c in zip(scene_ms[later], controller_ms[later], strict=True)]

    base = results["today: validate + rollout, one after the other"]
    lines = [
        f"Sweep of {len(scenes)} different MuJoCo scenarios, {duration:g} s each "
        "(physics steps/s; ratio to today's loop)",
        table(
            [
                (label, rate, wall, f"{results.get(label, 0) / base:.2f}")
                for label, rate, wall in rows[: len(results)]
            ],
            ("configuration", "steps/s", "wall s", "ratio"),
        ),
        "",
        "Physics alone (validated, scenes built): threads and the GIL",
        table(
            [(label, rate, wall) for label, rate, wall in rows[len(results) :]],
            ("configuration", "steps/s", "wall s"),
        ),
        f"2 threads / 1 thread: rollout {physics['rollout x2'] / physics['rollout x1']:.2f}, "
        f"fast_rollout {physics['fast_rollout x2'] / physics['fast_rollout x1']:.2f}",
        "",
        "Per-scenario overhead after the first scenario (median ms; fresh controller cache)",
        table(
            [
                ("scene build + controller set-up", f"{statistics.median(overhead):.1f}"),
                (
                    "  scene build (MJCF, meshes, compile)",
                    f"{statistics.median(scene_ms[later]):.1f}",
                ),
                (
                    "  controller set-up (code generation + cc)",
                    f"{statistics.median(controller_ms[later]):.1f}",
                ),
                (
                    "validation + resolution (sympy; not in the target)",
                    f"{statistics.median(validation_ms[later]):.1f}",
                ),
            ],
            ("step", "median ms"),
        ),
    ]
    ray_label = "sweep engine, Ray local (2 CPUs, start included)"
    if ray_label in results:
        lines.append(
            "Ray local / local engine: "
            f"{results[ray_label] / results['sweep engine, 2 threads']:.2f} (2 threads), "
            f"{results[ray_label] / results['sweep engine, 2 processes']:.2f} (2 processes)"
        )
    return "\n".join(lines)
