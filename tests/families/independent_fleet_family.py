#!/usr/bin/env python3
"""An independent adversarial family of patrolnav fleet scenarios.

Written from the documentation only (README.md, docs/fleet.md, docs/safety.md,
docs/validation.md, docs/paths.md, models/*.xml, tests/families/README.md and
the two families beside this file, whose geometry it reuses); it does not
import patrolnav and was written without reading the implementation of the
fleet.  Each scene is a TOML text with ``[[robots]]`` tables, built to break
two claims:

* no robot touches another robot or an obstacle;
* robots that share ``[path]`` spread out at equal arc length ``L / N`` and
  keep it.

It does so with random and clustered starts on the shared loop, crowded loops
(the formation's closest pair only a little farther apart than the disc and its
buffer, or closer), starts at the refusal threshold ``rho_jk + safety_buffer``,
robots that converge onto one point of the loop, head-on pairs on crossing,
tangent, coincident (reversed) and parallel paths of their own timed to meet,
robots on their own paths crossing the shared loop timed to meet a robot of
it, obstacles next to the loop, mixed robot sizes, high speeds, low control
rates, extreme ``[fleet]`` gains, scenes ``validate`` should refuse and
negative controls (``avoidance = false``).

Every scene's description starts with
``class=<class> robots=<N> shared=<n sharing [path]> obstacles=<n>``.

    python tests/families/independent_fleet_family.py --seed 0 --count 600 -o DIR

Deterministic: the same seed and count give the same bytes (scene i depends on
``numpy.random.default_rng([seed, i])`` only; ``build(seed, i)``).
"""

from __future__ import annotations

import argparse
import functools
import math
import os
import sys

import numpy as np

# ---------------------------------------------------------------------------
# documented constants (README "Scenario files", docs/fleet.md, models/robot.xml)
BUFFER = 0.05  # [control] safety_buffer default (m)
DEFAULT_ROBOT = {
    "wheel_radius": 0.04,
    "track_width": 0.2,
    "footprint_radius": 0.12,
    "offset": 0.06,
    "max_wheel_speed": 50.0,
    "margin": 0.02,
}
ROBOT_KEYS = tuple(DEFAULT_ROBOT)
TYRE_HALF_WIDTH = 0.0125  # models/robot.xml
DEFAULT_GAIN, DEFAULT_SHARE = 0.5, 0.5  # [fleet] defaults

# classes and their shares (weights, normalised when drawn)
CLASSES = [
    ("uniform", 0.09),
    ("cluster", 0.07),
    ("converge", 0.06),
    ("crowded", 0.10),
    ("edge-start", 0.08),
    ("head-on", 0.12),
    ("crossers", 0.09),
    ("near-obstacles", 0.09),
    ("mixed-sizes", 0.08),
    ("fast", 0.06),
    ("low-rate", 0.05),
    ("fleet-gains", 0.03),
    ("refuse", 0.05),
    ("negative-control", 0.03),
]
REFUSE_CLASSES = ("refuse",)
PATH_KINDS = ["circle", "ellipse", "quartic", "waypoints", "radius_fourier"]
EXPR_KINDS = ("circle", "ellipse", "quartic")
PAIR_VARIANTS = [
    ("cross", 0.25),
    ("tangent-ext", 0.2),
    ("tangent-int", 0.15),
    ("coincident", 0.15),
    ("lanes-opposite", 0.15),
    ("lanes-abreast", 0.1),
]
REFUSE_VARIANTS = [
    ("close-start", 0.4),
    ("u_p-shared", 0.2),
    ("no-speed", 0.2),
    ("start-and-robots", 0.2),
]


def fmt(v: float) -> str:
    """A short decimal (TOML float) for v."""
    s = f"{float(v):.4f}".rstrip("0")
    if s.endswith("."):
        s += "0"
    if s == "-0.0":
        s = "0.0"
    return s


def fmt_exact(v: float) -> str:
    """The shortest decimal that reads back as the same double (TOML float)."""
    s = repr(float(v))
    if "e" not in s and "." not in s:
        s += ".0"
    return "0.0" if s == "-0.0" else s


def r4(v: float) -> float:
    return float(fmt(v))


def pick(rng, table):
    names = [n for n, _ in table]
    w = np.array([x for _, x in table], dtype=float)
    return names[int(rng.choice(len(names), p=w / w.sum()))]


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def unit6(v):
    """A unit direction from v rounded to 6 decimals, in plain IEEE arithmetic: the
    starts written at full precision then do not depend on the last bits of the
    geometry (BLAS, libm) that produced v."""
    x, y = round(float(v[0]), 6), round(float(v[1]), 6)
    n = math.sqrt(x * x + y * y)
    return np.array([x / n, y / n])


# ---------------------------------------------------------------------------
# ellipses (C-space W = {q(x) <= 1}, q the normalised quadratic form)
class Ellipse:
    N = 512

    def __init__(self, center, a, b, angle_deg):
        self.m = np.asarray(center, dtype=float)
        self.a, self.b = float(a), float(b)
        self.phi = math.radians(angle_deg)
        c, s = math.cos(self.phi), math.sin(self.phi)
        self.R = np.array([[c, -s], [s, c]])
        self._boundary = None

    @property
    def boundary(self):
        if self._boundary is None:
            t = np.linspace(0.0, 2 * np.pi, self.N, endpoint=False)
            loc = np.stack([self.a * np.cos(t), self.b * np.sin(t)], axis=1)
            self._boundary = loc @ self.R.T + self.m
        return self._boundary

    def q(self, x):
        x = np.atleast_2d(x) - self.m
        loc = x @ self.R
        return (loc[:, 0] / self.a) ** 2 + (loc[:, 1] / self.b) ** 2

    def point(self, t):
        return self.m + self.R @ np.array([self.a * math.cos(t), self.b * math.sin(t)])

    def distance(self, x):
        """Euclidean distance from x (outside) to the ellipse; -1 inside."""
        x = np.asarray(x, dtype=float)
        if self.q(x)[0] <= 1.0:
            return -1.0
        d = np.hypot(*(self.boundary - x).T)
        i = int(np.argmin(d))
        h = 2 * np.pi / self.N
        lo, hi = i * h - h, i * h + h
        for _ in range(30):
            m1, m2 = lo + (hi - lo) / 3, hi - (hi - lo) / 3
            if np.linalg.norm(self.point(m1) - x) < np.linalg.norm(self.point(m2) - x):
                hi = m2
            else:
                lo = m1
        return float(min(d[i], np.linalg.norm(self.point((lo + hi) / 2) - x)))

    def k2m1(self, buffer):
        k = 1.0 + buffer / min(self.a, self.b)
        return k * k - 1.0


_QUARTER = np.linspace(0.0, np.pi / 2, 192)
_QC, _QS = np.cos(_QUARTER), np.sin(_QUARTER)


@functools.lru_cache(maxsize=8192)
def grown_semi_axes(a, b, g):
    """C-space semi-axes of a physical ellipse grown by the reach g: the ellipse
    (a + d, b + d) with the smallest d that holds the offset curve (the static
    family's construction, which reproduces what `patrolnav validate` prints)."""
    t = _QUARTER
    x, y = a * _QC, b * _QS
    nx, ny = b * np.cos(t), a * np.sin(t)
    nn = np.hypot(nx, ny)
    X, Y = x + g * nx / nn, y + g * ny / nn
    # per point the smallest d with f(d) = (X/(a+d))^2 + (Y/(b+d))^2 <= 1: f is convex
    # and decreasing and f(g) >= 1 ((a+g, b+g) lies inside the offset curve), so
    # Newton's steps from d = g climb monotonically to the root
    d = np.full_like(t, g)
    X2, Y2 = X * X, Y * Y
    for _ in range(7):
        A, B = a + d, b + d
        iA, iB = 1.0 / A, 1.0 / B
        u, w = X2 * iA * iA, Y2 * iB * iB
        d = d + (u + w - 1.0) / (2.0 * (u * iA + w * iB))
    dm = float(d.max()) + 2e-4  # a pad over the sampling of the quarter (< 1e-4)
    return a + dm, b + dm


def shield(x, ells, buffer):
    """h = sum c_i / w_i of docs/safety.md (inf inside an ellipse)."""
    x = np.atleast_2d(x)
    h = np.zeros(len(x))
    for e in ells:
        w = e.q(x) - 1.0
        with np.errstate(divide="ignore"):
            h += np.where(w > 0, e.k2m1(buffer) / np.maximum(w, 1e-300), np.inf)
    return h


def apart(e1, e2, gap=0.02):
    """The ellipses are at least about gap apart."""
    g1 = Ellipse(e1.m, e1.a + gap, e1.b + gap, math.degrees(e1.phi))
    g2 = Ellipse(e2.m, e2.a + gap, e2.b + gap, math.degrees(e2.phi))
    return bool(np.min(g1.q(e2.boundary[::4])) > 1.0 and np.min(g2.q(e1.boundary[::4])) > 1.0)


def clear_of(e, x, d):
    """The point x is at least d (Euclidean) outside e."""
    q = float(e.q(x)[0])
    if q > 1.0 and (math.sqrt(q) - 1.0) * min(e.a, e.b) >= d:
        return True
    return e.distance(x) >= d


# ---------------------------------------------------------------------------
# paths: a dense counterclockwise sample, its centre (the singular set), the TOML
def radial_root(pfun, c, th, rmax):
    u = np.stack([np.cos(th), np.sin(th)], axis=1)
    lo = np.zeros(len(th))
    hi = np.full(len(th), rmax)
    for _ in range(44):
        mid = (lo + hi) / 2
        inside = pfun(c + mid[:, None] * u) < 0
        lo = np.where(inside, mid, lo)
        hi = np.where(inside, hi, mid)
    return (lo + hi) / 2


