"""Fleet scenes the fleet tests share (TOML texts; ``docs/fleet.md`` is the format)."""

from __future__ import annotations

import numpy as np

PATHS = {
    "circle": "expressions = ['x^2 + y^2 - 9']",
    "ellipse": "expressions = ['x^2/16 + y^2/6.25 - 1']",
    "waypoints": (
        "waypoints = [[3.5, 0], [1, 2.2], [-2.5, 2.8], [-3.6, 0], [-2, -2.6], [1.5, -2.9]]"
    ),
}
"""Three shared paths: a polynomial circle and ellipse, a star-shaped waypoint loop."""


def random_fleet(count: int, path: str, seed: int, *, duration: float = 60.0) -> str:
    """``count`` robots at random starts in ``[-4.5, 4.5]^2`` (0.6 m apart) on one path."""
    rng = np.random.default_rng(seed)
    starts: list[np.ndarray] = []
    while len(starts) < count:
        point = rng.uniform(-4.5, 4.5, 2)
        if all(np.hypot(*(point - other)) > 0.6 for other in starts):
            starts.append(point)
    robots = "".join(f"[[robots]]\nx = {float(p[0])!r}\ny = {float(p[1])!r}\n" for p in starts)
    return (
        f"name = 'fleet-{path}-{count}'\nduration_s = {duration}\n[path]\n{PATHS[path]}\n"
        f"[control]\nspeed = 0.5\n{robots}"
    )


HEAD_ON = """name = 'head-on'
duration_s = 30.0
[path]
expressions = ['(x - 2)^2 + y^2 - 4']
[control]
speed = 0.5
[[robots]]
x = 2.0
y = 2.0
[[robots]]
x = -2.0
y = -2.0
path = { expressions = ['(x + 2)^2 + y^2 - 4'] }
"""
"""Two robots on circles tangent at the origin, both counter-clockwise: at the origin they
run at each other (they meet there after about 6 s)."""

STOPPED = """name = 'stopped-in-the-way'
duration_s = 30.0
[path]
expressions = ['x^2 + y^2 - 4']
[control]
speed = 0.5
[[robots]]
x = 2.0
y = 0.0
[[robots]]
x = 0.0
y = 2.0
[[robots]]
x = -2.0
y = 0.0
"""
"""Three robots on a circle; the tests hold the second still (a robot broken down in the way)."""

FIVE = """name = 'five'
duration_s = 40.0
[path]
waypoints = [[3.5, 0], [1, 2.2], [-2.5, 2.8], [-3.6, 0], [-2, -2.6], [1.5, -2.9]]
[control]
speed = 0.5
[[obstacles]]
center = [0.0, 0.3]
semi_axes = [0.8, 0.5]
[[robots]]
x = 3.4
y = 0.5
[[robots]]
x = -3.0
y = 0.5
[[robots]]
x = 0.5
y = 2.1
[[robots]]
x = 1.0
y = 2.6
[[robots]]
x = -1.0
y = -2.6
"""
"""Five robots on a waypoint loop round an obstacle, two starting close together."""
