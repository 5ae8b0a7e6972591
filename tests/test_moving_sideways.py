"""The robot among moving obstacles: P's sideways speed (inequality 5) and the governor's fallback.

Two failures of the independent moving family (``tests/families/``, scenes 102 and 114,
seed 0) came from what a point-offset robot cannot do: move its controlled point across
its heading faster than ``l omega_max`` (an obstacle closing in from the side at 0.42 m/s
on a robot that moves ``P`` sideways at 0.42 m/s), and from the braking governor, which
braked the robot in front of an obstacle that closed in (braking keeps the heading: it
ran into it). ``validate`` now refuses the first (inequality 5 of
``patrolnav_mj.scenarios.moving_checks``) and the governor applies the law's command
where only a moving obstacle stops it from certifying one.
"""

from __future__ import annotations

import copy
import dataclasses
import math

import pytest

from controllers.robots.braking_governor import BrakingGovernor, geometry_row
from controllers.robots.differential_drive import DifferentialDrive
from controllers.support.errors import InputError
from patrolnav_mj.mujoco.governor_setup import braking_governor
from patrolnav_mj.mujoco.scene import build_scene
from patrolnav_mj.scenarios.files import scenario_from_document
from patrolnav_mj.scenarios.moving_checks import sideways_speed
from patrolnav_mj.scenarios.validation import validated_problem
from tests.moving_scenes import SCENES


def _governor(offset: float, speed: float = 0.5) -> tuple[BrakingGovernor, DifferentialDrive]:
    document = copy.deepcopy(SCENES["head-on"])
    document["robot"]["offset"] = offset
    document["obstacles"][0]["motion"]["velocity"] = [speed, 0.0]
    problem = validated_problem(scenario_from_document(document))
    governor = braking_governor(problem, build_scene(problem))
    assert governor is not None
    robot = problem.scenario.robot
    return governor, DifferentialDrive(robot.wheel_radius, robot.track_width, robot.max_wheel_speed)


@pytest.mark.parametrize("offset", [0.03, 0.06, 0.15, 0.4])
def test_the_sideways_speed_is_what_the_drive_chain_delivers(offset: float) -> None:
    """Command ``P`` straight across the heading, far faster than it can go; the wheels the
    chain gives (point-offset linearization, saturation, the governor's turn limits) move
    ``P`` sideways at exactly :func:`sideways_speed` (forward kinematics, a second method)."""
    governor, drive = _governor(offset, 0.05)  # slow: the governor is built for every offset
    theta = 0.7
    for sign in (1.0, -1.0):
        ux, uy = -sign * 50.0 * math.sin(theta), sign * 50.0 * math.cos(theta)
        left, right = governor.turn_limited(*drive.command_wheels(ux, uy, theta, offset))
        v, omega = drive.body_velocity(left, right)
        assert abs(v) < 1e-9  # straight across: no motion along the heading
        expected = sideways_speed(
            offset,
            drive.wheel_radius,
            0.5 * drive.track_width,
            governor.max_yaw_rate,
            governor.max_wheel_speed,
        )
        assert abs(offset * omega) == pytest.approx(expected, rel=1e-9)


def test_validate_refuses_an_obstacle_faster_than_the_robot_moves_sideways() -> None:
    """The head-on scene at 0.5 m/s: the default offset (0.06 m, P sideways at 0.42 m/s)
    is refused naming the key and the bound; 0.15 m (1.04 m/s) is accepted; at the default
    offset an obstacle just under the bound is accepted and one just over it refused."""
    with pytest.raises(InputError, match=r"sideways at most 0.4173 m/s .* <= 0.5 x that = 0.2087"):
        _governor(0.06)
    _governor(0.15)
    _governor(0.06, speed=0.20)
    with pytest.raises(InputError, match=r"M1\).motion: the obstacle's edge moves at up to 0.22"):
        _governor(0.06, speed=0.22)


def _close_call(approach: tuple[float, ...]) -> tuple[float, float, bool]:
    """``P`` 1 mm from an obstacle's tip, running at it at 1 m/s; the law says: back away."""
    governor, drive = _governor(0.15)
    row = geometry_row((0.0, 0.0), (0.5, 0.3, 0.0))
    moving = dataclasses.replace(governor, obstacles=(row,), approach=approach)
    x, y, theta = 0.501, 0.0, math.pi  # facing the obstacle, 1 mm from it
    wheels = drive.command_wheels(-1.0, 0.0, theta, 0.15)  # measured: towards it
    target = drive.command_wheels(1.5, 0.0, theta, 0.15)  # the law: away, in reverse
    return moving.command(x, y, theta, wheels, target, wheels)


def test_the_governor_applies_the_law_when_only_a_moving_obstacle_blocks_a_certificate() -> None:
    """No command is certified (the measured speed alone closes the 1 mm). Against a moving
    obstacle the governor applies the law's reverse; the negative control, the same
    obstacle standing still, brakes the previous command (still towards it)."""
    left, right, braking = _close_call((0.5,))
    assert not braking and left < 0 and right < 0  # in reverse: away from it
    left, right, braking = _close_call(())
    assert braking and left > 0 and right > 0
