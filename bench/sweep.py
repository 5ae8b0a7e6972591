"""Benchmark: a sweep of different MuJoCo scenarios, today's loop against the sweep engines.

The sweep: the first 256 runs of :data:`FAMILY` that validate (1 to 4 generated
obstacles, polar starts, ``u_p``, the rule and the footprint on the unit circle;
20 s each, 10 000 physics steps). Each configuration starts as a first sweep
does: an empty compiled-controller cache (a fresh ``XDG_CACHE_HOME``) and empty
in-process caches (Algorithm 1, the path program, the path's samples):

* today: one scenario after the other, ``validated_problem`` then ``rollout`` (the
  single-rollout loop of ``patrolnav run``, without its process start; with this
  release's ``rollout``, so the ratios below are against today's code, not 0.1.0's);
* the local engine (:func:`patrolnav_mj.sweeps.engine.run_local`), 1 and 2 threads,
  2 processes; the Ray engine on a local Ray with 2 CPUs (when Ray is installed);
* physics alone: the same scenarios validated and their scenes built beforehand,
  ``rollout`` with its step-by-step Python loop (``loop="python"``) and with its
  chunked C loop (the default) in 1 and 2 threads (what the GIL allows);
* the per-scenario overhead after the first scenario: the scene build and the
  controller set-up (the library is compiled once per path, so after the first
  scenario this is its loading and the data), and the validation apart;
* **the floor** (:mod:`patrolnav_mj.sweeps.floor`): the same scenes stepped through
  the same motions with nothing else per step (each run's logged wheel commands
  replayed by a two-store C callback, bit for bit the rollout's trajectory), in one
  thread per core; measured before and after the configurations, and each
  configuration's ratio to the mean of the two. The physics-alone rows compare the
  chunked C loop with the floor of the same thread count, alternating repetitions,
  the median of the ratios (target >= 0.85 per thread).

``python -m bench.sweep --large [--runs N] [--workers W] [--backend B]`` (not in the
default run): a ``patrolnav sweep`` of :data:`LARGE_FAMILY` (10 000 runs of 20 s by
default) end to end, from the spec to the summary, against the floor of its first
:data:`LARGE_FLOOR_SAMPLE` runs on all cores (the floor's time for all the sweep's
steps at the sample's rate; target: the sweep within 7 minutes on 2 cores, at least
0.8 of the floor).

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

FAMILY = """
name = "bench"
base = "paper-fig1"
seed = 2026
samples = {samples}
duration_s = {duration}
chunk_size = 8

[axes]
"start.radius" = {{ uniform = [3.5, 5.0] }}
"start.bearing_deg" = {{ uniform = [0, 360] }}
"control.u_p" = {{ choice = [0.5, 1.0, -1.0] }}
"control.rule" = {{ choice = ["robust", "rule14"] }}
"robot.footprint_radius" = {{ choice = [0.12, 0.14] }}

[obstacles]
count = {{ integers = [1, 4] }}
semi_major = {{ uniform = [0.4, 0.8] }}
semi_minor = {{ uniform = [0.35, 0.6] }}
distance = {{ uniform = [2.0, 3.5] }}
angle_deg = {{ uniform = [0, 180] }}
"""
"""The benchmark's family: generated obstacles, starts, gains, robots and rules on one path."""

LARGE_FAMILY = """
name = "large"
base = "paper-fig1"
seed = 2029
samples = {runs}
duration_s = 20.0
chunk_size = 50

[axes]
"start.radius" = {{ uniform = [3.5, 5.0] }}
"start.bearing_deg" = {{ uniform = [0, 360] }}
"start.theta_deg" = {{ uniform = [-180, 180] }}
"control.u_p" = {{ choice = [0.5, 1.0, -1.0] }}
"control.rule" = {{ choice = ["robust", "rule14"] }}
"robot.footprint_radius" = {{ choice = [0.12, 0.14] }}

[obstacles]
count = {{ integers = [1, 4] }}
semi_major = {{ uniform = [0.4, 0.8] }}
semi_minor = {{ uniform = [0.35, 0.6] }}
distance = {{ uniform = [2.0, 3.5] }}
angle_deg = {{ uniform = [0, 180] }}
"""
"""The ``--large`` sweep (issue #29): 1-4 generated obstacles, random starts and headings."""

LARGE_RUNS = 10_000
LARGE_FLOOR_SAMPLE = 128
"""Runs of the ``--large`` sweep whose floor is measured (the first ones that simulate)."""

