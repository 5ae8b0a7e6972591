"""A generated family of moving-obstacle scenes (issue 26): 0-4 moving and 0-6 static obstacles.

``moving_scene(index)`` is a scenario document (the dict a TOML file reads as),
deterministic in ``index`` (``numpy.random.default_rng([SEED, index])``): a circle or an
ellipse path patrolled at 0.6-1.0 m/s, the robot starting 0.3-0.9 m off it; 0-6 static
physical ellipses placed off the path (rejection: clear of the path and of each other by
the C-space growth plus the buffer); 0-4 moving physical ellipses with a motion drawn
from the four kinds (linear across the path, a circle round the path's centre near its
radius in either direction, a closed polyline through the path's region, a spinning
plank beside the path), each at a speed up to the guarantee's bound
(:mod:`patrolnav_mj.scenarios.moving_checks`: the edge speed at most ``MAX_EDGE_SPEED``).
Scenes ``validate`` refuses (a start too close at ``t = 0``, a fast spin) are part of
the family: the bench counts them.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

SEED = 26
"""The family's seed (issue 26)."""

BUFFER_M = 0.08
"""The scenes' ``safety_buffer`` (the robot's inequality needs 0.057 m at 0.5 m/s)."""

MAX_EDGE_SPEED = 0.5
"""The fastest a moving obstacle's kept-set edge moves (m/s): the robot's inequality at
``BUFFER_M`` holds up to about 0.6 m/s, the speed share up to 0.75 m/s."""

OFFSET_M = 0.15
"""The robot's ``offset``: its controlled point moves sideways at up to 1.04 m/s, twice the
fastest edge (inequality 5 of :mod:`patrolnav_mj.scenarios.moving_checks`; the default
0.06 m moves it at 0.42 m/s)."""

GROWTH = 0.12 + OFFSET_M + 0.02
"""``R + l + margin`` of the robot (m): a physical ellipse grows by this into W_i."""

DURATION_S = 12.0


def _r(value: float) -> float:
    return float(f"{value:.4f}")


def moving_scene(index: int, seed: int = SEED) -> dict[str, Any]:
    """Scene ``index`` of the family (a scenario document)."""
    rng = np.random.default_rng([seed, index])
    a = float(rng.uniform(1.6, 2.6))
    b = a if rng.random() < 0.5 else float(rng.uniform(1.3, a))
    speed = float(rng.uniform(0.6, 1.0))
    start_angle = float(rng.uniform(0, 2 * math.pi))
    out = float(rng.uniform(0.3, 0.9))
    start = ((a + out) * math.cos(start_angle), (b + out) * math.sin(start_angle))
    obstacles: list[dict[str, Any]] = []
    placed: list[tuple[float, float, float]] = []  # (x, y, radius) of the static ones

    def clear(x: float, y: float, radius: float) -> bool:
        # off the path: the ellipse's radial gap, roughly (the validator certifies it)
        rho = math.hypot(x / a, y / b)
        gap = abs(rho - 1.0) * min(a, b)
        if gap < radius + GROWTH + 2 * BUFFER_M + 0.1:
            return False
        if math.hypot(x - start[0], y - start[1]) < radius + GROWTH + 0.3:
            return False
        return all(math.hypot(x - u, y - v) > radius + r + 2 * GROWTH + 0.3 for u, v, r in placed)

    for k in range(int(rng.integers(0, 7))):
        for _ in range(50):
            angle = float(rng.uniform(0, 2 * math.pi))
            scale = float(rng.choice([0.45, 1.45])) * float(rng.uniform(0.8, 1.2))
            x, y = a * scale * math.cos(angle), b * scale * math.sin(angle)
            semi = (float(rng.uniform(0.12, 0.4)), float(rng.uniform(0.1, 0.3)))
            if clear(x, y, max(semi)):
                placed.append((x, y, max(semi)))
                obstacles.append(
                    {
                        "name": f"S{k + 1}",
                        "center": [_r(x), _r(y)],
                        "semi_axes": [_r(max(semi)), _r(min(semi))],
                        "angle_deg": _r(float(rng.uniform(0, 180))),
                        "space": "physical",
                    }
                )
                break
    for k in range(int(rng.integers(0, 5))):
        obstacles.append(_mover(rng, f"M{k + 1}", a, b))
    return {
        "name": f"moving-family-{seed}-{index:04d}",
        "description": f"moving={sum(1 for o in obstacles if 'motion' in o)} "
        f"static={sum(1 for o in obstacles if 'motion' not in o)}",
        "duration_s": DURATION_S,
        "path": {"expressions": [f"x^2/{_r(a * a)} + y^2/{_r(b * b)} - 1"]},
        "start": {"x": _r(start[0]), "y": _r(start[1])},
        "control": {"speed": _r(speed), "safety_buffer": BUFFER_M},
        "robot": {"offset": OFFSET_M},
        "obstacles": obstacles,
    }


