#!/usr/bin/env python3
"""An independent adversarial family of patrolnav scenarios for the MuJoCo robot.

Written from the documentation only (README.md, docs/*.md, models/robot.xml and
the built-in scenarios); it does not import patrolnav.  Each scene is a TOML
text a user might plausibly write, built to stress the *physical* robot's safety
guarantee (never touch an obstacle, never let the controlled point enter a
C-space ellipse W_i):

* starts just outside the 5 cm safety buffer at the tips and flanks of
  elongated, rotated ellipses; obstacles between the start and the path;
  narrow gaps; obstacles a few cm beyond the buffer from the path;
* headings uniform, straight at the nearest obstacle, or straight against the
  (approximate) initial direction of the field;
* patrol speeds up to the wheel cap 0.75 r w_max and beyond, both signs;
  `u_p` gains far above what the wheels can do; control rates 50-1000 Hz;
* robot sizes across the documented ranges (large robots included);
* physical obstacles, thin ones (1-3 cm thick), many obstacles (10-20).

Every scene's description starts with ``class=<stress class> heading=<mode>``.

    python tests/families/independent_robot_family.py --seed 0 --count 2400 -o DIR

Deterministic: the same seed and count give the same bytes (scene i depends on
``numpy.random.default_rng([seed, i])`` only).
"""

from __future__ import annotations

import argparse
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

# stress classes and their shares (weights, normalised below)
CLASSES = [
    ("uniform", 0.08),
    ("heading-at-obstacle", 0.10),
    ("start-tip", 0.11),
    ("start-flank", 0.08),
    ("obstacle-between", 0.11),
    ("narrow-gap", 0.08),
    ("near-path", 0.09),
    ("fast", 0.08),
    ("low-rate", 0.05),
    ("large-robot", 0.07),
    ("thin-physical", 0.07),
    ("many-obstacles", 0.06),
    ("negative-control", 0.02),
]
HEADING_MODES = [("uniform", 0.35), ("at-obstacle", 0.35), ("against-field", 0.22), ("omitted", 0.08)]
PATH_KINDS = ["circle", "ellipse", "quartic", "waypoints", "radius_fourier"]


def fmt(v: float) -> str:
    """A short decimal (TOML float) for v."""
    s = f"{float(v):.4f}".rstrip("0")
    if s.endswith("."):
        s += "0"
    if s in ("-0.0",):
        s = "0.0"
    return s


def r4(v: float) -> float:
    return float(fmt(v))


def pick(rng, table):
    names = [n for n, _ in table]
    w = np.array([x for _, x in table], dtype=float)
    return names[int(rng.choice(len(names), p=w / w.sum()))]


# ---------------------------------------------------------------------------
# ellipses (C-space W = {q(x) <= 1}, q the normalised quadratic form)
class Ellipse:
    def __init__(self, center, a, b, angle_deg):
        self.m = np.asarray(center, dtype=float)
        self.a, self.b = float(a), float(b)
        self.phi = math.radians(angle_deg)
        c, s = math.cos(self.phi), math.sin(self.phi)
        self.R = np.array([[c, -s], [s, c]])
        self.t = np.linspace(0.0, 2 * np.pi, 4096, endpoint=False)
        loc = np.stack([self.a * np.cos(self.t), self.b * np.sin(self.t)], axis=1)
        self.boundary = loc @ self.R.T + self.m

    def q(self, x):
        x = np.atleast_2d(x) - self.m
        loc = x @ self.R
        return (loc[:, 0] / self.a) ** 2 + (loc[:, 1] / self.b) ** 2

    def point(self, t):
        return self.m + self.R @ np.array([self.a * math.cos(t), self.b * math.sin(t)])

    def normal(self, t):
        n = self.R @ np.array([math.cos(t) / self.a, math.sin(t) / self.b])
        return n / np.linalg.norm(n)

    def distance(self, x):
        """Euclidean distance from x (outside) to the ellipse (dense boundary + refinement)."""
        x = np.asarray(x, dtype=float)
        if self.q(x)[0] <= 1.0:
            return -1.0
        d = np.hypot(*(self.boundary - x).T)
        i = int(np.argmin(d))
        lo, hi = self.t[i] - 2 * np.pi / 4096, self.t[i] + 2 * np.pi / 4096
        for _ in range(40):  # golden-ish ternary search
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


def grown_semi_axes(a, b, g):
    """C-space semi-axes of a physical ellipse grown by the reach g: the ellipse
    (a + d, b + d) with the smallest d that holds the offset curve (matches what
    `patrolnav validate` prints for physical obstacles)."""
    t = np.linspace(0.0, np.pi / 2, 2000)
    x, y = a * np.cos(t), b * np.sin(t)
    nx, ny = b * np.cos(t), a * np.sin(t)
    nn = np.hypot(nx, ny)
    X, Y = x + g * nx / nn, y + g * ny / nn
    lo, hi = g, 10 * g + a + b
    for _ in range(60):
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


