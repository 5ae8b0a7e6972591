"""The distributed engine: chunks of runs as Ray tasks (``patrolnav sweep --backend ray``).

Each task runs :func:`patrolnav_mj.sweeps.engine.run_chunk` on one chunk (it expands the
chunk's runs, then runs them), the very function the local engines run, so the rows are
the same; the driver writes each
returned chunk as its part file (atomically), as the local engine does, so
``--resume`` and the summary work the same. Ray is an optional extra
(``pip install 'patrolnav[ray]'``); without it ``--backend ray`` is a one-line
error (exit 2) before anything is written.

On a cluster, ``--address`` is passed to ``ray.init`` (``auto`` inside a cluster
node, or ``ray://HEAD:10001`` through Ray Client); every node needs patrolnav
installed (the same version: the rows record it) and a C compiler for the
compiled controller (without one the Python controller gives the same rows,
slower).
"""

from __future__ import annotations

import contextlib
import time
from typing import Any

from controllers.support.errors import InputError
from patrolnav_mj.sweeps.engine import Progress, WriteChunk, progress_bar, run_chunk
from patrolnav_mj.sweeps.expand import Plan

LOCAL_OBJECT_STORE_BYTES = 256 * 2**20
"""Object store of a local Ray that the sweep starts: the spec and each chunk's rows (a few kB)
pass through it, and a small store starts about a second faster than Ray's default (30 % of
the memory)."""


def ray_available() -> bool:
    """Whether Ray can be imported."""
    try:
        import ray  # noqa: F401
    except ImportError:
        return False
    return True


def require_ray() -> None:
    """Fail with one line unless Ray is installed."""
    if not ray_available():
        raise InputError(
            "--backend ray needs Ray, which is not installed: pip install 'patrolnav[ray]'"
        )


def run_ray(
    plan: Plan,
    pending: list[int],
    write: WriteChunk,
    *,
    address: str | None = None,
    workers: int = 2,
    progress: bool = True,
) -> Progress:
    """Run the ``pending`` chunks as Ray tasks; ``write(chunk, rows)`` each as it returns.

    Args:
      plan: the sweep (each task expands its chunk).
      pending: the chunk numbers to run.
      write: called in this process, once per finished chunk.
      address: the cluster for ``ray.init``; ``None``: the Ray already initialised in
        this process, else a new local one with ``workers`` CPUs.
      workers: CPUs of a new local Ray (with an address: ignored; the cluster decides).
      progress: a progress bar on stderr.
    """
    require_ray()
    import ray

    total = sum(len(plan.chunk_range(c)) for c in pending)
    state = Progress(total=total, started=time.perf_counter())
    started_here = not ray.is_initialized()
    if started_here:
        options: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
        if address is None:
            options["num_cpus"] = workers
            options["object_store_memory"] = LOCAL_OBJECT_STORE_BYTES
        try:
            ray.init(address=address, **options)
        except (ConnectionError, ValueError, RuntimeError) as error:
            raise InputError(f"--address {address}: cannot start Ray: {error}") from None
    task = ray.remote(num_cpus=1)(run_chunk)
    bar = progress_bar(total, enabled=progress)
    refs: dict[Any, int] = {}
    try:
        plan_ref = ray.put(plan)  # once; each task expands its own chunk
        refs = {task.remote(plan_ref, chunk): chunk for chunk in pending}
        remaining = list(refs)
        while remaining:
            finished, remaining = ray.wait(remaining, num_returns=1)
            for ref in finished:
                chunk = refs[ref]
                write(chunk, ray.get(ref))
                state.done += len(plan.chunk_range(chunk))
                if bar is not None:
                    bar.update(len(plan.chunk_range(chunk)))
    except BaseException:
        for ref in refs:
            with contextlib.suppress(Exception):  # a finished task cannot be cancelled
                ray.cancel(ref, force=True)
        raise
    finally:
        if bar is not None:
            bar.close()
        if started_here:
            ray.shutdown()
    return state
