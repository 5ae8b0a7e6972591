"""A fleet (issue 27) on the independent family, and the cost of a fleet's step.

``python -m bench.fleet family --count 600 --workers 2 -o bench-output/fleet.json``: the
scenes of ``tests/families/independent_fleet_family.py`` (written by a session that saw
only the docs and the format), each validated (a refusal is recorded with its reason) and
every accepted scene run in MuJoCo with the paper's fleet (``pn.fleet``) and, on the first
``--baseline`` scenes, the barrier-certificate baseline beside it. Per scene: the
fleet's outcome, each robot's, the robot-robot and robot-obstacle contact steps (MuJoCo's
contact list), the least gap bound between two robots, the spacing error over the last
10 % of the run and the time to formation. Prints a table per class.

``python -m bench.fleet speed --robots 20``: the cost of the fleet's step. One 20-robot
rollout (the paper's fleet, every robot's control in C) against 20 separate bare
``mj_step`` loops of the single robot's scene (no controller: the physics floor), the same
simulated time, side by side in one run; and the wall time of a 20-robot, 60 s rollout.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import multiprocessing
import sys
import time
import tomllib
from collections import Counter
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
FAMILY = ROOT / "tests/families/independent_fleet_family.py"


def family_scenes(count: int, seed: int = 0) -> list[str]:
    """The first ``count`` scenes (TOML texts) of the independent fleet family."""
    spec = importlib.util.spec_from_file_location("independent_fleet_family", FAMILY)
    if spec is None or spec.loader is None:
        raise SystemExit(f"{FAMILY}: cannot be loaded")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return list(module.generate(seed, count))


def run_scene(job: tuple[int, str, bool]) -> dict[str, Any]:
    """One scene: validated, then run with the paper's fleet (and the baseline)."""
    import patrolnav_mj as pn
    from controllers.support.errors import InputError
    from patrolnav_mj.fleets.run import run_fleet_scenario
    from patrolnav_mj.fleets.validation import validated_fleet

    index, text, baseline = job
    document = tomllib.loads(text)
    description = str(document.get("description", ""))
    row: dict[str, Any] = {"index": index, "name": document.get("name")}
    row["class"] = description.split(" ")[0].removeprefix("class=")
    row["control"] = document.get("control", {}).get("avoidance", True) is False
    try:
        fleet = validated_fleet(pn.scenario(text), source=str(document.get("name")))
    except InputError as error:
        row["refused"] = str(error).split(": ", 1)[-1][:240]
        return row
    started = time.perf_counter()
    result = run_fleet_scenario(fleet)
    row["wall_s"] = time.perf_counter() - started
    row["robots"] = fleet.size
    row["outcome"] = result.outcome.name
    row["message"] = result.outcome.message[:240]
    row["robot_outcomes"] = dict(Counter(o.name for o in result.outcomes))
    row["pair_contacts"] = len(result.pair_contacts)
    row["first_pair"] = (
        [*result.pair_contacts[0].robots, result.pair_contacts[0].t]
        if result.pair_contacts
        else None
    )
    row["contact_steps"] = sum(m.contact_steps or 0 for m in result.robots)
    row["entries"] = sum(1 for o in result.outcomes if o.name == "entered W_i")
    row["min_pair_gap_m"] = result.min_pair_gap_m
    row["spacing_error"] = result.spacing_error
    row["time_to_formation_s"] = result.time_to_formation_s
    if baseline:
        from patrolnav_mj.fleets.certificates import run_certificate_fleet

        started = time.perf_counter()
        other = run_certificate_fleet(fleet)
        row["baseline"] = {
            "outcome": other.outcome.name,
            "message": other.outcome.message[:240],
            "pair_contacts": len(other.pair_contacts),
            "contact_steps": sum(m.contact_steps or 0 for m in other.robots),
            "min_pair_gap_m": other.min_pair_gap_m,
            "spacing_error": other.spacing_error,
            "wall_s": time.perf_counter() - started,
        }
    return row


def family(args: argparse.Namespace) -> int:
    """The independent family (module docstring)."""
    scenes = family_scenes(args.count, args.seed)
    jobs = [(i, text, i < args.baseline) for i, text in enumerate(scenes)]
    rows: list[dict[str, Any]] = []
    if args.workers > 1:
        with multiprocessing.get_context("spawn").Pool(args.workers) as pool:
            for row in pool.imap_unordered(run_scene, jobs):
                rows.append(row)
                _progress(len(rows), len(jobs), row)
    else:
        for job in jobs:
            rows.append(run_scene(job))
            _progress(len(rows), len(jobs), rows[-1])
    rows.sort(key=lambda r: r["index"])
    print(table(rows))
    compared = [r for r in rows if "baseline" in r and not r["control"]]
    if compared:
        print(comparison(compared))
    if args.output:
        Path(args.output).parent.mkdir(parents=True, exist_ok=True)
        Path(args.output).write_text(json.dumps(rows, indent=1) + "\n")
    return 0


def _progress(done: int, total: int, row: dict[str, Any]) -> None:
    state = row.get("outcome", "refused")
    print(f"[{done}/{total}] {row['name']}: {state}", file=sys.stderr, flush=True)


