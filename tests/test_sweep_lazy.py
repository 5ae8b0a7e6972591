"""Issue 23 item 8 / issue 29 item 2: the expansion is lazy, per chunk, bounded.

Independent computations: the expansion digest recorded from the eager expansion this
replaced (commit 03dfc2e, ``expand(spec).runs`` built every run before the sweep), and
single rollouts of a row's own scenario. Work is counted (runs expanded, placement
attempts), never seconds.
"""

from __future__ import annotations

import hashlib
import json

from patrolnav_mj.cli import main
from patrolnav_mj.sweeps import engine
from patrolnav_mj.sweeps import expand as expansion
from patrolnav_mj.sweeps.expand import PROBE_ATTEMPTS, expand
from patrolnav_mj.sweeps.spec import parse_spec
from patrolnav_mj.sweeps.sweep import run_sweep
from patrolnav_mj.sweeps.table import read_rows
from tests.hardening_helpers import snapshot

SAMPLE = """
name = "lazy"
base = "paper-fig1"
seed = 23
samples = 12
duration_s = 1.0
mode = "kinematic"
chunk_size = 5

[axes]
"control.rule" = ["robust", "paper"]
"start.radius" = { uniform = [3.5, 5.0] }
"start.bearing_deg" = { uniform = [0, 360] }
"control.u_p" = { choice = [0.5, 1.0, -1.0] }

[obstacles]
count = { integers = [0, 6] }
semi_major = { uniform = [0.4, 1.2] }
semi_minor = { uniform = [0.35, 0.6] }
distance = { uniform = [1.6, 3.5] }
angle_deg = { uniform = [0, 180] }
attempts = 2
"""

EAGER_DIGEST = "abc1eff134176115d6a207f5fd789bd17b9c53af3f1b5ebf91d68588ab9d1bac"
"""SHA-256 of ``[[index, scenario_hash, error, sorted(params)], ...]`` of SAMPLE's 24 runs
(9 of them unplaceable) from the eager expansion of commit 03dfc2e. The scenario hash is
of the canonical TOML, so this moves only if the expansion (or the scenario format) does.
Re-pinned once, at 0.4.1, when the canonical TOML began to spell rule (14) alone
``rule = "rule14"`` (``tests/test_renamed_rule.py``; it was ``7cf5e955...``): the per-run
documents were compared with 0.4.0's, and only the scenario hashes of the 12 runs with
``control.rule = "paper"`` differed."""


def _digest(runs) -> str:
    document = [[r.index, r.scenario_hash, r.error, sorted(r.params.items())] for r in runs]
    return hashlib.sha256(json.dumps(document).encode()).hexdigest()


def test_the_lazy_runs_are_the_eager_runs_in_any_order():
    plan = expand(parse_spec(SAMPLE))
    assert plan.total == 24 and plan.chunk_count == 5
    in_order = list(plan.runs)
    assert _digest(in_order) == EAGER_DIGEST
    assert sum(run.scenario is None for run in in_order) == 9  # the error rows too
    # chunk by chunk, last chunk first (as workers might): the same runs
    backwards = [run for chunk in reversed(range(5)) for run in plan.chunk_runs(chunk)]
    assert sorted(backwards, key=lambda r: r.index) == in_order
    assert plan.runs[-1] == in_order[-1] and plan.runs[3:5] == tuple(in_order[3:5])
    # negative control: another seed gives other runs
    other = expand(parse_spec(SAMPLE.replace("seed = 23", "seed = 24")))
    assert _digest(other.runs) != EAGER_DIGEST


def _count_expansions(monkeypatch) -> dict[str, int]:
    counts = {"expanded": 0, "at_first_run": -1}
    original_run, original_one = expansion.Plan.run, engine.run_one

    def counted_run(self, index):
        counts["expanded"] += 1
        return original_run(self, index)

    def first(run, spec):
        if counts["at_first_run"] < 0:
            counts["at_first_run"] = counts["expanded"]
        return original_one(run, spec)

    monkeypatch.setattr(expansion.Plan, "run", counted_run)
    monkeypatch.setattr(engine, "run_one", first)
    return counts


