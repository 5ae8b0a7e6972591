"""No refusal the geometry does not require (issue 22, item 4): elongated C-space ellipses.

Shrinking both semi-axes of a C-space ellipse alike leaves nothing for an elongated
one (the reach-grown set's flanks stick out near the tips), so such obstacles were
refused as "too thin" although a slender physical ellipse fits. The checks here use
an independent, denser sampling of the grown set than the footprint module's own.
"""

from __future__ import annotations

import numpy as np
import pytest

import patrolnav_mj as pn
from controllers.geometry.footprint import (
    MIN_PHYSICAL_SEMI_AXIS,
    parallel_curve,
    physical_obstacle,
)
from controllers.geometry.obstacles import Ellipse, ObstacleError
from controllers.support.errors import InputError


def _grown_fits(cspace: Ellipse, physical: Ellipse, reach: float) -> bool:
    """Whether the ``reach``-grown physical ellipse lies in the C-space one (40 000 points)."""
    a, b, _ = physical.semi_axes()
    big_a, big_b, _ = cspace.semi_axes()
    curve = parallel_curve(a, b, reach, 40_000)
    return bool(np.max((curve[:, 0] / big_a) ** 2 + (curve[:, 1] / big_b) ** 2) <= 1.0 + 1e-6)


@pytest.mark.parametrize(
    ("semi_axes", "reach"),
    [((0.897, 0.221), 0.2), ((0.887, 0.145 + 0.2), 0.326), ((1.12, 0.479), 0.411)],
)
def test_an_elongated_cspace_ellipse_gets_a_slender_physical_obstacle(semi_axes, reach):
    cspace = Ellipse.from_axes("W", (1.0, -2.0), semi_axes, 0.4)
    physical = physical_obstacle(cspace, reach)
    a, b, angle = physical.semi_axes()
    assert b >= MIN_PHYSICAL_SEMI_AXIS and a >= b
    assert abs(angle - cspace.semi_axes()[2]) < 1e-9
    assert _grown_fits(cspace, physical, reach)
    # the uniform shrink (the old construction) does not fit: that was the refusal
    uniform = Ellipse.from_axes("W", (0, 0), (semi_axes[0] - reach, semi_axes[1] - reach))
    assert not _grown_fits(Ellipse.from_axes("W", (0, 0), semi_axes), uniform, reach)


@pytest.mark.parametrize(
    ("semi_axes", "reach"),
    [((0.596, 0.114), 0.2), ((0.9, 0.2 + 0.004), 0.2), ((0.3, 0.3), 0.31)],
    ids=["minor-axis-below-the-reach", "less-than-1-cm-left", "disc-smaller-than-the-reach"],
)
def test_a_truly_too_thin_cspace_ellipse_is_still_refused(semi_axes, reach):
    """Negative control: where no physical ellipse 1 cm thick fits, the refusal stays."""
    with pytest.raises(ObstacleError, match="too thin"):
        physical_obstacle(Ellipse.from_axes("W", (0, 0), semi_axes, 0.0), reach)


def test_a_real_scene_refused_before_is_accepted_and_runs_without_contact():
    """``stress-9`` of the stress family was refused "too thin" (semi-axes 0.897 x 0.221)."""
    from patrolnav_mj.mujoco.rollout import rollout
    from patrolnav_mj.scenarios.robot_stress import robot_stress_scenario

    document = robot_stress_scenario(9, duration_s=6.0)
    assert document["obstacles"][0]["semi_axes"] == [0.897, 0.221]
    problem = pn.validate(document)
    metrics = rollout(problem).metrics
    assert not metrics.collided and not metrics.entered_obstacle
    overlapping = dict(document, obstacles=[dict(document["obstacles"][0], center=[1.88, 0.0])])
    with pytest.raises(InputError):  # the same obstacle across the path: still refused
        pn.validate(overlapping)
