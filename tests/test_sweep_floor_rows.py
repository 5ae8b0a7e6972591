"""Sweep rows pinned bit for bit: the per-step work of the C step may get cheaper, not different.

The digests were captured at commit ``2425256`` (before issue #29's per-step work
changed): the SHA-256 of each row's JSON (:func:`patrolnav_mj.sweeps.engine.row_json`)
without its ``version`` column (a version bump alone must not break the pin; a change
of results must). Two small families: ``CONTACTS`` (paper-fig4's seven obstacles plus
0-2 generated ones, avoidance on and off: collisions with contact pairs, stuck runs,
``invalid`` rows, clearances from -8 mm up) and ``FAR`` (1-4 generated obstacles on the
unit circle up to 4.5 m out: clearances between 0.3 m and the 1 m cap).

A sample of rows is also checked against ``patrolnav run --json`` of the row's own
scenario file (the single run's outcome and metrics).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json

import pytest

from patrolnav_mj.sweeps.engine import row_json, run_chunk
from patrolnav_mj.sweeps.expand import expand
from patrolnav_mj.sweeps.spec import parse_spec

CONTACTS = """
name = "pin"
base = "paper-fig4"
seed = 29
samples = 4
duration_s = 5.0
chunk_size = 4

[axes]
"control.avoidance" = [true, false]
"control.rule" = ["robust", "paper"]
"start.radius" = { uniform = [4.0, 5.5] }
"start.bearing_deg" = { uniform = [-40, 40] }
"start.theta_deg" = { uniform = [150, 210] }

[obstacles]
count = { integers = [0, 2] }
semi_major = { uniform = [0.4, 0.8] }
semi_minor = { uniform = [0.35, 0.6] }
distance = { uniform = [1.6, 2.6] }
angle_deg = { uniform = [0, 180] }
keep_base = true
path_clearance = 0.05
"""

FAR = """
name = "pin"
base = "paper-fig1"
seed = 29
samples = 6
duration_s = 6.0
chunk_size = 4

[axes]
"control.avoidance" = [true, false]
"start.radius" = { uniform = [1.6, 2.4] }
"start.bearing_deg" = { uniform = [0, 360] }
"control.rule" = { choice = ["robust", "paper"] }

[obstacles]
count = { integers = [1, 4] }
semi_major = { uniform = [0.4, 0.8] }
semi_minor = { uniform = [0.35, 0.6] }
distance = { uniform = [1.6, 4.5] }
angle_deg = { uniform = [0, 180] }
path_clearance = 0.05
"""

DIGESTS: dict[str, list[str]] = {
    "contacts": [
        "da67815711b59259a360f9a50e4020622b212e25708b1b4f7b9faef9eb254437",
        "c39142758de551a7bc9fd55823898f2d8d9f89bfd37359bb342fefc57d576b35",
        "ab2014dba328f290f9f2d7ab7e508a2569a92155087184bb42e83f81c013c770",
        "526e3b9b4b53fcef22482b3303bed7f2425320404829d47a394988b6290cfdc3",
        "b3df063faca3929ed3518a4c45752d1709b5b90dd40f347c6db418e91939588b",
        "a7340c7ba7cb7f1e914aa1e9b9cfa3029e8c04865b43b942dcb0f224a7f3816d",
        "4d88f41439dd1b7fcc29a490fc7bbbb7dce3d7bdab1100798d46da618bd08676",
        "8a3a5d83acc16bb4f56b021a12e95eded5343cc2014f6d4a292b5f2201769775",
        "1bd63027fe62b029b9a5a845ad48adca0540c18264f3947066a9f96ab8692da7",
        "6f6d9abff8eb2f51f735171d247d41e91398e3909364e02ebea3c33a4a805705",
        "cfee1d2d4d0c3ce0bd4951e746b2bbb03620692526766a9da7ff219e16f496e5",
        "b399d9c51d43d33d29b637c7fd97ab3b81709f026e34121cfbae005611900536",
        "f5fb5d85c811ac43950e65b211eb7eda71cc968b6e57f0e2f1231b4177b8965e",
        "8e3371bda49479c2edf79b812ab9c5c9ba792b6688297905419b359d39eba101",
        "581e3e7ded48d614c813851c732799070e80bc0f00ef409515943dc822bf109f",
        "fd5df3cc63b16ebc7e1f3972653e5716905f2fb3ed57300a77906c100ba27a3c",
    ],
    "far": [
        "6bf1a4264a0b8feee2d7617f49ff3ebff0a66039ca35c4873d5f12c494855bf9",
        "e17c24699cb3e734445b685aaf9dc50e67d672198a3fb81083639b41089ccd90",
        "294580a58d9894d91c4d3903625f14e7e5d7bb8ff4a53ee0f013c2d9ea505bf7",
        "06f8308ac4ae98f48abb74ba4d0f0826ce23e02a59dfc15209836d88cfc67722",
        "d48ff42910085dd156174330b89bbf236e2faeab562a564a91f86819f72a7425",
        "07c4701e673463c314ba7ebcc314e53d7d2b705baf70d5beeae8611085b2f327",
        "ce8ab115a7be59133f7f551f9bdc49466de6ec1b3cef43a9351fad153a9b52cf",
        "2b9e8560830c7cec3fbe432a79aeadbeb300e3fba2c6f598f671b3b385418862",
        "32df0e82a7ba9222138b655f6bdf57deb8758f0fc29ac0bfd39d3e9377e12d06",
        "fc99d6e16284de89233d54ce63ade134d8a32567c127d46e2d121e0a04fbff3e",
        "5b38b74db0cea73e094eadc73b128080d5f7888ff4381ad4d4121404805bb4f9",
        "cec99b4fc798c3e05d7ebbe847de0cc1fd5a7f8d69ca20bc84641f6644bfd062",
    ],
}
"""Per family, the rows' digests in run order (captured at ``2425256``).

