"""The independent moving-obstacle family's generator (no simulation).

Checks only the generator of tests/families/independent_moving_family.py:
determinism, seeds, TOML, the moving-obstacle format of the round, the class
counts that tests/families/README.md states. Fast: the first 120 scenes of seed 0.
"""

from __future__ import annotations

import collections
import importlib.util
import math
import pathlib
import re
import tomllib

import pytest

HERE = pathlib.Path(__file__).resolve().parent
FAMILY = HERE / "families" / "independent_moving_family.py"

# seed 0: the classes of the first 120 scenes (README: the table for seed 0, count 600)
EXPECTED_120 = {
    "circling": 6,
    "crossing": 13,
    "fast-refuse": 7,
    "from-behind": 11,
    "head-on": 12,
    "negative-control": 5,
    "polyline": 10,
    "rotating": 16,
    "several": 17,
    "squeeze": 9,
    "start-early": 6,
    "start-later": 5,
    "static-control": 3,
}


def _load():
    spec = importlib.util.spec_from_file_location("independent_moving_family", FAMILY)
    mod = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def fam():
    return _load()


@pytest.fixture(scope="module")
def texts(fam):
    return fam.generate(0, 120)


def _desc(text):
    return re.search(r'^description = "(.*)"$', text, re.M).group(1)


def _cls(text):
    return re.match(r"class=(\S+) ", _desc(text)).group(1)


def _facts(text):
    return dict(kv.split("=", 1) for kv in _desc(text).split() if "=" in kv and ":" not in kv)


def test_same_seed_same_bytes(fam, texts):
    again = fam.generate(0, 20)
    assert again == texts[:20]
    assert [t.encode("ascii") for t in again] == [t.encode("ascii") for t in texts[:20]]


def test_scene_depends_only_on_seed_and_index(fam, texts):
    # build(seed, i) alone gives scene i (no state carried between scenes)
    for i in (0, 7, 31):
        t = fam.build(0, i)
        name = f"mov-s0-{i:05d}-"
        match = [x for x in texts if name in x]
        assert t is None or match == [t]


def test_different_seeds_differ(fam, texts):
    other = fam.generate(1, 12)
    assert other != texts[:12]
    assert all(a != b for a, b in zip(other, texts[:12], strict=True))


def test_every_scene_parses_and_follows_the_format(fam, texts):
    names = set()
    for text in texts:
        d = tomllib.loads(text)
        assert d["name"] not in names
        names.add(d["name"])
        assert re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9._-]{0,79}", d["name"])
        assert d["description"].startswith("class=")
        assert set(d) <= {
            "name",
            "description",
            "duration_s",
            "path",
            "start",
            "control",
            "robot",
            "obstacles",
        }
        assert (
            len([k for k in ("expressions", "waypoints", "radius_fourier") if k in d["path"]]) == 1
        )
        assert ("speed" in d["control"]) != ("u_p" in d["control"])
        rate = d["control"].get("control_rate_hz", 500.0)
        assert 50.0 <= rate <= 1000.0
        for o in d.get("obstacles", []):
            assert set(o) <= {"name", "center", "semi_axes", "angle_deg", "space", "w", "motion"}
            m = o.get("motion")
            if m is None:
                assert "center" in o or "w" in o
                continue
            kind = m["kind"]
            assert kind in ("linear", "circle", "polyline", "rotation")
            if kind in ("circle", "polyline"):
                assert "center" not in o and "w" not in o
            else:
                assert "center" in o or "w" in o
            keys = {
                "linear": {"kind", "velocity"},
                "circle": {"kind", "center", "radius", "period_s", "phase_deg"},
                "polyline": {"kind", "waypoints", "speed"},
                "rotation": {"kind", "rate_deg_s"},
            }[kind]
            assert set(m) == keys
            if kind == "circle":
                assert m["period_s"] != 0 and m["radius"] > 0
            if kind == "polyline":
                assert len(m["waypoints"]) >= 2 and m["speed"] > 0
            if kind == "rotation":
                assert m["rate_deg_s"] != 0
            if "w" in o:
                assert kind == "linear"


def test_moving_counts_and_controls(fam, texts):
    for text in texts:
        d = tomllib.loads(text)
        obs = d.get("obstacles", [])
        moving = sum("motion" in o for o in obs)
        f = _facts(text)
        assert int(f["moving"]) == moving
        assert int(f["static"]) == len(obs) - moving
        if _cls(text) in fam.CONTROL_CLASSES:
            assert moving == 0 and obs
        else:
            assert moving >= 1
        if _cls(text) == "negative-control":
            assert d["control"]["avoidance"] is False


def test_speeds_as_the_classes_say(texts):
    for text in texts:
        f = _facts(text)
        frac, vp, cap = float(f["vmax"].rstrip("xvp")), float(f["vp"]), float(f["cap"])
        assert 0 < vp <= cap + 1e-9
        cls = _cls(text)
        if cls == "fast-refuse":
            assert frac * vp > 1.15 * cap  # beyond the robot's top speed
        elif cls == "static-control":
            assert frac == 0
        else:
            assert 0.05 <= frac <= 1.0 + 0.02  # rounding of the written numbers
            assert math.isfinite(frac)


def test_class_counts(fam, texts):
    counts = collections.Counter(_cls(t) for t in texts)
    assert set(counts) == {c for c, _ in fam.CLASSES}
    assert dict(counts) == EXPECTED_120


def test_cli_writes_one_file_per_scene(fam, tmp_path):
    assert fam.main(["--seed", "3", "--count", "5", "-o", str(tmp_path)]) == 0
    files = sorted(tmp_path.glob("*.toml"))
    assert len(files) == 5
    assert [p.read_text(encoding="ascii") for p in files] == sorted(
        fam.generate(3, 5), key=lambda t: t
    )
