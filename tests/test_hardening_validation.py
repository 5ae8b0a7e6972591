"""Validation that matches what the law needs (issue 11, point 3).

Table-driven: every case is a scenario file given to the real ``patrolnav
validate`` (subprocess). A refused case asserts exit status 2, exactly one line
on stderr (no traceback) naming the file, what was found and, for the path and
Assumption 1 checks, a point that is really there (it is parsed back from the
message and checked against the path or the expected place); nothing is written
to the folder; and a time bound (CPU seconds of the process and its forked
children, from ``os.wait4``, plus a generous wall-clock bound).

Negative controls: each refused class has close valid neighbours that pass (the
circle beside its square, the smooth Cassini oval beside the figure eight and
the two ovals, one circle beside two and beside a circle with a tiny second one,
a bounded quartic whose top form vanishes beside the parabola, a thin tilted
ellipse far from the origin, the degree-16 and degree-60 circles with a far
obstacle beside the same circles with a crossing one, a 1e-3 gap beside a 1e-9
one, both ends of every robot and rate range beside values just outside them).
Before this work ``(x^2+y^2)^8 - 1`` with an obstacle 1 m away was refused
("meets the path at (2.499, 0)") and ``(x^2+y^2)^30 - 1`` was refused; the
singular, multi-component and unbounded paths, ``control_rate_hz = 1e-9`` and
``wheel_radius = 1e-9`` were accepted.
"""

from __future__ import annotations

import math
import re
import textwrap
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from controllers.support import budget
from tests.hardening_helpers import run_measured

CPU_BOUND = 3.0 + budget.ALGORITHM1_SECONDS
"""CPU seconds for one ``validate``: start-up and Algorithm 1's budget (degree 60: 3-5 s)."""

WALL_BOUND = 3.0 + budget.WALL_FACTOR * budget.ALGORITHM1_SECONDS
"""Wall-clock seconds: a hang guard, not a speed test (speed is ``bench/``'s). Every verdict
counts work, and the budget's child is killed after ``WALL_FACTOR`` times its CPU
backstop; a fixed 40 s failed once at 41.7 s with three processes on two cores."""


def scene(path: str, extra: str = "") -> str:
    return f'name = "v"\n[path]\nexpressions = ["{path}"]\n' + textwrap.dedent(extra)


def obstacle(center: tuple[float, float], radius: float) -> str:
    return (
        f'\n[[obstacles]]\nname = "W1"\ncenter = [{center[0]}, {center[1]}]\n'
        f"semi_axes = [{radius}, {radius}]\n"
    )


def at(x: float, y: float, tolerance: float = 2e-3):
    """The message names a point within ``tolerance`` of ``(x, y)``."""
    return lambda px, py: math.hypot(px - x, py - y) <= tolerance


def on(p, tolerance: float = 1e-3):
    """The message names a point where ``|p| <= tolerance`` (4 significant digits)."""
    return lambda px, py: abs(p(px, py)) <= tolerance


def circle(x, y):
    return x * x + y * y - 1


SINGULAR = "singular point on the path at"
COMPONENTS = "separate components"
UNBOUNDED = "the path is unbounded"
MEETS = "Assumption 1 violated: the obstacle meets the path near"

