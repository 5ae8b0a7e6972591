"""Run a sweep's scenarios and turn each into one plain row.

:func:`run_one` validates a run's scenario (every check of ``patrolnav validate``)
and simulates it: MuJoCo with :func:`patrolnav_mj.mujoco.rollout.rollout` (the run
of ``patrolnav run``, stepped many physics steps per Python call with its per-step
work in C, so that threads run the physics in parallel) on the scene without its visual-only parts
(:func:`patrolnav_mj.sweeps.lean_scene.lean_scene`, the same dynamics bit for bit),
or the kinematic model
(:func:`controllers.sim.kinematic.kinematic_outcome_metrics`, as ``patrolnav run
--kinematic``). A scenario the checks refuse is an ``invalid`` row carrying the
message, as ``patrolnav run`` would print it.

:func:`run_local` is the local engine: a pool of threads (``mj_step`` releases the
GIL) or of processes over the runs; each finished chunk becomes one part file,
written atomically by the main thread. An interrupt (Ctrl-C, SIGTERM) cancels the
runs not started, lets the running ones finish (at most one run per worker),
and leaves complete part files only. The signal is noted while the engine waits
(:func:`patrolnav_mj.support.signals.deferred`) and raised between waits: raised inside
``concurrent.futures.wait`` it could leave a future's lock held and the pool hung. At
most ``2 x workers`` tasks are submitted at a time (chunks are submitted as workers
free up).
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
import time
import typing
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, Executor, Future, wait
from dataclasses import dataclass
from typing import Any

from controllers.sim.metrics import Metrics
from controllers.support.errors import InputError
from patrolnav_mj.support import signals
from patrolnav_mj.sweeps.expand import Plan, Run
from patrolnav_mj.sweeps.spec import SweepSpec

BACKENDS = ("auto", "threads", "processes", "ray")
INVALID = "invalid"
"""The outcome of a run whose scenario the checks refused (exit status 2 for ``run``)."""
ERROR = "error"
"""The outcome of a run that raised something unexpected (a bug: the message says what)."""


def version() -> str:
    """The package version recorded in every row."""
    from patrolnav_mj import __version__

    return __version__


def metrics_row(metrics: Metrics) -> dict[str, Any]:
    """The metric columns of a row: ``Metrics.to_dict()`` (what ``run --json`` writes)."""
    document = metrics.to_dict()
    document.pop("scenario", None)
    approaches = typing.cast(list[dict[str, Any]], document.pop("closest_approach", None) or [])
    if approaches:  # moving obstacles: the closest of them (table_schema.MOVING_COLUMNS)
        nearest = min(approaches, key=lambda a: float(a["distance_m"]))
        document["closest_approach_m"] = float(nearest["distance_m"])
        document["closest_approach_t"] = float(nearest["t_s"])
        document["closest_approach_obstacle"] = str(nearest["obstacle"])
    return document


def _identity(run: Run, spec: SweepSpec, outcome: str, status: int) -> dict[str, Any]:
    from patrolnav_mj.scenarios.files import dump_scenario

    row: dict[str, Any] = {
        "run_index": run.index,
        "sweep": spec.name,
        "seed": spec.seed,
        "scenario": run.scenario.name if run.scenario is not None else f"{spec.name}-{run.index}",
        "scenario_hash": run.scenario_hash,
        "version": version(),
        "outcome": outcome,
        "exit_status": status,
        "scenario_toml": dump_scenario(run.scenario) if run.scenario is not None else None,
    }
    row.update({f"param.{key}": value for key, value in run.params.items()})
    return row


def run_one(run: Run, spec: SweepSpec) -> dict[str, Any]:
    """Validate and simulate one run; its row (plain Python values)."""
    from controllers.sim.outcome import EXIT_BAD_INPUT, outcome

    if run.scenario is None:
        row = _identity(run, spec, INVALID, EXIT_BAD_INPUT)
        row["message"] = run.error
        return row
    from patrolnav_mj.scenarios.validation import validated_problem

    try:
        problem = validated_problem(run.scenario, source=run.scenario.name)
    except InputError as error:
        row = _identity(run, spec, INVALID, EXIT_BAD_INPUT)
        row["message"] = " ".join(str(error).split())
        return row
    try:
        metrics = simulate(problem, spec)
    except (Exception, RecursionError) as error:  # a bug: recorded, the sweep goes on
        row = _identity(run, spec, ERROR, 1)
        row["message"] = f"{type(error).__name__}: {error}"
        return row
    verdict = outcome(metrics)
    row = _identity(run, spec, verdict.name, verdict.exit_status)
    row.update(metrics_row(metrics))
    return row


def simulate(problem: Any, spec: SweepSpec) -> Metrics:
    """The metrics of one validated scenario in the spec's mode."""
    if spec.mode == "kinematic":
        from controllers.sim.kinematic import kinematic_outcome_metrics

        return kinematic_outcome_metrics(problem, model=spec.model)
    from patrolnav_mj.mujoco.rollout import rollout
    from patrolnav_mj.sweeps.lean_scene import lean_scene

    return rollout(problem, scene=lean_scene(problem)).metrics


