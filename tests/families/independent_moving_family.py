#!/usr/bin/env python3
"""An independent adversarial family of patrolnav scenarios with moving obstacles.

Written from the documentation only (README.md, docs/*.md, models/*.xml, the
built-in scenarios, the CLI's output and the moving-obstacle format of this
round); it does not import patrolnav and was written without reading the
implementation of moving obstacles.  Each scene is a TOML text a user might
plausibly write, built to break the claim "the robot never touches an
obstacle" when obstacles move:

* obstacles crossing the path head-on, from behind and transversally, timed
  (roughly) to meet the robot where it should be on the path;
* obstacles circling the path's centre near its radius, both directions;
* elongated ellipses (C-space or thin physical planks) rotating next to the
  path, their tips sweeping across it;
* polyline patrols across the path; several moving obstacles among statics;
* obstacles that approach the start right away, or sweep over it later;
* a moving obstacle squeezing the gap between the path and a static one;
* obstacles faster than the robot can drive (no guarantee can cover them:
  ``validate`` should refuse them);
* two controls: the same kind of scene with the obstacles static, and one with
  avoidance off.

Every scene's description starts with ``class=<class> moving=<n> static=<n>
vmax=<fraction>xvp``: the fastest point of any obstacle as a fraction of the
patrol speed ``vp`` (``|speed|``, or ``|u_p|`` on the unit circle, capped at
the robot's 0.75 r w_max).

    python tests/families/independent_moving_family.py --seed 0 --count 600 -o DIR

Deterministic: the same seed and count give the same bytes (scene i depends on
``numpy.random.default_rng([seed, i])`` only).
"""

from __future__ import annotations

import argparse
import functools
import math
import os
import sys

import numpy as np

# ---------------------------------------------------------------------------
# documented constants (README "Scenario files", docs/safety.md, docs/paths.md)
BUFFER = 0.05  # [control] safety_buffer default (m)
DEFAULT_ROBOT = {
    "wheel_radius": 0.04,
    "track_width": 0.2,
    "footprint_radius": 0.12,
    "offset": 0.06,
    "max_wheel_speed": 50.0,
    "margin": 0.02,
}
TYRE_HALF_WIDTH = 0.0125  # models/robot.xml

# classes and their shares (weights, normalised when drawn)
CLASSES = [
    ("head-on", 0.12),
    ("from-behind", 0.08),
    ("crossing", 0.08),
    ("circling", 0.10),
    ("rotating", 0.10),
    ("polyline", 0.09),
    ("several", 0.12),
    ("start-early", 0.07),
    ("squeeze", 0.08),
    ("fast-refuse", 0.06),
    ("start-later", 0.05),
    ("static-control", 0.02),
    ("negative-control", 0.03),
]
CONTROL_CLASSES = ("static-control",)  # the only class without a moving obstacle
PATH_KINDS = ["circle", "ellipse", "quartic", "waypoints", "radius_fourier"]
HEADING_MODES = [("uniform", 0.4), ("at-obstacle", 0.3), ("omitted", 0.3)]


def fmt(v: float) -> str:
    """A short decimal (TOML float) for v."""
    s = f"{float(v):.4f}".rstrip("0")
    if s.endswith("."):
        s += "0"
    if s == "-0.0":
        s = "0.0"
    return s


def r4(v: float) -> float:
    return float(fmt(v))


def pick(rng, table):
    names = [n for n, _ in table]
    w = np.array([x for _, x in table], dtype=float)
    return names[int(rng.choice(len(names), p=w / w.sum()))]


