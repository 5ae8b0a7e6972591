"""Moving obstacles (issue 26) on generated families: ``python -m bench moving``.

``python -m bench.moving --help`` lists every option.

Two families, each validated and every accepted scene run in MuJoCo:

* ``ours``: :mod:`patrolnav_mj.scenarios.moving_family` (0-4 moving and 0-6 static
  obstacles, edge speeds up to 0.5 m/s);
* ``independent``: ``tests/families/independent_moving_family.py``, written by a session
  that saw only the docs and the motion format.

Per scene: the paper's law (robust rule, the time-varying barrier), the gvf-cbf baseline
with its ``dh/dt`` term, and the negative control (the paper's law without the
time-derivative term: ``MovingField(feed_forward=False)``) on the first
``--negative`` scenes. Prints one table per family (outcomes as ``bench robot``'s, plus
contact steps and the smallest ``min w``) and writes ``bench-output/moving.json``.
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

from bench.robot_guarantee import OUTCOMES, outcome

ROOT = Path(__file__).resolve().parents[1]
VARIANTS = ("paper", "gvf-cbf", "no-feed-forward")


def _independent(count: int) -> list[dict[str, Any]]:
    spec = importlib.util.spec_from_file_location(
        "independent_moving_family", ROOT / "tests/families/independent_moving_family.py"
    )
    if spec is None or spec.loader is None:
        return []
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return [tomllib.loads(text) for text in module.generate(0, count)]


def _run(job: tuple[str, int, dict[str, Any], tuple[str, ...]]) -> dict[str, Any]:
    import patrolnav_mj as pn
    from controllers.fields.moving_field import MovingField
    from controllers.support.errors import InputError
    from patrolnav_mj.mujoco.rollout import rollout

    family, index, document, variants = job
    row: dict[str, Any] = {"family": family, "index": index, "name": document.get("name")}
    row["class"] = str(document.get("description", "")).split(" ")[0]
    try:
        problem = pn.validate(document)
    except InputError as error:
        row["refused"] = str(error).split(": ", 1)[-1][:200]
        return row
    row["moving"] = sum(1 for m in problem.motions if m.moves)
    for variant in variants:
        try:
            if variant == "gvf-cbf":
                copy = json.loads(json.dumps(document))
                copy.setdefault("control", {})["law"] = "gvf-cbf"
                resolved = pn.validate(copy)
            else:
                resolved = pn.validate(document)
            if variant == "no-feed-forward" and resolved.moving:
                off = MovingField(resolved.field, resolved.motions, feed_forward=False)
                resolved.__dict__["timed_field"] = off
            metrics = rollout(resolved).metrics
        except InputError as error:
            row[variant] = "refused: " + str(error).split(": ", 1)[-1][:160]
            continue
        row[variant] = outcome(metrics)
        row[variant + "_contacts"] = metrics.contact_steps
        row[variant + "_min_w"] = metrics.min_w
    return row


def measure(
    count: int, *, family: str = "both", negative: int = 150, workers: int = 2, gvf: int = 10**9
) -> tuple[list[dict[str, Any]], str]:
    """Run the families: ``(rows, the tables as text)``."""
    from patrolnav_mj.scenarios.moving_family import moving_family

    jobs: list[tuple[str, int, dict[str, Any], tuple[str, ...]]] = []

    def variants(index: int) -> tuple[str, ...]:
        chosen = ["paper"]
        if index < gvf:
            chosen.append("gvf-cbf")
        if index < negative:
            chosen.append("no-feed-forward")
        return tuple(chosen)

    if family in ("ours", "both"):
        jobs += [("ours", i, d, variants(i)) for i, d in enumerate(moving_family(count))]
    if family in ("independent", "both"):
        jobs += [("independent", i, d, variants(i)) for i, d in enumerate(_independent(count))]
    rows: list[dict[str, Any]] = []
    with multiprocessing.get_context("forkserver").Pool(workers) as pool:
        for row in pool.imap_unordered(_run, jobs, chunksize=2):
            rows.append(row)
            if len(rows) % 50 == 0:
                print(f"{len(rows)}/{len(jobs)} scenes", file=sys.stderr, flush=True)
    rows.sort(key=lambda r: (r["family"], r["index"]))
    return rows, tables(rows)


def tables(rows: list[dict[str, Any]]) -> str:
    """One table per family: each variant's outcomes, contact steps and smallest min w."""
    lines: list[str] = []
    for family in sorted({r["family"] for r in rows}):
        subset = [r for r in rows if r["family"] == family]
        accepted = [r for r in subset if "refused" not in r]
        moving = sum(1 for r in accepted if r.get("moving"))
        lines.append(
            f"{family}: {len(subset)} generated, {len(accepted)} accepted by validate "
            f"({moving} with a moving obstacle)"
        )
        lines.append(
            "| variant | run | " + " | ".join(OUTCOMES) + " | scenes with contact | min w |"
        )
        lines.append("|---" * (len(OUTCOMES) + 4) + "|")
        for variant in VARIANTS:
            ran = [r for r in accepted if variant in r and not str(r[variant]).startswith("ref")]
            if not ran:
                continue
            counts = Counter(r[variant] for r in ran)
            touched = sum(1 for r in ran if r.get(variant + "_contacts"))
            values = [r[variant + "_min_w"] for r in ran if r.get(variant + "_min_w") is not None]
            smallest = f"{min(values):.4g}" if values else "-"
            lines.append(
                f"| {variant} | {len(ran)} | "
                + " | ".join(str(counts.get(o, 0)) for o in OUTCOMES)
                + f" | {touched} | {smallest} |"
            )
        refusals = Counter(
            r["refused"].split(" (")[0].split(":")[0][:60] for r in subset if "refused" in r
        )
        lines += [f"  refused {number}: {reason}" for reason, number in refusals.most_common(6)]
        for variant in VARIANTS:
            when_run = Counter(
                str(r[variant])[9:70] for r in accepted if str(r.get(variant, "")).startswith("ref")
            )
            lines += [
                f"  {variant} refused when run {n}: {why}" for why, n in when_run.most_common(3)
            ]
        lines.append("")
    return "\n".join(lines)