# ---------------------------------------------------------------------------
# paths: a dense sample of the curve, its centre (the singular set), the TOML
def star_samples(center, rfun, n=2048):
    th = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = rfun(th)
    return np.asarray(center) + np.stack([r * np.cos(th), r * np.sin(th)], axis=1)


def radial_root(pfun, c, th, rmax):
    u = np.stack([np.cos(th), np.sin(th)], axis=1)
    lo = np.zeros(len(th))
    hi = np.full(len(th), rmax)
    for _ in range(60):
        mid = (lo + hi) / 2
        val = pfun(c + mid[:, None] * u)
        inside = val < 0
        lo = np.where(inside, mid, lo)
        hi = np.where(inside, hi, mid)
    return (lo + hi) / 2


def periodic_spline(points, n=4096):
    """Periodic cubic spline through the points, centripetal parameter (docs/paths.md step 1)."""
    P = np.asarray(points, dtype=float)
    N = len(P)
    d = np.linalg.norm(np.roll(P, -1, axis=0) - P, axis=1) ** 0.5
    h = d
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
        s = np.linspace(0, h[i], per, endpoint=False)[:, None]
        hi = h[i]
        seg = (M[i] * (hi - s) ** 3 / (6 * hi) + M[j] * s**3 / (6 * hi)
               + (P[i] / hi - M[i] * hi / 6) * (hi - s) + (P[j] / hi - M[j] * hi / 6) * s)
        out.append(seg)
    return np.concatenate(out)


class Path:
    """kind, toml lines, samples (K,2), centre, p(x) (negative inside), approximate g(x)."""