def test_runs_start_before_the_sweep_is_expanded_and_resume_expands_only_the_missing(
    tmp_path, monkeypatch
):
    spec = tmp_path / "spec.toml"
    spec.write_text(SAMPLE.replace("samples = 12", "samples = 30"))  # 60 runs, 12 chunks
    counts = _count_expansions(monkeypatch)
    report = run_sweep(spec, tmp_path / "out", backend="threads", workers=2, progress=False)
    assert report.ran == 60
    # the first run started after at most 2 x 2 runs in flight were expanded (the eager
    # expansion had built all 60); every run was expanded once
    assert 1 <= counts["at_first_run"] <= 4
    assert counts["expanded"] == 60
    rows = read_rows(report.folder).to_pylist()
    # the rows are those of the single, eager-equal runs: one row checked in full
    plan = expand(parse_spec(spec.read_text()))
    row = rows[37]
    assert row["scenario_hash"] == plan.run(37).scenario_hash
    assert row == engine.run_one(plan.run(37), plan.spec)
    # --resume of a complete sweep expands nothing; of one missing chunk, that chunk
    counts["expanded"] = 0
    assert run_sweep(spec, report.folder, resume=True, progress=False).ran == 0
    assert counts["expanded"] == 0
    (report.folder / "part-00007.parquet").unlink()
    resumed = run_sweep(spec, report.folder, resume=True, progress=False)
    assert resumed.ran == 5 and counts["expanded"] == 5
    assert read_rows(report.folder).to_pylist() == rows


def test_obstacles_that_cannot_be_placed_end_within_the_attempt_budget(
    tmp_path, capsys, monkeypatch
):
    """``attempts = 100000``, obstacles 3 m wide centred on the path: nothing ever fits."""
    text = (
        'name = "nofit"\nbase = "paper-fig1"\nsamples = 1000\n'
        "[obstacles]\ncount = 3\nsemi_major = 3.0\ndistance = 1.0\nattempts = 100000\n"
    )
    spec = tmp_path / "spec.toml"
    spec.write_text(text)
    spent = [0]
    original = expansion._Attempts.spend

    def counted(self):
        spent[0] += 1
        original(self)

    monkeypatch.setattr(expansion._Attempts, "spend", counted)
    before = snapshot(tmp_path)
    assert main(["sweep", str(spec), "-o", str(tmp_path / "out"), "-q"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert "cannot be placed" in err and f"{PROBE_ATTEMPTS} placement attempts" in err, err
    assert spent[0] == PROBE_ATTEMPTS + 1  # the budget, and the one attempt that exceeded it
    assert snapshot(tmp_path) == before  # no folder, nothing written
    # negative control: obstacles that fit pass the probe after a few attempts
    spent[0] = 0
    fits = text.replace("semi_major = 3.0\ndistance = 1.0", "semi_major = 0.4\ndistance = 3.0")
    plan = expand(parse_spec(fits))
    expansion.probe_placement(plan)
    assert 3 <= spent[0] < 100


def test_a_spec_whose_runs_all_fail_placement_within_attempts_is_refused(tmp_path, capsys):
    """Each probed run spends its ``attempts`` and fails: refused after PROBE_RUNS runs."""
    spec = tmp_path / "spec.toml"
    spec.write_text(
        'name = "nofit"\nbase = "paper-fig1"\nsamples = 100\n'
        "[obstacles]\ncount = 2\nsemi_major = 3.0\ndistance = 1.0\nattempts = 10\n"
    )
    assert main(["sweep", str(spec), "-o", str(tmp_path / "out"), "-q"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert f"runs 0-{expansion.PROBE_RUNS - 1} each failed" in err and "160 placement" in err
    assert not (tmp_path / "out").exists()