def run(quick: bool) -> str:
    """``python -m bench moving``: 500 scenes of each family (quick: 1 of ours)."""
    if quick:
        rows, text = measure(1, family="ours", negative=1, workers=1)
    else:
        rows, text = measure(500)
        output = Path("bench-output/moving.json")
        output.parent.mkdir(parents=True, exist_ok=True)
        output.write_text(json.dumps(rows, indent=1, default=str))
    return "moving obstacles (MuJoCo)\n" + text


def main(argv: list[str] | None = None) -> int:
    """Run the families with every option and print the tables."""
    parser = argparse.ArgumentParser(prog="python -m bench.moving", description=__doc__)
    parser.add_argument("--count", type=int, default=500, help="scenes generated per family")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--family", choices=("ours", "independent", "both"), default="both")
    parser.add_argument("--negative", type=int, default=150, help="scenes with the control")
    parser.add_argument("--gvf", type=int, default=10**9, help="scenes with gvf-cbf beside")
    parser.add_argument("-o", "--output", default="bench-output/moving.json")
    args = parser.parse_args(argv)
    rows, text = measure(
        args.count,
        family=args.family,
        negative=args.negative,
        workers=args.workers,
        gvf=args.gvf,
    )
    print(text)
    output = Path(args.output)
    output.parent.mkdir(parents=True, exist_ok=True)
    output.write_text(json.dumps(rows, indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())


SPEED_SCENE: dict[str, Any] = {
    "name": "bench-four-moving",
    "duration_s": 20.0,
    "path": {"expressions": ["x^2 + y^2 - 4"]},
    "start": {"x": 2.6, "y": 0.0},
    "control": {"speed": 1.0, "safety_buffer": 0.08},
    "robot": {"offset": 0.15},  # inequality 5: sideways 1.04 m/s, twice the edge speeds
    "obstacles": [
        {
            "name": "M1",
            "semi_axes": [0.3, 0.2],
            "space": "physical",
            "motion": {
                "kind": "circle",
                "center": [0.0, 0.0],
                "radius": 2.0,
                "period_s": -25.13,
                "phase_deg": 150.0,
            },
        },
        {
            "name": "M2",
            "center": [0.0, -4.0],
            "semi_axes": [0.25, 0.25],
            "space": "physical",
            "motion": {"kind": "linear", "velocity": [0.0, 0.4]},
        },
        {
            "name": "M3",
            "semi_axes": [0.3, 0.2],
            "space": "physical",
            "motion": {
                "kind": "polyline",
                "waypoints": [[-3.0, 0.0], [-1.0, 0.0], [-1.0, -1.0]],
                "speed": 0.4,
            },
        },
        {
            "name": "M4",
            "center": [0.0, 2.9],
            "semi_axes": [0.9, 0.12],
            "space": "physical",
            "motion": {"kind": "rotation", "rate_deg_s": 20.0},
        },
        {"name": "S1", "center": [3.3, 1.5], "semi_axes": [0.3, 0.3], "space": "physical"},
    ],
}
"""Four moving obstacles (a circle, a line, a polyline, a spinning plank) and a static one."""


def run_speed(quick: bool) -> str:
    """``python -m bench moving-speed``: the closed loop among 4 moving obstacles / bare mj_step.

    The bare loop steps the same compiled model with constant wheel commands; the closed
    loop is :func:`~patrolnav_mj.mujoco.rollout.rollout` twice: the C loop (the default:
    the compiled moving chain inside ``mj_step``, the C step moving the mocap bodies) and
    the Python reference (``loop="python"``: the Python controller in the step-by-step
    loop, the mocap bodies moved from Python), which give the same run bit for bit.
    Interleaved repetitions, medians. Measured on 2 shared cores (20 s runs, the scene with
    the robot offset 0.15 m that inequality 5 needs): the C loop 0.61-0.87 of the bare loop
    over six runs of this bench (median 0.70; the machine's load moves the bare loop from
    9.5 to 17.7 us/step), the Python loop 0.02-0.03 in the same runs; before the C twin
    (main at 84e5545, the same scene) the moving rollout was the Python loop alone, 0.02.
    """
    import statistics
    import time

    import mujoco

    from bench.timing import table
    from patrolnav_mj.mujoco.controller_setup import set_initial_state
    from patrolnav_mj.mujoco.rollout import rollout
    from patrolnav_mj.mujoco.scene import build_scene
    from patrolnav_mj.scenarios.files import scenario_from_document
    from patrolnav_mj.scenarios.validation import validated_problem

    problem = validated_problem(scenario_from_document(SPEED_SCENE))
    scene = build_scene(problem)
    model = scene.model
    duration = 1.0 if quick else 20.0
    steps = round(duration / model.opt.timestep)
    data = mujoco.MjData(model)

    def bare() -> float:
        set_initial_state(scene, data, problem)
        data.ctrl[:] = 20.0
        begin = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(model, data)
        return (time.perf_counter() - begin) / steps

    def closed(loop: str) -> float:
        begin = time.perf_counter()
        result = rollout(problem, duration=duration, scene=scene, loop=loop)
        if (loop == "auto") != result.native:
            raise RuntimeError(f"the {loop!r} loop ran the wrong controller")
        return (time.perf_counter() - begin) / steps

    bare_s: list[float] = []
    c_s: list[float] = []
    python_s: list[float] = []
    for _ in range(1 if quick else 5):
        bare_s.append(bare())
        c_s.append(closed("auto"))
        python_s.append(closed("python"))
    b = statistics.median(bare_s)
    rows = [("bare mj_step loop (constant controls)", f"{1 / b:,.0f}", f"{b * 1e6:.1f}", "1.00")]
    for label, samples in (
        ("closed loop among 4 moving obstacles, C (default)", c_s),
        ("closed loop among 4 moving obstacles, Python controller and loop", python_s),
    ):
        c = statistics.median(samples)
        rows.append((label, f"{1 / c:,.0f}", f"{c * 1e6:.1f}", f"{b / c:.2f}"))
    return "MuJoCo rollout among moving obstacles (steps/s; ratio to the bare loop)\n" + table(
        rows, ("loop", "steps/s", "us/step", "ratio")
    )