# (id, file text, fragments of the one line, where the named point must be, or None)
REFUSED = [
    # singular points on the path
    (
        "square-of-circle",
        scene("(x^2+y^2-1)^2"),
        ["is not a curve the law can follow", "dp/dx vanishes at every point of it"],
        on(circle),
    ),
    ("cusp", scene("y^2 - x^3"), [SINGULAR, "cusp"], at(0, 0)),
    ("crossing-lines", scene("x*y"), [SINGULAR], at(0, 0)),
    ("lemniscate", scene("(x^2+y^2)^2 - 2*(x^2-y^2)"), [SINGULAR], at(0, 0)),
    ("tangent-circles", scene("((x-1)^2+y^2-1)*((x+1)^2+y^2-1)"), [SINGULAR], at(0, 0)),
    ("figure-eight-cassini", scene("((x-1)^2+y^2)*((x+1)^2+y^2) - 1"), [SINGULAR], at(0, 0)),
    ("isolated-point", scene("(x^2+y^2)*(x^2+y^2-4)"), [SINGULAR, "isolated"], at(0, 0)),
    # several components
    (
        "two-disjoint-circles",
        scene("((x-3)^2+y^2-1)*((x+3)^2+y^2-1)"),
        ["the path has 2 " + COMPONENTS],
        lambda x, y: abs(math.hypot(abs(x) - 3, y) - 1) < 1e-3,
    ),
    (
        "two-cassini-ovals",
        scene("((x-1)^2+y^2)*((x+1)^2+y^2) - 0.5"),
        ["the path has 2 " + COMPONENTS],
        on(lambda x, y: ((x - 1) ** 2 + y**2) * ((x + 1) ** 2 + y**2) - 0.5),
    ),
    (
        # smaller than the sampling grid: found by the lines through the critical points
        "tiny-second-component",
        scene("((x-3)^2+y^2-0.0001)*(x^2+y^2-1)"),
        ["the path has 2 " + COMPONENTS],
        lambda x, y: abs(math.hypot(x - 3, y) - 0.01) < 1e-4,
    ),
    # unbounded
    ("hyperbola", scene("x*y - 1"), [UNBOUNDED, "on the edge of [-"], on(lambda x, y: x * y - 1)),
    ("parabola", scene("y - x^2"), [UNBOUNDED, "on the edge of [-"], None),
    ("two-lines", scene("y^2 - 4"), [UNBOUNDED, "on the edge of [-"], on(lambda x, y: y * y - 4)),
    # Assumption 1 (certified)
    (
        "degree-16-obstacle-crossing",
        scene("(x^2+y^2)^8 - 1", obstacle((1.2, 0.0), 0.5)),
        ["obstacles[0] (W1): " + MEETS],
        at(1, 0),
    ),
    (
        # smaller than the spacing of the samples of the path: found by the certificate
        "tiny-obstacle-on-the-path",
        scene("x^2 + y^2 - 1", obstacle((0.6, 0.8), 1e-4)),
        ["obstacles[0] (W1): " + MEETS],
        at(0.6, 0.8, 2e-4),
    ),
    (
        "obstacle-1e-9-from-the-path",
        scene("x^2 + y^2 - 1", obstacle((2.5, 0.0), 1.499999999)),
        ["Assumption 1 not certified: the obstacle touches the path or comes within 1e-06"],
        at(1, 0),
    ),
    # control rate and robot sizes
    (
        "control-rate-1e-9",
        scene("x^2 + y^2 - 1", "[control]\ncontrol_rate_hz = 1e-9\n"),
        ["control.control_rate_hz: 1e-09 Hz is too slow for the robot: must be >= 50 Hz"],
        None,
    ),
    (
        "wheel-radius-1e-9",
        scene("x^2 + y^2 - 1", "[robot]\nwheel_radius = 1e-9\n"),
        ["robot.wheel_radius: out of range, got 1e-09 (the MuJoCo model is simulated for 0.01"],
        None,
    ),
    (
        "track-width-0.01",
        scene("x^2 + y^2 - 1", "[robot]\ntrack_width = 0.01\n"),
        ["robot.track_width: out of range, got 0.01", "0.05 to 2 m"],
        None,
    ),
    (
        "offset-1e-9",
        scene("x^2 + y^2 - 1", "[robot]\noffset = 1e-9\n"),
        ["robot.offset: out of range, got 1e-09", "0.01 to 1 m"],
        None,
    ),
]

LOW_ENDS = """
[control]
control_rate_hz = 50.0
[robot]
wheel_radius = 0.01
track_width = 0.05
footprint_radius = 0.05
offset = 0.01
max_wheel_speed = 1.0
"""

HIGH_ENDS = """
[control]
control_rate_hz = 10000.0
[robot]
wheel_radius = 0.5
track_width = 2.0
footprint_radius = 2.5
offset = 1.0
max_wheel_speed = 1000.0
"""

# (id, file text): each passes; its refused neighbours are named in the module docstring
ACCEPTED = [
    ("circle", scene("x^2 + y^2 - 1")),
    ("smooth-cassini", scene("((x-1)^2+y^2)*((x+1)^2+y^2) - 2")),
    ("one-circle", scene("(x-3)^2+y^2-1")),
    ("bounded-quartic-with-vanishing-top-form", scene("x^2 + y^4 - 1")),
    (
        # 1 x 0.1 m, tilted 45 degrees, 1100 m from the origin: found and zoomed onto
        "thin-tilted-ellipse-far-away",
        scene(
            "2*(x-1000+y+500)^2 + 0.02*(x-1000-y-500)^2 - 1",
            "[start]\nx = 1005.0\ny = -500.0\n",
        ),
    ),
    ("degree-16-obstacle-1m-away", scene("(x^2+y^2)^8 - 1", obstacle((2.5, 0.0), 0.5))),
    ("degree-60-obstacle-1m-away", scene("(x^2+y^2)^30 - 1", obstacle((2.5, 0.0), 0.5))),
    # (Assumption 1 only: the robust rule's 5 cm buffer would refuse it, by design)
    (
        "obstacle-1e-3-from-the-path",
        scene("x^2 + y^2 - 1", obstacle((2.5, 0.0), 1.499) + '\n[control]\nrule = "rule14"\n'),
    ),
    ("low-ends-of-the-ranges", scene("x^2 + y^2 - 1", LOW_ENDS)),
    ("high-ends-of-the-ranges", scene("x^2/100 + y^2/100 - 1", HIGH_ENDS)),
]