PHYSICS_COUNT = 64
"""Scenes of the physics-alone comparison (the first of the family)."""
PHYSICS_REPEATS = 3


def floor_items(problems: list[Any], scenes: list[Any], commands: list[Any]) -> list[Any]:
    """``(model, data, commands, left, right)`` per run, ``data`` at the run's initial state."""
    import mujoco

    from patrolnav_mj.mujoco.controller_setup import set_initial_state

    items = []
    for problem, scene, wheels in zip(problems, scenes, commands, strict=True):
        data = mujoco.MjData(scene.model)
        set_initial_state(scene, data, problem)
        items.append((scene.model, data, wheels, scene.left_actuator, scene.right_actuator))
    return items


def floor_rate(problems: list[Any], scenes: list[Any], commands: list[Any], workers: int) -> float:
    """The floor's physics steps/s (wall) over these runs on ``workers`` threads."""
    from patrolnav_mj.sweeps import floor

    items = floor_items(problems, scenes, commands)
    begin = time.perf_counter()
    steps = floor.replay_all(items, workers)
    return steps / (time.perf_counter() - begin)


def logged_commands(problems: list[Any], scenes: list[Any]) -> list[Any]:
    """Each run's ``(K, 2)`` wheel commands (one chunked rollout each): what the floor replays."""
    from patrolnav_mj.mujoco.rollout import rollout

    return [
        rollout(problem, scene=scene).wheel_commands[:-1]
        for problem, scene in zip(problems, scenes, strict=True)
    ]


def clear_memory_caches() -> None:
    """Empty the in-process caches a first sweep starts without.

    Per path: Algorithm 1, the path program, the compiled library, the path's samples.
    """
    from controllers.fields import path_program
    from controllers.robots import c_controller
    from controllers.scenario import path_checks, resolved

    for cache in (
        resolved._PATHS,
        path_program._CACHE,
        path_program._BY_OBJECT,
        c_controller._LIBRARIES,
        path_checks._CACHE,
    ):
        cache.clear()


@contextlib.contextmanager
def fresh_cache() -> Iterator[None]:
    """A first sweep's start: empty caches, on disk (``XDG_CACHE_HOME``) and in memory."""
    clear_memory_caches()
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


def _family(count: int, duration: float) -> tuple[Any, list[Any]]:
    """The first ``count`` runs of :data:`FAMILY` that validate: their plan and problems."""
    import dataclasses

    from controllers.support.errors import InputError
    from patrolnav_mj.scenarios.validation import validated_problem
    from patrolnav_mj.sweeps.expand import Plan, canonical_hash, expand
    from patrolnav_mj.sweeps.spec import parse_spec

    spec = parse_spec(FAMILY.format(samples=3 * count, duration=duration))
    runs: list[Any] = []
    problems: list[Any] = []
    for run in expand(spec).runs:
        if len(runs) == count:
            break
        if run.scenario is None:
            continue
        try:
            problems.append(validated_problem(run.scenario, source=run.scenario.name))
        except InputError:
            continue
        hashed = canonical_hash(run.scenario, spec.variant)
        runs.append(dataclasses.replace(run, index=len(runs), scenario_hash=hashed))
    return Plan.of_runs(spec, tuple(runs), ()), problems


def _timed(function: Callable[[], int]) -> tuple[float, int]:
    with fresh_cache():
        begin = time.perf_counter()
        steps = function()
        return time.perf_counter() - begin, steps


