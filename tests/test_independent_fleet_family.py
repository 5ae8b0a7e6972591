"""The independent fleet family's generator (no simulation).

Checks only the generator of tests/families/independent_fleet_family.py:
determinism, seeds, TOML, the fleet format of docs/fleet.md (each [[robots]]
has x and y, no [start], `[control] speed` whenever two or more robots share
[path], starts at least rho_jk + safety_buffer apart), the geometry it promises
(starts outside every obstacle's buffer, every robot's path clear of the
obstacles and inside their kept set h <= 1, the loop long enough for its
robots), re-derived from the written TOML, and the class counts that
tests/families/README.md states. Fast: the first 80 scenes of seed 0.
"""

from __future__ import annotations

import ast
import collections
import importlib.util
import math
import pathlib
import re
import tomllib

import numpy as np
import pytest

HERE = pathlib.Path(__file__).resolve().parent
FAMILY = HERE / "families" / "independent_fleet_family.py"
COUNT = 80

# seed 0: the classes of the first 80 scenes (README: the table for seed 0, count 600)
EXPECTED_80 = {
    "cluster": 6,
    "converge": 4,
    "crossers": 8,
    "crowded": 7,
    "edge-start": 6,
    "fast": 3,
    "fleet-gains": 3,
    "head-on": 12,
    "low-rate": 2,
    "mixed-sizes": 8,
    "near-obstacles": 8,
    "negative-control": 3,
    "refuse": 4,
    "uniform": 6,
}

TOP = {"name", "description", "duration_s", "path", "control", "fleet", "robot", "robots"}
TOP |= {"obstacles", "start"}
ROBOT_KEYS = {"x", "y", "theta_deg", "name", "path", "robot"}
SIZES = {
    "wheel_radius": (0.01, 0.5),
    "track_width": (0.05, 2.0),
    "footprint_radius": (0.05, 2.5),
    "offset": (0.01, 1.0),
    "max_wheel_speed": (1.0, 1000.0),
    "margin": (0.0, 1.0),
}
DEFAULT = {
    "wheel_radius": 0.04,
    "track_width": 0.2,
    "footprint_radius": 0.12,
    "offset": 0.06,
    "max_wheel_speed": 50.0,
    "margin": 0.02,
}
FORMS = ("expressions", "waypoints", "radius_fourier")


def _load():
    spec = importlib.util.spec_from_file_location("independent_fleet_family", FAMILY)
    mod = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def fam():
    return _load()


@pytest.fixture(scope="module")
def texts(fam):
    return fam.generate(0, COUNT)


def _desc(text):
    return re.search(r'^description = "(.*)"$', text, re.M).group(1)


def _cls(text):
    return re.match(r"class=(\S+) ", _desc(text)).group(1)


def _facts(text):
    return dict(kv.split("=", 1) for kv in _desc(text).split() if "=" in kv)


def _refusal(text):
    f = _facts(text)
    return f.get("refuse", "").split(":")[0] or None


# --- the geometry, re-derived from the TOML ---------------------------------
def _poly(expr):
    """A numpy function of the path polynomial (a safe walk of its syntax tree)."""
    tree = ast.parse(expr.replace("^", "**"), mode="eval")

    def ev(n, x, y):
        if isinstance(n, ast.Expression):
            return ev(n.body, x, y)
        if isinstance(n, ast.Constant):
            return float(n.value)
        if isinstance(n, ast.Name):
            return {"x": x, "y": y}[n.id]
        if isinstance(n, ast.UnaryOp) and isinstance(n.op, ast.USub):
            return -ev(n.operand, x, y)
        if isinstance(n, ast.BinOp):
            a, b = ev(n.left, x, y), ev(n.right, x, y)
            ops = {ast.Add: np.add, ast.Sub: np.subtract, ast.Mult: np.multiply}
            ops |= {ast.Div: np.divide, ast.Pow: np.power}
            return ops[type(n.op)](a, b)
        raise AssertionError(f"unexpected syntax in {expr!r}")

    return lambda pts: ev(tree, pts[:, 0], pts[:, 1])


