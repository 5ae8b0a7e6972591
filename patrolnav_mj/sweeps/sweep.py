"""``patrolnav sweep``: a spec in, a Parquet dataset and its summary out.

:func:`run_sweep` checks everything before writing anything (the spec, the
output folder, the backend, whether the generated obstacles can be placed at all),
takes the folder's lock, runs the chunks not yet written on the chosen engine (each
worker expands its chunk's runs: nothing is expanded ahead), then reads the whole
dataset back (each part checked against its SHA-256) and writes the summary.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from controllers.support.errors import InputError
from patrolnav_mj.sweeps.engine import BACKENDS, default_workers, run_local
from patrolnav_mj.sweeps.expand import Plan, expand, probe_placement
from patrolnav_mj.sweeps.spec import SweepSpec, load_spec
from patrolnav_mj.sweeps.summary import write_summary
from patrolnav_mj.sweeps.table import SweepFolder, read_rows


@dataclass(frozen=True)
class SweepReport:
    """What :func:`run_sweep` did: the folder, the summary and this session's counts."""

    folder: Path
    summary: dict[str, Any]
    text: str
    ran: int
    skipped: int
    wall_s: float


def prepared(
    spec_path: str | os.PathLike[str],
    output: str | os.PathLike[str],
    *,
    resume: bool = False,
    kinematic: bool = False,
    backend: str = "auto",
) -> tuple[Plan, SweepFolder]:
    """Check the spec, the backend and the folder's location; the plan. Nothing is written.

    No run is expanded here but those of the placement probe
    (:func:`patrolnav_mj.sweeps.expand.probe_placement`, bounded in attempts): the workers
    expand their chunks. The folder's contents are checked under its lock
    (:meth:`SweepFolder.check`).
    """
    if backend not in BACKENDS:
        raise InputError(f"--backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend == "ray":
        from patrolnav_mj.sweeps.ray_engine import require_ray

        require_ray()
    spec: SweepSpec = load_spec(spec_path)
    if kinematic:
        spec = spec.with_mode("kinematic")
    path = Path(output)
    if not os.fspath(output).strip():
        raise InputError("-o '': name the sweep's folder (an empty name is refused)")
    SweepFolder.check_location(path, resume=resume)  # the cheap checks before the base's
    plan = expand(spec)
    probe_placement(plan)
    return plan, SweepFolder(path, plan)


AUTO_PROCESSES_RUNS = 4
"""``auto`` takes processes from this many runs per worker (bench/sweep.py: a MuJoCo
sweep is bound by each scenario's validation, in sympy, which holds the GIL; worker
processes cost about 2 s to start)."""


def breakdown_axes(spec: SweepSpec) -> tuple[str, ...]:
    """The keys the summary breaks the rates down by: grid axes and choices, in file order.

    ``obstacles.count`` too when it is a grid, a choice or an ``integers`` range.
    """
    from patrolnav_mj.sweeps.spec import Distribution

    keys = [key for key, _ in spec.grid_axes()]
    for key, value in spec.axes.items():
        if isinstance(value, Distribution) and value.kind == "choice":
            keys.append(key)
    if spec.obstacles is not None:
        count = spec.obstacles.values.get("count")
        if isinstance(count, Distribution) and count.kind in ("choice", "integers"):
            keys.append("obstacles.count")
    return tuple(dict.fromkeys(keys))


def choose_backend(runs: int, workers: int) -> str:
    """The local engine ``auto`` picks for ``runs`` runs on ``workers`` workers."""
    return "processes" if workers > 1 and runs >= AUTO_PROCESSES_RUNS * workers else "threads"


def run_sweep(
    spec_path: str | os.PathLike[str],
    output: str | os.PathLike[str],
    *,
    resume: bool = False,
    kinematic: bool = False,
    backend: str = "auto",
    workers: int | None = None,
    address: str | None = None,
    progress: bool = True,
    repair: bool = False,
) -> SweepReport:
    """Run (or resume) a sweep and write its dataset and summary.

    Args:
      spec_path: the sweep specification (TOML).
      output: the dataset folder (new or empty; with ``resume``, a folder of this sweep).
      resume: skip the chunks whose part files are there (each checked).
      kinematic: the kinematic model instead of MuJoCo.
      backend: ``"auto"`` (default: processes when there are at least ``AUTO_PROCESSES_RUNS``
        runs per worker to run, else threads), ``"threads"``, ``"processes"`` or ``"ray"``.
      workers: threads or processes (default: one per core); Ray: tasks in flight.
      address: the Ray cluster (``ray.init(address=...)``; default a local Ray).
      progress: a progress bar on stderr.
      repair: with ``resume``, rerun the chunks whose parts do not hash to their record
        (else such a part is refused by name).
    """
    workers = default_workers() if workers is None else workers
    if not 1 <= workers <= 1024:
        raise InputError(f"--workers must be in [1, 1024], got {workers}")
    if address is not None and backend != "ray":
        raise InputError("--address names a Ray cluster: use it with --backend ray")
    if repair and not resume:
        raise InputError("--repair reruns damaged parts of a sweep: use it with --resume")
    plan, folder = prepared(spec_path, output, resume=resume, kinematic=kinematic, backend=backend)
    with folder.locked():
        done, damaged = folder.check(resume=resume, repair=repair)
        pending = [chunk for chunk in range(plan.chunk_count) if chunk not in set(done)]
        skipped = sum(len(plan.chunk_range(c)) for c in done)
        if backend == "auto":
            backend = choose_backend(plan.total - skipped, workers)
        folder.prepare(damaged)
        begin = time.perf_counter()
        if backend == "ray":
            from patrolnav_mj.sweeps.ray_engine import run_ray

            ran = run_ray(
                plan,
                pending,
                folder.write_part,
                address=address,
                workers=workers,
                progress=progress,
            ).done
        else:
            ran = run_local(
                plan,
                pending,
                folder.write_part,
                workers=workers,
                backend=backend,
                progress=progress,
            ).done
        wall = time.perf_counter() - begin
        rows = read_rows(folder.folder).to_pylist()
        if len(rows) != plan.total:
            raise InputError(f"{folder.folder}: {len(rows)} rows where the sweep has {plan.total}")
        throughput = {
            "runs": ran,
            "skipped": skipped,
            "wall_s": wall,
            "runs_per_s": ran / wall if wall > 0 else 0.0,
            "backend": backend,
            "workers": workers,
        }
        document, text = write_summary(
            folder.folder, rows, plan.spec.name, throughput, breakdown_axes(plan.spec)
        )
    return SweepReport(folder.folder, document, text, ran, skipped, wall)
