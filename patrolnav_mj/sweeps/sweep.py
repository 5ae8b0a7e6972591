"""``patrolnav sweep``: a spec in, a Parquet dataset and its summary out.

:func:`run_sweep` checks everything before writing anything (the spec, the
output folder, the backend), expands the runs, runs the chunks not yet written
on the chosen engine, then reads the whole dataset back and writes the summary.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from controllers.support.errors import InputError
from patrolnav_mj.sweeps.engine import BACKENDS, default_workers, run_local
from patrolnav_mj.sweeps.expand import Plan, expand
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
) -> tuple[Plan, SweepFolder, list[int]]:
    """Check the spec, the backend and the folder, and expand the runs; nothing is written."""
    if backend not in BACKENDS:
        raise InputError(f"--backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend == "ray":
        from patrolnav_mj.sweeps.ray_engine import require_ray

        require_ray()
    spec: SweepSpec = load_spec(spec_path)
    if kinematic:
        spec = spec.with_mode("kinematic")
    folder = SweepFolder(Path(output), _placeholder_plan(spec))
    folder.check_location(resume=resume)  # the cheap checks before the expansion
    plan = expand(spec)
    folder = SweepFolder(Path(output), plan)
    done = folder.check(resume=resume)
    return plan, folder, done


AUTO_PROCESSES_RUNS = 4
"""``auto`` takes processes from this many runs per worker (bench/sweep.py: a MuJoCo
sweep is bound by each scenario's validation, in sympy, which holds the GIL; worker
processes cost about 2 s to start)."""


def choose_backend(runs: int, workers: int) -> str:
    """The local engine ``auto`` picks for ``runs`` runs on ``workers`` workers."""
    return "processes" if workers > 1 and runs >= AUTO_PROCESSES_RUNS * workers else "threads"


def _placeholder_plan(spec: SweepSpec) -> Plan:
    return Plan(spec, (), ())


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
    """
    workers = default_workers() if workers is None else workers
    if not 1 <= workers <= 1024:
        raise InputError(f"--workers must be in [1, 1024], got {workers}")
    if address is not None and backend != "ray":
        raise InputError("--address names a Ray cluster: use it with --backend ray")
    plan, folder, done = prepared(
        spec_path, output, resume=resume, kinematic=kinematic, backend=backend
    )
    chunks = plan.chunks()
    pending = [chunk for chunk in range(len(chunks)) if chunk not in set(done)]
    skipped = sum(len(chunks[c]) for c in done)
    if backend == "auto":
        backend = choose_backend(len(plan.runs) - skipped, workers)
    folder.prepare()
    begin = time.perf_counter()
    if backend == "ray":
        from patrolnav_mj.sweeps.ray_engine import run_ray

        ran = run_ray(
            plan, pending, folder.write_part, address=address, workers=workers, progress=progress
        ).done
    else:
        ran = run_local(
            plan, pending, folder.write_part, workers=workers, backend=backend, progress=progress
        ).done
    wall = time.perf_counter() - begin
    rows = read_rows(folder.folder).to_pylist()
    if len(rows) != len(plan.runs):
        raise InputError(f"{folder.folder}: {len(rows)} rows where the sweep has {len(plan.runs)}")
    throughput = {
        "runs": ran,
        "skipped": skipped,
        "wall_s": wall,
        "runs_per_s": ran / wall if wall > 0 else 0.0,
        "backend": backend,
        "workers": workers,
    }
    document, text = write_summary(folder.folder, rows, plan.spec.name, throughput)
    return SweepReport(folder.folder, document, text, ran, skipped, wall)