def _samples(fam, path):
    """(samples of the closed curve, centre of its radial map)."""
    th = np.linspace(0, 2 * np.pi, 1024, endpoint=False)
    u = np.stack([np.cos(th), np.sin(th)], axis=1)
    if "expressions" in path:
        (expr,) = path["expressions"]
        p = _poly(expr)
        c = np.zeros(2)
        m = re.search(r"\(x ([+-]) ([\d.]+)\)", expr)
        if m:
            c[0] = float(m.group(2)) * (1 if m.group(1) == "-" else -1)
        m = re.search(r"\(y ([+-]) ([\d.]+)\)", expr)
        if m:
            c[1] = float(m.group(2)) * (1 if m.group(1) == "-" else -1)
        sign = -np.sign(p(c[None, :])[0])  # p or -p: negative inside (a negated path)
        r = fam.radial_root(lambda q: sign * p(q), c, th, 200.0)
        return c + r[:, None] * u, c
    if "radius_fourier" in path:
        a = path["radius_fourier"]
        c = np.array(path.get("center", [0.0, 0.0]), dtype=float)
        r = np.full_like(th, a[0])
        for k in range(1, (len(a) - 1) // 2 + 1):
            r = r + a[2 * k - 1] * np.cos(k * th) + a[2 * k] * np.sin(k * th)
        return c + r[:, None] * u, c
    pts = np.array(path["waypoints"], dtype=float)
    if "center" in path:
        c = np.array(path["center"], dtype=float)
    else:
        x0, y0 = pts[:, 0], pts[:, 1]
        x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
        cr = x0 * y1 - x1 * y0
        area = cr.sum() / 2
        c = np.array([((x0 + x1) * cr).sum(), ((y0 + y1) * cr).sum()]) / (6 * area)
    t, r = fam.waypoint_radius(pts, c)
    return c + r[:, None] * np.stack([np.cos(t), np.sin(t)], axis=1), c


def _sizes(d, entry):
    scen = dict(DEFAULT, **d.get("robot", {}))
    return scen, dict(scen, **entry.get("robot", {}))


def _ellipse(fam, o, rob, scen):
    """The C-space ellipse of obstacle o for robot rob (a C-space one given for the
    scenario's robot is converted as the generator's docstring says)."""
    g = rob["footprint_radius"] + rob["offset"] + rob["margin"]
    g0 = scen["footprint_radius"] + scen["offset"] + scen["margin"]
    if "w" in o:
        m = re.fullmatch(r"([\d.]+)\*(.+)\^2 \+ ([\d.]+)\*(.+)\^2 - 1", o["w"])
        kx, ky = float(m.group(1)), float(m.group(3))
        c = []
        for part, var in ((m.group(2), "x"), (m.group(4), "y")):
            if part == var:
                c.append(0.0)
            else:
                mm = re.fullmatch(rf"\({var} ([+-]) ([\d.]+)\)", part)
                c.append(float(mm.group(2)) * (1 if mm.group(1) == "-" else -1))
        a, b, ang = 1 / math.sqrt(kx), 1 / math.sqrt(ky), 0.0
    else:
        c, (a, b), ang = o["center"], o["semi_axes"], o["angle_deg"]
    if o.get("space", "cspace") == "physical":
        a, b = fam.grown_semi_axes(a, b, g)
    elif abs(g - g0) > 1e-12:
        a, b = fam.grown_semi_axes(max(a - g0, 0.005), max(b - g0, 0.005), g)
    return fam.Ellipse(c, a, b, ang)


def _rho(a, b):
    ra = a["footprint_radius"] + a["offset"]
    rb = b["footprint_radius"] + b["offset"]
    return ra + rb + max(a["margin"], b["margin"])


# --- tests ------------------------------------------------------------------
def test_same_seed_same_bytes(fam, texts):
    again = fam.generate(0, 20)
    assert again == texts[:20]
    assert [t.encode("ascii") for t in again] == [t.encode("ascii") for t in texts[:20]]


def test_scene_depends_only_on_seed_and_index(fam, texts):
    # build(seed, i) alone gives scene i (no state carried between scenes)
    for i in (0, 7, 31, 63):
        t = fam.build(0, i)
        match = [x for x in texts if f'name = "flt-s0-{i:05d}-' in x]
        assert t is None or match == [t]


def test_different_seeds_differ(fam, texts):
    other = fam.generate(1, 12)
    assert all(a != b for a, b in zip(other, texts[:12], strict=True))
    assert all(re.search(r'^name = "flt-s1-', t, re.M) for t in other)


def test_every_scene_parses_and_follows_the_format(texts):
    names = set()
    for text in texts:
        d = tomllib.loads(text)
        cls, refusal = _cls(text), _refusal(text)
        assert d["name"] not in names
        names.add(d["name"])
        assert re.fullmatch(r"flt-s0-\d{5}-" + re.escape(cls), d["name"])
        assert set(d) <= TOP
        assert ("start" in d) == (refusal == "start-and-robots")
        robots = d["robots"]
        assert 2 <= len(robots) <= 20
        obstacles = d.get("obstacles", [])
        assert 0 <= len(obstacles) <= 6
        assert all("motion" not in o for o in obstacles)  # no moving obstacles in a fleet
        shared = [r for r in robots if "path" not in r]
        head = f"class={cls} robots={len(robots)} shared={len(shared)} obstacles={len(obstacles)} "
        assert d["description"].startswith(head)
        for path in [d["path"]] + [r["path"] for r in robots if "path" in r]:
            assert len([k for k in FORMS if k in path]) == 1
        given = d.get("robot", {})
        assert set(given) <= set(SIZES) and "mjcf" not in given
        names_r = [r.get("name") for r in robots]
        assert all(n is None for n in names_r) or len(set(names_r)) == len(robots)
        all_sizes = [_sizes(d, r)[1] for r in robots]
        for r in robots:
            assert set(r) <= ROBOT_KEYS and {"x", "y"} <= set(r)
            assert isinstance(r["x"], float) and isinstance(r["y"], float)
            if "name" in r:
                assert re.fullmatch(r"[A-Za-z0-9_]+", r["name"])
            _, rob = _sizes(d, r)
            assert set(r.get("robot", {})) <= set(SIZES)
            for k, (lo, hi) in SIZES.items():
                assert lo <= rob[k] <= hi, (d["name"], k, rob[k])
            # the wheels (tyre half width 0.0125 m) inside the footprint
            wheel = math.hypot(rob["track_width"] / 2 + 0.0125, rob["wheel_radius"])
            assert wheel <= rob["footprint_radius"], d["name"]
        c = d.get("control", {})
        if len(shared) >= 2 and refusal not in ("u_p-shared", "no-speed"):
            assert "speed" in c and "u_p" not in c, d["name"]
        if refusal == "u_p-shared":
            assert "u_p" in c and "speed" not in c and len(shared) >= 2
        if refusal == "no-speed":
            assert "u_p" not in c and "speed" not in c and len(shared) >= 2
        if "speed" in c:  # at most the slowest robot's top speed 0.75 r w_max
            caps = [0.75 * rob["wheel_radius"] * rob["max_wheel_speed"] for rob in all_sizes]
            assert 0 < abs(c["speed"]) <= min(caps) + 1e-4, d["name"]
        assert 50.0 <= c.get("control_rate_hz", 500.0) <= 1000.0
        assert c.get("avoidance", True) is (cls != "negative-control")
        fl = d.get("fleet", {})
        assert set(fl) <= {"spacing_gain", "speed_share"}
        assert 0 <= fl.get("spacing_gain", 0.5) <= 100 and 0 <= fl.get("speed_share", 0.5) <= 0.9
        assert 0 < d["duration_s"] <= 3600
        assert (cls == "refuse") == (refusal is not None)


def test_starts_keep_rho_plus_buffer(texts):
    """Every pair starts at least rho_jk + safety_buffer apart (docs/fleet.md),
    except the refusal class's close starts, which are closer by what they say."""
    edge_seen = 0
    for text in texts:
        d = tomllib.loads(text)
        buf = d.get("control", {}).get("safety_buffer", 0.05)
        robs = [(_sizes(d, r)[1], r) for r in d["robots"]]
        worst = math.inf
        for i, (a, ra) in enumerate(robs):
            for b, rb in robs[i + 1 :]:
                dist = math.hypot(ra["x"] - rb["x"], ra["y"] - rb["y"])
                worst = min(worst, dist - (_rho(a, b) + buf))
        f = _facts(text)
        if f.get("refuse", "").startswith("close-start"):
            assert worst < 0, d["name"]
            assert worst == pytest.approx(-float(f["short_by"].removesuffix("mm")) / 1000, abs=2e-6)
        else:
            assert worst >= 0, (d["name"], worst)
        if _cls(text) == "edge-start":
            edge = float(f["edge"].split("mm")[0]) / 1000
            assert -1e-12 <= worst - max(edge, 1e-9) <= 1e-9, (d["name"], worst, edge)
            edge_seen += 1
    assert edge_seen > 0


def test_geometry_from_the_written_files(fam, texts):
    """Re-derived from the TOML: every start outside each obstacle's C-space ellipse
    by the buffer (for its own robot), every robot's path clear of them and in the
    kept set h <= 1 (Assumption 1 with the robust rule's buffer, docs/safety.md), no
    start within 0.15 r_min of its path's centre, and the shared loop long enough:
    its closest formation pair above rho + buffer (by 30 %) outside `crowded`."""
    for text in texts:
        d = tomllib.loads(text)
        buf = d.get("control", {}).get("safety_buffer", 0.05)
        shared_pts = _samples(fam, d["path"])
        for r in d["robots"]:
            scen, rob = _sizes(d, r)
            pts, c = _samples(fam, r["path"]) if "path" in r else shared_pts
            x = np.array([r["x"], r["y"]])
            rmin = float(np.linalg.norm(pts - c, axis=1).min())
            assert np.linalg.norm(x - c) >= 0.15 * rmin - 1e-9, d["name"]
            ells = [_ellipse(fam, o, rob, scen) for o in d.get("obstacles", [])]
            for e in ells:
                assert e.distance(x) >= buf, (d["name"], r)
            if ells:
                h = fam.shield(pts, ells, buf)
                assert np.all(np.isfinite(h)) and h.max() <= 1.0 + 1e-6, (d["name"], h.max())
        f = _facts(text)
        if int(f["shared"]) >= 2 and _cls(text) != "crowded":
            assert float(f["gap/need"]) >= 1.3 - 1e-3, d["name"]
            assert float(f["L"]) >= int(f["shared"]) * float(f["need"]), d["name"]


def test_kinds_and_variants_appear(texts):
    facts = [_facts(t) for t in texts]
    kinds = collections.Counter(f["path"].removesuffix("-rev") for f in facts)
    assert set(kinds) == {"circle", "ellipse", "quartic", "waypoints", "radius_fourier"}
    pairs = ";".join(f.get("pairs", "") for f in facts)
    for v in ("cross", "tangent-ext", "tangent-int", "coincident", "lanes-"):
        assert v in pairs, v
    assert any(int(f["own_paths"]) > 0 and "crossers" in f for f in facts)
    assert any(f["sizes"] == "mixed" for f in facts)
    assert {f.get("fill") for f in facts} >= {"tight", "exact"}


def test_class_counts(fam, texts):
    counts = collections.Counter(_cls(t) for t in texts)
    assert set(counts) == {c for c, _ in fam.CLASSES}
    assert dict(counts) == EXPECTED_80


def test_cli_writes_one_file_per_scene(fam, tmp_path):
    assert fam.main(["--seed", "3", "--count", "5", "-o", str(tmp_path)]) == 0
    files = sorted(tmp_path.glob("*.toml"))
    assert len(files) == 5
    assert all(re.fullmatch(r"flt-s3-\d{5}-[a-z-]+\.toml", p.name) for p in files)
    assert sorted(p.read_text(encoding="ascii") for p in files) == sorted(fam.generate(3, 5))