def run_index(plan: Plan, index: int) -> dict[str, Any]:
    """Expand run ``index`` of ``plan`` and run it: its row (a thread's task)."""
    return run_one(plan.run(index), plan.spec)


def run_chunk(plan: Plan, chunk: int) -> list[dict[str, Any]]:
    """Expand chunk ``chunk`` of ``plan`` here and run it: its rows in run order.

    The task of a worker process or of Ray: the expansion (generated obstacles, the
    scenario hash) happens in the worker, chunk by chunk, not before the sweep starts.
    """
    return [run_one(plan.run(index), plan.spec) for index in plan.chunk_range(chunk)]


@dataclass
class Progress:
    """Counts of a sweep as it runs (for the bar and the summary)."""

    total: int
    skipped: int = 0
    done: int = 0
    started: float = 0.0
    physics_steps: int = 0

    @property
    def elapsed(self) -> float:
        """Seconds since the engine started."""
        return time.perf_counter() - self.started


def progress_bar(total: int, *, enabled: bool) -> Any:
    """A tqdm bar over the runs on stderr: runs/s and the time left (``None`` when off)."""
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(
        total=total,
        unit="run",
        desc="sweep",
        file=sys.stderr,
        dynamic_ncols=True,
        disable=not sys.stderr.isatty(),
    )


def default_workers() -> int:
    """One worker per core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


WAIT_S = 0.2
"""How often (s) an engine's loop looks for a signal noted while it waits."""

WriteChunk = Callable[[int, list[dict[str, Any]]], object]
"""Writes one finished chunk's rows (its return value is ignored)."""


def run_local(
    plan: Plan,
    pending: list[int],
    write: WriteChunk,
    *,
    workers: int,
    backend: str = "threads",
    progress: bool = True,
) -> Progress:
    """Run the ``pending`` chunks of ``plan`` on this machine; ``write(chunk, rows)`` each.

    Args:
      plan: the sweep (its runs are expanded in the workers, chunk by chunk).
      pending: the chunk numbers to run (the others are done).
      write: called in this thread, once per finished chunk, with its rows in run order.
      workers: threads or processes.
      backend: ``"threads"`` (runs in a thread pool) or ``"processes"`` (chunks in a
        process pool).
      progress: a progress bar on stderr.
    """
    total = sum(len(plan.chunk_range(c)) for c in pending)
    state = Progress(total=total, started=time.perf_counter())
    bar = progress_bar(total, enabled=progress)
    try:
        if backend == "processes":
            _run_processes(plan, pending, write, workers, state, bar)
        else:
            _run_threads(plan, pending, write, workers, state, bar)
    finally:
        if bar is not None:
            bar.close()
    return state


@contextlib.contextmanager
def _pool(executor: Executor) -> Iterator[Executor]:
    """The executor, shut down on the way out: pending work cancelled, running work awaited."""
    try:
        yield executor
    finally:
        executor.shutdown(wait=True, cancel_futures=True)


def _run_threads(
    plan: Plan,
    pending: list[int],
    write: WriteChunk,
    workers: int,
    state: Progress,
    bar: Any,
) -> None:
    from concurrent.futures import ThreadPoolExecutor

    rows: dict[int, list[dict[str, Any]]] = {chunk: [] for chunk in pending}
    queue = ((chunk, index) for chunk in pending for index in plan.chunk_range(chunk))
    in_flight: dict[Future[dict[str, Any]], int] = {}
    with (
        signals.deferred(),
        _pool(ThreadPoolExecutor(max_workers=workers, thread_name_prefix="sweep")) as pool,
    ):
        following = next(queue, None)
        while following is not None or in_flight:
            while following is not None and len(in_flight) < 2 * workers:
                chunk, index = following
                in_flight[pool.submit(run_index, plan, index)] = chunk
                following = next(queue, None)
            finished, _ = wait(in_flight, timeout=WAIT_S, return_when=FIRST_COMPLETED)
            for future in finished:
                chunk = in_flight.pop(future)
                rows[chunk].append(future.result())
                _count(state, bar, 1)
                if len(rows[chunk]) == len(plan.chunk_range(chunk)):
                    write(chunk, rows.pop(chunk))
            signals.check()  # a signal: the runs not started are cancelled on the way out


