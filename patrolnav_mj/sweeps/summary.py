"""What a sweep found: rates with Wilson intervals, the clearance distribution, a plot.

Rates are over the *simulated* runs (the ``invalid`` rows, scenarios the checks
refused, are counted apart): ``success`` (outcome ``ok``), ``collision`` (a MuJoCo
contact; kinematically the point entering a ``W_i``, as the metrics' ``collided``),
``cspace_entry`` (the controlled point entered a ``W_i``: ``entered_obstacle``) and
``stuck``. Each comes with its 95 % Wilson score interval (:func:`wilson`), overall and
per value of each grid axis and each choice (e.g. the robust and the paper rule side by
side). MuJoCo measures the clearance up to 1 m: the runs at that cap are counted and
drawn apart, not as a spike of the histogram.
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

CLEARANCE_CAP_M = 1.0
"""MuJoCo's clearance is measured up to this distance (m): ``mj_geomDistance`` with
``distmax`` = :data:`patrolnav_mj.mujoco.contacts.CLEARANCE_RANGE` (the same value,
tested); a run never closer to an obstacle reports exactly this. Kinematic runs are not
capped."""

MAX_BREAKDOWN_VALUES = 12
"""An axis is broken down only with at most this many distinct values."""

RATES = ("success", "collision", "cspace_entry", "stuck")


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


def _rates(simulated: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    total = len(simulated)
    return {
        "success": _rate(sum(row["outcome"] == "ok" for row in simulated), total),
        "collision": _rate(sum(bool(row.get("collided")) for row in simulated), total),
        "cspace_entry": _rate(sum(bool(row.get("entered_obstacle")) for row in simulated), total),
        "stuck": _rate(sum(row["outcome"] == "stuck" for row in simulated), total),
    }


def _simulated(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [row for row in rows if row["outcome"] not in ("invalid", "error")]


def _capped(row: dict[str, Any]) -> bool:
    """Whether a row's clearance is MuJoCo's cap (at least 1 m, not measured beyond)."""
    value = row.get("min_clearance_m")
    return row.get("mode") == "mujoco" and value is not None and value >= CLEARANCE_CAP_M


def summarize(
    rows: list[dict[str, Any]],
    *,
    throughput: dict[str, Any] | None = None,
    axes: tuple[str, ...] = (),
) -> dict:
    """The summary document of a sweep's rows (plain dicts, one per run).

    Returns a JSON-ready dict: ``runs``, ``simulated``, ``invalid``, ``outcomes``
    (name -> count), ``rates`` (success, collision, cspace_entry, stuck: count, of,
    rate and ``ci95``), ``clearance_m`` (quantiles of ``min_clearance_m`` over the
    simulated runs that have one, and ``at_cap``: the MuJoCo runs at the 1 m cap, whose
    true clearance is at least that), ``by_axis`` (for each key of ``axes`` with at most
    :data:`MAX_BREAKDOWN_VALUES` values: per value, the runs, the rates and the median
    clearance) and ``throughput`` when given.
    """
    outcomes = Counter(str(row["outcome"]) for row in rows)
    simulated = _simulated(rows)
    total = len(simulated)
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
        "rates": _rates(simulated),
        "clearance_m": {
            "runs": len(clearances),
            "cap_m": CLEARANCE_CAP_M,
            "at_cap": sum(_capped(row) for row in simulated),
            **quantiles,
        },
        "by_axis": breakdown(rows, axes),
    }
    if throughput is not None:
        document["throughput"] = throughput
    return document


def breakdown(rows: list[dict[str, Any]], axes: tuple[str, ...]) -> dict[str, list[dict]]:
    """Per axis key (``param.<key>`` of the rows), per value: runs, rates, median clearance.

    Axes with one value, or more than :data:`MAX_BREAKDOWN_VALUES`, are left out. Numbers
    are sorted; other values keep their first appearance's order (the grid's order).
    """
    import numpy as np

    result: dict[str, list[dict[str, Any]]] = {}
    simulated = _simulated(rows)
    for key in axes:
        column = f"param.{key}"
        values = list(dict.fromkeys(row.get(column) for row in rows))
        if not 2 <= len(values) <= MAX_BREAKDOWN_VALUES:
            continue
        if all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
            values.sort()
        entries = []
        for value in values:
            group = [row for row in simulated if row.get(column) == value]
            clearance = [
                float(row["min_clearance_m"])
                for row in group
                if row.get("min_clearance_m") is not None
            ]
            entries.append(
                {
                    "value": value,
                    "runs": sum(row.get(column) == value for row in rows),
                    "simulated": len(group),
                    "rates": _rates(group),
                    "median_clearance_m": float(np.median(clearance)) if clearance else None,
                    "at_cap": sum(_capped(row) for row in group),
                }
            )
        result[key] = entries
    return result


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
        quantiles = {k: v for k, v in clearance.items() if k.startswith("q")}
        lines += [
            "",
            f"Min clearance (m) over {clearance['runs']} runs: "
            + ", ".join(f"{key} {value:.4g}" for key, value in quantiles.items()),
        ]
        if clearance.get("at_cap"):
            lines.append(
                f"MuJoCo measures the clearance up to {clearance['cap_m']:g} m: "
                f"{clearance['at_cap']} runs never came closer and count as "
                f"{clearance['cap_m']:g} m (a quantile of {clearance['cap_m']:g} means "
                f"'at least {clearance['cap_m']:g} m')."
            )
    for key, entries in document.get("by_axis", {}).items():
        lines += [
            "",
            f"By {key}:",
            "",
            f"| {key} | runs | success | collision | C-space entry | stuck "
            "| median clearance (m) |",
            "|---|---|---|---|---|---|---|",
        ]
        for entry in entries:
            cells = [_cell(entry["rates"][name]) for name in RATES]
            median = entry["median_clearance_m"]
            capped = f" ({entry['at_cap']} at the cap)" if entry["at_cap"] else ""
            lines.append(
                f"| {entry['value']} | {entry['simulated']} | {' | '.join(cells)} | "
                + ("-" if median is None else f"{median:.3g}{capped}")
                + " |"
            )
    if "throughput" in document:
        rate = document["throughput"]
        lines += [
            "",
            f"This session: {rate['runs']} runs in {rate['wall_s']:.1f} s "
            f"({rate['runs_per_s']:.2f} runs/s, {rate['workers']} {rate['backend']} workers; "
            f"{rate['skipped']} runs resumed from part files).",
        ]
    return "\n".join(lines) + "\n"


def _cell(rate: dict[str, Any]) -> str:
    """``0.750 [0.41, 0.93]`` (the rate and its Wilson interval), ``-`` without runs."""
    if rate["rate"] is None:
        return "-"
    low, high = rate["ci95"]
    return f"{rate['rate']:.3f} [{low:.2f}, {high:.2f}]"


def plot(rows: list[dict[str, Any]], document: dict[str, Any], target: Path, title: str) -> Path:
    """``summary.png``: the rates with their intervals, and the clearance histogram."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from patrolnav_mj.support.atomic import atomic_path

    by_axis = document.get("by_axis", {})
    panels = 3 if by_axis else 2
    figure, axes = plt.subplots(1, panels, figsize=(5 * panels, 4))
    left, right = axes[0], axes[1]
    names = list(document["rates"])
    rates = [document["rates"][n]["rate"] or 0.0 for n in names]
    intervals = [document["rates"][n]["ci95"] for n in names]
    lows = [max(0.0, r - low) for r, (low, _) in zip(rates, intervals, strict=True)]
    highs = [max(0.0, high - r) for r, (_, high) in zip(rates, intervals, strict=True)]
    left.bar(names, rates, yerr=[lows, highs], capsize=6, color="#4c72b0")
    left.set_ylim(0, 1)
    left.set_ylabel("fraction of simulated runs")
    left.set_title(f"{document['simulated']} runs, 95 % Wilson intervals")
    simulated = [row for row in _simulated(rows) if row.get("min_clearance_m") is not None]
    measured = [float(row["min_clearance_m"]) for row in simulated if not _capped(row)]
    capped = sum(_capped(row) for row in simulated)
    if measured:
        right.hist(measured, bins=min(40, max(5, len(measured) // 4)), color="#55a868")
        right.axvline(0.0, color="#c44e52", linewidth=1)
    if capped:  # not a spike of the histogram: a bar of its own, labelled
        width = 0.05 * CLEARANCE_CAP_M
        right.bar(
            CLEARANCE_CAP_M + width,
            capped,
            width=width,
            color="#cccccc",
            edgecolor="#555555",
            hatch="//",
            label=f">= {CLEARANCE_CAP_M:g} m (not measured beyond): {capped}",
        )
        right.legend(loc="upper left", fontsize=8)
    right.set_xlabel("min clearance (m)")
    right.set_ylabel("runs")
    right.set_title("clearance distribution")
    if by_axis:
        _breakdown_panel(axes[2], *next(iter(by_axis.items())))
    figure.suptitle(title)
    figure.tight_layout()
    with atomic_path(target) as temporary:
        figure.savefig(temporary, format="png", dpi=100)
    plt.close(figure)
    return target


def _breakdown_panel(panel: Any, key: str, entries: list[dict[str, Any]]) -> None:
    """Success and collision rates per value of ``key``, side by side, with intervals."""
    import numpy as np

    positions = np.arange(len(entries))
    for shift, (name, color) in zip(
        (-0.2, 0.2), (("success", "#4c72b0"), ("collision", "#c44e52")), strict=True
    ):
        rates = [entry["rates"][name]["rate"] or 0.0 for entry in entries]
        intervals = [entry["rates"][name]["ci95"] for entry in entries]
        errors = [
            [max(0.0, r - low) for r, (low, _) in zip(rates, intervals, strict=True)],
            [max(0.0, high - r) for r, (_, high) in zip(rates, intervals, strict=True)],
        ]
        panel.bar(positions + shift, rates, 0.4, yerr=errors, capsize=4, color=color, label=name)
    panel.set_xticks(positions, [str(entry["value"]) for entry in entries])
    panel.set_ylim(0, 1)
    panel.set_xlabel(key)
    panel.set_title(f"by {key} (95 % Wilson intervals)")
    panel.legend(fontsize=8)


def write_summary(
    folder: Path,
    rows: list[dict[str, Any]],
    title: str,
    throughput: dict[str, Any] | None,
    axes: tuple[str, ...] = (),
) -> tuple[dict[str, Any], str]:
    """Write ``summary.json``, ``summary.md`` and ``summary.png``; the document and its text.

    ``axes``: the parameter keys to break the rates down by (:func:`breakdown`).
    """
    from patrolnav_mj.support.atomic import write_text_atomic

    document = summarize(rows, throughput=throughput, axes=axes)
    text = markdown(document, title)
    write_text_atomic(folder / "summary.json", json.dumps(document, indent=2) + "\n")
    write_text_atomic(folder / "summary.md", text)
    plot(rows, document, folder / "summary.png", title)
    return document, text
