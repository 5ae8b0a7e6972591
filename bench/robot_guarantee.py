"""The physical robot's guarantee on generated families: ``python -m bench robot``.

``python -m bench.robot_guarantee --help`` lists every option (counts, laws, families).

Two families, each validated and every accepted scene run in MuJoCo under the
paper's law (robust rule) and the gvf-cbf baseline:

* ``stress``: :mod:`patrolnav_mj.scenarios.robot_stress` (ours, built to break it);
* ``independent``: ``tests/families/independent_robot_family.py``, written by a
  session that saw only the docs and the scenario format.

``--robot FILE.xml`` (with ``--forward`` where the model's heading is ambiguous) runs
every scene with that robot model instead of the scene's own ``[robot]`` sizes (issue 25:
your own robot); the scene's offset and margin are kept, everything else is read from
the model, and a patrol speed the robot cannot reach is refused by ``validate``.

Prints one table per family (outcomes: ok, collision, entered a W_i without
contact, stuck, path not reached, not patrolling, other) and writes
``bench-output/robot-guarantee.json`` with every run's outcome.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import multiprocessing
import sys
import tomllib
from collections import Counter
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
OUTCOMES = ("ok", "collision", "entered", "stuck", "not reached", "not patrolling", "other")


def _independent(count: int) -> list[dict[str, Any]]:
    spec = importlib.util.spec_from_file_location(
        "independent_robot_family", ROOT / "tests/families/independent_robot_family.py"
    )
    if spec is None or spec.loader is None:
        return []
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return [tomllib.loads(text) for text in module.generate(0, count)]


def outcome(metrics: Any) -> str:
    """The table's outcome class of a run's metrics (the verdict of ``patrolnav run``)."""
    from controllers.sim.outcome import outcome as verdict

    name = verdict(metrics).name
    return {"entered W_i": "entered", "path not reached": "not reached"}.get(
        name, name if name in OUTCOMES else "other"
    )


def with_robot(document: dict[str, Any], mjcf: str | None, forward: str | None) -> dict[str, Any]:
    """``document`` with ``[robot]`` replaced by the model ``mjcf`` (offset and margin kept)."""
    if mjcf is None:
        return document
    copy = json.loads(json.dumps(document))
    kept = {k: v for k, v in copy.get("robot", {}).items() if k in ("offset", "margin")}
    copy["robot"] = {"mjcf": str(Path(mjcf).resolve()), **kept}
    if forward is not None:
        copy["robot"]["forward"] = forward
    return copy


def _run(job: tuple[str, int, dict[str, Any], tuple[str, ...]]) -> dict[str, Any]:
    import patrolnav_mj as pn
    from controllers.support.errors import InputError
    from patrolnav_mj.mujoco.rollout import rollout

    family, index, document, laws = job
    row: dict[str, Any] = {"family": family, "index": index, "name": document.get("name")}
    row["class"] = str(document.get("description", ""))
    try:
        problem = pn.validate(document)
    except InputError as error:
        row["refused"] = str(error).split(": ", 1)[-1][:160]
        return row
    for law in laws:
        try:
            resolved = problem if law == "paper" else pn.validate(_with_law(document, law))
            metrics = rollout(resolved).metrics
        except InputError as error:
            row[law] = "refused: " + str(error)[:120]
            continue
        row[law] = outcome(metrics)
        row[law + "_min_w"] = metrics.min_w
        row[law + "_message"] = metrics.message
    return row


def _with_law(document: dict[str, Any], law: str) -> dict[str, Any]:
    copy = json.loads(json.dumps(document))
    copy.setdefault("control", {})["law"] = law
    return copy


def measure(
    count: int,
    *,
    skip: int = 0,
    laws: tuple[str, ...] = ("paper", "gvf-cbf"),
    family: str = "both",
    workers: int = 2,
    robot: str | None = None,
    forward: str | None = None,
) -> tuple[list[dict[str, Any]], str]:
    """Run scenes ``skip .. count - 1`` of the families: ``(rows, the tables as text)``.

    ``robot``: a robot MJCF that replaces every scene's ``[robot]`` (:func:`with_robot`).
    """
    from patrolnav_mj.scenarios.robot_stress import robot_stress_scenario
    from patrolnav_mj.support.progress import progress_bar

    jobs: list[tuple[str, int, dict[str, Any], tuple[str, ...]]] = []
    if family in ("stress", "both"):
        jobs += [("stress", i, robot_stress_scenario(i), laws) for i in range(skip, count)]
    if family in ("independent", "both"):
        scenes = _independent(count)
        jobs += [("independent", i, scenes[i], laws) for i in range(skip, count)]
    jobs = [(f, i, with_robot(d, robot, forward), ls) for f, i, d, ls in jobs]
    rows: list[dict[str, Any]] = []
    bar = progress_bar(len(jobs), unit="scene", label="robot guarantee")
    with multiprocessing.get_context("forkserver").Pool(workers) as pool:
        for row in pool.imap_unordered(_run, jobs, chunksize=2):
            rows.append(row)
            if bar is not None:
                bar.update(1)
            if len(rows) % 50 == 0:
                print(f"{len(rows)}/{len(jobs)} scenes", file=sys.stderr, flush=True)
    if bar is not None:
        bar.close()
    rows.sort(key=lambda r: (r["family"], r["index"]))
    return rows, tables(rows, laws)


def tables(rows: list[dict[str, Any]], laws: tuple[str, ...]) -> str:
    """One table per family: the outcomes of each law on the accepted scenes."""
    lines: list[str] = []
    for family in sorted({r["family"] for r in rows}):
        subset = [r for r in rows if r["family"] == family]
        accepted = [r for r in subset if "refused" not in r]
        lines.append(f"{family}: {len(subset)} generated, {len(accepted)} accepted by validate")
        lines.append("| law | run | " + " | ".join(OUTCOMES) + " | refused when run |")
        lines.append("|---" * (len(OUTCOMES) + 3) + "|")
        for law in laws:
            ran = [r for r in accepted if law in r and not str(r[law]).startswith("refused")]
            counts = Counter(r[law] for r in ran)
            refused = len(accepted) - len(ran)
            lines.append(
                f"| {law} | {len(ran)} | "
                + " | ".join(str(counts.get(o, 0)) for o in OUTCOMES)
                + f" | {refused} |"
            )
        refusals = Counter(r["refused"].split(" (")[0][:70] for r in subset if "refused" in r)
        lines += [f"  refused {number}: {reason}" for reason, number in refusals.most_common(6)]
        lines.append("")
    return "\n".join(lines)


def run(quick: bool) -> str:
    """``python -m bench robot``: 400 scenes of each family, both laws (quick: 3, paper only)."""
    if quick:
        rows, text = measure(3, laws=("paper",), workers=1)
    else:
        rows, text = measure(400)
        output = Path("bench-output/robot-guarantee.json")
        output.parent.mkdir(parents=True, exist_ok=True)
        output.write_text(json.dumps(rows, indent=1, default=str))
    return "robot guarantee (MuJoCo)\n" + text


def main(argv: list[str] | None = None) -> int:
    """Run the families with every option and print the tables."""
    parser = argparse.ArgumentParser(prog="python -m bench.robot_guarantee", description=__doc__)
    parser.add_argument("--count", type=int, default=400, help="scenes generated per family")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--family", choices=("stress", "independent", "both"), default="both")
    parser.add_argument("-o", "--output", default="bench-output/robot-guarantee.json")
    parser.add_argument("--skip", type=int, default=0, help="leave out the first N of each family")
    parser.add_argument(
        "--laws", default="paper,gvf-cbf", help="comma-separated laws (default paper,gvf-cbf)"
    )
    parser.add_argument(
        "--robot", help="a robot MJCF run in every scene instead of the scene's [robot] sizes"
    )
    parser.add_argument("--forward", help="the robot's forward axis, where ambiguous (e.g. -y)")
    args = parser.parse_args(argv)
    laws = tuple(args.laws.split(","))
    if args.robot is not None and not Path(args.robot).is_file():
        parser.error(f"--robot: {args.robot}: no such file")
    rows, text = measure(
        args.count,
        skip=args.skip,
        laws=laws,
        family=args.family,
        workers=args.workers,
        robot=args.robot,
        forward=args.forward,
    )
    print(text)
    output = Path(args.output)
    output.parent.mkdir(parents=True, exist_ok=True)
    output.write_text(json.dumps(rows, indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