def run(quick: bool) -> str:
    """Steps/s of each way to run the sweep, their ratios, and the per-scenario overhead."""
    import mujoco

    from controllers.robots.c_controller import native_controller
    from patrolnav_mj.mujoco.c_step import step_library
    from patrolnav_mj.mujoco.controller_setup import python_controller
    from patrolnav_mj.mujoco.rollout import rollout
    from patrolnav_mj.mujoco.scene import build_scene
    from patrolnav_mj.scenarios.validation import validated_problem
    from patrolnav_mj.sweeps.engine import default_workers, run_local
    from patrolnav_mj.sweeps.lean_scene import lean_scene
    from patrolnav_mj.sweeps.ray_engine import ray_available, run_ray

    count = QUICK_COUNT if quick else FULL_COUNT
    duration = 0.5 if quick else 20.0
    plan, problems = _family(count, duration)
    scenes = [run.scenario for run in plan.runs]
    step_library()  # built once per machine, outside the timings
    cores = default_workers()
    # the floor: the same runs' motions replayed, one thread per core (before and after)
    built = [lean_scene(problem) for problem in problems]
    commands = logged_commands(problems, built)
    floors = [floor_rate(problems, built, commands, cores)]
    rows: list[tuple[str, ...]] = []
    rates_in_order: list[tuple[str, float, float]] = []
    today_rate: list[float] = []

    def steps_of(row: dict[str, Any]) -> int:
        return round(float(row.get("duration_s") or 0.0) / 0.002)

    def record(label: str, seconds: float, steps: int) -> float:
        rate = steps / seconds
        if not today_rate:
            today_rate.append(rate)
        rates_in_order.append((label, rate, seconds))
        return rate

    def today() -> int:
        total = 0
        for scene in scenes:
            result = rollout(validated_problem(scene, source=scene.name))
            total += len(result.t) - 1
        return total

    seconds, steps = _timed(today)
    record("today: validate + rollout, one after the other", seconds, steps)

    def engine(workers: int, backend: str, which: Any = plan) -> Callable[[], int]:
        def go() -> int:
            collected: list[dict[str, Any]] = []
            run_local(
                which,
                list(range(which.chunk_count)),
                lambda _, chunk_rows: collected.extend(chunk_rows),
                workers=workers,
                backend=backend,
                progress=False,
            )
            return sum(steps_of(row) for row in collected)

        return go

    rates: dict[str, float] = {}
    configurations = [
        ("sweep engine, 1 thread", 1, "threads", plan),
        ("sweep engine, 2 threads", 2, "threads", plan),
    ]
    if not quick:
        configurations.append(("sweep engine, 2 processes", 2, "processes", plan))
    for label, workers, backend, which in configurations:
        seconds, steps = _timed(engine(workers, backend, which))
        rates[label] = record(label, seconds, steps)
    ray_label = "Ray local engine (2 CPUs; its start included)"
    warm_label = "Ray local engine (2 CPUs, started beforehand, as a cluster)"
    if ray_available() and not quick:
        import ray

        def on_ray(start: bool) -> Callable[[], int]:
            def go() -> int:
                collected: list[dict[str, Any]] = []
                try:
                    run_ray(
                        plan,
                        list(range(plan.chunk_count)),
                        lambda _, chunk_rows: collected.extend(chunk_rows),
                        progress=False,
                    )
                finally:
                    if start and ray.is_initialized():
                        ray.shutdown()
                return sum(steps_of(row) for row in collected)

            return go

        seconds, steps = _timed(on_ray(True))
        rates[ray_label] = record(ray_label, seconds, steps)
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
        try:
            seconds, steps = _timed(on_ray(False))
        finally:
            ray.shutdown()
        rates[warm_label] = record(warm_label, seconds, steps)

    floors.append(floor_rate(problems, built, commands, cores))
    floor_all = statistics.mean(floors)
    for label, rate, seconds in rates_in_order:
        rows.append(
            (
                label,
                f"{rate:,.0f}",
                f"{seconds:.1f}",
                f"{rate / today_rate[0]:.2f}",
                f"{rate / floor_all:.2f}",
            )
        )

    # physics alone: validated problems, built scenes, compiled controllers (warm cache)
    for problem in problems:
        native_controller(python_controller(problem))
    physics_rows: list[tuple[str, ...]] = []
    physics: dict[str, float] = {}
    some = slice(0, min(PHYSICS_COUNT, len(problems)))
    sub_problems, sub_scenes, sub_commands = problems[some], built[some], commands[some]

    def rollouts(workers: int, loop: str) -> float:
        def simulate(index: int) -> int:
            return len(rollout(sub_problems[index], scene=sub_scenes[index], loop=loop).t) - 1

        begin = time.perf_counter()
        with ThreadPoolExecutor(workers) as pool:
            steps = sum(pool.map(simulate, range(len(sub_problems))))
        return steps / (time.perf_counter() - begin)

    per_thread: dict[int, float] = {}
    for workers in (1, 2):
        floor_rates, chunked_rates = [], []
        for _ in range(1 if quick else PHYSICS_REPEATS):  # alternating, the median ratio
            floor_rates.append(floor_rate(sub_problems, sub_scenes, sub_commands, workers))
            chunked_rates.append(rollouts(workers, "auto"))
        per_thread[workers] = statistics.median(
            c / f for c, f in zip(chunked_rates, floor_rates, strict=True)
        )
        physics[f"floor x{workers}"] = statistics.median(floor_rates)
        physics[f"auto x{workers}"] = statistics.median(chunked_rates)
        physics[f"python x{workers}"] = rollouts(workers, "python")
    for name, key in (
        ("floor: the same motions replayed, nothing else per step", "floor"),
        ("rollout, chunked C loop", "auto"),
        ("rollout, step-by-step loop", "python"),
    ):
        for workers in (1, 2):
            rate = physics[f"{key} x{workers}"]
            ratio = rate / physics[f"floor x{workers}"]
            if key == "auto":
                ratio = per_thread[workers]
            physics_rows.append((f"{name}, {workers} thread(s)", f"{rate:,.0f}", f"{ratio:.2f}"))
    # the share of rollout's time spent inside mj_step(nstep), where the GIL is free
    stepping = [0.0]
    original = mujoco.mj_step

    def timed_step(*args: Any, **kwargs: Any) -> None:
        begin = time.perf_counter()
        original(*args, **kwargs)
        stepping[0] += time.perf_counter() - begin

    begin = time.perf_counter()
    mujoco.mj_step = timed_step
    try:
        for problem, scene in zip(problems, built, strict=True):
            rollout(problem, scene=scene)
    finally:
        mujoco.mj_step = original
    free = stepping[0] / (time.perf_counter() - begin)

    # per-scenario overhead after the first scenario (fresh controller cache)
    def overhead(build: Callable[[Any], Any], setup: Callable[[Any], Any]) -> tuple[float, ...]:
        scene_ms, controller_ms = [], []
        with fresh_cache():
            for scene in scenes:
                problem = validated_problem(scene, source=scene.name)  # a new field: no reuse
                begin = time.perf_counter()
                build(problem)
                middle = time.perf_counter()
                setup(python_controller(problem))
                end = time.perf_counter()
                scene_ms.append((middle - begin) * 1e3)
                controller_ms.append((end - middle) * 1e3)
        later = slice(1, None) if len(problems) > 1 else slice(None)
        total = [a + b for a, b in zip(scene_ms[later], controller_ms[later], strict=True)]
        return (
            statistics.median(total),
            statistics.median(scene_ms[later]),
            statistics.median(controller_ms[later]),
        )

    validation_ms = []
    for scene in scenes:
        begin = time.perf_counter()
        validated_problem(scene, source=scene.name)
        validation_ms.append((time.perf_counter() - begin) * 1e3)
    today_overhead = overhead(build_scene, native_controller)
    sweep_overhead = overhead(lean_scene, native_controller)

    lines = [
        f"Sweep of {len(scenes)} different MuJoCo scenarios on one path, {duration:g} s each "
        "(physics steps/s of wall time; ratio to today's loop and to the floor; fresh "
        "controller cache each)",
        table(rows, ("configuration", "steps/s", "wall s", "ratio", "/ floor")),
        f"floor: the same {len(scenes)} runs' motions replayed on {cores} core(s), nothing "
        f"else per step: {floor_all:,.0f} steps/s (before {floors[0]:,.0f}, after "
        f"{floors[1]:,.0f})",
    ]
    if ray_label in rates:
        for label, name in ((ray_label, "its start included"), (warm_label, "started before")):
            lines.append(
                f"Ray local ({name}) / local engine: "
                f"{rates[label] / rates['sweep engine, 2 threads']:.2f} of 2 threads, "
                f"{rates[label] / rates['sweep engine, 2 processes']:.2f} of 2 processes"
            )
    lines += [
        "",
        f"Physics alone on the first {len(sub_problems)} scenes (validated, scenes built, "
        "controllers compiled): ratio to the floor of the same thread count (chunked loop: "
        f"the median of {1 if quick else PHYSICS_REPEATS} alternating repetitions)",
        table(physics_rows, ("configuration", "steps/s", "/ floor")),
        f"2 threads / 1 thread: step-by-step loop "
        f"{physics['python x2'] / physics['python x1']:.2f}, chunked C loop "
        f"{physics['auto x2'] / physics['auto x1']:.2f}; the chunked loop spends "
        f"{free:.0%} of its time in mj_step(nstep), without the GIL "
        f"(Amdahl bound on 2 cores {1 / ((1 - free) + free / 2):.2f}x)",
        "",
        "Per-scenario overhead after the first scenario (median ms; fresh controller cache)",
        table(
            [
                ("build_scene + controller set-up", *map(_ms, today_overhead)),
                ("sweep: lean scene + controller set-up", *map(_ms, sweep_overhead)),
            ],
            ("scene + controller", "total", "scene", "controller"),
        ),
        f"validation + resolution (sympy, every mode, not in the overhead): median "
        f"{statistics.median(validation_ms):.0f} ms",
    ]
    return "\n".join(lines)


