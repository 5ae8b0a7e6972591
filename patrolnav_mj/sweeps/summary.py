"""What a sweep found: rates with Wilson intervals, the clearance distribution, a plot.

Rates are over the *simulated* runs (the ``invalid`` rows, scenarios the checks
refused, are counted apart): ``success`` (outcome ``ok``), ``collision`` (a MuJoCo
contact; kinematically the point entering a ``W_i``, as the metrics' ``collided``),
``cspace_entry`` (the controlled point entered a ``W_i``: ``entered_obstacle``) and
``stuck``. Each comes with its 95 % Wilson score interval (:func:`wilson`).
``summary.json``, ``summary.md`` and ``summary.png`` are written beside the parts.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from pathlib import Path
from typing import Any

Z95 = 1.959963984540054
"""The two-sided 95 % normal quantile."""

QUANTILES = (0.0, 0.05, 0.25, 0.5, 0.75, 0.95, 1.0)


def wilson(successes: int, trials: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval ``(low, high)`` of a binomial proportion.

    ``p = k/n``, ``centre = (p + z^2/2n) / (1 + z^2/n)``, ``half = z sqrt(p(1-p)/n +
    z^2/4n^2) / (1 + z^2/n)``; ``(0, 1)`` for ``n = 0``.
    """
    if trials <= 0:
        return 0.0, 1.0
    if not 0 <= successes <= trials:
        raise ValueError(f"successes must be in [0, {trials}], got {successes}")
    p = successes / trials
    z2 = z * z
    denominator = 1.0 + z2 / trials
    centre = (p + z2 / (2 * trials)) / denominator
    half = z * math.sqrt(p * (1 - p) / trials + z2 / (4 * trials * trials)) / denominator
    return max(0.0, centre - half), min(1.0, centre + half)


def _rate(count: int, total: int) -> dict[str, Any]:
    low, high = wilson(count, total)
    return {
        "count": count,
        "of": total,
        "rate": count / total if total else None,
        "ci95": [low, high],
    }


def summarize(rows: list[dict[str, Any]], *, throughput: dict[str, Any] | None = None) -> dict:
    """The summary document of a sweep's rows (plain dicts, one per run).

    Returns a JSON-ready dict: ``runs``, ``simulated``, ``invalid``, ``outcomes``
    (name -> count), ``rates`` (success, collision, cspace_entry, stuck: count, of,
    rate and ``ci95``), ``clearance_m`` (quantiles of ``min_clearance_m`` over the
    simulated runs that have one) and ``throughput`` when given.
    """
    outcomes = Counter(str(row["outcome"]) for row in rows)
    simulated = [row for row in rows if row["outcome"] not in ("invalid", "error")]
    total = len(simulated)
    rates = {
        "success": _rate(sum(row["outcome"] == "ok" for row in simulated), total),
        "collision": _rate(sum(bool(row.get("collided")) for row in simulated), total),
        "cspace_entry": _rate(sum(bool(row.get("entered_obstacle")) for row in simulated), total),
        "stuck": _rate(sum(row["outcome"] == "stuck" for row in simulated), total),
    }
    clearances = sorted(
        float(row["min_clearance_m"]) for row in simulated if row.get("min_clearance_m") is not None
    )
    quantiles = {}
    if clearances:
        import numpy as np

        values = np.quantile(np.asarray(clearances), QUANTILES)
        quantiles = {
            f"q{int(q * 100):02d}": float(v) for q, v in zip(QUANTILES, values, strict=True)
        }
    document: dict[str, Any] = {
        "runs": len(rows),
        "simulated": total,
        "invalid": outcomes.get("invalid", 0),
        "errors": outcomes.get("error", 0),
        "outcomes": dict(sorted(outcomes.items())),
        "rates": rates,
        "clearance_m": {"runs": len(clearances), **quantiles},
    }
    if throughput is not None:
        document["throughput"] = throughput
    return document


def markdown(document: dict[str, Any], title: str) -> str:
    """The summary as a Markdown page (also what ``patrolnav sweep`` prints)."""
    lines = [
        f"# Sweep {title}",
        "",
        f"{document['runs']} runs: {document['simulated']} simulated, "
        f"{document['invalid']} refused by the checks (invalid), {document['errors']} errors.",
        "",
        "| rate | count | of | rate | 95 % CI (Wilson) |",
        "|---|---|---|---|---|",
    ]
    for name, rate in document["rates"].items():
        shown = "-" if rate["rate"] is None else f"{rate['rate']:.3f}"
        low, high = rate["ci95"]
        lines.append(
            f"| {name} | {rate['count']} | {rate['of']} | {shown} | [{low:.3f}, {high:.3f}] |"
        )
    lines += ["", "| outcome | runs |", "|---|---|"]
    lines += [f"| {name} | {count} |" for name, count in document["outcomes"].items()]
    clearance = document["clearance_m"]
    if clearance.get("runs"):
        lines += [
            "",
            f"Min clearance (m) over {clearance['runs']} runs: "
            + ", ".join(f"{key} {value:.4g}" for key, value in clearance.items() if key != "runs"),
        ]
    if "throughput" in document:
        rate = document["throughput"]
        lines += [
            "",
            f"This session: {rate['runs']} runs in {rate['wall_s']:.1f} s "
            f"({rate['runs_per_s']:.2f} runs/s, {rate['workers']} {rate['backend']} workers; "
            f"{rate['skipped']} runs resumed from part files).",
        ]
    return "\n".join(lines) + "\n"


def plot(rows: list[dict[str, Any]], document: dict[str, Any], target: Path, title: str) -> Path:
    """``summary.png``: the rates with their intervals, and the clearance histogram."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from patrolnav_mj.support.atomic import atomic_path

    figure, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    names = list(document["rates"])
    rates = [document["rates"][n]["rate"] or 0.0 for n in names]
    intervals = [document["rates"][n]["ci95"] for n in names]
    lows = [max(0.0, r - low) for r, (low, _) in zip(rates, intervals, strict=True)]
    highs = [max(0.0, high - r) for r, (_, high) in zip(rates, intervals, strict=True)]
    left.bar(names, rates, yerr=[lows, highs], capsize=6, color="#4c72b0")
    left.set_ylim(0, 1)
    left.set_ylabel("fraction of simulated runs")
    left.set_title(f"{document['simulated']} runs, 95 % Wilson intervals")
    clearances = [
        float(row["min_clearance_m"])
        for row in rows
        if row["outcome"] not in ("invalid", "error") and row.get("min_clearance_m") is not None
    ]
    if clearances:
        right.hist(clearances, bins=min(40, max(5, len(clearances) // 4)), color="#55a868")
        right.axvline(0.0, color="#c44e52", linewidth=1)
    right.set_xlabel("min clearance (m)")
    right.set_ylabel("runs")
    right.set_title("clearance distribution")
    figure.suptitle(title)
    figure.tight_layout()
    with atomic_path(target) as temporary:
        figure.savefig(temporary, format="png", dpi=100)
    plt.close(figure)
    return target


def write_summary(
    folder: Path, rows: list[dict[str, Any]], title: str, throughput: dict[str, Any] | None
) -> tuple[dict[str, Any], str]:
    """Write ``summary.json``, ``summary.md`` and ``summary.png``; the document and its text."""
    from patrolnav_mj.support.atomic import write_text_atomic

    document = summarize(rows, throughput=throughput)
    text = markdown(document, title)
    write_text_atomic(folder / "summary.json", json.dumps(document, indent=2) + "\n")
    write_text_atomic(folder / "summary.md", text)
    plot(rows, document, folder / "summary.png", title)
    return document, text