def table(rows: list[dict[str, Any]]) -> str:
    """Per class: scenes, refused, run, fleet outcomes, contacts, entries, spacing."""
    lines = [
        "| class | scenes | refused | run | ok | collision | entered W_i | stuck | other "
        "| robot-robot contact scenes | spacing < 5 % (shared) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    classes = sorted({r["class"] for r in rows})
    for name in [*classes, "all (no controls)"]:
        group = [
            r
            for r in rows
            if (r["class"] == name if name != "all (no controls)" else not r["control"])
        ]
        run = [r for r in group if "outcome" in r]
        counts = Counter(r["outcome"] for r in run)
        other = len(run) - sum(counts[k] for k in ("ok", "collision", "entered W_i", "stuck"))
        spaced = [r for r in run if r["spacing_error"] is not None]
        formed = sum(1 for r in spaced if r["spacing_error"] < 0.05)
        lines.append(
            f"| {name} | {len(group)} | {len(group) - len(run)} | {len(run)} | {counts['ok']} | "
            f"{counts['collision']} | {counts['entered W_i']} | {counts['stuck']} | {other} | "
            f"{sum(1 for r in run if r['pair_contacts'])} | {formed}/{len(spaced)} |"
        )
    return "\n".join(lines)


def comparison(rows: list[dict[str, Any]]) -> str:
    """The paper's fleet beside the barrier-certificate baseline, on the same scenes."""
    lines = [
        "| law | scenes | ok | collision | entered W_i | stuck | other | robot-robot contact "
        "scenes | contact steps | spacing < 5 % |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for label, pick in (("paper", lambda r: r), ("barrier certificates", lambda r: r["baseline"])):
        picked = [pick(r) for r in rows]
        counts = Counter(p["outcome"] for p in picked)
        other = len(picked) - sum(counts[k] for k in ("ok", "collision", "entered W_i", "stuck"))
        spaced = [p for p in picked if p["spacing_error"] is not None]
        formed = sum(1 for p in spaced if p["spacing_error"] < 0.05)
        lines.append(
            f"| {label} | {len(picked)} | {counts['ok']} | {counts['collision']} | "
            f"{counts['entered W_i']} | {counts['stuck']} | {other} | "
            f"{sum(1 for p in picked if p['pair_contacts'])} | "
            f"{sum(p['contact_steps'] for p in picked)} | {formed}/{len(spaced)} |"
        )
    return "\n".join(lines)


def speed(args: argparse.Namespace) -> int:
    """The fleet's step against bare single-robot steps (module docstring)."""
    import mujoco
    import numpy as np

    from patrolnav_mj.fleets.rollout import run_fleet
    from patrolnav_mj.fleets.validation import validated_fleet
    from patrolnav_mj.mujoco.controller_setup import set_initial_state
    from patrolnav_mj.mujoco.scene import build_scene
    from patrolnav_mj.scenarios.files import parse_scenario
    from tests.fleet_scenes import random_fleet

    count, seconds = args.robots, args.seconds
    fleet = validated_fleet(parse_scenario(random_fleet(count, "circle", seed=count)), source="b")
    single = build_scene(fleet.members[0].problem, visuals=False)
    steps = round(seconds / single.model.opt.timestep)
    run_fleet(fleet, duration=0.1)  # compile and warm up
    bare = []
    for _ in range(args.repeat):
        started = time.perf_counter()
        for member in fleet.members:  # N separate bare loops of the single robot's scene
            data = mujoco.MjData(single.model)
            set_initial_state(single, data, member.problem)
            mujoco.mj_step(single.model, data, nstep=steps)
        bare.append(time.perf_counter() - started)
        started = time.perf_counter()
        run_fleet(fleet, duration=seconds)
        bare.append(-(time.perf_counter() - started))
    bare_s = float(np.median([b for b in bare if b > 0]))
    fleet_s = float(np.median([-b for b in bare if b < 0]))
    print(f"{count} robots, {seconds:g} s simulated, median of {args.repeat} (same run):")
    print(f"  {count} bare single-robot mj_step loops: {bare_s:.3f} s")
    print(f"  one {count}-robot fleet rollout (C step): {fleet_s:.3f} s")
    print(f"  ratio (bare / fleet): {bare_s / fleet_s:.2f} (target >= 0.5)")
    started = time.perf_counter()
    run_fleet(fleet, duration=60.0)
    print(f"  a {count}-robot, 60 s rollout: {time.perf_counter() - started:.2f} s wall")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m bench.fleet", description=__doc__.split("\n\n")[0]
    )
    commands = parser.add_subparsers(dest="command", required=True)
    run = commands.add_parser("family", help="the independent family in MuJoCo")
    run.add_argument("--count", type=int, default=600, help="scenes (default 600)")
    run.add_argument("--seed", type=int, default=0, help="the family's seed (default 0)")
    run.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    run.add_argument("-o", "--output", help="write the rows as JSON here")
    run.add_argument(
        "--baseline",
        type=int,
        default=0,
        help="also run the barrier-certificate baseline on the first N scenes (default 0)",
    )
    cost = commands.add_parser("speed", help="the fleet's step against bare steps")
    cost.add_argument("--robots", type=int, default=20, help="robots (default 20)")
    cost.add_argument("--seconds", type=float, default=10.0, help="simulated s (default 10)")
    cost.add_argument("--repeat", type=int, default=3, help="repeats (default 3)")
    args = parser.parse_args(argv)
    return family(args) if args.command == "family" else speed(args)


if __name__ == "__main__":
    sys.exit(main())