def rot(v, deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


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

    def nearest(self, x):
        d = np.hypot(*(self.boundary - np.asarray(x)).T)
        return self.boundary[int(np.argmin(d))]

    def k2m1(self, buffer):
        k = 1.0 + buffer / min(self.a, self.b)
        return k * k - 1.0


@functools.lru_cache(maxsize=4096)
def grown_semi_axes(a, b, g):
    """C-space semi-axes of a physical ellipse grown by the reach g: the ellipse
    (a + d, b + d) with the smallest d that holds the offset curve."""
    t = np.linspace(0.0, np.pi / 2, 400)
    x, y = a * np.cos(t), b * np.sin(t)
    nx, ny = b * np.cos(t), a * np.sin(t)
    nn = np.hypot(nx, ny)
    X, Y = x + g * nx / nn, y + g * ny / nn
    lo, hi = g, 10 * g + a + b
    for _ in range(40):
        d = (lo + hi) / 2
        if np.max((X / (a + d)) ** 2 + (Y / (b + d)) ** 2) <= 1.0:
            hi = d
        else:
            lo = d
    return a + hi, b + hi


def shield(x, ells, buffer):
    """h = sum c_i / w_i of docs/safety.md (inf inside an ellipse)."""
    x = np.atleast_2d(x)
    h = np.zeros(len(x))
    for e in ells:
        w = e.q(x) - 1.0
        with np.errstate(divide="ignore"):
            h += np.where(w > 0, e.k2m1(buffer) / np.maximum(w, 1e-300), np.inf)
    return h


def boundary_gap(e1, e2):
    """Approximate Euclidean gap between two ellipses (negative: they overlap)."""
    if np.min(e1.q(e2.boundary)) <= 1.0 or np.min(e2.q(e1.boundary)) <= 1.0:
        return -1.0
    b1, b2 = e1.boundary[::4], e2.boundary[::4]
    d = np.linalg.norm(b1[:, None, :] - b2[None, :, :], axis=2)
    return float(d.min())


def apart(e1, e2, gap=0.02):
    """The ellipses are at least about gap apart: each one grown by gap misses
    the other's boundary samples."""
    g1 = Ellipse(e1.m, e1.a + gap, e1.b + gap, math.degrees(e1.phi))
    g2 = Ellipse(e2.m, e2.a + gap, e2.b + gap, math.degrees(e2.phi))
    return bool(np.min(g1.q(e2.boundary[::8])) > 1.0 and np.min(g2.q(e1.boundary[::8])) > 1.0)


def clear_of(e, x, d):
    """The point x is at least d (Euclidean) outside e: a cheap lower bound
    (sqrt(q) - 1) b first, the exact distance when that is not enough."""
    q = float(e.q(x)[0])
    if q > 1.0 and (math.sqrt(q) - 1.0) * min(e.a, e.b) >= d:
        return True
    return e.distance(x) >= d


# ---------------------------------------------------------------------------
# paths: a dense CCW sample of the curve, its centre (the singular set), the TOML
def radial_root(pfun, c, th, rmax):
    u = np.stack([np.cos(th), np.sin(th)], axis=1)
    lo = np.zeros(len(th))
    hi = np.full(len(th), rmax)
    for _ in range(40):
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


class Path:
    """kind, toml lines, samples (K, 2) counterclockwise, centre, p(x) (negative inside)."""

    def finish(self):
        d = np.roll(self.samples, -1, axis=0) - self.samples
        ds = np.linalg.norm(d, axis=1)
        self.tangent = d / ds[:, None]  # counterclockwise unit tangent
        self.s = np.concatenate([[0.0], np.cumsum(ds)[:-1]])
        self.L = float(ds.sum())
        self.coarse = self.samples[:: max(1, len(self.samples) // 128)]
        rr = np.linalg.norm(self.samples - self.center, axis=1)
        self.rmin, self.rmax, self.rmean = float(rr.min()), float(rr.max()), float(rr.mean())

    def at(self, s):
        """Point, CCW tangent and outward normal at arc length s (mod L)."""
        s = s % self.L
        i = int(np.searchsorted(self.s, s, side="right")) - 1
        t = self.tangent[i]
        return self.samples[i] + (s - self.s[i]) * t, t, np.array([t[1], -t[0]])

    def nearest(self, x):
        i = int(np.argmin(np.linalg.norm(self.samples - x, axis=1)))
        return i, float(np.linalg.norm(self.samples[i] - x))


def xs(v, name):
    if v == 0:
        return name
    return f"({name} - {fmt(v)})" if v > 0 else f"({name} + {fmt(-v)})"


def make_path(rng, scale, kind):
    P = Path()
    P.kind = kind
    if kind == "unit-circle":
        cx, cy = (r4(v) for v in rng.uniform(-1.0, 1.0, 2)) if rng.random() < 0.4 else (0.0, 0.0)
    elif rng.random() < 0.5:
        cx, cy = (r4(v) for v in rng.uniform(-0.6, 0.6, 2) * scale)
    else:
        cx, cy = 0.0, 0.0
    c = np.array([cx, cy])
    P.center = c
    X, Y = xs(cx, "x"), xs(cy, "y")
    if kind == "unit-circle":
        expr = f"{X}^2 + {Y}^2 - 1"
        P.pfun = lambda x: (x[:, 0] - cx) ** 2 + (x[:, 1] - cy) ** 2 - 1
    elif kind == "circle":
        r = r4(rng.uniform(1.2, 3.0) * scale)
        rr = r4(r * r)
        if rng.random() < 0.5:
            expr = f"{X}^2 + {Y}^2 - {fmt(rr)}"
            P.pfun = lambda x: (x[:, 0] - cx) ** 2 + (x[:, 1] - cy) ** 2 - rr
        else:
            expr = f"{X}^2/{fmt(rr)} + {Y}^2/{fmt(rr)} - 1"
            P.pfun = lambda x: ((x[:, 0] - cx) ** 2 + (x[:, 1] - cy) ** 2) / rr - 1
    elif kind == "ellipse":
        A = rng.uniform(1.4, 3.5) * scale
        B = A * rng.uniform(0.4, 0.9)
        if rng.random() < 0.5:
            A, B = B, A
        A2, B2 = r4(A * A), r4(B * B)
        expr = f"{X}^2/{fmt(A2)} + {Y}^2/{fmt(B2)} - 1"
        P.pfun = lambda x: (x[:, 0] - cx) ** 2 / A2 + (x[:, 1] - cy) ** 2 / B2 - 1
    elif kind == "quartic":
        A = rng.uniform(1.4, 3.0) * scale
        B = A * rng.uniform(0.5, 1.0)
        A4, B4 = r4(A**4), r4(B**4)
        k = r4(rng.uniform(0.0, 1.0)) if rng.random() < 0.4 else 0.0
        AB = r4(A * A * B * B)
        expr = f"{X}^4/{fmt(A4)} + {Y}^4/{fmt(B4)} - 1"
        if k:
            expr = f"{X}^4/{fmt(A4)} + {fmt(k)}*{X}^2*{Y}^2/{fmt(AB)} + {Y}^4/{fmt(B4)} - 1"
        P.pfun = lambda x: (
            (x[:, 0] - cx) ** 4 / A4
            + k * (x[:, 0] - cx) ** 2 * (x[:, 1] - cy) ** 2 / AB
            + (x[:, 1] - cy) ** 4 / B4
            - 1
        )
    if kind in ("unit-circle", "circle", "ellipse", "quartic"):
        P.lines = [f'expressions = ["{expr}"]']
        th = np.linspace(0, 2 * np.pi, 1024, endpoint=False)
        r = radial_root(P.pfun, c, th, 20 * scale)
        P.samples = c + np.stack([r * np.cos(th), r * np.sin(th)], axis=1)
    elif kind == "waypoints":
        n = int(rng.integers(5, 13))
        th = np.linspace(0, 2 * np.pi, n, endpoint=False) + rng.uniform(-0.25, 0.25, n) * (
            2 * np.pi / n
        )
        th += rng.uniform(0, 2 * np.pi)
        base = rng.uniform(1.5, 3.0) * scale
        rad = base * rng.uniform(0.8, 1.2, n)
        pts = [
            (r4(cx + rr * math.cos(t)), r4(cy + rr * math.sin(t)))
            for rr, t in zip(rad, th, strict=True)
        ]
        P.lines = ["waypoints = [" + ", ".join(f"[{fmt(a)}, {fmt(b)}]" for a, b in pts) + "]"]
        if cx or cy or rng.random() < 0.3:
            P.lines.append(f"center = [{fmt(cx)}, {fmt(cy)}]")
        else:  # the default centre: the polygon's area centroid
            Q = np.array(pts)
            x0, y0 = Q[:, 0], Q[:, 1]
            x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
            cr = x0 * y1 - x1 * y0
            area = cr.sum() / 2
            P.center = np.array(
                [((x0 + x1) * cr).sum() / (6 * area), ((y0 + y1) * cr).sum() / (6 * area)]
            )
        P.samples = periodic_spline(pts)
    elif kind == "radius_fourier":
        a0 = r4(rng.uniform(1.5, 3.0) * scale)
        nh = int(rng.integers(1, 5))
        coef = [a0]
        for kh in range(1, nh + 1):
            amp = rng.uniform(0, 0.3 * a0 / (nh * kh**0.5))
            ph = rng.uniform(0, 2 * np.pi)
            coef += [r4(amp * math.cos(ph)), r4(amp * math.sin(ph))]
        P.lines = ["radius_fourier = [" + ", ".join(fmt(v) for v in coef) + "]"]
        if cx or cy:
            P.lines.append(f"center = [{fmt(cx)}, {fmt(cy)}]")
        th = np.linspace(0, 2 * np.pi, 1024, endpoint=False)
        r = np.full_like(th, coef[0])
        for kh in range(1, nh + 1):
            r = r + coef[2 * kh - 1] * np.cos(kh * th) + coef[2 * kh] * np.sin(kh * th)
        P.samples = c + np.stack([r * np.cos(th), r * np.sin(th)], axis=1)
    P.finish()
    return P


# ---------------------------------------------------------------------------
# robots
def robot_random(rng):
    r = rng.uniform(0.02, 0.1)
    track = rng.uniform(0.1, 0.45)
    need = math.hypot(track / 2 + TYRE_HALF_WIDTH, r)
    R = max(need + rng.uniform(0.005, 0.08), rng.uniform(0.08, 0.3))
    cap = rng.uniform(0.5, 3.0)  # 0.75 r w_max
    w = min(1000.0, max(1.0, cap / (0.75 * r)))
    return {
        "wheel_radius": r4(r),
        "track_width": r4(track),
        "footprint_radius": r4(R),
        "offset": r4(rng.uniform(0.02, 0.25)),
        "max_wheel_speed": r4(w),
        "margin": r4(rng.uniform(0.0, 0.06)),
    }


# ---------------------------------------------------------------------------
# obstacles, static and moving
class Obstacle:
    """One [[obstacles]] entry: its C-space ellipse at time t and its TOML."""

    def __init__(
        self, name, center, a, b, angle, space, reach, motion=None, wform=False, subtable=False
    ):
        self.name = name
        self._W0 = None
        self.center0 = np.array([r4(center[0]), r4(center[1])])
        self.pa, self.pb = r4(a), r4(b)
        self.angle0 = r4(angle % 180.0)
        self.space = space
        self.motion = motion  # dict or None (static)
        self.wform = wform
        self.subtable = subtable
        if wform:  # axis-aligned C-space quadratic form
            self.kx, self.ky = r4(1.0 / (self.pa * self.pa)), r4(1.0 / (self.pb * self.pb))
            self.A, self.B, self.angle0 = 1 / math.sqrt(self.kx), 1 / math.sqrt(self.ky), 0.0
        elif space == "physical":
            self.A, self.B = grown_semi_axes(self.pa, self.pb, reach)
        else:
            self.A, self.B = self.pa, self.pb
        if motion is not None and motion["kind"] == "circle":
            m = motion
            ph = math.radians(m["phase_deg"])
            self.center0 = np.array(m["center"]) + m["radius"] * np.array(
                [math.cos(ph), math.sin(ph)]
            )
        if motion is not None and motion["kind"] == "polyline":
            self.center0 = np.array(motion["waypoints"][0], dtype=float)
            self._poly()

    def _poly(self):
        W = np.array(self.motion["waypoints"], dtype=float)
        seg = np.roll(W, -1, axis=0) - W
        self._pw, self._pseg = W, seg
        self._plen = np.linalg.norm(seg, axis=1)
        self._pcum = np.concatenate([[0.0], np.cumsum(self._plen)])

    @property
    def center0(self):
        return self._center0

    @center0.setter
    def center0(self, c):
        self._center0 = np.asarray(c, dtype=float)
        self._W0 = None

    @property
    def moving(self):
        return self.motion is not None

    def centers(self, t):
        """Centre at the times t (array) from the motion's definition."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        m = self.motion
        if m is None or m["kind"] == "rotation":
            return np.repeat(self.center0[None, :], len(t), axis=0)
        if m["kind"] == "linear":
            return self.center0[None, :] + t[:, None] * np.array(m["velocity"])[None, :]
        if m["kind"] == "circle":
            ang = math.radians(m["phase_deg"]) + 2 * np.pi * t / m["period_s"]
            return np.array(m["center"])[None, :] + m["radius"] * np.stack(
                [np.cos(ang), np.sin(ang)], axis=1
            )
        # polyline
        s = (m["speed"] * t) % self._pcum[-1]
        i = np.clip(np.searchsorted(self._pcum, s, side="right") - 1, 0, len(self._plen) - 1)
        f = (s - self._pcum[i]) / self._plen[i]
        return self._pw[i] + f[:, None] * self._pseg[i]

    def angles(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if self.motion is not None and self.motion["kind"] == "rotation":
            return self.angle0 + self.motion["rate_deg_s"] * t
        return np.full(len(t), self.angle0)

    def W(self, t=0.0):
        if t == 0.0:
            if self._W0 is None:
                self._W0 = Ellipse(self.center0, self.A, self.B, self.angle0)
            return self._W0
        return Ellipse(self.centers(t)[0], self.A, self.B, float(self.angles(t)[0]))

    def q_over_time(self, pts, times):
        """q of the C-space ellipse at each time for each point: (T, K)."""
        c = self.centers(times)
        ph = np.radians(self.angles(times))
        d = pts[None, :, :] - c[:, None, :]
        co, si = np.cos(ph)[:, None], np.sin(ph)[:, None]
        u = d[:, :, 0] * co + d[:, :, 1] * si
        v = -d[:, :, 0] * si + d[:, :, 1] * co
        return (u / self.A) ** 2 + (v / self.B) ** 2

    def max_speed(self):
        """Speed of the obstacle's fastest point (m/s)."""
        m = self.motion
        if m is None:
            return 0.0
        if m["kind"] == "linear":
            return float(np.hypot(*m["velocity"]))
        if m["kind"] == "circle":
            return 2 * math.pi * m["radius"] / abs(m["period_s"])
        if m["kind"] == "polyline":
            return float(m["speed"])
        return math.radians(abs(m["rate_deg_s"])) * max(self.A, self.B)

    def motion_toml(self):
        m = self.motion
        if m["kind"] == "linear":
            kv = [
                ("kind", '"linear"'),
                ("velocity", f"[{fmt(m['velocity'][0])}, {fmt(m['velocity'][1])}]"),
            ]
        elif m["kind"] == "circle":
            kv = [
                ("kind", '"circle"'),
                ("center", f"[{fmt(m['center'][0])}, {fmt(m['center'][1])}]"),
                ("radius", fmt(m["radius"])),
                ("period_s", fmt(m["period_s"])),
                ("phase_deg", fmt(m["phase_deg"])),
            ]
        elif m["kind"] == "polyline":
            wp = ", ".join(f"[{fmt(a)}, {fmt(b)}]" for a, b in m["waypoints"])
            kv = [("kind", '"polyline"'), ("waypoints", f"[{wp}]"), ("speed", fmt(m["speed"]))]
        else:
            kv = [("kind", '"rotation"'), ("rate_deg_s", fmt(m["rate_deg_s"]))]
        return kv

    def lines(self):
        out = ["[[obstacles]]", f'name = "{self.name}"']
        if self.wform:
            c = self.center0
            out.append(
                f'w = "{fmt(self.kx)}*{xs(c[0], "x")}^2 + {fmt(self.ky)}*{xs(c[1], "y")}^2 - 1"'
            )
        else:
            if self.motion is None or self.motion["kind"] in ("linear", "rotation"):
                out.append(f"center = [{fmt(self.center0[0])}, {fmt(self.center0[1])}]")
            out += [
                f"semi_axes = [{fmt(self.pa)}, {fmt(self.pb)}]",
                f"angle_deg = {fmt(self.angle0)}",
            ]
            if self.space == "physical":
                out.append('space = "physical"')
        if self.motion is not None:
            kv = self.motion_toml()
            if self.subtable:
                out += ["", "[obstacles.motion]"] + [f"{k} = {v}" for k, v in kv]
            else:
                out.append("motion = { " + ", ".join(f"{k} = {v}" for k, v in kv) + " }")
        return out


def obstacle_size(rng, reach, scale, aspect=(1.0, 2.5)):
    """C-space semi-axes (a >= b) that validate's thinness check accepts:
    b >= reach + 6 cm and a tip curvature radius b^2/a >= 0.45 reach."""
    b = reach + rng.uniform(0.06, 0.45) * scale
    a = min(b * rng.uniform(*aspect), b * b / (0.45 * reach))
    return max(a, b), b


def make_obstacle(
    rng, name, center, reach, scale, motion=None, aspect=(1.0, 2.5), angle=None, allow_w=True
):
    """An obstacle of random size and space; the C-space ellipse is what matters."""
    a, b = obstacle_size(rng, reach, scale, aspect)
    space = "physical" if rng.random() < 0.3 else "cspace"
    if space == "physical":
        a, b = max(0.05, a - reach), max(0.01, b - reach)
    if angle is None:
        angle = rng.uniform(0, 180)
    wform = (
        allow_w
        and space == "cspace"
        and rng.random() < 0.12
        and (motion is None or motion["kind"] == "linear")
    )
    if wform and rng.random() < 0.5:
        a, b = b, a
    subtable = motion is not None and rng.random() < 0.3
    return Obstacle(
        name,
        center,
        max(a, b) if not wform else a,
        min(a, b) if not wform else b,
        angle,
        space,
        reach,
        motion,
        wform,
        subtable,
    )


class Ctx:
    """What the builders share: the path, the start, the robot's (rough) schedule."""

    def __init__(self, rng, P, start, vp, sgn, cap, reach, scale, duration, buffer):
        self.P, self.start, self.vp, self.sgn, self.cap = P, start, vp, sgn, cap
        self.reach, self.scale, self.duration, self.buffer = reach, scale, duration, buffer
        i, D = P.nearest(start)
        # a rough guess of when and where the robot lands on the path: a capped
        # approach at half the cap, landing half the distance ahead of the
        # nearest point in the patrol direction (the law has a tangential part)
        self.t_reach = 1.5 + D / (0.5 * cap)
        self.s_land = P.s[i] + sgn * 0.5 * D
        self.lap = P.L / vp

    def robot_at(self, t):
        """Where the robot should be on the path at time t (after landing)."""
        return self.P.at(self.s_land + self.sgn * self.vp * max(0.0, t - self.t_reach))

    def meet_time(self, rng):
        lo = self.t_reach + 0.5
        hi = min(self.duration - 3.0, lo + min(self.lap, 12.0))
        return float(rng.uniform(lo, max(lo + 0.5, hi)))


def ok_at_zero(ctx, obs, others, path_clear=True, slack=0.03):
    """t = 0: the start `buffer` outside, no overlap with the others, and
    (path_clear) the path inside the kept set of all obstacles at t = 0."""
    W = obs.W(0.0)
    if not clear_of(W, ctx.start, ctx.buffer + 0.003):
        return False
    for o in others:
        if not apart(W, o.W(0.0)):
            return False
    if path_clear:
        h = shield(ctx.P.samples, [W] + [o.W(0.0) for o in others], ctx.buffer)
        if not (np.all(np.isfinite(h)) and h.max() <= 1.0 / (1.0 + slack)):
            return False
    return True


def static_path_ok(ctx, obs, others, slack=0.05):
    """A static obstacle: the path inside the kept set (for all time), start clear."""
    return ok_at_zero(ctx, obs, others, True, slack)


def first_meet(ctx, obs, pts=None, t_end=None):
    """First time (0.2 s grid) at which the C-space ellipse covers a point of
    pts (default: the path)."""
    if not obs.moving:
        return None
    pts = ctx.P.coarse if pts is None else np.atleast_2d(pts)
    times = np.arange(0.0, (t_end or ctx.duration) + 1e-9, 0.2)
    q = obs.q_over_time(pts, times)
    hit = np.nonzero(q.min(axis=1) <= 1.0)[0]
    return float(times[hit[0]]) if len(hit) else None


# --- single moving obstacles ------------------------------------------------
def linear_meeting(rng, ctx, name, rel_angle, frac, others, lateral=0.5):
    """A linear obstacle at the robot's guessed position at a guessed meeting
    time, its velocity at rel_angle degrees from the patrol direction."""
    for _ in range(30):
        tm = ctx.meet_time(rng)
        q, tan, nrm = ctx.robot_at(tm)
        d = ctx.sgn * tan
        v = frac * ctx.vp
        vel = rot(d, rel_angle + rng.uniform(-8, 8)) * v
        vel = np.array([r4(vel[0]), r4(vel[1])])
        along = math.degrees(math.atan2(vel[1], vel[0]))
        probe = make_obstacle(
            rng,
            name,
            [0, 0],
            ctx.reach,
            ctx.scale,
            {"kind": "linear", "velocity": list(vel)},
            angle=along + (0 if rng.random() < 0.6 else rng.uniform(0, 180)),
        )
        c_meet = q + nrm * rng.uniform(-lateral, lateral) * probe.B
        probe.center0 = np.array([r4(v_) for v_ in c_meet - vel * tm])
        if ok_at_zero(ctx, probe, others):
            return probe
    return None


def circling(rng, ctx, name, frac, others, variant=None):
    P = ctx.P
    variant = variant or pick(rng, [("outside", 0.4), ("inside", 0.3), ("on", 0.3)])
    for _ in range(30):
        probe = make_obstacle(rng, name, [0, 0], ctx.reach, ctx.scale, None, aspect=(1.0, 1.8))
        e = rng.uniform(0.0, 0.4) * ctx.scale
        if variant == "outside":
            R = P.rmax + probe.B + ctx.buffer + e
        elif variant == "inside":
            R = P.rmin - probe.B - ctx.buffer - e
            if R < probe.A + 0.1:
                variant = "outside"
                continue
        else:
            R = P.rmean + rng.uniform(-0.5, 0.5) * probe.B
        v = frac * ctx.vp
        R = r4(R)
        period = r4(2 * math.pi * R / v * (1 if rng.random() < 0.5 else -1))
        phase = r4(rng.uniform(0, 360))
        motion = {
            "kind": "circle",
            "center": [r4(P.center[0]), r4(P.center[1])],
            "radius": R,
            "period_s": period,
            "phase_deg": phase,
        }
        o = Obstacle(
            name,
            [0, 0],
            probe.pa,
            probe.pb,
            probe.angle0,
            probe.space,
            ctx.reach,
            motion,
            subtable=rng.random() < 0.3,
        )
        if ok_at_zero(ctx, o, others, path_clear=variant != "on"):
            o.note = f"ring={variant}"
            return o
    return None


def rotating(rng, ctx, name, frac, others):
    """An elongated ellipse next to the path, along the tangent at t = 0; in
    the sweep variant its tip crosses the path when it points at it, timed
    (when a whole number of half-turns allows) for the robot's guessed arrival."""
    P = ctx.P
    variant = "sweep" if rng.random() < 0.65 else "miss"
    for _ in range(40):
        tm = ctx.meet_time(rng)
        q, tan, nrm = ctx.robot_at(tm) if variant == "sweep" else P.at(rng.uniform(0, P.L))
        side = 1.0 if rng.random() < 0.65 else -1.0
        if rng.random() < 0.5:  # a thin physical plank
            pa, pb = rng.uniform(0.4, 1.6) * ctx.scale, rng.uniform(0.02, 0.12)
            space = "physical"
            A, B = grown_semi_axes(r4(pa), r4(pb), ctx.reach)
        else:
            B = ctx.reach + rng.uniform(0.06, 0.3) * ctx.scale
            A = min(B * rng.uniform(2.5, 6.0), B * B / (0.45 * ctx.reach))
            pa, pb, space = A, B, "cspace"
        if variant == "sweep":
            lo_d = B + ctx.buffer + 0.05  # the path clear at t = 0 (the long axis along it)
            dist = rng.uniform(lo_d, max(lo_d + 0.05, lo_d + 0.5 * (A - lo_d)))
        else:
            dist = A + ctx.buffer + rng.uniform(0.02, 0.3)
        ctr = q + side * nrm * dist
        ang = math.degrees(math.atan2(tan[1], tan[0])) + rng.uniform(-10, 10)
        sign = 1 if rng.random() < 0.5 else -1
        omega = frac * ctx.vp / A  # rad/s of the tip speed asked
        if variant == "sweep":
            # a quarter turn plus k half-turns by tm, if that keeps the tip speed in 0.1-1.0 vp
            ks = [
                k
                for k in range(0, 12)
                if 0.1 * ctx.vp / A <= (math.pi / 2 + k * math.pi) / tm <= ctx.vp / A
            ]
            if ks and frac <= 1.0:
                k = ks[int(rng.integers(len(ks)))]
                omega = (math.pi / 2 + k * math.pi) / tm
        rate = math.degrees(omega) * sign
        o = Obstacle(
            name,
            ctr,
            pa,
            pb,
            ang,
            space,
            ctx.reach,
            {"kind": "rotation", "rate_deg_s": r4(rate)},
            subtable=rng.random() < 0.3,
        )
        if abs(o.motion["rate_deg_s"]) < 1e-4:
            continue
        if ok_at_zero(ctx, o, others):
            o.note = f"rot={variant}"
            return o
    return None


def polyline(rng, ctx, name, frac, others):
    for _ in range(30):
        tm = ctx.meet_time(rng)
        q, tan, nrm = ctx.robot_at(tm)
        probe = make_obstacle(
            rng, name, [0, 0], ctx.reach, ctx.scale, None, aspect=(1.0, 2.0), allow_w=False
        )
        side = 1.0 if rng.random() < 0.6 else -1.0
        far = probe.A + ctx.buffer + rng.uniform(0.1, 1.5) * ctx.scale
        through = probe.A + rng.uniform(0.0, 1.0) * ctx.scale
        a_pt = q + side * nrm * far
        b_pt = q - side * nrm * through
        npts = int(rng.choice([2, 3, 3, 4, 5]))
        if npts == 2:
            wp = [a_pt, b_pt]
        else:  # a loop through a_pt and b_pt, bulging along the tangent
            wp = [a_pt]
            for k in range(1, npts):
                f = k / npts
                mid = a_pt + (b_pt - a_pt) * (0.5 - 0.5 * math.cos(2 * math.pi * f))
                wp.append(mid + tan * math.sin(2 * math.pi * f) * rng.uniform(0.3, 1.5) * ctx.scale)
        wp = [[r4(p[0]), r4(p[1])] for p in wp]
        if (
            min(np.linalg.norm(np.array(wp[k]) - np.array(wp[k - 1])) for k in range(len(wp)))
            < 0.05
        ):
            continue
        motion = {"kind": "polyline", "waypoints": wp, "speed": r4(frac * ctx.vp)}
        o = Obstacle(
            name,
            [0, 0],
            probe.pa,
            probe.pb,
            probe.angle0,
            probe.space,
            ctx.reach,
            motion,
            subtable=rng.random() < 0.3,
        )
        if ok_at_zero(ctx, o, others):
            o.note = f"poly={npts}"
            return o
    return None


def toward_point(rng, ctx, name, frac, others, target, t_hit, early):
    """A linear obstacle whose centre passes (near) target at about t_hit; the
    early ones start 5 cm - 1 m outside the start's buffer, half of them coming
    from the path's side (head-on with the robot's way to the path)."""
    i, _ = ctx.P.nearest(target)
    to_path = ctx.P.samples[i] - target
    to_path = to_path / (np.linalg.norm(to_path) + 1e-12)
    from_path = early and rng.random() < 0.5
    for _ in range(40):
        u = (
            rot(to_path, rng.uniform(-40, 40))
            if from_path
            else rot(np.array([1.0, 0.0]), rng.uniform(0, 360))
        )
        v = frac * ctx.vp
        vel = -u * v
        vel = np.array([r4(vel[0]), r4(vel[1])])
        probe = make_obstacle(
            rng, name, [0, 0], ctx.reach, ctx.scale, {"kind": "linear", "velocity": list(vel)}
        )
        lat = rot(u, 90) * rng.uniform(-0.6, 0.6) * probe.B
        if early:
            gap = ctx.buffer + rng.uniform(0.05, 1.0)
            e0 = Ellipse([0, 0], probe.A, probe.B, probe.angle0)
            ext = float(np.max(e0.boundary @ (-u)))  # support in the direction of the start
            c0 = target + u * (gap + ext) + lat
        else:
            c0 = target + u * v * t_hit + lat
        probe.center0 = np.array([r4(c0[0]), r4(c0[1])])
        if ok_at_zero(ctx, probe, others):
            probe.note = "from_path" if from_path else "any_side"
            return probe
    return None


def squeeze(rng, ctx, frac, others):
    """A static obstacle beside the path and a moving one closing the gap from
    the other side (back and forth on a two-point polyline)."""
    for _ in range(40):
        tm = ctx.meet_time(rng)
        q, tan, nrm = ctx.robot_at(tm)
        side = 1.0 if rng.random() < 0.6 else -1.0
        S = make_obstacle(
            rng,
            "S1",
            [0, 0],
            ctx.reach,
            ctx.scale,
            None,
            aspect=(1.0, 2.0),
            allow_w=False,
            angle=math.degrees(math.atan2(tan[1], tan[0])),
        )
        e1 = rng.uniform(0.03, 0.2) * ctx.scale
        S.center0 = np.array([r4(v_) for v_ in q + side * nrm * (S.B + ctx.buffer + e1)])
        if not static_path_ok(ctx, S, others, slack=0.02):
            continue
        closes = rng.random() < 0.3
        if closes:
            gap = rng.choice([-0.1, 0.0, 0.5 * ctx.buffer, ctx.buffer])
        else:
            gap = 2 * ctx.buffer + rng.choice([0.0, 0.02, 0.05, 0.1, 0.2, 0.4]) * ctx.scale
        M = make_obstacle(
            rng,
            "M1",
            [0, 0],
            ctx.reach,
            ctx.scale,
            None,
            aspect=(1.0, 2.0),
            allow_w=False,
            angle=math.degrees(math.atan2(tan[1], tan[0])),
        )
        # S's boundary is e1 + buffer beyond the path, so M's near boundary is
        # gap - (e1 + buffer) beyond it on the other side
        near_off = gap - (e1 + ctx.buffer)
        near = q - side * nrm * (M.B + near_off)
        far = near - side * nrm * rng.uniform(0.6, 2.0) * ctx.scale
        wp = [[r4(far[0]), r4(far[1])], [r4(near[0]), r4(near[1])]]
        motion = {"kind": "polyline", "waypoints": wp, "speed": r4(frac * ctx.vp)}
        M = Obstacle(
            "M1",
            [0, 0],
            M.pa,
            M.pb,
            M.angle0,
            M.space,
            ctx.reach,
            motion,
            False,
            rng.random() < 0.3,
        )
        if not ok_at_zero(ctx, M, [*others, S]):
            continue
        # the gap at the moment M is nearest (t = |far - near| / speed)
        tn = float(np.linalg.norm(np.array(wp[1]) - np.array(wp[0]))) / M.motion["speed"]
        g = boundary_gap(S.W(0.0), M.W(tn))
        M.note = f"gap={fmt(g)} closes={'yes' if closes else 'no'}"
        return S, M
    return None


SINGLE_KINDS = ["head-on", "from-behind", "crossing", "circling", "rotating", "polyline"]


def single(rng, ctx, kind, name, frac, others, ring=None):
    if kind == "head-on":
        return linear_meeting(rng, ctx, name, 180.0 + rng.uniform(-25, 25), frac, others)
    if kind == "from-behind":
        return linear_meeting(rng, ctx, name, rng.uniform(-40, 40), frac, others)
    if kind == "crossing":
        return linear_meeting(
            rng, ctx, name, rng.choice([-1, 1]) * (90 + rng.uniform(-45, 45)), frac, others
        )
    if kind == "circling":
        return circling(rng, ctx, name, frac, others, ring)
    if kind == "rotating":
        return rotating(rng, ctx, name, frac, others)
    return polyline(rng, ctx, name, frac, others)


def place_static(rng, ctx, scene, n, attempts=200):
    placed = 0
    for _ in range(attempts):
        if placed >= n:
            break
        ang = rng.uniform(0, 2 * np.pi)
        rad = rng.uniform(0.0, ctx.P.rmax * 1.9 + 1.5 * ctx.scale)
        ctr = ctx.P.center + rad * np.array([math.cos(ang), math.sin(ang)])
        o = make_obstacle(
            rng, f"S{sum(1 for x in scene if not x.moving) + 1}", ctr, ctx.reach, ctx.scale
        )
        if static_path_ok(ctx, o, scene):
            scene.append(o)
            placed += 1
    return placed


def polar_start(rng, P, scale, inside_ok=True, near=(0.3, 2.5)):
    ang = rng.uniform(0, 2 * np.pi)
    u = np.array([math.cos(ang), math.sin(ang)])
    j = int(np.argmax((P.samples - P.center) @ u))
    rp = float(np.linalg.norm(P.samples[j] - P.center))
    if inside_ok and rng.random() < 0.2:
        rad = rng.uniform(0.35, 0.75) * rp
    else:
        rad = rp + rng.uniform(*near) * scale
    return P.center + rad * u


# ---------------------------------------------------------------------------
def frac_range(rng, cls):
    if cls == "from-behind":
        return float(rng.uniform(0.5, 1.0))
    return float(rng.uniform(0.1, 1.0))


def build(seed: int, index: int) -> str | None:
    rng = np.random.default_rng([seed, index])
    cls = pick(rng, CLASSES)
    hmode = pick(rng, HEADING_MODES)

    # robot: default (60 %) or random within the documented ranges
    if rng.random() < 0.6:
        robot = dict(DEFAULT_ROBOT)
        write_robot = rng.random() < 0.3
    else:
        robot = robot_random(rng)
        write_robot = True
    reach = robot["footprint_radius"] + robot["offset"] + robot["margin"]
    cap = 0.75 * robot["wheel_radius"] * robot["max_wheel_speed"]
    scale = max(1.0, reach / 0.3)
    buffer = BUFFER

    # patrol speed: u_p on the unit circle (|g| = 1 on it: the speed is |u_p|), else `speed`
    use_up = reach <= 0.3 and rng.random() < 0.2
    kind = "unit-circle" if use_up else PATH_KINDS[int(rng.integers(len(PATH_KINDS)))]
    P = make_path(rng, scale, kind)
    if use_up:
        asked = r4(rng.uniform(0.3, 1.5) * (1 if rng.random() < 0.6 else -1))
    else:
        asked = r4(rng.uniform(0.3, 1.0) * cap * (1 if rng.random() < 0.6 else -1))
    if asked == 0:
        asked = 0.5
    vp = min(abs(asked), cap)
    sgn = 1.0 if asked > 0 else -1.0
    duration = r4(round(rng.uniform(20.0, 25.0) * 2) / 2)

    scene = None
    start = None
    notes = []
    for _attempt in range(20):
        start = polar_start(rng, P, scale, inside_ok=cls not in ("squeeze",))
        start = np.array([r4(start[0]), r4(start[1])])
        if np.linalg.norm(start - P.center) < 0.25 * max(P.rmin, 0.2):
            continue
        ctx = Ctx(rng, P, start, vp, sgn, cap, reach, scale, duration, buffer)
        scene = []
        notes = []
        if cls in SINGLE_KINDS or cls in ("negative-control", "static-control"):
            k = "head-on" if cls in ("negative-control", "static-control") else cls
            o = single(rng, ctx, k, "M1", frac_range(rng, cls), scene)
            if o is None:
                continue
            scene.append(o)
            place_static(rng, ctx, scene, int(rng.integers(0, 3)))
            if cls == "static-control":
                o.motion = None
                o.subtable = False
                o.name = "S0"
        elif cls == "several":
            n = int(rng.integers(2, 5))
            for k in range(n):
                kk = SINGLE_KINDS[int(rng.integers(len(SINGLE_KINDS)))]
                ring = "outside" if rng.random() < 0.6 else "inside"  # never on the path at t = 0
                o = single(rng, ctx, kk, f"M{k + 1}", frac_range(rng, kk), scene, ring)
                if o is not None:
                    scene.append(o)
            if sum(o.moving for o in scene) < 2:
                continue
            place_static(rng, ctx, scene, int(rng.integers(0, 7)))
        elif cls in ("start-early", "start-later"):
            early = cls == "start-early"
            t_hit = float(rng.uniform(2.0, 12.0))
            o = toward_point(rng, ctx, "M1", frac_range(rng, cls), scene, start, t_hit, early)
            if o is None:
                continue
            scene.append(o)
            place_static(rng, ctx, scene, int(rng.integers(0, 3)))
            th = first_meet(ctx, o, pts=start)
            notes.append(f"covers_start={fmt(th) if th is not None else 'never'}")
        elif cls == "squeeze":
            r = squeeze(rng, ctx, frac_range(rng, cls), scene)
            if r is None:
                continue
            scene += list(r)
            place_static(rng, ctx, scene, int(rng.integers(0, 3)))
        elif cls == "fast-refuse":
            factor = float(rng.uniform(1.2, 4.0))
            kk = pick(
                rng,
                [
                    ("head-on", 0.25),
                    ("crossing", 0.15),
                    ("circling", 0.2),
                    ("rotating", 0.15),
                    ("polyline", 0.1),
                    ("start-early", 0.15),
                ],
            )
            # the obstacle's fastest point runs at factor x the robot's top speed
            frac = factor * cap / vp
            if kk == "start-early":
                o = toward_point(rng, ctx, "M1", frac, scene, start, 5.0, True)
            else:
                o = single(rng, ctx, kk, "M1", frac, scene, "outside")
            if o is None:
                continue
            scene.append(o)
            place_static(rng, ctx, scene, int(rng.integers(0, 3)))
            notes.append(f"fast={kk} x{fmt(factor)}cap")
        if scene:
            break
    if not scene:
        return None

    moving = [o for o in scene if o.moving]
    statics = [o for o in scene if not o.moving]
    if cls not in CONTROL_CLASSES and not moving:
        return None
    vmax = max([o.max_speed() for o in moving], default=0.0)
    for o in moving:
        if getattr(o, "note", None):
            notes.append(f"{o.name}:{o.note}")
    meets = [first_meet(ctx, o) for o in moving]
    meets = [m for m in meets if m is not None]
    notes.append(f"meets_path={fmt(min(meets)) if meets else 'never'}")
    notes.append(f"t_meet_guess>={fmt(ctx.t_reach)}")

    # heading
    theta = None
    if hmode == "at-obstacle":
        W = min((o.W(0.0) for o in scene), key=lambda e: e.distance(start))
        tgt = W.nearest(start)
        theta = math.degrees(math.atan2(tgt[1] - start[1], tgt[0] - start[0]))
    elif hmode == "uniform":
        theta = rng.uniform(-180, 180)
    if theta is not None:
        theta = (theta + 180.0) % 360.0 - 180.0

    ctrl = [f"u_p = {fmt(asked)}"] if use_up else [f"speed = {fmt(asked)}"]
    if rng.random() < 0.8:
        rate = r4(math.exp(rng.uniform(math.log(50.0), math.log(1000.0))))
        if rng.random() < 0.15:
            rate = float(rng.choice([50.0, 1000.0]))
        ctrl.append(f"control_rate_hz = {fmt(rate)}")
    if cls == "negative-control":
        ctrl.append("avoidance = false")

    kinds = sorted({o.motion["kind"] for o in moving})
    name = f"mov-s{seed}-{index:05d}-{cls}"
    desc = (
        f"class={cls} moving={len(moving)} static={len(statics)} "
        f"vmax={fmt(vmax / vp)}xvp vp={fmt(vp)} path={P.kind} "
        f"motions={','.join(kinds) or 'none'} heading={hmode} "
        f"reach={fmt(reach)} cap={fmt(cap)} " + " ".join(notes)
    )
    out = [
        f'name = "{name}"',
        f'description = "{desc}"',
        f"duration_s = {fmt(duration)}",
        "",
        "[path]",
    ]
    out += P.lines
    out += ["", "[start]", f"x = {fmt(start[0])}", f"y = {fmt(start[1])}"]
    if theta is not None:
        out.append(f"theta_deg = {fmt(theta)}")
    out += ["", "[control]", *ctrl]
    if write_robot:
        out += ["", "[robot]"] + [f"{k} = {fmt(v)}" for k, v in robot.items()]
    for o in scene:
        out += ["", *o.lines()]
    return "\n".join(out) + "\n"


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
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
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