def _mover(rng: np.random.Generator, name: str, a: float, b: float) -> dict[str, Any]:
    kind = str(rng.choice(["linear", "circle", "polyline", "rotation"]))
    major = float(rng.uniform(0.15, 0.35))
    semi = [_r(major), _r(major * float(rng.uniform(0.5, 1.0)))]
    angle = _r(float(rng.uniform(0, 180)))
    speed = float(rng.uniform(0.1, 1.0)) * MAX_EDGE_SPEED
    obstacle: dict[str, Any] = {"name": name, "semi_axes": semi, "angle_deg": angle}
    obstacle["space"] = "physical"
    if kind == "linear":
        # from outside, across the path region
        angle_in = float(rng.uniform(0, 2 * math.pi))
        far = 1.8 * max(a, b) + 1.0
        x, y = far * math.cos(angle_in), far * math.sin(angle_in)
        aim = float(rng.uniform(-0.5, 0.5)) + angle_in + math.pi
        obstacle["center"] = [_r(x), _r(y)]
        obstacle["motion"] = {
            "kind": "linear",
            "velocity": [_r(speed * math.cos(aim)), _r(speed * math.sin(aim))],
        }
    elif kind == "circle":
        radius = math.sqrt(a * b) * float(rng.uniform(0.7, 1.3))
        period = 2 * math.pi * radius / speed * float(rng.choice([-1.0, 1.0]))
        obstacle["motion"] = {
            "kind": "circle",
            "center": [0.0, 0.0],
            "radius": _r(radius),
            "period_s": _r(period),
            "phase_deg": _r(float(rng.uniform(0, 360))),
        }
    elif kind == "polyline":
        count = int(rng.integers(2, 5))
        points = []
        for _ in range(count):
            t, s = float(rng.uniform(0, 2 * math.pi)), float(rng.uniform(0.3, 1.6))
            points.append([_r(a * s * math.cos(t)), _r(b * s * math.sin(t))])
        obstacle["motion"] = {"kind": "polyline", "waypoints": points, "speed": _r(speed)}
    else:
        # a plank beside the path, its ends sweeping across it
        plank = float(rng.uniform(0.5, 0.9))
        obstacle["semi_axes"] = [_r(plank), _r(float(rng.uniform(0.08, 0.15)))]
        t = float(rng.uniform(0, 2 * math.pi))
        side = float(rng.choice([-1.0, 1.0])) * (plank + GROWTH) * 0.8
        x = (a + side) * math.cos(t)
        y = (b + side) * math.sin(t)
        reach = plank + GROWTH
        rate = math.degrees(speed / reach) * float(rng.choice([-1.0, 1.0]))
        obstacle["center"] = [_r(x), _r(y)]
        obstacle["motion"] = {"kind": "rotation", "rate_deg_s": _r(rate)}
    return obstacle


def moving_family(count: int, seed: int = SEED) -> list[dict[str, Any]]:
    """Scenes ``0 .. count - 1``."""
    return [moving_scene(index, seed) for index in range(count)]