def _ms(value: float) -> str:
    return f"{value:.1f}"


def run_large(runs: int = LARGE_RUNS, workers: int | None = None, backend: str = "auto") -> str:
    """``patrolnav sweep`` of :data:`LARGE_FAMILY` end to end, against the floor of its runs.

    The sweep runs as the command does (:func:`patrolnav_mj.sweeps.sweep.run_sweep`: spec,
    placement probe, workers expanding their chunks, Parquet parts, summary), from a
    fresh controller cache. The floor of its first :data:`LARGE_FLOOR_SAMPLE` runs that
    simulate is measured on ``workers`` threads before and after the sweep (the machine's
    load changes over a quarter of an hour); the floor's time for the sweep is all its
    steps at the mean of the two rates.
    """
    from controllers.support.errors import InputError
    from patrolnav_mj.scenarios.validation import validated_problem
    from patrolnav_mj.sweeps.engine import default_workers
    from patrolnav_mj.sweeps.expand import expand
    from patrolnav_mj.sweeps.lean_scene import lean_scene
    from patrolnav_mj.sweeps.spec import parse_spec
    from patrolnav_mj.sweeps.sweep import run_sweep
    from patrolnav_mj.sweeps.table import read_rows

    workers = default_workers() if workers is None else workers
    text = LARGE_FAMILY.format(runs=runs)
    # the floor's sample: the first runs that simulate, and their logged motions
    plan = expand(parse_spec(text))
    problems: list[Any] = []
    scenes: list[Any] = []
    for index in range(plan.total):
        if len(problems) == min(LARGE_FLOOR_SAMPLE, runs):
            break
        scenario = plan.run(index).scenario
        if scenario is None:
            continue
        try:
            problem = validated_problem(scenario, source=scenario.name)
        except InputError:
            continue
        problems.append(problem)
        scenes.append(lean_scene(problem))
    commands = logged_commands(problems, scenes)
    floors = [floor_rate(problems, scenes, commands, workers)]
    with tempfile.TemporaryDirectory(prefix="patrolnav-large-") as folder, fresh_cache():
        spec_path = os.path.join(folder, "large.toml")
        with open(spec_path, "w", encoding="utf-8") as handle:
            handle.write(text)
        begin = time.perf_counter()
        run_sweep(
            spec_path, os.path.join(folder, "out"), workers=workers, backend=backend, progress=False
        )
        wall = time.perf_counter() - begin
        rows = read_rows(os.path.join(folder, "out")).to_pylist()
    floors.append(floor_rate(problems, scenes, commands, workers))
    floor = statistics.mean(floors)
    steps = sum(round(float(row.get("duration_s") or 0.0) / 0.002) for row in rows)
    simulated = sum(1 for row in rows if row.get("duration_s"))
    floor_s = steps / floor
    lines = [
        f"patrolnav sweep of {runs} runs x 20 s end to end ({len(rows)} rows, {simulated} "
        f"simulated, {steps:,} physics steps; {workers} workers, backend {backend})",
        table(
            [
                (
                    "sweep, end to end",
                    f"{steps / wall:,.0f}",
                    f"{wall:.0f}",
                    f"{floor_s / wall:.2f}",
                ),
                (
                    f"floor of its first {len(problems)} simulated runs, {workers} thread(s)",
                    f"{floor:,.0f}",
                    f"{floor_s:.0f}",
                    "1.00",
                ),
            ],
            ("configuration", "steps/s", "wall s (floor: for all steps)", "/ floor"),
        ),
        f"floor before the sweep {floors[0]:,.0f} steps/s, after {floors[1]:,.0f}; runs/s "
        f"{len(rows) / wall:.1f}; target: under 420 s and at least 0.8 of the floor",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """``python -m bench.sweep [--quick] [--large [--runs N] [--workers W] [--backend B]]``."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m bench.sweep", description=__doc__)
    parser.add_argument("--quick", action="store_true", help="tiny sizes")
    parser.add_argument("--large", action="store_true", help="the 10 000-run sweep end to end")
    parser.add_argument("--runs", type=int, default=LARGE_RUNS, help="--large: runs")
    parser.add_argument("--workers", type=int, default=None, help="--large: workers")
    parser.add_argument("--backend", default="auto", help="--large: the sweep's backend")
    args = parser.parse_args(argv)
    if args.large:
        print(run_large(args.runs, args.workers, args.backend))
    else:
        print(run(args.quick))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