def _run_processes(
    plan: Plan,
    pending: list[int],
    write: WriteChunk,
    workers: int,
    state: Progress,
    bar: Any,
) -> None:
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    context = multiprocessing.get_context("forkserver")
    _start_forkserver(context)
    executor = ProcessPoolExecutor(
        max_workers=workers,
        mp_context=context,
        initializer=_worker_start,
        initargs=(plan, os.getpid(), _sendable_laws()),
    )
    queue = iter(pending)
    futures: dict[Future[list[dict[str, Any]]], int] = {}
    with signals.deferred(), _pool(executor) as pool:
        try:
            following = next(queue, None)
            while following is not None or futures:
                while following is not None and len(futures) < 2 * workers:
                    futures[pool.submit(_worker_chunk, following)] = following
                    following = next(queue, None)
                finished, _ = wait(futures, timeout=WAIT_S, return_when=FIRST_COMPLETED)
                for future in finished:
                    chunk = futures.pop(future)
                    write(chunk, future.result())
                    _count(state, bar, len(plan.chunk_range(chunk)))
                signals.check()
        except KeyboardInterrupt:
            # the chunks not started are cancelled; the running ones finish and are kept
            for future in futures:
                future.cancel()
            running = [future for future in futures if not future.cancelled()]
            for future in wait(running).done:
                if future.exception() is None:
                    write(futures[future], future.result())
            raise


_WORKER_PLAN: list[Plan] = []
"""In a worker process: the sweep's plan, received once by :func:`_worker_start`."""


def _start_forkserver(context: Any) -> None:
    """Start the forkserver from this (the main) thread, preloading the lifeline.

    The forkserver then gets ``SIGKILL`` when this process dies
    (:mod:`patrolnav_mj.sweeps.lifeline_preload`); ``PDEATHSIG`` follows the thread that
    started it, so it must not be a pool's thread that may end first. A forkserver that
    already runs (started earlier in this process) is kept; the workers' own watchdog
    covers it.
    """
    import threading
    from multiprocessing import forkserver

    if threading.current_thread() is threading.main_thread():
        context.set_forkserver_preload(["patrolnav_mj.sweeps.lifeline_preload"])
        forkserver.ensure_running()


def _sendable_laws() -> tuple[Any, ...]:
    """The laws registered at run time in this process, as the workers will register them.

    A worker is a fresh interpreter (forkserver): it knows the package's laws, not one a
    user or a test registered here. Each such :class:`LawEntry` whose builder pickles (a
    module-level function: sent by reference) goes as is; one that does not (a closure, a
    lambda) goes as a stand-in whose runs are invalid with a line saying why, so no run
    silently takes another law.
    """
    import pickle

    from controllers.scenario.law_registry import LAWS, LawEntry

    entries: list[Any] = []
    for entry in LAWS.runtime_entries():
        try:
            pickle.dumps(entry)
        except (pickle.PicklingError, AttributeError, TypeError):
            entry = LawEntry(entry.name, entry.description, _UnsendableLaw(entry.name))
        entries.append(entry)
    return tuple(entries)


@dataclass(frozen=True)
class _UnsendableLaw:
    """A worker's stand-in for a law whose builder could not be sent from the sweep."""

    name: str

    def __call__(self, setting: Any) -> Any:
        raise InputError(
            f"control.law: law {self.name!r} is registered in the sweep's process, but its "
            "builder cannot be sent to worker processes (define it at module level, or run "
            "the sweep with backend 'threads' (--backend threads))"
        )


def _worker_start(plan: Plan, sweep_pid: int, laws: tuple[Any, ...] = ()) -> None:
    """A worker process's initializer: die with the sweep, keep the plan, leave Ctrl-C.

    The worker gets ``SIGKILL`` when its parent (the forkserver) dies, and a watchdog
    thread ends it when the sweep's process ``sweep_pid`` exits
    (:mod:`patrolnav_mj.sweeps.lifeline`): ``kill -9`` of the sweep leaves no worker.
    The plan (the spec, the base scenario and its path samples) comes once per worker, so
    a task is a chunk number. A terminal sends Ctrl-C to the whole group: the parent
    cancels the chunks not started and waits for the running ones, so the part files
    stay whole.
    """
    import signal

    from patrolnav_mj.sweeps.lifeline import die_with_parent, watch_parent

    die_with_parent()
    watch_parent(sweep_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    from controllers.scenario.law_registry import LAWS

    LAWS.adopt(laws)  # the laws the sweep's process registered at run time
    _WORKER_PLAN[:] = [plan]


def _worker_chunk(chunk: int) -> list[dict[str, Any]]:
    """In a worker process: expand and run chunk ``chunk`` of the plan it was given."""
    return run_chunk(_WORKER_PLAN[0], chunk)


def _count(state: Progress, bar: Any, runs: int) -> None:
    state.done += runs
    if bar is not None:
        bar.update(runs)


def row_json(row: dict[str, Any]) -> str:
    """A row as one JSON line (for debugging and the tests)."""
    return json.dumps(row, sort_keys=True)