def periodic_spline(points, n=1024):
    """Periodic cubic spline through the points, centripetal parameter (docs/paths.md)."""
    P = np.asarray(points, dtype=float)
    N = len(P)
    h = np.linalg.norm(np.roll(P, -1, axis=0) - P, axis=1) ** 0.5
    A = np.zeros((N, N))
    rhs = np.zeros((N, 2))
    for i in range(N):
        hp, hn = h[i - 1], h[i]
        A[i, i - 1] += hp
        A[i, i] += 2 * (hp + hn)
        A[i, (i + 1) % N] += hn
        rhs[i] = 6 * ((P[(i + 1) % N] - P[i]) / hn - (P[i] - P[i - 1]) / hp)
    M = np.linalg.solve(A, rhs)
    out = []
    per = max(4, n // N)
    for i in range(N):
        j = (i + 1) % N
        hi = h[i]
        s = np.linspace(0, hi, per, endpoint=False)[:, None]
        seg = (
            M[i] * (hi - s) ** 3 / (6 * hi)
            + M[j] * s**3 / (6 * hi)
            + (P[i] / hi - M[i] * hi / 6) * (hi - s)
            + (P[j] / hi - M[j] * hi / 6) * s
        )
        out.append(seg)
    return np.concatenate(out)


def waypoint_radius(points, center, n=1024):
    """r(theta) of the closed curve through the waypoints as docs/paths.md builds it:
    the harmonics (M = min(256, max(24, 2N))) through every waypoint that minimise
    int (r - r_spline)^2 dtheta + mu int r''^2 dtheta (mu = 2e-4), r_spline the
    periodic centripetal spline seen from the centre.  Returns (theta, r) at n
    equal angles."""
    pts = np.asarray(points, dtype=float)
    c = np.asarray(center, dtype=float)
    N = len(pts)
    M = min(256, max(24, 2 * N))
    sp = periodic_spline([tuple(q) for q in pts], n=4096) - c
    th_s = np.arctan2(sp[:, 1], sp[:, 0])
    r_s = np.hypot(sp[:, 0], sp[:, 1])
    o = np.argsort(th_s)
    K = 2048
    th = np.linspace(-np.pi, np.pi, K, endpoint=False)
    rs = np.interp(th, th_s[o], r_s[o], period=2 * np.pi)
    k = np.arange(1, M + 1)

    def basis(t):
        t = np.atleast_1d(t)[:, None]
        return np.hstack([np.ones((len(t), 1)), np.cos(k * t), np.sin(k * t)])

    w = 2 * np.pi / K
    # on K equal angles the Gram matrix of the harmonics (k < K/2) is diagonal:
    # w B'B = diag(2 pi, pi, ..., pi); int r''^2 = pi sum k^4 (a_k^2 + b_k^2)
    D = np.concatenate([[0.0], k**4.0, k**4.0]) * np.pi * 2e-4
    G = np.concatenate([[2 * np.pi], np.full(2 * M, np.pi)])
    H = 2 * np.diag(G + D)
    g = -2 * w * (basis(th).T @ rs)
    rel = pts - c
    A = basis(np.arctan2(rel[:, 1], rel[:, 0]))
    rw = np.hypot(rel[:, 0], rel[:, 1])
    KKT = np.block([[H, A.T], [A, np.zeros((N, N))]])
    sol = np.linalg.solve(KKT, np.concatenate([-g, rw]))
    coef = sol[: 2 * M + 1]
    tt = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return tt, basis(tt) @ coef


def xs(v, name):
    if v == 0:
        return name
    return f"({name} - {fmt(v)})" if v > 0 else f"({name} + {fmt(-v)})"


def draw_shape(rng, kind):
    """Unitless shape parameters (size about 1); realize() scales and places them."""
    sp = {"kind": kind}
    if kind == "circle":
        sp["form"] = int(rng.integers(2))
    elif kind == "ellipse":
        sp["ratio"] = float(rng.uniform(0.5, 0.9))
        sp["swap"] = bool(rng.random() < 0.5)
    elif kind == "quartic":
        sp["ratio"] = float(rng.uniform(0.55, 1.0))
        sp["k"] = float(rng.uniform(0.0, 1.0)) if rng.random() < 0.4 else 0.0
    elif kind == "waypoints":
        n = int(rng.integers(5, 13))
        th = np.linspace(0, 2 * np.pi, n, endpoint=False)
        th = th + rng.uniform(-0.25, 0.25, n) * (2 * np.pi / n) + rng.uniform(0, 2 * np.pi)
        sp["th"] = th
        sp["rad"] = rng.uniform(0.82, 1.18, n)
        sp["cw"] = bool(rng.random() < 0.2)  # listed clockwise: the same curve (docs/paths.md)
        sp["write_center"] = bool(rng.random() < 0.3)
    elif kind == "radius_fourier":
        nh = int(rng.integers(1, 5))
        amps = [float(rng.uniform(0, 0.28 / (nh * kh**0.5))) for kh in range(1, nh + 1)]
        sp["harm"] = [(a, float(rng.uniform(0, 2 * np.pi))) for a in amps]
    return sp


class Path:
    """kind, TOML key/values, samples (K, 2) counterclockwise, centre, orientation."""

    def finish(self):
        d = np.roll(self.samples, -1, axis=0) - self.samples
        ds = np.linalg.norm(d, axis=1)
        self.s = np.concatenate([[0.0], np.cumsum(ds)[:-1]])
        self.L = float(ds.sum())
        t = np.roll(self.samples, -1, axis=0) - np.roll(self.samples, 1, axis=0)
        self.tangent = t / np.linalg.norm(t, axis=1)[:, None]  # counterclockwise
        rel = self.samples - self.center
        rr = np.linalg.norm(rel, axis=1)
        self.rmin, self.rmax, self.rmean = float(rr.min()), float(rr.max()), float(rr.mean())
        th = np.arctan2(rel[:, 1], rel[:, 0])
        o = np.argsort(th)
        self._th, self._r = th[o], rr[o]
        self._closed = np.vstack([self.samples, self.samples[:1]])
        self._sc = np.concatenate([self.s, [self.L]])

    def points_at(self, s):
        s = np.mod(np.asarray(s, dtype=float), self.L)
        return np.stack(
            [
                np.interp(s, self._sc, self._closed[:, 0]),
                np.interp(s, self._sc, self._closed[:, 1]),
            ],
            axis=1,
        )

    def at(self, s):
        """Point, counterclockwise tangent and outward normal at arc length s."""
        s = float(s) % self.L
        i = min(int(np.searchsorted(self.s, s, side="right")) - 1, len(self.s) - 1)
        t = self.tangent[i]
        q = self.points_at([s])[0]
        return q, t, np.array([t[1], -t[0]])

    def nearest(self, x):
        d = np.linalg.norm(self.samples - np.asarray(x), axis=1)
        i = int(np.argmin(d))
        return i, float(d[i])

    def radius_at(self, th):
        return np.interp(th, self._th, self._r, period=2 * np.pi)

    def inside(self, pts):
        rel = np.atleast_2d(pts) - self.center
        th = np.arctan2(rel[:, 1], rel[:, 0])
        return np.linalg.norm(rel, axis=1) < self.radius_at(th)

    def inline(self):
        return "{ " + ", ".join(f"{k} = {v}" for k, v in self.pairs) + " }"


def realize(sp, scale, center, reverse=False, grow=0.0):
    """The path of shape sp at size scale (m) about center; grow: a parallel lane
    (radii and semi-axes + grow); reverse: the polynomial negated (patrolled the
    other way: g's orientation is det[grad p, g] > 0, README "Algorithm 1")."""
    kind = sp["kind"]
    P = Path()
    P.kind, P.spec, P.scale, P.grow = kind, sp, scale, grow
    cx, cy = r4(center[0]), r4(center[1])
    c = np.array([cx, cy])
    P.center = c
    P.orient = -1 if (reverse and kind in EXPR_KINDS) else 1
    X, Y = xs(cx, "x"), xs(cy, "y")
    th = np.linspace(0, 2 * np.pi, 1024, endpoint=False)
    if kind == "circle":
        r = r4(scale + grow)
        rr = r4(r * r)
        if sp["form"] == 0:
            expr = f"{X}^2 + {Y}^2 - {fmt(rr)}"
        else:
            expr = f"{X}^2/{fmt(rr)} + {Y}^2/{fmt(rr)} - 1"
        rad = np.full_like(th, math.sqrt(rr))
        P.size = (math.sqrt(rr), math.sqrt(rr))
    elif kind == "ellipse":
        A, B = scale, scale * sp["ratio"]
        if sp["swap"]:
            A, B = B, A
        A2, B2 = r4((A + grow) ** 2), r4((B + grow) ** 2)
        expr = f"{X}^2/{fmt(A2)} + {Y}^2/{fmt(B2)} - 1"
        rad = 1.0 / np.sqrt(np.cos(th) ** 2 / A2 + np.sin(th) ** 2 / B2)
        P.size = (math.sqrt(A2), math.sqrt(B2))
    elif kind == "quartic":
        A, B = scale + grow, scale * sp["ratio"] + grow
        A4, B4, AB = r4(A**4), r4(B**4), r4(A * A * B * B)
        k = r4(sp["k"])
        expr = f"{X}^4/{fmt(A4)} + {Y}^4/{fmt(B4)} - 1"
        if k:
            expr = f"{X}^4/{fmt(A4)} + {fmt(k)}*{X}^2*{Y}^2/{fmt(AB)} + {Y}^4/{fmt(B4)} - 1"
        co, si = np.cos(th), np.sin(th)
        rad = (co**4 / A4 + k * co**2 * si**2 / AB + si**4 / B4) ** -0.25
        P.size = (A, B)
    if kind in EXPR_KINDS:
        if P.orient < 0:
            expr = f"-({expr})"
        P.expr = expr
        P.pairs = [("expressions", f'["{expr}"]')]
        P.samples = c + np.stack([rad * np.cos(th), rad * np.sin(th)], axis=1)
    elif kind == "waypoints":
        rads = sp["rad"] * scale + grow
        pts = [
            (r4(cx + rr * math.cos(t)), r4(cy + rr * math.sin(t)))
            for rr, t in zip(rads, sp["th"], strict=True)
        ]
        listed = pts[::-1] if sp["cw"] else pts
        P.pairs = [("waypoints", "[" + ", ".join(f"[{fmt(a)}, {fmt(b)}]" for a, b in listed) + "]")]
        if cx or cy or sp["write_center"]:
            P.pairs.append(("center", f"[{fmt(cx)}, {fmt(cy)}]"))
        else:  # the default centre: the polygon's area centroid
            Q = np.array(pts)
            x0, y0 = Q[:, 0], Q[:, 1]
            x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
            cr = x0 * y1 - x1 * y0
            area = cr.sum() / 2
            P.center = np.array(
                [((x0 + x1) * cr).sum() / (6 * area), ((y0 + y1) * cr).sum() / (6 * area)]
            )
        tt, rr_ = waypoint_radius(pts, P.center)
        P.samples = P.center + np.stack([rr_ * np.cos(tt), rr_ * np.sin(tt)], axis=1)
        P.waypoints = pts
        P.size = (float(rads.max()), float(rads.min()))
    elif kind == "radius_fourier":
        a0 = r4(scale + grow)
        coef = [a0]
        for kh, (amp, ph) in enumerate(sp["harm"], start=1):
            del kh
            coef += [r4(amp * scale * math.cos(ph)), r4(amp * scale * math.sin(ph))]
        P.pairs = [("radius_fourier", "[" + ", ".join(fmt(v) for v in coef) + "]")]
        if cx or cy:
            P.pairs.append(("center", f"[{fmt(cx)}, {fmt(cy)}]"))
        rad = np.full_like(th, coef[0])
        for kh in range(1, len(sp["harm"]) + 1):
            rad = rad + coef[2 * kh - 1] * np.cos(kh * th) + coef[2 * kh] * np.sin(kh * th)
        P.samples = c + np.stack([rad * np.cos(th), rad * np.sin(th)], axis=1)
        P.size = (float(rad.max()), float(rad.min()))
    # counterclockwise samples (a clockwise waypoint listing gives the same curve)
    rel = P.samples - P.center
    area = np.sum(rel[:, 0] * np.roll(rel[:, 1], -1) - np.roll(rel[:, 0], -1) * rel[:, 1])
    if area < 0:
        P.samples = P.samples[::-1].copy()
    P.finish()
    return P


def formation_gap(P, n, M=2048):
    """The closest two robots of an ideal formation (n slots at equal arc length
    L/n on the loop, any phase) come: min over the phase and the slot offsets
    m = 1 .. n/2 of the chord |x(s) - x(s + m L/n)|."""
    if n < 2:
        return float("inf")
    s = np.linspace(0, P.L, M, endpoint=False)
    Q = P.points_at(s)
    best = float("inf")
    for m in range(1, n // 2 + 1):
        R = P.points_at(s + m * P.L / n)
        best = min(best, float(np.linalg.norm(R - Q, axis=1).min()))
    return best


# ---------------------------------------------------------------------------
# robots
def reach(r):
    return r["footprint_radius"] + r["offset"]


def greach(r):
    """The C-space growth of a physical obstacle for this robot: R + l + margin."""
    return reach(r) + r["margin"]


def cap(r):
    return 0.75 * r["wheel_radius"] * r["max_wheel_speed"]


def rho(a, b):
    """docs/fleet.md: rho_jk = reach_j + reach_k + max(margin_j, margin_k)."""
    return reach(a) + reach(b) + max(a["margin"], b["margin"])


def wheels_inside(r):
    return (
        math.hypot(r["track_width"] / 2 + TYRE_HALF_WIDTH, r["wheel_radius"])
        <= r["footprint_radius"]
    )


def robot_random(rng, cap_range=(0.6, 2.5), big=False):
    """A robot within the documented ranges, the wheels inside the footprint."""
    for _ in range(50):
        r = rng.uniform(0.025, 0.1)
        track = rng.uniform(0.1, 0.45)
        need = math.hypot(track / 2 + TYRE_HALF_WIDTH, r)
        R = max(need + rng.uniform(0.005, 0.06), rng.uniform(0.08, 0.45 if big else 0.3))
        c = rng.uniform(*cap_range)  # 0.75 r w_max
        w = min(1000.0, max(1.0, c / (0.75 * r)))
        rob = {
            "wheel_radius": r4(r),
            "track_width": r4(track),
            "footprint_radius": r4(R),
            "offset": r4(rng.uniform(0.03, 0.25)),
            "max_wheel_speed": r4(w),
            "margin": r4(rng.uniform(0.0, 0.06)),
        }
        if wheels_inside(rob):
            return rob
    return dict(DEFAULT_ROBOT)


def robot_partial(rng):
    """The docs' example form: footprint_radius and offset only (the default
    wheels, 0.1194 m from the axle, stay inside R >= 0.12)."""
    return {"footprint_radius": r4(rng.uniform(0.12, 0.3)), "offset": r4(rng.uniform(0.03, 0.2))}


def robot_fast(rng):
    """A robot with a top speed 0.75 r w_max of 1.5-3 m/s."""
    for _ in range(50):
        r = rng.uniform(0.04, 0.1)
        track = rng.uniform(0.15, 0.4)
        need = math.hypot(track / 2 + TYRE_HALF_WIDTH, r)
        R = max(need + rng.uniform(0.005, 0.05), rng.uniform(0.12, 0.3))
        c = rng.uniform(1.5, 3.0)
        rob = {
            "wheel_radius": r4(r),
            "track_width": r4(track),
            "footprint_radius": r4(R),
            "offset": r4(rng.uniform(0.05, 0.2)),
            "max_wheel_speed": r4(min(1000.0, c / (0.75 * r))),
            "margin": r4(rng.uniform(0.0, 0.04)),
        }
        if wheels_inside(rob):
            return rob
    return dict(DEFAULT_ROBOT)


# ---------------------------------------------------------------------------
# obstacles
class Obs:
    """One static [[obstacles]] entry and its C-space ellipse for each robot."""

    def __init__(self, name, center, a, b, angle, space, wform=False):
        self.name = name
        self.center = np.array([r4(center[0]), r4(center[1])])
        self.a, self.b = r4(a), r4(b)
        self.angle = r4(angle % 180.0)
        self.space = space
        self.wform = wform
        if wform:
            self.kx, self.ky = r4(1.0 / (self.a * self.a)), r4(1.0 / (self.b * self.b))
            self.a, self.b, self.angle = 1 / math.sqrt(self.kx), 1 / math.sqrt(self.ky), 0.0
        self._W = {}

    def W(self, rob, scen):
        """The C-space ellipse robot rob avoids: a physical obstacle grown by its
        R + l + margin; a C-space one is the scenario robot's, and for a robot of
        other sizes (docs/fleet.md: the same physical obstacle grown by its own
        reach) the generator takes, conservatively, the semi-axes less the
        scenario robot's growth, grown by rob's."""
        g = round(greach(rob), 9)
        g0 = round(greach(scen), 9)
        key = (g, g0)
        if key not in self._W:
            if self.space == "physical":
                A, B = grown_semi_axes(self.a, self.b, g)
            elif g == g0:
                A, B = self.a, self.b
            else:
                A, B = grown_semi_axes(max(self.a - g0, 0.005), max(self.b - g0, 0.005), g)
            self._W[key] = Ellipse(self.center, A, B, self.angle)
        return self._W[key]

    def lines(self):
        out = ["[[obstacles]]", f'name = "{self.name}"']
        if self.wform:
            c = self.center
            out.append(
                f'w = "{fmt(self.kx)}*{xs(c[0], "x")}^2 + {fmt(self.ky)}*{xs(c[1], "y")}^2 - 1"'
            )
        else:
            out += [
                f"center = [{fmt(self.center[0])}, {fmt(self.center[1])}]",
                f"semi_axes = [{fmt(self.a)}, {fmt(self.b)}]",
                f"angle_deg = {fmt(self.angle)}",
            ]
            if self.space == "physical":
                out.append('space = "physical"')
        return out


def obstacle_size(rng, G, ss, aspect=(1.0, 2.5)):
    """C-space semi-axes (a >= b) that validate's thinness check accepts for a
    robot growing by up to G: b >= G + 6 cm, b^2/a >= 0.45 G (static family)."""
    b = G + rng.uniform(0.06, 0.45) * ss
    a = min(b * rng.uniform(*aspect), b * b / (0.45 * G))
    return max(a, b), b


def make_obs(rng, sc, name, center, ss, physical_share=0.3, angle=None):
    G = sc.max_greach()
    a, b = obstacle_size(rng, G, ss)
    space = "physical" if rng.random() < physical_share else "cspace"
    if space == "physical":
        a, b = max(0.05, a - G), max(0.01, b - G)
        a, b = max(a, b), min(a, b)
    if angle is None:
        angle = rng.uniform(0, 180)
    wform = space == "cspace" and rng.random() < 0.12
    if wform and rng.random() < 0.5:
        a, b = b, a
    return Obs(name, center, a, b, angle, space, wform)


# ---------------------------------------------------------------------------
class Robot:
    def __init__(self, rob, table=None, path=None):
        self.rob = rob  # effective sizes
        self.table = table  # what its `robot = {...}` writes (None: the scenario's)
        self.path = path  # its own Path (None: the shared [path])
        self.x = None  # start of the controlled point
        self.theta = None
        self.precise = False  # write the start at full precision
        self.hmode = None  # how the heading was chosen (None: not yet)

    @property
    def pos(self):
        return np.array(self.x)


class Scene:
    def __init__(self, cls):
        self.cls = cls
        self.buffer = BUFFER
        self.buffer_written = False
        self.scen = dict(DEFAULT_ROBOT)
        self.scen_written = False
        self.P = None  # the shared path
        self.robots = []
        self.obstacles = []
        self.facts = []
        self.speed = None
        self.extra_control = []
        self.fleet = None  # (gain, share) written
        self.rate = None
        self.avoidance = True
        self.t_meet = []
        self.start_mode = "-"
        self.refuse = None  # the refusal class's fault
        self._h = {}  # cached shields of the placed obstacles along each path

    # --- sizes
    def max_greach(self):
        return max([greach(self.scen)] + [greach(r.rob) for r in self.robots])

    def need(self, a, b):
        return rho(a.rob, b.rob) + self.buffer

    def shared(self):
        return [r for r in self.robots if r.path is None]

    def path_of(self, r):
        return self.P if r.path is None else r.path

    def max_need(self, robots=None):
        robots = self.robots if robots is None else robots
        if len(robots) < 2:
            return 2 * greach(self.scen) + self.buffer
        return max(self.need(a, b) for i, a in enumerate(robots) for b in robots[i + 1 :])

    # --- checks
    def groups(self):
        """(path, robot sizes) pairs whose kept set must hold the path."""
        out, seen = [], set()
        for r in self.robots:
            P = self.path_of(r)
            key = (id(P), round(greach(r.rob), 9))
            if key not in seen:
                seen.add(key)
                out.append((P, r.rob))
        if not out:
            out.append((self.P, self.scen))
        return out

    def path_ok(self, obstacles, slack):
        """Every robot's path in the kept set h <= 1/(1 + slack) of the obstacles (its
        own C-space ellipses); the shield of the scene's placed obstacles is cached."""
        limit = 1.0 / (1.0 + slack)
        placed = [o for o in obstacles if o in self.obstacles]
        new = [o for o in obstacles if o not in self.obstacles]
        for P, rob in self.groups():
            key = (P, round(greach(rob), 9), tuple(placed))
            if key not in self._h:
                ells = [o.W(rob, self.scen) for o in placed]
                self._h[key] = shield(P.samples, ells, self.buffer)
            base = self._h[key]
            ells = [o.W(rob, self.scen) for o in new]
            # a coarse pass first: most candidates that fail, fail there
            if not np.all(base[::8] + shield(P.samples[::8], ells, self.buffer) <= limit):
                return False
            h = base + shield(P.samples, ells, self.buffer)
            if not (np.all(np.isfinite(h)) and h.max() <= limit):
                return False
        return True

    def start_clear(self, r, x, obstacles=None):
        obstacles = self.obstacles if obstacles is None else obstacles
        P = self.path_of(r)
        if np.linalg.norm(np.asarray(x) - P.center) < max(0.15 * P.rmin, 0.05):
            return False
        return all(clear_of(o.W(r.rob, self.scen), x, self.buffer + 0.003) for o in obstacles)

    def spacing_ok(self, r, x, eps=0.005, placed=None):
        placed = (
            [q for q in self.robots if q.x is not None and q is not r] if placed is None else placed
        )
        return all(np.linalg.norm(np.asarray(x) - q.pos) >= self.need(r, q) + eps for q in placed)

    def try_place(self, r, x, eps=0.005):
        x = np.array([r4(x[0]), r4(x[1])])
        if self.spacing_ok(r, x, eps) and self.start_clear(r, x):
            r.x = x
            return True
        return False

    def min_excess(self):
        """min over pairs of |P_j - P_k| - (rho_jk + buffer), m (from the written starts)."""
        best = float("inf")
        for i, a in enumerate(self.robots):
            for b in self.robots[i + 1 :]:
                d = math.hypot(a.x[0] - b.x[0], a.x[1] - b.x[1])
                best = min(best, d - self.need(a, b))
        return best

    def direction(self, P):
        """+1: the robots on P run along the counterclockwise samples."""
        return int(np.sign(self.speed)) * P.orient


# ---------------------------------------------------------------------------
# the shared path and its starts
def shared_path(
    rng, sc, n, factor, kind=None, min_scale=1.0, max_scale=14.0, rev_share=0.15, spec=None
):
    kind = kind or PATH_KINDS[int(rng.integers(len(PATH_KINDS)))]
    sp = spec or draw_shape(rng, kind)
    need = sc.max_need(sc.shared()) if n >= 2 else 2 * sc.max_greach() + sc.buffer
    scale = min_scale
    if n >= 2:
        G1 = formation_gap(realize(sp, 1.0, (0.0, 0.0)), n)
        scale = max(min_scale, factor * need / G1)
    scale = min(scale, max_scale)
    c = rng.uniform(-0.5, 0.5, 2) * scale if rng.random() < 0.5 else np.zeros(2)
    rev = kind in EXPR_KINDS and rng.random() < rev_share
    P = realize(sp, scale, c, reverse=rev)
    if n >= 2 and factor >= 1.0:  # rounding must not push the formation below `factor`
        for _ in range(8):
            G = formation_gap(P, n)
            if factor * need <= G:
                break
            scale *= 1.0 + max(0.002, (factor * need - G) / max(G, 1e-9))
            P = realize(sp, scale, c, reverse=rev)
    sc.P = P
    return P


def place_slots(rng, sc, robots, jitter=0.0, offset=0.0):
    P = sc.P
    n = len(robots)
    phi0 = rng.uniform(0, P.L)
    for k, r in enumerate(robots):
        for attempt in range(20):
            j = jitter * (P.L / n) * rng.uniform(-1, 1) if attempt < 19 else 0.0
            q, _, nrm = P.at(phi0 + k * P.L / n + j)
            off = offset * rng.uniform(-1, 1) if attempt < 19 else 0.0
            if sc.try_place(r, q + nrm * off, eps=0.002):
                break
        else:
            return False
    return True


def radial_offset_point(rng, P, q):
    """q moved along its ray from the path's centre: on the path (half), a little
    off it, or far outside / well inside."""
    u = rng.random()
    rel = q - P.center
    rq = float(np.linalg.norm(rel))
    if u < 0.5:
        return q, "on"
    if u < 0.8:
        off = rng.uniform(-0.3, 0.3) * min(1.0, P.scale)
        return P.center + rel * max(0.3, (rq + off) / rq), "near"
    if rng.random() < 0.7:
        return P.center + rel * (rq + rng.uniform(0.5, 2.5)) / rq, "far-out"
    return P.center + rel * rng.uniform(0.35, 0.7), "far-in"


def place_uniform(rng, sc, robots, on_path_only=False):
    P = sc.P
    kinds = []
    for r in robots:
        for _ in range(300):
            q, _, _ = P.at(rng.uniform(0, P.L))
            x, k = (q, "on") if on_path_only else radial_offset_point(rng, P, q)
            if sc.try_place(r, x):
                kinds.append(k)
                break
        else:
            return False
    sc.facts.append("offsets=" + ",".join(f"{k}:{kinds.count(k)}" for k in sorted(set(kinds))))
    return True


def place_cluster(rng, sc, robots):
    """All robots in one run along the loop, each a chord of need x 1.0-1.25
    from the one before (+5 mm): the spacing term has to spread them out."""
    P = sc.P
    s0 = rng.uniform(0, P.L)
    step = 1 if rng.random() < 0.6 else -1  # along the samples or against them
    M = 8192
    pts = P.points_at(s0 + step * np.linspace(0, P.L, M, endpoint=False))
    idx = 0
    for k, r in enumerate(robots):
        if k == 0:
            if not sc.try_place(r, pts[0], eps=0.002):
                return False
            continue
        target = sc.need(r, robots[k - 1]) * rng.uniform(1.0, 1.25) + 0.005
        prev = robots[k - 1].pos
        d = np.linalg.norm(pts[idx:] - prev, axis=1)
        cand = idx + np.nonzero(d >= target)[0]
        placed = False
        for j in cand[:60]:
            if j > 0.97 * M:
                break
            if sc.try_place(r, pts[j], eps=0.002):
                idx = int(j)
                placed = True
                break
        if not placed:
            return False
    span = (idx / M) * P.L
    sc.facts.append(f"cluster_span={fmt(span)} cluster_frac={span / P.L:.3f}")
    return True


def place_converge(rng, sc, robots):
    """Pairs (or a triple) on one ray from the path's centre, one inside the loop
    and one outside (or both outside): the same phase, the same landing point."""
    P = sc.P
    n_groups = int(rng.integers(1, max(1, len(robots) // 2) + 1))
    n_groups = min(n_groups, 3)
    i = 0
    desc = []
    for _g in range(n_groups):
        triple = rng.random() < 0.2 and len(robots) - i >= 3
        members = robots[i : i + (3 if triple else 2)]
        if len(members) < 2:
            break
        done = False
        for _ in range(60):
            q, _, _ = P.at(rng.uniform(0, P.L))
            rel = q - P.center
            rq = float(np.linalg.norm(rel))
            u = rel / rq
            seps = [
                sc.need(members[k], members[k + 1]) + rng.uniform(0.005, 0.15)
                for k in range(len(members) - 1)
            ]
            total = sum(seps)
            variant = pick(rng, [("across", 0.6), ("outside", 0.25), ("inside", 0.15)])
            if variant == "across":  # one inside the loop, one outside
                inner = rq - rng.uniform(0.2, 0.8) * total
            elif variant == "inside":
                inner = rq - rng.uniform(0.05, 0.3) - total
            if variant == "outside" or inner < 0.35 * rq:
                inner = rq + rng.uniform(0.05, 0.3)
                variant = "outside"
            radii = [inner]
            for s_ in seps:
                radii.append(radii[-1] + s_)
            saved = [m.x for m in members]
            ok = True
            for m, rad in zip(members, radii, strict=True):
                if not sc.try_place(m, P.center + u * rad, eps=0.004):
                    ok = False
                    break
            if ok:
                done = True
                desc.append(f"{variant}{len(members)}")
                break
            for m, x in zip(members, saved, strict=True):
                m.x = x
        if not done:
            return False
        i += len(members)
    if not place_uniform(rng, sc, robots[i:]):
        return False
    sc.facts.append("groups=" + ",".join(desc))
    return True


# ---------------------------------------------------------------------------
# head-on pairs (own paths) and crossers
def arc_of(P, x):
    i, _ = P.nearest(x)
    return float(P.s[i])


def start_before(sc, P, s_meet, t_meet):
    """The point of P from which a robot patrolling P at |speed| reaches the arc
    s_meet after t_meet seconds."""
    v = abs(sc.speed)
    return P.at(s_meet - sc.direction(P) * v * t_meet)[0]


def pair_path(rng, sc, X, variant):
    """A robot's own path through (or next to) X, the point of the shared loop
    where it should meet the robot of the loop."""
    P = sc.P
    iX, _ = P.nearest(X)
    nP = np.array([P.tangent[iX][1], -P.tangent[iX][0]])  # outward normal of the loop
    tP = P.tangent[iX]
    scaleP = P.scale
    if variant == "coincident":
        if P.kind not in EXPR_KINDS:
            return None
        B = realize(P.spec, P.scale, P.center, reverse=P.orient > 0)
        return B, X, "coincident"
    if variant in ("lanes-opposite", "lanes-abreast"):
        if variant == "lanes-opposite" and P.kind not in EXPR_KINDS:
            variant = "lanes-abreast"
        d = sc.max_need() * rng.uniform(0.25, 1.2) * (1 if rng.random() < 0.6 else -1)
        if P.rmin + d < 0.6 * P.rmin:
            d = abs(d)
        rev = variant == "lanes-opposite"
        B = realize(P.spec, P.scale, P.center, reverse=(P.orient > 0) == rev, grow=d)
        # the point of B on X's ray from the common centre
        rel = X - P.center
        th = math.atan2(rel[1], rel[0])
        Y = B.center + B.radius_at(th) * np.array([math.cos(th), math.sin(th)])
        gap = float(
            np.min(np.linalg.norm(B.samples[::4, None, :] - P.samples[None, ::4, :], axis=2))
        )
        return B, Y, f"{variant}:gap={fmt(gap)}"
    for _ in range(30):
        kind = PATH_KINDS[int(rng.integers(len(PATH_KINDS)))]
        if variant == "tangent-int":
            kind = EXPR_KINDS[int(rng.integers(3))]
        sp = draw_shape(rng, kind)
        sB = scaleP * (
            rng.uniform(0.3, 0.65) if variant == "tangent-int" else rng.uniform(0.45, 1.2)
        )
        sB = max(sB, 0.8)
        if variant == "tangent-int" and sB > 0.7 * P.rmin:
            sB = 0.7 * P.rmin
            if sB < 0.6:
                return None
        # inside and touching, only a robot running the other way meets head-on;
        # outside and touching, one running the same way round
        if variant == "tangent-int":
            rev = P.orient > 0
        elif variant == "tangent-ext":
            rev = P.orient < 0
            if rev and kind not in EXPR_KINDS:
                continue
        else:
            rev = kind in EXPR_KINDS and rng.random() < 0.3
        B0 = realize(sp, sB, (0.0, 0.0), reverse=rev)
        if variant == "cross":
            j = int(rng.integers(len(B0.samples)))
            tB = B0.tangent[j]
            ang = math.degrees(math.acos(min(1.0, abs(float(tB @ tP)))))
            if ang < 25:
                continue
            shift = X - B0.samples[j]
        else:
            want = -nP if variant == "tangent-ext" else nP
            nB = np.stack([B0.tangent[:, 1], -B0.tangent[:, 0]], axis=1)
            j = int(np.argmax(nB @ want))
            shift = X - B0.samples[j]
        B = realize(sp, sB, B0.center + shift, reverse=rev)
        inside = P.inside(B.samples)
        if variant == "tangent-ext" and inside.mean() > 0.01:
            continue
        if variant == "tangent-int" and inside.mean() < 0.99:
            continue
        if variant == "cross" and (inside.all() or not inside.any()):
            continue
        jY, _ = B.nearest(X)
        Y = B.samples[jY]
        ang = math.degrees(math.acos(min(1.0, abs(float(B.tangent[jY] @ tP)))))
        tag = f"{variant}:{kind}{'-rev' if B.orient < 0 else ''}"
        if variant == "cross":
            tag += f":angle={ang:.0f}"
        return B, Y, tag
    return None


def add_pairs(rng, sc, n_pairs):
    """Pairs: robot k of the shared loop (at its slot, patrolling) and a robot on
    a path of its own, started so that both reach the meeting point X at t_meet
    (the shared one at |speed| from its slot, the other at |speed| along its path)."""
    P = sc.P
    shared = sc.shared()
    v = abs(sc.speed)
    tags = []
    for k in range(n_pairs):
        A = shared[k]
        B = Robot(sc.scen, None)
        B.hmode = "omitted" if rng.random() < 0.8 else None
        sc.robots.append(B)
        for _ in range(25):
            variant = pick(rng, PAIR_VARIANTS)
            t_m = float(rng.uniform(2.5, 8.0))
            sA = arc_of(P, A.pos)
            X = P.at(sA + sc.direction(P) * v * t_m)[0]
            got = pair_path(rng, sc, X, variant)
            if got is None:
                continue
            Bp, Y, tag = got
            B.path = Bp
            sY = arc_of(Bp, Y)
            x0 = start_before(sc, Bp, sY, t_m)
            if rng.random() < 0.2:  # a little off its path
                x0 = x0 + unit(x0 - Bp.center) * rng.uniform(-0.15, 0.25)
            if sc.try_place(B, x0):
                tags.append(f"{tag}@{t_m:.1f}s")
                sc.t_meet.append(t_m)
                break
            B.path = None
        else:
            sc.robots.remove(B)
            return False
    sc.facts.append("pairs=" + ";".join(tags))
    return True


def crosser_path(rng, sc):
    P = sc.P
    for _ in range(30):
        kind = PATH_KINDS[int(rng.integers(len(PATH_KINDS)))]
        sp = draw_shape(rng, kind)
        sB = max(0.8, P.scale * rng.uniform(0.35, 1.0))
        ang = rng.uniform(0, 2 * np.pi)
        u = np.array([math.cos(ang), math.sin(ang)])
        dist = P.radius_at(ang) + rng.uniform(-0.6, 0.6) * sB
        c = P.center + u * dist
        rev = kind in EXPR_KINDS and rng.random() < 0.35
        B = realize(sp, sB, c, reverse=rev)
        inside = P.inside(B.samples)
        if inside.all() or not inside.any():
            continue
        if np.linalg.norm(B.center - P.center) < 0.3 * P.rmin:
            continue
        flips = np.nonzero(inside != np.roll(inside, -1))[0]
        return B, flips
    return None


def add_crossers(rng, sc, n_cross, robot_of=None):
    """Robots on their own paths that cross the shared loop, timed to reach a
    crossing when a robot of the loop (patrolling from its slot) is there."""
    P = sc.P
    v = abs(sc.speed)
    shared = sc.shared()
    tags = []
    for _k in range(n_cross):
        rob, table = sc.scen, None
        for _ in range(20 if robot_of else 0):
            rob, table = robot_of(rng)
            if cap(rob) * 0.85 >= abs(sc.speed):
                break
            rob, table = sc.scen, None
        C = Robot(rob, table)
        C.hmode = "omitted" if rng.random() < 0.8 else None
        sc.robots.append(C)
        for _ in range(25):
            got = crosser_path(rng, sc)
            if got is None:
                continue
            B, flips = got
            C.path = B
            X = B.samples[int(flips[int(rng.integers(len(flips)))])]
            sX = arc_of(P, X)
            best = None
            for A in shared:
                d = sc.direction(P)
                t = ((d * (sX - arc_of(P, A.pos))) % P.L) / v
                while t < 2.5:
                    t += P.L / v
                if best is None or t < best:
                    best = t
            if best is None:
                best = float(rng.uniform(3.0, 8.0))
            sY = arc_of(B, X)
            x0 = start_before(sc, B, sY, best)
            if sc.try_place(C, x0):
                tags.append(f"{B.kind}{'-rev' if B.orient < 0 else ''}@{best:.1f}s")
                sc.t_meet.append(best)
                break
            C.path = None
        else:
            sc.robots.remove(C)
            return False
    sc.facts.append("crossers=" + ";".join(tags))
    return True


# ---------------------------------------------------------------------------
# obstacles against the fleet
def place_obstacles(rng, sc, n, slack=0.05, physical_share=0.3, attempts=200):
    placed = 0
    paths = [sc.P] + [r.path for r in sc.robots if r.path is not None]
    for _ in range(attempts):
        if placed >= n or len(sc.obstacles) >= 6:
            break
        P = paths[int(rng.integers(len(paths)))]
        ang = rng.uniform(0, 2 * np.pi)
        rad = rng.uniform(0.0, P.rmax * 1.8 + 1.5)
        ctr = P.center + rad * np.array([math.cos(ang), math.sin(ang)])
        ss = min(1.0, max(0.4, P.scale / 2.5))
        o = make_obs(rng, sc, f"W{len(sc.obstacles) + 1}", ctr, ss, physical_share)
        if not obstacle_fits(sc, o, slack):
            continue
        sc.obstacles.append(o)
        placed += 1
    return placed


def obstacle_fits(sc, o, slack):
    W0 = o.W(sc.scen, sc.scen)
    if any(not apart(W0, p.W(sc.scen, sc.scen)) for p in sc.obstacles):
        return False
    if not sc.path_ok([*sc.obstacles, o], slack):
        return False
    return all(r.x is None or sc.start_clear(r, r.x, [o]) for r in sc.robots)


def place_near_path(rng, sc, n, physical_share=0.3):
    """Obstacles slid towards the shared loop until its max h is 1/(1 + want)."""
    P = sc.P
    wants = []
    for _k in range(n):
        for _ in range(60):
            j = int(rng.integers(len(P.samples)))
            qn = P.samples[j]
            side = 1.0 if rng.random() < 0.6 else -1.0
            nrm = np.array([P.tangent[j][1], -P.tangent[j][0]]) * side
            ss = min(1.0, max(0.4, P.scale / 2.5))
            o = make_obs(rng, sc, f"W{len(sc.obstacles) + 1}", qn, ss, physical_share)
            W = o.W(sc.scen, sc.scen)
            half = min(W.a, W.b)
            want = float(rng.choice([0.01, 0.02, 0.04, 0.08]))
            if P.kind == "waypoints":  # our copy of the documented fit: keep 2 % more
                want = max(want, 0.02)
            lo, hi = 0.0, 3.0 + max(W.a, W.b)
            far = Obs(o.name, qn + nrm * (hi + half), o.a, o.b, o.angle, o.space, False)
            if not sc.path_ok([*sc.obstacles, far], want):
                continue
            for _b in range(22):
                mid = (lo + hi) / 2
                t = Obs(o.name, qn + nrm * (mid + half), o.a, o.b, o.angle, o.space, False)
                if sc.path_ok([*sc.obstacles, t], want):
                    hi = mid
                else:
                    lo = mid
            o2 = Obs(o.name, qn + nrm * (hi + half), o.a, o.b, o.angle, o.space, False)
            if obstacle_fits(sc, o2, 0.0):
                sc.obstacles.append(o2)
                wants.append(f"{'out' if side > 0 else 'in'}:{want:g}")
                break
    sc.facts.append("near=" + ",".join(wants))
    return len(wants)


# ---------------------------------------------------------------------------
def heading_for(rng, sc, r, mode):
    if mode == "omitted":
        return None
    P = sc.path_of(r)
    if mode in ("along", "against"):
        i, _ = P.nearest(r.pos)
        t = P.tangent[i] * sc.direction(P) * (1 if mode == "along" else -1)
        return math.degrees(math.atan2(t[1], t[0]))
    if mode == "at-robot":
        others = [q for q in sc.robots if q is not r]
        q = min(others, key=lambda q: np.linalg.norm(q.pos - r.pos))
        d = q.pos - r.pos
        return math.degrees(math.atan2(d[1], d[0]))
    return float(rng.uniform(-180, 180))


def set_headings(rng, sc, weights=None):
    weights = weights or [
        ("omitted", 0.35),
        ("uniform", 0.25),
        ("at-robot", 0.25),
        ("against", 0.15),
    ]
    counts = {}
    for r in sc.robots:
        if r.hmode is not None:
            counts[r.hmode] = counts.get(r.hmode, 0) + 1
            continue
        m = pick(rng, weights)
        th = heading_for(rng, sc, r, m)
        r.theta = None if th is None else ((th + 180.0) % 360.0) - 180.0
        r.hmode = m
        counts[m] = counts.get(m, 0) + 1
    sc.facts.append("heading=" + ",".join(f"{k}:{v}" for k, v in sorted(counts.items())))


def draw_speed(rng, sc, lo=0.3, hi=0.85, sign_pos=0.7):
    c = min(cap(r.rob) for r in sc.robots) if sc.robots else cap(sc.scen)
    v = r4(rng.uniform(lo, hi) * c)
    v = max(v, 0.05)
    sc.speed = v if rng.random() < sign_pos else -v


# ---------------------------------------------------------------------------
def new_scene(rng, cls, scen_custom=0.2, buffer_share=0.1):
    sc = Scene(cls)
    u = rng.random()
    if u < scen_custom:
        sc.scen = robot_random(rng)
        sc.scen_written = True
    elif u < scen_custom + 0.15:
        sc.scen_written = True  # the default robot written out
    if rng.random() < buffer_share:
        sc.buffer = r4(rng.uniform(0.03, 0.12))
        sc.buffer_written = True
    return sc


def add_robots(sc, n, rob_of=None, rng=None):
    out = []
    for _ in range(n):
        if rob_of is None:
            r = Robot(sc.scen, None)
        else:
            rob, table = rob_of(rng)
            r = Robot(rob, table)
        sc.robots.append(r)
        out.append(r)
    return out


def mixed_robot_of(sc):
    def f(rng):
        u = rng.random()
        if u < 0.6:
            rob = robot_random(rng, big=rng.random() < 0.3)
            return rob, dict(rob)
        if u < 0.85 and not (sc.scen_written and sc.scen != DEFAULT_ROBOT):
            t = robot_partial(rng)
            rob = dict(DEFAULT_ROBOT)
            rob.update(t)
            return rob, t
        return sc.scen, None

    return f


def shared_starts(rng, sc, robots, mode):
    sc.start_mode = mode
    if mode == "slots":
        return place_slots(rng, sc, robots, jitter=rng.choice([0.0, 0.02, 0.1]), offset=0.0)
    if mode == "uniform":
        return place_uniform(rng, sc, robots)
    if mode == "cluster":
        return place_cluster(rng, sc, robots)
    if mode == "converge":
        return place_converge(rng, sc, robots)
    raise ValueError(mode)


def n_obstacles(rng):
    u = rng.random()
    if u < 0.3:
        return 0
    if u < 0.75:
        return int(rng.integers(1, 4))
    return int(rng.integers(4, 7))


def gen_shared(rng, sc, n, mode, factor, rob_of=None, kind=None, n_obs=None, min_scale=None):
    """A shared-loop scene: n robots on [path], starts by mode, random obstacles."""
    robots = add_robots(sc, n, rob_of, rng)
    draw_speed(rng, sc)
    if min_scale is None:
        min_scale = float(rng.uniform(1.0, 2.5))
    shared_path(rng, sc, n, factor, kind=kind, min_scale=min_scale)
    if not shared_starts(rng, sc, robots, mode):
        return False
    place_obstacles(
        rng,
        sc,
        n_obstacles(rng) if n_obs is None else n_obs,
        physical_share=0.3 if rob_of is None else 0.75,
    )
    return True


# --- the classes --------------------------------------------------------------
def c_uniform(rng, sc):
    n = int(rng.integers(2, 13))
    return gen_shared(rng, sc, n, "uniform", rng.uniform(1.4, 3.5))


def c_cluster(rng, sc):
    n = int(rng.integers(3, 13))
    return gen_shared(rng, sc, n, "cluster", rng.uniform(1.5, 3.0))


def c_converge(rng, sc):
    n = int(rng.integers(2, 11))
    return gen_shared(rng, sc, n, "converge", rng.uniform(1.5, 3.0))


def c_crowded(rng, sc):
    n = int(rng.integers(8, 21))
    fill = pick(rng, [("tight", 0.6), ("exact", 0.2), ("over", 0.2)])
    factor = {
        "tight": rng.uniform(1.02, 1.15),
        "exact": rng.uniform(1.0, 1.02),
        "over": rng.uniform(0.8, 0.98),
    }[fill]
    robots = add_robots(sc, n)
    draw_speed(rng, sc, 0.3, 0.7)
    if fill != "over":  # at least 4 mm over the threshold: the starts sit at the slots
        factor = max(factor, (sc.max_need() + 0.004) / sc.max_need())
    # more robots until the loop is at least 0.9 m in size (a loop smaller than the
    # robots is not a fleet patrol)
    kind = PATH_KINDS[int(rng.integers(len(PATH_KINDS)))]
    sp = draw_shape(rng, kind)
    unit_path = realize(sp, 1.0, (0.0, 0.0))
    while n < 20 and factor * sc.max_need() / formation_gap(unit_path, n) < 0.9:
        n += 1
        robots += add_robots(sc, 1)
    P = shared_path(rng, sc, n, factor, kind=kind, min_scale=0.5, spec=sp)
    G = formation_gap(P, n)
    need = sc.max_need()
    sc.start_mode = "slots"
    if fill != "over":
        room = max(0.0, (G - need - 0.003) / 2)
        jit = min(0.3, room / (P.L / n)) * rng.uniform(0.0, 1.0)
        if not place_slots(rng, sc, robots, jitter=jit):
            return False
    else:
        # as many as fit on the loop at slots, the rest on an outer ring
        m = n
        while m > 2 and formation_gap(P, m) < need + 0.004:
            m -= 1
        if not place_slots(rng, sc, robots[:m]):
            return False
        rest = robots[m:]
        ring = 0.0
        for r in rest:
            ok = False
            for _ in range(200):
                ring_off = need + 0.01 + ring
                q, _, nrm = P.at(rng.uniform(0, P.L))
                if sc.try_place(r, q + nrm * ring_off):
                    ok = True
                    break
                ring += 0.01
            if not ok:
                return False
        sc.facts.append(f"on_loop={m} outer={len(rest)}")
    sc.facts.append(f"fill={fill}")
    place_obstacles(rng, sc, int(rng.integers(0, 4)), slack=0.05)
    return True


def c_edge(rng, sc):
    """Starts exactly at rho_jk + buffer (+1 nm) or 1-5 mm beyond it."""
    n = int(rng.integers(2, 9))
    mixed = rng.random() < 0.3
    rob_of = mixed_robot_of(sc) if mixed else None
    robots = add_robots(sc, n, rob_of, rng)
    draw_speed(rng, sc)
    P = shared_path(rng, sc, n, rng.uniform(1.5, 3.0))
    chain = min(n, int(rng.integers(3, 5))) if rng.random() < 0.25 else 2
    variant = (
        "chain"
        if chain > 2
        else pick(rng, [("tandem", 0.3), ("abreast", 0.25), ("facing", 0.25), ("random", 0.2)])
    )
    delta_mm = int(rng.choice([0, 0, 1, 2, 3, 4, 5]))
    delta = 1e-9 if delta_mm == 0 else delta_mm * 1e-3
    group = robots[:chain]
    for _ in range(60):
        for r in group:
            r.x = None
        q, _, _ = P.at(rng.uniform(0, P.L))
        if not sc.start_clear(group[0], q):
            continue
        group[0].x = np.array([r4(q[0]), r4(q[1])])
        ok = True
        for k in range(1, chain):
            prev = group[k - 1]
            if variant in ("tandem", "chain"):
                i, _ = P.nearest(prev.pos)
                d = P.tangent[i] * sc.direction(P) * (-1 if rng.random() < 0.5 and k == 1 else 1)
            elif variant == "abreast":
                i, _ = P.nearest(prev.pos)
                d = np.array([P.tangent[i][1], -P.tangent[i][0]]) * (
                    1 if rng.random() < 0.6 else -1
                )
            else:
                a = rng.uniform(0, 2 * np.pi)
                d = np.array([math.cos(a), math.sin(a)])
            x = exact_at(prev.pos, d, sc.need(prev, group[k]) + delta)
            group[k].x = x
            group[k].precise = True
            # the pairs that are not consecutive keep 5 mm more than their threshold
            if not sc.spacing_ok(group[k], x, eps=0.005, placed=group[: k - 1]):
                ok = False
                break
            if not sc.start_clear(group[k], x):
                ok = False
                break
        if ok:
            break
    else:
        return False
    if variant == "facing":
        a, b = group[0], group[1]
        d = b.pos - a.pos
        a.theta = math.degrees(math.atan2(d[1], d[0]))
        b.theta = math.degrees(math.atan2(-d[1], -d[0]))
        a.hmode = b.hmode = "facing"
    sc.start_mode = f"edge-{variant}"
    if not place_uniform(rng, sc, robots[chain:]):
        return False
    sc.facts.append(f"edge={delta_mm}mm{'(+1nm)' if delta_mm == 0 else ''} edge_pairs={chain - 1}")
    place_obstacles(rng, sc, n_obstacles(rng), physical_share=0.75 if mixed else 0.3)
    return True


def exact_at(p, d, dist):
    """A point at distance >= dist from p along d, as close to dist as doubles allow
    (both hypot and sqrt(dx^2 + dy^2) of the written coordinates)."""
    d = unit6(d)
    t = dist
    for _ in range(200):
        x = p + d * t
        dx, dy = x[0] - p[0], x[1] - p[1]
        if math.hypot(dx, dy) >= dist and math.sqrt(dx * dx + dy * dy) >= dist:
            return x
        t = t + max(abs(t) * 2e-16, 1e-15) * 4
    return p + d * (dist + 1e-9)


def c_head_on(rng, sc):
    n_pairs = int(rng.choice([1, 1, 1, 2, 2, 3]))
    extra = int(rng.choice([0, 0, 1, 2]))
    n_sh = n_pairs + extra
    robots = add_robots(sc, n_sh)
    draw_speed(rng, sc, 0.3, 0.8)
    kinds = PATH_KINDS if rng.random() < 0.5 else EXPR_KINDS  # coincident, lanes: polynomials
    kind = kinds[int(rng.integers(len(kinds)))]
    shared_path(rng, sc, n_sh, rng.uniform(2.0, 3.5), kind=kind, min_scale=1.5)
    if not place_slots(rng, sc, robots):
        return False
    sc.start_mode = "slots+pairs"
    if not add_pairs(rng, sc, n_pairs):
        return False
    place_obstacles(rng, sc, int(rng.integers(0, 4)))
    for r in sc.robots:
        if r.hmode is None and rng.random() < 0.8:
            r.hmode = "omitted"  # along the loop's first direction: the timing holds
    return True


def c_crossers(rng, sc):
    n_sh = int(rng.integers(2, 11))
    n_cross = int(rng.integers(1, 5))
    robots = add_robots(sc, n_sh)
    draw_speed(rng, sc, 0.3, 0.8)
    shared_path(rng, sc, n_sh, rng.uniform(1.6, 3.5), min_scale=1.5)
    if not place_slots(rng, sc, robots, jitter=rng.choice([0.0, 0.03])):
        return False
    sc.start_mode = "slots+crossers"
    if not add_crossers(rng, sc, n_cross):
        return False
    place_obstacles(rng, sc, int(rng.integers(0, 4)))
    return True


def c_near_obstacles(rng, sc):
    n = int(rng.integers(2, 9))
    mixed = rng.random() < 0.25
    rob_of = mixed_robot_of(sc) if mixed else None
    robots = add_robots(sc, n, rob_of, rng)
    draw_speed(rng, sc)
    shared_path(rng, sc, n, rng.uniform(1.5, 3.0), min_scale=1.2)
    k = place_near_path(rng, sc, int(rng.integers(1, 5)), physical_share=0.75 if mixed else 0.3)
    if k == 0:
        return False
    mode = pick(rng, [("uniform", 0.5), ("cluster", 0.25), ("converge", 0.25)])
    if not shared_starts(rng, sc, robots, mode):
        return False
    place_obstacles(rng, sc, int(rng.integers(0, 3)), physical_share=0.75 if mixed else 0.3)
    return True


def c_mixed(rng, sc):
    n = int(rng.integers(2, 11))
    rob_of = mixed_robot_of(sc)
    robots = add_robots(sc, n, rob_of, rng)
    draw_speed(rng, sc, 0.3, 0.85)
    shared_path(rng, sc, n, rng.uniform(1.4, 3.0), min_scale=1.2)
    mode = pick(rng, [("uniform", 0.45), ("cluster", 0.25), ("converge", 0.15), ("slots", 0.15)])
    if not shared_starts(rng, sc, robots, mode):
        return False
    if rng.random() < 0.2 and not add_crossers(rng, sc, 1, robot_of=rob_of):
        return False
    place_obstacles(rng, sc, n_obstacles(rng), physical_share=0.75)
    return True


def c_fast(rng, sc):
    if rng.random() < 0.7:
        sc.scen = robot_fast(rng)
        sc.scen_written = True
    n = int(rng.integers(2, 9))
    robots = add_robots(sc, n)
    draw_speed(rng, sc, 0.8, 1.0, sign_pos=0.6)
    v = abs(sc.speed)
    shared_path(rng, sc, n, rng.uniform(1.5, 3.0), min_scale=max(1.5, v * v / 1.2))
    mode = pick(rng, [("uniform", 0.35), ("cluster", 0.25), ("converge", 0.2), ("slots", 0.2)])
    if not shared_starts(rng, sc, robots, mode):
        return False
    if rng.random() < 0.3:
        extra = add_pairs(rng, sc, 1) if mode == "slots" else add_crossers(rng, sc, 1)
        if not extra:
            return False
    sc.rate = (
        None if rng.random() < 0.4 else r4(math.exp(rng.uniform(math.log(200), math.log(1000))))
    )
    place_obstacles(rng, sc, n_obstacles(rng))
    sc.facts.append(f"v/cap={abs(sc.speed) / min(cap(r.rob) for r in sc.robots):.2f}")
    return True


def c_low_rate(rng, sc):
    n = int(rng.integers(2, 9))
    robots = add_robots(sc, n)
    draw_speed(rng, sc, 0.5, 1.0)
    shared_path(rng, sc, n, rng.uniform(1.5, 3.0), min_scale=1.2)
    mode = pick(rng, [("uniform", 0.3), ("cluster", 0.25), ("converge", 0.2), ("slots", 0.25)])
    if not shared_starts(rng, sc, robots, mode):
        return False
    if mode == "slots":
        if rng.random() < 0.5:
            if not add_pairs(rng, sc, 1):
                return False
        elif not add_crossers(rng, sc, int(rng.integers(1, 3))):
            return False
    sc.rate = 50.0 if rng.random() < 0.2 else r4(rng.uniform(50.0, 65.0))
    place_obstacles(rng, sc, n_obstacles(rng))
    return True


def c_gains(rng, sc):
    n = int(rng.integers(2, 11))
    gain = float(rng.choice([0.0, 0.05, 2.0, 5.0, 20.0, 100.0]))
    share = float(rng.choice([0.0, 0.05, 0.2, 0.9, 0.9]))
    sc.fleet = (gain, share)
    mode = pick(rng, [("uniform", 0.5), ("cluster", 0.5)])
    if not gen_shared(rng, sc, n, mode, rng.uniform(1.4, 3.0)):
        return False
    sc.facts.append(f"spacing={'off' if gain == 0 or share == 0 else 'on'}")
    return True


def c_refuse(rng, sc):
    variant = pick(rng, REFUSE_VARIANTS)
    n = int(rng.integers(2, 8))
    mixed = variant == "close-start" and rng.random() < 0.4
    rob_of = mixed_robot_of(sc) if mixed else None
    if not gen_shared(rng, sc, n, "uniform", rng.uniform(1.5, 3.0), rob_of=rob_of):
        return False
    sc.refuse = variant
    if variant == "close-start":
        a, b = sc.robots[0], sc.robots[1]
        need = sc.need(a, b)
        how = pick(
            rng, [("1mm", 0.25), ("5mm", 0.15), ("2cm", 0.15), ("overlap", 0.15), ("1um", 0.3)]
        )
        gap = {
            "1mm": 1e-3,
            "5mm": 5e-3,
            "2cm": 0.02,
            "overlap": need * rng.uniform(0.3, 0.9),
            "1um": 1e-6,
        }[how]
        d = unit6(b.pos - a.pos) if rng.random() < 0.5 else unit6(rng.normal(size=2))
        for _ in range(40):
            x = a.pos + d * (need - gap)
            if sc.start_clear(b, x) and all(
                np.linalg.norm(x - q.pos) >= sc.need(b, q) + 0.005
                for q in sc.robots
                if q is not a and q is not b
            ):
                b.x = x
                b.precise = True
                break
            d = unit6(rng.normal(size=2))
        else:
            return False
        sc.facts.append(f"refuse=close-start:{how} short_by={gap * 1000:.6g}mm")
    else:
        sc.facts.append(f"refuse={variant}")
    return True


def c_negative(rng, sc):
    base = pick(rng, [("head-on", 0.4), ("converge", 0.3), ("cluster", 0.3)])
    sc.avoidance = False
    sc.facts.append(f"base={base}")
    if base == "head-on":
        return c_head_on(rng, sc)
    return gen_shared(rng, sc, int(rng.integers(2, 9)), base, rng.uniform(1.3, 2.0))


BUILDERS = {
    "uniform": c_uniform,
    "cluster": c_cluster,
    "converge": c_converge,
    "crowded": c_crowded,
    "edge-start": c_edge,
    "head-on": c_head_on,
    "crossers": c_crossers,
    "near-obstacles": c_near_obstacles,
    "mixed-sizes": c_mixed,
    "fast": c_fast,
    "low-rate": c_low_rate,
    "fleet-gains": c_gains,
    "refuse": c_refuse,
    "negative-control": c_negative,
}


# ---------------------------------------------------------------------------
def slot_errors(sc):
    """The spacing errors of docs/fleet.md at t = 0 (phase: arc of the nearest
    point, a stand-in for the radial map), max |e| in m."""
    P = sc.P
    sh = sc.shared()
    n = len(sh)
    if n < 2:
        return 0.0
    d = sc.direction(P)
    ph = np.array([(d * arc_of(P, r.pos)) % P.L for r in sh])
    ph.sort()
    rank = np.arange(n)
    z = np.exp(2j * np.pi * (ph - rank * P.L / n) / P.L)
    ref = (np.angle(z.mean()) / (2 * np.pi)) * P.L
    e = (ph - (ref + rank * P.L / n) + P.L / 2) % P.L - P.L / 2
    return float(np.max(np.abs(e)))


def finish(rng, sc):
    """Control, headings, duration, facts."""
    if sc.rate is None and sc.cls not in ("fast",) and rng.random() < 0.7:
        sc.rate = r4(math.exp(rng.uniform(math.log(50.0), math.log(1000.0))))
    if rng.random() < 0.2:
        sc.extra_control.append(
            f"delta = {fmt(r4(math.exp(rng.uniform(math.log(0.5), math.log(3.0)))))}"
        )
    if sc.fleet is None and rng.random() < 0.35:
        sc.fleet = (r4(rng.uniform(0.2, 2.0)), r4(rng.uniform(0.2, 0.8)))
    set_headings(rng, sc)
    gain, share = sc.fleet or (DEFAULT_GAIN, DEFAULT_SHARE)
    v = abs(sc.speed)
    D = max(sc.path_of(r).nearest(r.pos)[1] for r in sc.robots)
    t_reach = 1.5 + D / (0.5 * min(cap(r.rob) for r in sc.robots))
    e0 = slot_errors(sc)
    if len(sc.shared()) >= 2 and gain > 0 and share > 0:
        t_form = t_reach + e0 / (0.7 * share * v) + 3.0 / gain
    else:
        t_form = t_reach + 10.0
    dur = min(120.0, max(25.0, 1.3 * t_form + 10.0, max(sc.t_meet, default=0.0) + 15.0))
    sc.duration = r4(round(dur))
    sc.t_form = t_form
    sc.e0 = e0


def render(sc, seed, index):
    P = sc.P
    sh = sc.shared()
    n_sh = len(sh)
    rob_all = [r.rob for r in sc.robots]
    caps = [cap(r) for r in rob_all]
    reaches = [reach(r) for r in rob_all]
    name = f"flt-s{seed}-{index:05d}-{sc.cls}"
    head = f"class={sc.cls} robots={len(sc.robots)} shared={n_sh} obstacles={len(sc.obstacles)}"
    need_sh = sc.max_need(sh) if n_sh >= 2 else float("nan")
    G = formation_gap(P, n_sh) if n_sh >= 2 else float("nan")
    facts = [
        f"path={P.kind}{'-rev' if P.orient < 0 else ''}",
        f"L={fmt(P.L)}",
        f"arc={fmt(P.L / n_sh) if n_sh else '-'}",
        f"need={fmt(need_sh) if n_sh >= 2 else '-'}",
        f"gap_form={fmt(G) if n_sh >= 2 else '-'}",
        f"gap/need={G / need_sh:.3f}" if n_sh >= 2 else "gap/need=-",
        f"v={fmt(sc.speed)}",
        f"cap={fmt(min(caps))}",
        f"reach={fmt(min(reaches))}-{fmt(max(reaches))}",
        f"buffer={fmt(sc.buffer)}",
        f"rate={fmt(sc.rate) if sc.rate else 'step'}",
        f"start={sc.start_mode}",
        f"min_excess_mm={sc.min_excess() * 1000:.4g}",
        f"own_paths={sum(r.path is not None for r in sc.robots)}",
        f"sizes={'mixed' if len({tuple(sorted(r.items())) for r in rob_all}) > 1 else 'one'}",
        f"e0={fmt(sc.e0)}",
        f"t_form_guess={sc.t_form:.0f}",
    ]
    if sc.t_meet:
        facts.append("t_meet=" + ",".join(f"{t:.1f}" for t in sc.t_meet))
    facts += sc.facts
    if not sc.avoidance:
        facts.append("avoidance=false")
    desc = head + " " + " ".join(facts)
    refuse = sc.refuse
    out = [f'name = "{name}"', f'description = "{desc}"', f"duration_s = {fmt(sc.duration)}", ""]
    out += ["[path]"] + [f"{k} = {v}" for k, v in P.pairs] + [""]
    if refuse == "start-and-robots":
        r0 = sc.robots[0]
        out += ["[start]", f"x = {fmt(r0.x[0])}", f"y = {fmt(r0.x[1])}", ""]
    ctrl = []
    if refuse == "u_p-shared":
        ctrl.append(f"u_p = {fmt(sc.speed)}")  # a gain: its speed varies along the loop
    elif refuse != "no-speed":
        ctrl.append(f"speed = {fmt(sc.speed)}")
    if sc.rate:
        ctrl.append(f"control_rate_hz = {fmt(sc.rate)}")
    ctrl += sc.extra_control
    if not sc.avoidance:
        ctrl.append("avoidance = false")
    if sc.buffer_written:
        ctrl.append(f"safety_buffer = {fmt(sc.buffer)}")
    if ctrl:
        out += ["[control]", *ctrl, ""]
    if sc.fleet is not None:
        out += [
            "[fleet]",
            f"spacing_gain = {fmt(sc.fleet[0])}",
            f"speed_share = {fmt(sc.fleet[1])}",
            "",
        ]
    if sc.scen_written:
        out += ["[robot]"] + [f"{k} = {fmt(sc.scen[k])}" for k in ROBOT_KEYS] + [""]
    names = None
    if index % 5 == 0:
        names = [
            f"{'ab'[k % 2]}{k}_{'s' if r.path is None else 'o'}" for k, r in enumerate(sc.robots)
        ]
    for k, r in enumerate(sc.robots):
        f = fmt_exact if r.precise else fmt
        out += ["[[robots]]", f"x = {f(r.x[0])}", f"y = {f(r.x[1])}"]
        if r.theta is not None:
            out.append(f"theta_deg = {fmt(r.theta)}")
        if names:
            out.append(f'name = "{names[k]}"')
        if r.path is not None:
            out.append(f"path = {r.path.inline()}")
        if r.table is not None:
            out.append(
                "robot = { " + ", ".join(f"{k2} = {fmt(v)}" for k2, v in r.table.items()) + " }"
            )
        out.append("")
    for o in sc.obstacles:
        out += [*o.lines(), ""]
    return "\n".join(out).rstrip("\n") + "\n"


def build(seed: int, index: int) -> str | None:
    rng = np.random.default_rng([seed, index])
    cls = pick(rng, CLASSES)
    for _attempt in range(12):
        sc = new_scene(rng, cls)
        if BUILDERS[cls](rng, sc) and len(sc.robots) >= 2:
            finish(rng, sc)
            return render(sc, seed, index)
    return None


def generate(seed: int, count: int) -> list[str]:
    """count TOML scenario texts; scene i depends on (seed, i) only."""
    texts = []
    i = 0
    while len(texts) < count:
        t = build(seed, i)
        i += 1
        if t is not None:
            texts.append(t)
        if i > 20 * count + 100:
            break
    return texts


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--count", type=int, default=600)
    ap.add_argument("-o", "--output", required=True)
    a = ap.parse_args(argv)
    os.makedirs(a.output, exist_ok=True)
    for text in generate(a.seed, a.count):
        name = text.split('"', 2)[1]
        with open(os.path.join(a.output, name + ".toml"), "w", encoding="ascii", newline="\n") as f:
            f.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
