"""Under the speed cap the approach to the path keeps its rate whatever ``u_p`` (issue 22, item 3).

:func:`controllers.fields.switching_law.approach_first` against an independent
computation of ``dp/dt`` after capping (the normal speed ``grad p . u / |grad p|``), on
random inputs: the command is ``F0 + sigma K`` exactly below the cap or where the patrol
term is small, and otherwise the approach keeps at least ``APPROACH_SHARE`` of its rate
without the patrol term. In MuJoCo a large ``u_p`` reaches the path; the negative
control (the whole command scaled to the cap, as before 0.4.0) does not, on the same
scene.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import patrolnav_mj as pn
from controllers.fields.switching_law import APPROACH_SHARE, approach_first, capped
from controllers.sim.outcome import outcome
from patrolnav_mj.mujoco.rollout import rollout

CAP = 1.5


def normal_speed(u: tuple[float, float], gradient: np.ndarray) -> float:
    """``grad p . u / |grad p|`` (m/s)."""
    return float(np.dot(u, gradient) / np.linalg.norm(gradient))


def test_below_the_cap_the_command_is_the_fields():
    u = approach_first(0.3, -0.2, 0.1, 0.4, -1.0, CAP, 0.5, 2.0, 1.0, 60.0)
    assert u == (0.3 - 0.1, -0.2 - 0.4)


def test_a_small_patrol_term_leaves_the_command_as_it_is():
    """The paper's start: the attraction dwarfs ``u_p g``: the orbit is the paper's."""
    gradient = np.array([10.0, 0.0])  # the circle of radius 5 at (5, 0)
    F0 = -240.0 * gradient / 10.0 + np.array([0.0, 5.0])  # delta f (normal) + u_p g
    u = approach_first(*F0, 0.0, 0.0, 1.0, CAP, 24.0, *gradient, 60.0)
    assert u == (F0[0], F0[1])


def test_near_the_path_the_normal_part_is_limited_to_the_approach_rate():
    """Where the patrol share is shortened, ``F0``'s normal part is at most ``rate d``."""
    gradient = np.array([0.0, 360.0])  # x^4 + y^4 - 400 near (0, 4.47)
    p, rate = 3.6, 3.5  # d = |p| / |grad p| = 1 cm
    F0 = np.array([300.0, -60.0 * 0.01 * 360.0 / 360.0])  # u_p g and a 60/s normal part
    u = approach_first(*F0, 0.0, 0.0, 1.0, CAP, p, *gradient, rate)
    normal = normal_speed(u, gradient)
    assert normal == pytest.approx(-rate * abs(p) / 360.0)
    assert math.hypot(*u) == pytest.approx(2 * CAP)  # the patrol share fills the rest


def test_the_approach_keeps_its_share_of_the_rate_on_random_inputs():
    rng = np.random.default_rng(0)
    shortened = 0
    for _ in range(2000):
        gradient = rng.normal(size=2) * rng.uniform(0.1, 10)
        normal = gradient / np.linalg.norm(gradient)
        tangent = np.array([-normal[1], normal[0]])
        F0 = (
            rng.normal() * rng.uniform(0, 5) * normal
            + rng.normal() * 10 ** rng.uniform(-1, 3) * tangent
        )
        K = rng.normal() * rng.uniform(0, 3) * tangent
        sigma = rng.choice([-1.0, 1.0])
        u = capped(*approach_first(*F0, *K, sigma, CAP, 0.0, *gradient, math.inf), CAP)
        whole = capped(*(F0 + sigma * K), CAP)
        without_patrol = capped(*(F0 @ normal * normal + sigma * K), CAP)
        assert math.hypot(*u) <= CAP * (1 + 1e-12)
        rate, best = normal_speed(u, gradient), normal_speed(without_patrol, gradient)
        # the approach keeps its direction and at least its share of the rate
        assert rate * best >= 0
        assert abs(rate) >= APPROACH_SHARE * abs(best) - 1e-12
        assert abs(rate) >= abs(normal_speed(whole, gradient)) - 1e-12  # never slower
        shortened += u != whole
    assert shortened > 100  # the random inputs do reach the case that changes


SCENE = """
name = "large-u_p"
duration_s = 10.0
[path]
expressions = ["x^2 + y^2 - 4"]
[start]
x = 4.0
y = 0.0
theta_deg = 90.0
[control]
u_p = 300.0
"""


def test_a_large_u_p_reaches_the_path_in_mujoco():
    metrics = rollout(pn.validate(SCENE)).metrics
    assert outcome(metrics).ok, outcome(metrics).message
    assert metrics.time_to_path_s < 5.0 and metrics.contact_steps == 0


def test_scaling_the_whole_command_does_not_reach_it(monkeypatch):
    """Negative control: the 0.3.0 cap (the whole command scaled) on the same scene."""
    import controllers.robots.differential_drive as drive

    monkeypatch.setattr(
        drive,
        "approach_first",
        lambda F0x, F0y, Kx, Ky, sigma, *_: (F0x + sigma * Kx, F0y + sigma * Ky),
    )
    metrics = rollout(pn.validate(SCENE), native=False).metrics
    assert not metrics.reached_path
    assert outcome(metrics).name == "path not reached"


def test_python_and_compiled_controllers_agree_under_a_large_u_p():
    """The C twin applies the same rule: the same run bit for bit."""
    problem = pn.validate(SCENE)
    runs = [rollout(problem, native=native, duration=5.0) for native in (True, False)]
    assert runs[0].native and not runs[1].native
    assert np.array_equal(runs[0].positions, runs[1].positions)
    assert runs[0].metrics.time_to_path_s < 5.0
