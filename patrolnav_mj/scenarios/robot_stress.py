"""Scenes built to break the physical robot's guarantee (``docs/safety.md``, "The robot").

:func:`robot_stress_scenario` draws, from a seed, one scene of the kinds that broke
earlier controllers in MuJoCo: a start just outside the safety buffer of an
elongated, rotated ellipse (at its tip or its flank), with the heading drawn
uniformly, pointed straight at the obstacle or straight away from it; obstacles
between the start and the path; speeds up to what the wheels allow; control rates
of 50-1000 Hz; robot sizes across the accepted ranges; all four path kinds
(polynomial circle or ellipse, superellipse, waypoints, Fourier radius). Scenes
are documents shaped like the TOML file, so ``patrolnav validate`` decides what
is accepted; :func:`robot_stress_family` keeps the first ``count`` it accepts.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

KINDS = ("heading-at-obstacle", "heading-away", "heading-uniform", "between", "fast", "slow-rate")
"""The stress classes, in the order the seed cycles through them."""


def _path(rng: np.random.Generator) -> tuple[dict[str, Any], float]:
    """A ``[path]`` table and the path's typical radius (m)."""
    kind = int(rng.integers(4))
    a = round(float(rng.uniform(1.2, 3.0)), 2)
    b = round(float(rng.uniform(1.0, 2.5)), 2)
    if kind == 0:
        return {"expressions": [f"x^2/{a * a:.4f} + y^2/{b * b:.4f} - 1"]}, min(a, b)
    if kind == 1:
        return {"expressions": [f"(x/{a})^4 + (y/{b})^4 - 1"]}, min(a, b)
    if kind == 2:
        count = int(rng.integers(5, 10))
        angles = np.sort(rng.uniform(0, 2 * math.pi, count))
        angles = angles + np.linspace(0, 0.3, count)  # keep them apart
        radii = rng.uniform(1.4, 2.6, count)
        points = [
            [round(r * math.cos(t), 4), round(r * math.sin(t), 4)]
            for r, t in zip(radii, angles, strict=True)
        ]
        return {"waypoints": points}, float(radii.min())
    a0 = round(float(rng.uniform(1.6, 2.6)), 3)
    coefficients = [a0] + [round(float(rng.uniform(-0.15, 0.15)), 3) for _ in range(4)]
    return {"radius_fourier": coefficients}, a0 - 0.6


def robot_stress_scenario(seed: int, *, duration_s: float = 20.0) -> dict[str, Any]:
    """One stress scene (a document shaped like the TOML file), deterministic in ``seed``."""
    rng = np.random.default_rng([seed, 22])
    kind = KINDS[seed % len(KINDS)]
    path, radius = _path(rng)
    control: dict[str, Any] = {
        "speed": round(float(rng.choice([-1, 1]) * rng.uniform(0.4, 1.2)), 3)
    }
    robot: dict[str, Any] = {}
    if rng.uniform() < 0.5:
        robot = {
            "wheel_radius": round(float(rng.uniform(0.03, 0.07)), 3),
            "track_width": round(float(rng.uniform(0.15, 0.35)), 3),
            "offset": round(float(rng.uniform(0.03, 0.15)), 3),
            "max_wheel_speed": round(float(rng.uniform(25, 80)), 1),
        }
        robot["footprint_radius"] = round(
            robot["track_width"] / 2 + 0.03 + float(rng.uniform(0, 0.08)), 3
        )
    if kind == "fast":
        control["speed"] = round(float(np.sign(control["speed"]) * rng.uniform(1.2, 2.0)), 3)
    if kind == "slow-rate" or rng.uniform() < 0.3:
        control["control_rate_hz"] = float(rng.choice([50.0, 100.0, 200.0, 1000.0]))
    reach = robot.get("footprint_radius", 0.12) + robot.get("offset", 0.06) + 0.02
    # the obstacle the start is placed at: outside the path, elongated and rotated
    bearing = float(rng.uniform(0, 2 * math.pi))
    thickness = reach + float(rng.uniform(0.02, 0.25))
    semi = [round(thickness + float(rng.uniform(0.1, 0.9)), 3), round(thickness, 3)]
    semi_room = semi[0] + 0.25
    distance = (
        radius + semi_room + float(rng.uniform(0, 1.2)) if kind != "between" else radius * 0.3
    )
    angle = float(rng.uniform(-90, 90))
    centre = [distance * math.cos(bearing), distance * math.sin(bearing)]
    obstacles = [
        {
            "name": "target",
            "center": [round(v, 4) for v in centre],
            "semi_axes": semi,
            "angle_deg": round(angle, 2),
        }
    ]
    for index in range(int(rng.integers(0, 5))):
        t = float(rng.uniform(0, 2 * math.pi))
        far = radius + 0.9 + float(rng.uniform(0, 2.0)) if rng.uniform() < 0.7 else radius * 0.3
        obstacles.append(
            {
                "name": f"O{index}",
                "center": [round(far * math.cos(t), 4), round(far * math.sin(t), 4)],
                "semi_axes": [
                    round(reach + float(rng.uniform(0.15, 0.6)), 3),
                    round(reach + float(rng.uniform(0.02, 0.15)), 3),
                ],
                "angle_deg": round(float(rng.uniform(-90, 90)), 2),
            }
        )
    # the start: just outside the robust rule's buffer of the target's C-space ellipse
    along = (
        float(rng.choice([0.0, 1.0])) if rng.uniform() < 0.7 else float(rng.uniform(0, 2 * math.pi))
    )
    phase = along * math.pi / 2 if along in (0.0, 1.0) else along
    phase += float(rng.choice([0.0, math.pi]))
    scale = 1.0 + (0.05 + float(rng.uniform(0.002, 0.03))) / semi[1]
    c, s = math.cos(math.radians(angle)), math.sin(math.radians(angle))
    local = (scale * semi[0] * math.cos(phase), scale * semi[1] * math.sin(phase))
    start = (centre[0] + c * local[0] - s * local[1], centre[1] + s * local[0] + c * local[1])
    to_obstacle = math.degrees(math.atan2(centre[1] - start[1], centre[0] - start[0]))
    heading = {
        "heading-at-obstacle": to_obstacle,
        "heading-away": to_obstacle + 180.0,
    }.get(kind, float(rng.uniform(-180, 180)))
    document: dict[str, Any] = {
        "name": f"stress-{seed}",
        "description": f"class={kind}",
        "duration_s": duration_s,
        "path": path,
        "start": {"x": round(start[0], 5), "y": round(start[1], 5), "theta_deg": round(heading, 3)},
        "control": control,
        "obstacles": obstacles,
    }
    if robot:
        document["robot"] = robot
    return document
