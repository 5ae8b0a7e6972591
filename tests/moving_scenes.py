"""The moving-obstacle scenes of issue 26 (tests/test_moving_*.py): dicts in the TOML format.

The path is the circle of radius 2 m patrolled counter-clockwise at 1 m/s from (2.6, 0);
each obstacle moves at up to 0.5 m/s (0.5 x the patrol speed) or spins.
"""

from __future__ import annotations

import math
from typing import Any

PATROL_SPEED = 1.0
BUFFER = 0.08
"""The robot's inequality (``moving_checks.robot_moving_problem``) needs >= 0.057 m at 0.5 m/s."""
OFFSET = 0.15
"""The robot's ``offset`` (m): the controlled point moves sideways at up to ``l omega_max``
(1.04 m/s here; 0.42 m/s at the default 0.06 m), and the guarantee needs twice the
obstacles' 0.5 m/s (``moving_checks``, inequality 5)."""
RADIUS = 2.0


def scene(name: str, obstacles: list[dict[str, Any]], duration: float = 16.0) -> dict[str, Any]:
    """A scenario document on the circle with these obstacles."""
    return {
        "name": name,
        "duration_s": duration,
        "path": {"expressions": [f"x^2 + y^2 - {RADIUS**2:g}"]},
        "start": {"x": 2.6, "y": 0.0},
        "control": {"speed": PATROL_SPEED, "safety_buffer": BUFFER},
        "robot": {"offset": OFFSET},
        "obstacles": obstacles,
    }


def _on_circle(speed: float, radius: float, phase_deg: float, clockwise: bool) -> dict[str, Any]:
    period = 2 * math.pi * radius / speed
    return {
        "kind": "circle",
        "center": [0.0, 0.0],
        "radius": radius,
        "period_s": -period if clockwise else period,
        "phase_deg": phase_deg,
    }


HALF = 0.5 * PATROL_SPEED

SCENES: dict[str, dict[str, Any]] = {
    # across the top of the circle, against the robot's direction there (it runs -x at y = 2)
    "head-on": scene(
        "moving-head-on",
        [
            {
                "name": "M1",
                "center": [-4.0, 2.0],
                "semi_axes": [0.3, 0.2],
                "space": "physical",
                "motion": {"kind": "linear", "velocity": [HALF, 0.0]},
            }
        ],
    ),
    # along the path, against the patrol: the robot is met head-on on the path itself
    "head-on-on-path": scene(
        "moving-head-on-on-path",
        [
            {
                "name": "M1",
                "semi_axes": [0.3, 0.2],
                "space": "physical",
                "motion": _on_circle(HALF, RADIUS, 120.0, clockwise=True),
            }
        ],
    ),
    # ahead of the robot on the path, the same way at half its speed: it comes from behind
    "from-behind": scene(
        "moving-from-behind",
        [
            {
                "name": "M1",
                "semi_axes": [0.3, 0.2],
                "space": "physical",
                "motion": _on_circle(HALF, RADIUS, 60.0, clockwise=False),
            }
        ],
    ),
    # round the path, outside it
    "circling": scene(
        "moving-circling",
        [
            {
                "name": "M1",
                "semi_axes": [0.3, 0.3],
                "space": "physical",
                "motion": _on_circle(HALF, 2.75, 200.0, clockwise=True),
            }
        ],
    ),
    # a long ellipse spinning beside the path, its ends sweeping across it
    "rotating": scene(
        "moving-rotating",
        [
            {
                "name": "M1",
                "center": [0.0, 2.9],
                "semi_axes": [0.9, 0.12],
                "angle_deg": 0.0,
                "space": "physical",
                "motion": {"kind": "rotation", "rate_deg_s": 20.0},
            }
        ],
    ),
    # several at once, with two that stand still
    "several": scene(
        "moving-several",
        [
            {
                "name": "M1",
                "semi_axes": [0.3, 0.2],
                "space": "physical",
                "motion": _on_circle(HALF, RADIUS, 150.0, clockwise=True),
            },
            {
                "name": "M2",
                "center": [0.0, -4.0],
                "semi_axes": [0.25, 0.25],
                "space": "physical",
                "motion": {"kind": "linear", "velocity": [0.0, 0.4]},
            },
            {
                "name": "M3",
                "semi_axes": [0.3, 0.2],
                "angle_deg": 30.0,
                "space": "physical",
                "motion": {
                    "kind": "polyline",
                    "waypoints": [[-3.0, 0.0], [-1.0, 0.0], [-1.0, -1.0]],
                    "speed": 0.4,
                },
            },
            {"name": "S1", "center": [3.3, 1.5], "semi_axes": [0.3, 0.3], "space": "physical"},
            {"name": "S2", "center": [-2.9, 2.2], "semi_axes": [0.25, 0.4], "space": "physical"},
        ],
    ),
}