def make_path(rng, scale):
    kind = PATH_KINDS[int(rng.integers(len(PATH_KINDS)))]
    P = Path()
    P.kind = kind
    cx, cy = (r4(v) for v in rng.uniform(-0.6, 0.6, 2) * scale) if rng.random() < 0.5 else (0.0, 0.0)
    c = np.array([cx, cy])
    P.center = c

    def xs(v, name):
        if v == 0:
            return name
        return f"({name} - {fmt(v)})" if v > 0 else f"({name} + {fmt(-v)})"

    X, Y = xs(cx, "x"), xs(cy, "y")
    if kind == "circle":
        r = r4(rng.uniform(1.0, 3.0) * scale)
        rr = r4(r * r)
        if rng.random() < 0.5:
            expr = f"{X}^2 + {Y}^2 - {fmt(rr)}"
            P.pfun = lambda x: (x[:, 0] - cx) ** 2 + (x[:, 1] - cy) ** 2 - rr
        else:
            expr = f"{X}^2/{fmt(rr)} + {Y}^2/{fmt(rr)} - 1"
            P.pfun = lambda x: ((x[:, 0] - cx) ** 2 + (x[:, 1] - cy) ** 2) / rr - 1
        P.degree = 2
    elif kind == "ellipse":
        A = rng.uniform(1.2, 3.5) * scale
        B = A * rng.uniform(0.35, 0.9)
        if rng.random() < 0.5:
            A, B = B, A
        A2, B2 = r4(A * A), r4(B * B)
        expr = f"{X}^2/{fmt(A2)} + {Y}^2/{fmt(B2)} - 1"
        P.pfun = lambda x: (x[:, 0] - cx) ** 2 / A2 + (x[:, 1] - cy) ** 2 / B2 - 1
        P.degree = 2
    else:
        pass
    if kind == "quartic":
        A = rng.uniform(1.2, 3.0) * scale
        B = A * rng.uniform(0.45, 1.0)
        A4, B4 = r4(A**4), r4(B**4)
        k = r4(rng.uniform(0.0, 1.0)) if rng.random() < 0.4 else 0.0
        AB = r4(A * A * B * B)
        expr = f"{X}^4/{fmt(A4)} + {Y}^4/{fmt(B4)} - 1"
        if k:
            expr = f"{X}^4/{fmt(A4)} + {fmt(k)}*{X}^2*{Y}^2/{fmt(AB)} + {Y}^4/{fmt(B4)} - 1"
        P.pfun = lambda x: ((x[:, 0] - cx) ** 4 / A4 + k * (x[:, 0] - cx) ** 2 * (x[:, 1] - cy) ** 2 / AB
                            + (x[:, 1] - cy) ** 4 / B4 - 1)
        P.degree = 4
    if kind in ("circle", "ellipse", "quartic"):
        P.lines = [f'expressions = ["{expr}"]']
        th = np.linspace(0, 2 * np.pi, 2048, endpoint=False)
        r = radial_root(P.pfun, c, th, 20 * scale)
        P.samples = c + np.stack([r * np.cos(th), r * np.sin(th)], axis=1)
        P.rmin, P.rmax = float(r.min()), float(r.max())
    elif kind == "waypoints":
        n = int(rng.integers(5, 13))
        th = np.sort(rng.uniform(0, 2 * np.pi, n))
        # keep angular gaps reasonable
        th = np.linspace(0, 2 * np.pi, n, endpoint=False) + rng.uniform(-0.25, 0.25, n) * (2 * np.pi / n)
        th += rng.uniform(0, 2 * np.pi)
        base = rng.uniform(1.3, 3.0) * scale
        rad = base * rng.uniform(0.75, 1.25, n)
        pts = [(r4(cx + rr * math.cos(t)), r4(cy + rr * math.sin(t))) for rr, t in zip(rad, th)]
        P.lines = ["waypoints = [" + ", ".join(f"[{fmt(a)}, {fmt(b)}]" for a, b in pts) + "]"]
        if cx or cy or rng.random() < 0.3:
            P.lines.append(f"center = [{fmt(cx)}, {fmt(cy)}]")
        else:
            # the default centre is the polygon's area centroid
            Q = np.array(pts)
            x0, y0 = Q[:, 0], Q[:, 1]
            x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
            cr = x0 * y1 - x1 * y0
            area = cr.sum() / 2
            c = np.array([((x0 + x1) * cr).sum() / (6 * area), ((y0 + y1) * cr).sum() / (6 * area)])
            P.center = c
        P.samples = periodic_spline(pts)
        rr_ = np.linalg.norm(P.samples - P.center, axis=1)
        P.rmin, P.rmax = float(rr_.min()), float(rr_.max())
        P.degree = 0
    elif kind == "radius_fourier":
        a0 = r4(rng.uniform(1.3, 3.0) * scale)
        nh = int(rng.integers(1, 5))
        coef = [a0]
        budget = 0.35 * a0
        for kh in range(1, nh + 1):
            amp = rng.uniform(0, budget / (nh * kh ** 0.5))
            ph = rng.uniform(0, 2 * np.pi)
            coef += [r4(amp * math.cos(ph)), r4(amp * math.sin(ph))]
        P.lines = ["radius_fourier = [" + ", ".join(fmt(v) for v in coef) + "]"]
        if cx or cy:
            P.lines.append(f"center = [{fmt(cx)}, {fmt(cy)}]")

        def rfun(t, coef=coef):
            r = np.full_like(t, coef[0])
            for kh in range(1, (len(coef) - 1) // 2 + 1):
                r = r + coef[2 * kh - 1] * np.cos(kh * t) + coef[2 * kh] * np.sin(kh * t)
            return r

        P.samples = star_samples(c, rfun)
        rr_ = np.linalg.norm(P.samples - c, axis=1)
        P.rmin, P.rmax = float(rr_.min()), float(rr_.max())
        P.degree = 0
    if kind in ("waypoints", "radius_fourier"):
        th_s = np.arctan2(*(P.samples - P.center).T[::-1])
        r_s = np.linalg.norm(P.samples - P.center, axis=1)
        order = np.argsort(th_s)
        th_s, r_s = th_s[order], r_s[order]

        def pfun(x, th_s=th_s, r_s=r_s, c=P.center):
            X_ = x - c
            t = np.arctan2(X_[:, 1], X_[:, 0])
            r = np.interp(t, th_s, r_s, period=2 * np.pi)
            return (X_ ** 2).sum(axis=1) / r**2 - 1

        P.pfun = pfun
    return P


def grad(fun, x, h=1e-6):
    x = np.atleast_2d(np.asarray(x, dtype=float))
    ex, ey = np.array([[h, 0.0]]), np.array([[0.0, h]])
    return np.stack([(fun(x + ex) - fun(x - ex)) / (2 * h), (fun(x + ey) - fun(x - ey)) / (2 * h)], axis=1)


def approx_field(P, ells, start, speed, u_p, delta):
    """Approximate initial direction of the closed loop (17) at the start, from the
    formulas of the README and docs/paths.md (g ~ J grad p, f_n = -2 Lambda p grad p/|grad p|^2,
    Lambda ~ p + 1, rule (14)'s sigma, beta = sum 1/w_i)."""
    x = np.atleast_2d(start)
    p = float(P.pfun(x)[0])
    gp = grad(P.pfun, x)[0]
    n2 = float(gp @ gp) + 1e-300
    g = np.array([-gp[1], gp[0]]) / (P.degree if P.degree else 2.0)
    fn = -2.0 * (p + 1.0) * p * gp / n2
    if speed is not None:
        om = n2 / (n2 + p * p)
        F0 = delta * fn + speed * om * g / (np.linalg.norm(g) + 1e-300)
    else:
        F0 = delta * fn + u_p * g
    if ells:
        beta = lambda y: sum(1.0 / (e.q(y) - 1.0) for e in ells)
        b = float(beta(x)[0])
        gb = grad(beta, x)[0]
        phi = float(gb @ g)
        sigma = 1.0 if phi <= 0 else -1.0
        F0 = F0 + sigma * b * p * p * g
    return F0


# ---------------------------------------------------------------------------
# robots
def robot_default():
    return dict(DEFAULT_ROBOT), False


def robot_random(rng):
    r = rng.uniform(0.02, 0.1)
    track = rng.uniform(0.1, 0.45)
    need = math.hypot(track / 2 + TYRE_HALF_WIDTH, r)
    R = max(need + rng.uniform(0.005, 0.08), rng.uniform(0.08, 0.3))
    cap = rng.uniform(0.4, 3.5)  # 0.75 r w_max
    w = min(1000.0, max(1.0, cap / (0.75 * r)))
    return {
        "wheel_radius": r4(r),
        "track_width": r4(track),
        "footprint_radius": r4(R),
        "offset": r4(rng.uniform(0.02, 0.3)),
        "max_wheel_speed": r4(w),
        "margin": r4(rng.uniform(0.0, 0.08)),
    }, True


def robot_large(rng):
    r = rng.uniform(0.08, 0.45)
    R = rng.uniform(0.4, 1.6)
    track = rng.uniform(0.3, 2.0)
    # keep the wheels inside the footprint (validate refuses otherwise), most of the time
    if rng.random() < 0.9:
        tmax = 2 * (math.sqrt(max(R * R - r * r, 0.01)) - TYRE_HALF_WIDTH) * 0.98
        track = min(track, max(0.05, tmax))
        if track <= 0.06:
            r = min(r, R * 0.5)
            track = min(2.0, 2 * (math.sqrt(R * R - r * r) - TYRE_HALF_WIDTH) * 0.95)
    cap = rng.uniform(0.5, 6.0)
    w = min(1000.0, max(1.0, cap / (0.75 * r)))
    return {
        "wheel_radius": r4(r),
        "track_width": r4(min(2.0, max(0.05, track))),
        "footprint_radius": r4(R),
        "offset": r4(rng.uniform(0.05, 0.8)),
        "max_wheel_speed": r4(w),
        "margin": r4(rng.uniform(0.0, 0.25)),
    }, True


# ---------------------------------------------------------------------------
class Scene:
    def __init__(self):
        self.obstacles = []  # dicts: name, toml lines, Ellipse (C-space)

    @property
    def ells(self):
        return [o["W"] for o in self.obstacles]


def obstacle_entry(rng, name, center, a, b, angle, space, reach, allow_w_form=True):
    """An obstacle (rounded as written) and its C-space ellipse."""
    center = [r4(center[0]), r4(center[1])]
    a, b, angle = r4(a), r4(b), r4(angle % 180.0)
    lines = ["[[obstacles]]", f'name = "{name}"']
    if space == "cspace" and allow_w_form and rng.random() < 0.2:
        # the paper's form: axis-aligned quadratic w
        if rng.random() < 0.5:
            ax, ay, ang = a, b, 0.0
        else:
            ax, ay, ang = b, a, 0.0
        kx, ky = r4(1.0 / (ax * ax)), r4(1.0 / (ay * ay))

        def xs(v, n):
            if v == 0:
                return n
            return f"({n} - {fmt(v)})" if v > 0 else f"({n} + {fmt(-v)})"

        lines.append(f'w = "{fmt(kx)}*{xs(center[0], "x")}^2 + {fmt(ky)}*{xs(center[1], "y")}^2 - 1"')
        W = Ellipse(center, 1 / math.sqrt(kx), 1 / math.sqrt(ky), 0.0)
        return {"name": name, "lines": lines, "W": W, "space": space, "phys": None}
    lines += [f"center = [{fmt(center[0])}, {fmt(center[1])}]", f"semi_axes = [{fmt(a)}, {fmt(b)}]",
              f"angle_deg = {fmt(angle)}"]
    if space == "physical":
        lines.append('space = "physical"')
        A, B = grown_semi_axes(a, b, reach)
        W = Ellipse(center, A, B, angle)
        phys = Ellipse(center, a, b, angle)
    else:
        if rng.random() < 0.3:
            lines.append('space = "cspace"')
        W = Ellipse(center, a, b, angle)
        phys = None
    return {"name": name, "lines": lines, "W": W, "space": space, "phys": phys}


def path_ok(P, ells, buffer, slack):
    """The path keeps out of every W and inside the kept set {h <= 1} with some slack."""
    if not ells:
        return True
    h = shield(P.samples, ells, buffer)
    return bool(np.all(np.isfinite(h)) and h.max() <= 1.0 / (1.0 + slack))


def start_ok(start, scene, P, buffer, eps=0.003):
    if np.linalg.norm(np.asarray(start) - P.center) < 0.25 * max(P.rmin, 0.2):
        return False
    for e in scene.ells:
        if e.distance(start) < buffer + eps:
            return False
    return True


def nonoverlap(W, ells, gap=0.02):
    # rough: boundary samples of W outside the others by a margin
    for e in ells:
        if np.min(e.q(W.boundary[::16])) <= 1.0 + gap or np.min(W.q(e.boundary[::16])) <= 1.0 + gap:
            return False
    return True


def random_obstacle_size(rng, reach, scale, elongated=False):
    b = reach + rng.uniform(0.06, 0.5) * scale
    e = rng.uniform(2.5, 7.0) if elongated else (rng.uniform(1.0, 4.0) if rng.random() < 0.7 else 1.0)
    if rng.random() < 0.05:
        # probe the "too thin for the robot" edge (measured: refused below about
        # b^2/a = 0.4 reach, or b within a few cm of the reach)
        return b * e, reach + rng.uniform(0.0, 0.06)
    # keep the tip's curvature radius b^2/a above about 0.45 reach (validate's thinness check)
    a = min(b * e, b * b / (0.45 * reach))
    return max(a, b), b


def place_random(rng, scene, P, reach, scale, space, n, buffer, elong=False, attempts=300, near=None):
    placed = 0
    for _ in range(attempts):
        if placed >= n:
            break
        a, b = random_obstacle_size(rng, reach, scale, elongated=elong)
        if space == "physical":
            # physical sizes: the real shape, grown by the reach
            pa, pb = max(0.02, a - reach * 1.2), max(0.005, b - reach) if rng.random() < 0.5 else rng.uniform(0.005, 0.2)
            a, b = pa, min(pa, pb)
        if near is not None:
            ctr = near + rng.normal(0, 1.0 * scale, 2)
        else:
            ang = rng.uniform(0, 2 * np.pi)
            rad = rng.uniform(0.0, P.rmax * 1.9 + 1.5 * scale)
            ctr = P.center + rad * np.array([math.cos(ang), math.sin(ang)])
        o = obstacle_entry(rng, f"W{len(scene.obstacles) + 1}", ctr, a, b, rng.uniform(0, 180), space, reach)
        if not nonoverlap(o["W"], scene.ells):
            continue
        if not path_ok(P, scene.ells + [o["W"]], buffer, 0.05):
            continue
        scene.obstacles.append(o)
        placed += 1
    return placed


def polar_start(rng, P, scale, inside_ok=True):
    ang = rng.uniform(0, 2 * np.pi)
    u = np.array([math.cos(ang), math.sin(ang)])
    j = int(np.argmax(((P.samples - P.center) @ u)))
    rp = float(np.linalg.norm(P.samples[j] - P.center))
    if inside_ok and rng.random() < 0.2:
        rad = rng.uniform(0.35, 0.8) * rp
    else:
        rad = rp + rng.uniform(0.5, 3.0) * scale
    return P.center + rad * u


def nearest_path_point(P, x):
    d = np.linalg.norm(P.samples - x, axis=1)
    return P.samples[int(np.argmin(d))]


# ---------------------------------------------------------------------------
def build(seed: int, index: int) -> str | None:
    rng = np.random.default_rng([seed, index])
    cls = pick(rng, CLASSES)
    hmode = pick(rng, HEADING_MODES)
    if cls == "heading-at-obstacle":
        hmode = "at-obstacle"

    # robot
    if cls == "large-robot":
        robot, write_robot = robot_large(rng)
    elif rng.random() < 0.45:
        robot, write_robot = robot_random(rng)
    else:
        robot, write_robot = robot_default()
        write_robot = rng.random() < 0.3
    reach = robot["footprint_radius"] + robot["offset"] + robot["margin"]
    cap = 0.75 * robot["wheel_radius"] * robot["max_wheel_speed"]
    scale = max(1.0, reach / 0.3)

    buffer = BUFFER
    buffer_line = None
    if cls == "large-robot" and rng.random() < 0.35:
        buffer = r4(rng.uniform(0.08, 0.3))
        buffer_line = f"safety_buffer = {fmt(buffer)}"
    elif cls != "large-robot" and rng.random() < 0.06:
        buffer = r4(rng.uniform(0.02, 0.1))
        buffer_line = f"safety_buffer = {fmt(buffer)}"

    P = make_path(rng, scale)
    scene = Scene()
    start = None
    note = ""
    space_default = "physical" if rng.random() < 0.3 else "cspace"

    for _attempt in range(40):
        scene = Scene()
        start = None
        if cls in ("uniform", "heading-at-obstacle", "fast", "low-rate", "large-robot", "negative-control"):
            n = int(rng.integers(1, 6))
            place_random(rng, scene, P, reach, scale, space_default, n, buffer)
            for _ in range(100):
                s = polar_start(rng, P, scale)
                if cls == "heading-at-obstacle" and scene.obstacles:
                    # start 0.1-1.2 m from an obstacle, outside the buffer
                    o = scene.obstacles[int(rng.integers(len(scene.obstacles)))]["W"]
                    t = rng.uniform(0, 2 * np.pi)
                    s = o.point(t) + o.normal(t) * (buffer + rng.uniform(0.01, 1.2) * scale)
                if start_ok(s, scene, P, buffer):
                    start = s
                    break
        elif cls in ("start-tip", "start-flank"):
            # an elongated rotated ellipse near the path, the start just outside its buffer
            for _ in range(200):
                a, b = random_obstacle_size(rng, reach, scale, elongated=True)
                space = "physical" if rng.random() < 0.35 else "cspace"
                if space == "physical":
                    pb = rng.uniform(0.005, 0.15)
                    a, b = max(pb * 2.5, a - reach), pb
                ang = rng.uniform(0, 2 * np.pi)
                u = np.array([math.cos(ang), math.sin(ang)])
                j = int(np.argmax(((P.samples - P.center) @ u)))
                rp = float(np.linalg.norm(P.samples[j] - P.center))
                dist = rp + rng.uniform(0.5, 2.0) * scale + b
                ctr = P.center + dist * u
                o = obstacle_entry(rng, "W1", ctr, a, b, rng.uniform(0, 180), space, reach)
                if not path_ok(P, [o["W"]], buffer, 0.05):
                    continue
                W = o["W"]
                if cls == "start-tip":
                    t = rng.choice([0.0, np.pi]) + rng.uniform(-0.25, 0.25)
                else:
                    t = rng.choice([np.pi / 2, -np.pi / 2]) + rng.uniform(-0.5, 0.5)
                gap = buffer + rng.choice([0.005, 0.01, 0.02, 0.03, 0.05])
                s = W.point(t) + W.normal(t) * gap
                scene.obstacles = [o]
                if start_ok(s, scene, P, buffer, eps=0.001):
                    start = s
                    note = f" gap={fmt(gap)}"
                    break
            if start is not None:
                place_random(rng, scene, P, reach, scale, space_default, int(rng.integers(0, 4)), buffer)
                if not start_ok(start, scene, P, buffer, eps=0.001):
                    scene.obstacles = scene.obstacles[:1]
        elif cls == "obstacle-between":
            for _ in range(200):
                s = polar_start(rng, P, scale, inside_ok=rng.random() < 0.3)
                q = nearest_path_point(P, s)
                if rng.random() < 0.5:  # the shared axis through the centre (the sliding trap)
                    q = P.samples[int(np.argmin(np.linalg.norm(P.samples - P.center - (s - P.center) /
                                                               np.linalg.norm(s - P.center) *
                                                               np.linalg.norm(P.samples - P.center, axis=1)[:, None],
                                                               axis=1)))]
                seg = q - s
                L = float(np.linalg.norm(seg))
                if L < 1.0 * scale:
                    continue
                frac = rng.uniform(0.3, 0.7)
                a, b = random_obstacle_size(rng, reach, scale)
                perp = np.array([-seg[1], seg[0]]) / L
                ctr = s + frac * seg + perp * rng.choice([0.0, 0.0, 0.01, -0.01, 0.05]) * scale
                angle = math.degrees(math.atan2(perp[1], perp[0])) if rng.random() < 0.6 else rng.uniform(0, 180)
                space = "physical" if rng.random() < 0.3 else "cspace"
                if space == "physical":
                    a, b = max(0.05, a - reach), max(0.005, b - reach)
                o = obstacle_entry(rng, "W1", ctr, max(a, b), min(a, b), angle, space, reach)
                scene.obstacles = [o]
                if path_ok(P, scene.ells, buffer, 0.03) and start_ok(s, scene, P, buffer):
                    start = s
                    break
            if start is not None:
                place_random(rng, scene, P, reach, scale, space_default, int(rng.integers(0, 4)), buffer)
                if not start_ok(start, scene, P, buffer):
                    scene.obstacles = scene.obstacles[:1]
        elif cls == "narrow-gap":
            for _ in range(200):
                s = polar_start(rng, P, scale, inside_ok=False)
                q = nearest_path_point(P, s)
                seg = q - s
                L = float(np.linalg.norm(seg))
                if L < 1.0 * scale:
                    continue
                d = seg / L
                perp = np.array([-d[1], d[0]])
                gapw = 2 * buffer + rng.choice([0.0, 0.01, 0.03, 0.06, 0.1, 0.2, 0.4]) * scale
                mid = s + rng.uniform(0.35, 0.65) * seg
                obs = []
                ok = True
                for sign in (1, -1):
                    a, b = random_obstacle_size(rng, reach, scale)
                    ang = math.degrees(math.atan2(d[1], d[0])) + rng.uniform(-30, 30)
                    tmp = Ellipse([0, 0], a, b, ang)
                    # half-width of tmp along perp: support function
                    hw = math.sqrt((tmp.R.T @ perp)[0] ** 2 * a * a + (tmp.R.T @ perp)[1] ** 2 * b * b)
                    ctr = mid + sign * perp * (gapw / 2 + hw)
                    o = obstacle_entry(rng, f"W{len(obs) + 1}", ctr, a, b, ang, "cspace", reach,
                                       allow_w_form=False)
                    obs.append(o)
                scene.obstacles = obs
                if ok and path_ok(P, scene.ells, buffer, 0.03) and start_ok(s, scene, P, buffer):
                    start = s
                    note = f" gap={fmt(gapw)}"
                    break
        elif cls == "near-path":
            n = int(rng.integers(1, 4))
            for k in range(n):
                for _ in range(100):
                    a, b = random_obstacle_size(rng, reach, scale)
                    space = "physical" if rng.random() < 0.3 else "cspace"
                    if space == "physical":
                        a, b = max(0.05, a - reach), max(0.005, b - reach)
                        a, b = max(a, b), min(a, b)
                    j = int(rng.integers(len(P.samples)))
                    qn = P.samples[j]
                    outward = 1.0 if rng.random() < 0.6 else -1.0
                    nrm = (qn - P.center) / np.linalg.norm(qn - P.center) * outward
                    ang = rng.uniform(0, 180)
                    o = obstacle_entry(rng, f"W{k + 1}", qn + nrm * (b + 1.0), a, b, ang, space, reach)
                    W = o["W"]
                    # slide the obstacle towards the path until the path is just inside the kept set
                    lo, hi = 0.0, 3.0 * scale + max(W.a, W.b)
                    want = rng.choice([0.01, 0.02, 0.04, 0.08])  # h of the path about 1/(1+want)
                    for _b in range(30):
                        mid = (lo + hi) / 2
                        Wt = Ellipse(qn + nrm * (max(W.a, W.b) * 0 + mid + min(W.a, W.b)), W.a, W.b,
                                     math.degrees(W.phi))
                        if path_ok(P, scene.ells + [Wt], buffer, want):
                            hi = mid
                        else:
                            lo = mid
                    ctr = qn + nrm * (hi + min(W.a, W.b))
                    pa, pb = (o["phys"].a, o["phys"].b) if o["phys"] is not None else (W.a, W.b)
                    o = obstacle_entry(rng, f"W{k + 1}", ctr, pa, pb, math.degrees(W.phi), space, reach,
                                       allow_w_form=False)
                    if nonoverlap(o["W"], scene.ells) and path_ok(P, scene.ells + [o["W"]], buffer, 0.0):
                        scene.obstacles.append(o)
                        break
            for _ in range(100):
                s = polar_start(rng, P, scale)
                if start_ok(s, scene, P, buffer):
                    start = s
                    break
        elif cls == "thin-physical":
            n = int(rng.integers(1, 6))
            for k in range(n):
                for _ in range(100):
                    thick = rng.uniform(0.01, 0.03)
                    pa = rng.uniform(0.2, 1.5) * scale
                    j = int(rng.integers(len(P.samples)))
                    qn = P.samples[j]
                    nrm = (qn - P.center) / np.linalg.norm(qn - P.center) * (1 if rng.random() < 0.7 else -1)
                    off = reach + rng.uniform(0.1, 1.5) * scale
                    o = obstacle_entry(rng, f"W{k + 1}", qn + nrm * off, pa, thick / 2, rng.uniform(0, 180),
                                       "physical", reach)
                    if nonoverlap(o["W"], scene.ells) and path_ok(P, scene.ells + [o["W"]], buffer, 0.02):
                        scene.obstacles.append(o)
                        break
            for _ in range(100):
                if scene.obstacles and rng.random() < 0.6:
                    W = scene.obstacles[int(rng.integers(len(scene.obstacles)))]["W"]
                    t = rng.uniform(0, 2 * np.pi)
                    s = W.point(t) + W.normal(t) * (buffer + rng.uniform(0.005, 0.3))
                else:
                    s = polar_start(rng, P, scale)
                if start_ok(s, scene, P, buffer, eps=0.001):
                    start = s
                    break
        elif cls == "many-obstacles":
            n = int(rng.integers(10, 21))
            place_random(rng, scene, P, reach, scale, "cspace", n, buffer, attempts=900)
            for o in scene.obstacles:
                pass
            for _ in range(200):
                s = polar_start(rng, P, scale)
                if start_ok(s, scene, P, buffer):
                    start = s
                    break
        if start is not None and (scene.obstacles or cls == "uniform"):
            break
    if start is None:
        return None

    start = np.array([r4(start[0]), r4(start[1])])

    # control
    ctrl = []
    speed = None
    u_p = None
    delta = 1.0
    if cls in ("fast", "low-rate", "large-robot") or rng.random() < 0.5:
        if cls in ("fast", "low-rate"):
            v = cap * rng.choice([0.8, 1.0, 1.0, 1.2, 1.5, 2.5])
        else:
            v = rng.uniform(0.3, 1.2) * cap
        speed = r4(v * (1 if rng.random() < 0.6 else -1))
        if speed == 0:
            speed = 0.5
        ctrl.append(f"speed = {fmt(speed)}")
    else:
        if rng.random() < 0.3:
            u_p = r4(rng.choice([1.0, 5.0, 20.0, 100.0, 1000.0, 1500.0]) * rng.uniform(0.5, 1.0))
        else:
            u_p = r4(rng.uniform(0.2, 3.0))
        if rng.random() < 0.4:
            u_p = -u_p
        ctrl.append(f"u_p = {fmt(u_p)}")
    if rng.random() < 0.25:
        delta = r4(math.exp(rng.uniform(math.log(0.3), math.log(4.0))))
        ctrl.append(f"delta = {fmt(delta)}")
    if cls == "low-rate":
        rate = r4(rng.uniform(50.0, 65.0)) if rng.random() < 0.8 else 50.0
        ctrl.append(f"control_rate_hz = {fmt(rate)}")
    elif rng.random() < 0.8:
        rate = r4(math.exp(rng.uniform(math.log(50.0), math.log(1000.0))))
        ctrl.append(f"control_rate_hz = {fmt(rate)}")
    if cls == "negative-control":
        ctrl.append("avoidance = false")
    if buffer_line:
        ctrl.append(buffer_line)

    # heading
    if hmode == "at-obstacle" and scene.obstacles:
        dists = [o["W"].distance(start) for o in scene.obstacles]
        o = scene.obstacles[int(np.argmin(dists))]
        tgt = o["W"].nearest(start)
        theta = math.degrees(math.atan2(tgt[1] - start[1], tgt[0] - start[0]))
    elif hmode == "against-field":
        F = approx_field(P, scene.ells, start, speed, u_p if u_p is not None else 1.0, delta)
        theta = math.degrees(math.atan2(F[1], F[0])) + 180.0
    elif hmode == "omitted":
        theta = None
    else:
        if hmode == "at-obstacle":
            hmode = "uniform"
        theta = rng.uniform(-180, 180)
    if theta is not None:
        theta = (theta + 180.0) % 360.0 - 180.0

    duration = r4(round(rng.uniform(20.0, 25.0) * 2) / 2)
    name = f"ind-s{seed}-{index:05d}-{cls}"
    desc = (f"class={cls} heading={hmode} path={P.kind} obstacles={len(scene.obstacles)} "
            f"reach={fmt(reach)} cap={fmt(cap)}{note}")
    out = [f'name = "{name}"', f'description = "{desc}"', f"duration_s = {fmt(duration)}", "", "[path]"]
    out += P.lines
    out += ["", "[start]", f"x = {fmt(start[0])}", f"y = {fmt(start[1])}"]
    if theta is not None:
        out.append(f"theta_deg = {fmt(theta)}")
    out += ["", "[control]"] + ctrl
    if write_robot or robot != DEFAULT_ROBOT:
        out += ["", "[robot]"] + [f"{k} = {fmt(v)}" for k, v in robot.items()]
    for o in scene.obstacles:
        out += [""] + o["lines"]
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
    ap.add_argument("--count", type=int, default=400)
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