Changed on purpose once, in 0.4.1, for runs 1-3 of ``contacts`` only: the braking
governor refines its scale by bisection (``REFINE_STEPS``, ``tests/test_governor_refinement.py``)
where it used to halve, which moves those three robots near an obstacle (same outcomes:
runs 1 and 3 "path not reached" in their 6 s, no contact; run 1's clearance 0.604 ->
0.591 m, run 3's min w 0.677 -> 0.683). The other 25 rows are unchanged."""

FAMILIES = {"contacts": CONTACTS, "far": FAR}


def sweep_rows(text: str) -> list[dict]:
    """Every row of the family ``text``, in run order (the sweep engine's own task)."""
    plan = expand(parse_spec(text))
    rows: list[dict] = []
    for chunk in range(plan.chunk_count):
        rows += run_chunk(plan, chunk)
    return rows


def row_digest(row: dict) -> str:
    """SHA-256 of the row's JSON without its ``version``, rule (14) alone spelled as pinned.

    Before 0.4.1 the rows said ``"rule": "paper"`` and ``rule = "paper"`` in their TOML
    (now ``"rule14"``, ``tests/test_renamed_rule.py``): the digest is taken with those
    two spelled as then, so nothing else in a row may move.
    """
    kept = {key: value for key, value in row.items() if key != "version"}
    if kept.get("rule") == "rule14":
        kept["rule"] = "paper"
    if isinstance(kept.get("scenario_toml"), str):
        kept["scenario_hash"] = _pinned_hash(kept["scenario_toml"], kept["scenario_hash"])
        kept["scenario_toml"] = kept["scenario_toml"].replace('rule = "rule14"', 'rule = "paper"')
    return hashlib.sha256(row_json(kept).encode()).hexdigest()


def _pinned_hash(scenario_toml: str, scenario_hash: str) -> str:
    """``scenario_hash`` recomputed with ``rule = "paper"`` (checked to be the row's own first)."""
    from patrolnav_mj.scenarios.files import dump_scenario, parse_scenario

    scenario = parse_scenario(scenario_toml)
    anonymous = dump_scenario(dataclasses.replace(scenario, name="run", description=""))
    for variant in ("mujoco", "kinematic/integrator", "kinematic/unicycle"):
        text = f"# mode {variant}\n" + anonymous
        if hashlib.sha256(text.encode()).hexdigest() == scenario_hash:
            text = text.replace('rule = "rule14"', 'rule = "paper"')
            return hashlib.sha256(text.encode()).hexdigest()
    raise AssertionError("the row's scenario_hash is not its TOML's")


@pytest.fixture(scope="module")
def rows() -> dict[str, list[dict]]:
    return {name: sweep_rows(text) for name, text in FAMILIES.items()}


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_sweep_rows_are_bit_identical_to_the_pinned_ones(rows, family):
    found = [row_digest(row) for row in rows[family]]
    assert found == DIGESTS[family]


def test_the_pinned_families_cover_contacts_stuck_invalid_and_the_cap(rows):
    contacts = rows["contacts"]
    outcomes = {row["outcome"] for row in contacts}
    assert {"collision", "invalid", "ok"} <= outcomes
    assert any(row.get("status") == "stuck" for row in contacts)
    assert any((row.get("contact_steps") or 0) > 0 for row in contacts)
    clearances = [row["min_clearance_m"] for row in rows["far"]]
    assert 1.0 in clearances and min(clearances) < 0.5


def test_a_changed_row_changes_its_digest(rows):
    """Negative control: one clearance moved by one unit in the last digit is caught."""
    row = dict(rows["far"][0])
    row["min_clearance_m"] = float(row["min_clearance_m"]) + 1e-12
    assert row_digest(row) != DIGESTS["far"][0]


@pytest.mark.parametrize(("family", "index"), [("contacts", 8), ("contacts", 12), ("far", 7)])
def test_sampled_rows_are_single_patrolnav_runs(rows, family, index, tmp_path, capsys):
    from patrolnav_mj.cli import main

    row = rows[family][index]
    scenario = tmp_path / f"{row['scenario']}.toml"
    scenario.write_text(row["scenario_toml"])
    metrics = tmp_path / "metrics.json"
    assert main(["run", str(scenario), "--json", str(metrics), "-q", "--exit-zero"]) == 0
    expected = json.loads(metrics.read_text())
    for key, value in expected.items():
        if key != "scenario":
            assert row[key] == value, key
    capsys.readouterr()
