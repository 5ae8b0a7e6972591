"""Independent helpers for the tests (not used by the package)."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


def resample_by_arclength(points: np.ndarray, spacing: float) -> np.ndarray:
    """Polyline ``points`` resampled at a uniform arc-length ``spacing`` (linear interpolation)."""
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(steps)])
    grid = np.arange(0.0, s[-1], spacing)
    return np.stack([np.interp(grid, s, points[:, k]) for k in range(points.shape[1])], axis=1)


def orbit_distance(a: np.ndarray, b: np.ndarray, spacing: float = 1e-3) -> float:
    """max over points of ``a`` of the distance to the polyline ``b`` (one-sided Hausdorff)."""
    dense = resample_by_arclength(b, spacing)
    tree = cKDTree(dense)
    _, index = tree.query(a)
    best = np.full(len(a), np.inf)
    for shift in (-1, 0):
        i0 = np.clip(index + shift, 0, len(dense) - 2)
        p0, p1 = dense[i0], dense[i0 + 1]
        d = p1 - p0
        t = np.clip(np.sum((a - p0) * d, axis=1) / np.maximum(np.sum(d * d, axis=1), 1e-300), 0, 1)
        best = np.minimum(best, np.linalg.norm(a - (p0 + t[:, None] * d), axis=1))
    return float(best.max())


def rk4_fixed(rhs, x0, dt, steps):
    """Plain fixed-step RK4 (the trap of docs/paper.md, "Errata and readings")."""
    x = np.array(x0, float)
    out = [x.copy()]
    for _ in range(steps):
        k1 = rhs(x)
        k2 = rhs(x + dt / 2 * k1)
        k3 = rhs(x + dt / 2 * k2)
        k4 = rhs(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(x.copy())
    return np.array(out)