POINT = re.compile(r"\((-?[0-9.e+-]+), (-?[0-9.e+-]+)\)")


def validate(folder: Path, text: str | None, target: str = "s.toml") -> dict:
    """``patrolnav validate`` in ``folder``: status, output, CPU and wall seconds."""
    return run_measured(["validate", target], folder, text, target)


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """Every case, two at a time."""
    cases = [(c[0], c[1]) for c in REFUSED] + list(ACCEPTED)
    with ThreadPoolExecutor(max_workers=2) as pool:
        futures = {
            name: pool.submit(validate, tmp_path_factory.mktemp(name), text) for name, text in cases
        }
        futures["paper-fig4"] = pool.submit(
            validate, tmp_path_factory.mktemp("paper"), None, "paper-fig4"
        )
        return {name: future.result() for name, future in futures.items()}


@pytest.mark.parametrize(
    ("name", "fragments", "where"),
    [(c[0], c[2], c[3]) for c in REFUSED],
    ids=[c[0] for c in REFUSED],
)
def test_what_the_law_cannot_use_is_refused_with_what_and_where(results, name, fragments, where):
    result = results[name]
    err = result["stderr"]
    assert result["status"] == 2, (name, err, result["stdout"])
    assert err.count("\n") == 1 and err.startswith("patrolnav: error: s.toml: "), err
    assert "Traceback" not in err
    for fragment in fragments:
        assert fragment in err, (fragment, err)
    if where is not None:
        points = [(float(a), float(b)) for a, b in POINT.findall(err)]
        assert any(where(x, y) for x, y in points), (points, err)
    assert result["stdout"] == ""
    assert result["unchanged"]
    assert result["cpu"] < CPU_BOUND, result
    assert result["wall"] < WALL_BOUND, result


@pytest.mark.parametrize("name", [c[0] for c in ACCEPTED] + ["paper-fig4"])
def test_close_valid_neighbours_pass(results, name):
    result = results[name]
    assert result["status"] == 0, (name, result["stderr"])
    assert result["stderr"] == ""
    assert ": OK" in result["stdout"].splitlines()[0]
    assert result["cpu"] < CPU_BOUND, result
    assert result["wall"] < WALL_BOUND, result


def test_the_tables_cover_every_class_with_distinct_messages():
    kinds = {SINGULAR: 0, COMPONENTS: 0, UNBOUNDED: 0, "Assumption 1": 0, "robot.": 0}
    for _, _, fragments, _ in REFUSED:
        for kind in kinds:
            kinds[kind] += any(kind in f for f in fragments)
    assert all(count >= 2 for count in kinds.values()), kinds
    assert len({c[0] for c in REFUSED}) == len(REFUSED)


@pytest.mark.parametrize("power", [1, 30])
def test_the_assumption_1_certificate_agrees_with_the_exact_distance(power):
    """``(x^2+y^2)^k - 1`` is the unit circle for every k: a disc meets it iff | |c| - 1 | <= r.

    Random discs on both sides of the circle, some crossing it, some clear of it by
    as little as 1e-5: "clear" only when really clear, "meets" only when really
    meeting (then the point named lies on the circle and in the disc).
    """
    import numpy as np
    import sympy as sp

    from controllers.algebra.obstacle_certificate import obstacle_clearance
    from controllers.algebra.polynomial_numerics import NumericPolynomial
    from controllers.support.budget import Deadline

    x, y = sp.symbols("x y")
    p = NumericPolynomial.from_expression(sp.expand((x**2 + y**2) ** power - 1), (x, y))
    rng = np.random.default_rng(power)
    verdicts = {"clear": 0, "meets": 0}
    for _ in range(100):
        angle, distance = rng.uniform(0, 2 * np.pi), rng.uniform(0.2, 2.5)
        center = distance * np.array([np.cos(angle), np.sin(angle)])
        gap = 10 ** rng.uniform(-5, -0.5) * rng.choice([-1, 1])
        radius = abs(distance - 1) - gap
        if radius <= 1e-3:
            continue
        verdict = obstacle_clearance(
            p,
            center,
            np.eye(2),
            radius,
            resolution=1e-6,
            max_boxes=200_000,
            deadline=Deadline(100_000, "test"),
            what="test",
        )
        verdicts[verdict.status] = verdicts.get(verdict.status, 0) + 1
        if gap > 0:  # clear of the circle by gap >= 1e-5
            assert verdict.status == "clear", (center, radius, gap, verdict)
        else:  # crossing it by at least 1e-5
            assert verdict.status == "meets", (center, radius, gap, verdict)
            px, py = verdict.point
            assert abs(math.hypot(px, py) - 1) < 1e-9
            assert math.hypot(px - center[0], py - center[1]) <= radius + 1e-9
    assert verdicts["clear"] > 20 and verdicts["meets"] > 20, verdicts
