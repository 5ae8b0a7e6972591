"""A fleet file's refusals (docs/fleet.md, "The format"): one line, the key and why.

Each refusal has its accepted neighbour, so the check is the refusal's and not a crash:
``[start]`` beside ``[[robots]]``, ``u_p`` on a shared path, starts closer than the disc
and the buffer (and exactly at it: accepted), moving obstacles, a robot's own MJCF, a
``[fleet]`` range, a repeated name, a robot that is not acceptable on its own (named).
The independent family's refusal class (``tests/families``) is refused scene by scene.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

import patrolnav_mj as pn
from controllers.support.errors import InputError
from patrolnav_mj.fleets.validation import validated_fleet
from patrolnav_mj.scenarios.files import parse_scenario
from tests.fleet_scenes import FIVE, HEAD_ON

FAMILY = Path(__file__).resolve().parent / "families" / "independent_fleet_family.py"


def refusal(text: str) -> str:
    with pytest.raises(InputError) as caught:
        validated_fleet(parse_scenario(text), source="f.toml")
    message = str(caught.value)
    assert "\n" not in message and message.startswith("f.toml")
    return message


def test_start_beside_robots_is_refused() -> None:
    with pytest.raises(InputError, match=r"start: a fleet gives each robot its start"):
        parse_scenario(FIVE + "[start]\nx = 1.0\ny = 0.0\n")


def test_u_p_on_a_shared_path_is_refused() -> None:
    message = refusal(FIVE.replace("speed = 0.5", "u_p = 1.0"))
    assert "control.speed" in message and "exact patrol speed" in message


def test_starts_within_the_disc_and_buffer_are_refused_and_at_it_accepted() -> None:
    fleet = validated_fleet(parse_scenario(FIVE), source="f.toml")
    rho = fleet.pair_radius(0, 1)
    at = FIVE.replace("x = -3.0\ny = 0.5", f"x = {3.4 - (rho + 0.05)!r}\ny = 0.5")
    assert validated_fleet(parse_scenario(at), source="f.toml").size == 5
    inside = FIVE.replace("x = -3.0\ny = 0.5", f"x = {3.4 - (rho + 0.049)!r}\ny = 0.5")
    message = refusal(inside)
    assert re.search(r"robots: r0 and r1 start 0\.4\d* m apart", message), message


def test_moving_obstacles_and_own_mjcf_are_refused() -> None:
    moving = FIVE.replace(
        "semi_axes = [0.8, 0.5]",
        "semi_axes = [0.8, 0.5]\nmotion = { kind = 'rotation', rate_deg_s = 10.0 }",
    )
    assert "not supported in a fleet yet" in refusal(moving)
    own = FIVE.replace("x = 3.4\ny = 0.5", "x = 3.4\ny = 0.5\nrobot = { mjcf = 'robot.xml' }", 1)
    models = Path(__file__).resolve().parents[1] / "models"
    with pytest.raises(InputError, match=r"robot\.mjcf: a fleet's robots are the built-in robot"):
        validated_fleet(parse_scenario(own, folder=models), source="f.toml")


def test_fleet_ranges_names_and_unknown_keys() -> None:
    assert "fleet.spacing_gain" in refusal(
        FIVE.replace("speed = 0.5", "speed = 0.5\n[fleet]\nspacing_gain = -1.0")
    )
    with pytest.raises(InputError, match=r"robots\[1\]\.name: 'a' is used twice"):
        parse_scenario(
            HEAD_ON.replace("x = 2.0\ny = 2.0", "x = 2.0\ny = 2.0\nname = 'a'").replace(
                "x = -2.0\ny = -2.0", "x = -2.0\ny = -2.0\nname = 'a'"
            )
        )
    with pytest.raises(InputError, match=r"robots\[0\]\.heading: unknown key"):
        parse_scenario(HEAD_ON.replace("x = 2.0\ny = 2.0", "x = 2.0\ny = 2.0\nheading = 1.0"))


def test_a_robot_not_acceptable_on_its_own_is_named() -> None:
    inside = FIVE.replace("x = -1.0\ny = -2.6", "x = 0.0\ny = 0.3")  # in the obstacle
    message = refusal(inside)
    assert "robots[4] (r4)" in message and "inside obstacle" in message


def test_single_robot_functions_point_to_fleet() -> None:
    with pytest.raises(InputError, match=r"a fleet \(\[\[robots\]\]\): run it with fleet\(\)"):
        pn.rollout(FIVE)
    with pytest.raises(InputError, match=r"has no \[\[robots\]\]: use rollout\(\)"):
        pn.fleet("paper-fig4")


def test_the_independent_familys_refusal_class_is_refused(tmp_path: Path) -> None:
    subprocess.run(
        [sys.executable, str(FAMILY), "--seed", "0", "--count", "120", "-o", str(tmp_path)],
        check=True,
        capture_output=True,
    )
    refused = sorted(tmp_path.glob("*-refuse.toml"))
    assert len(refused) >= 4
    for path in refused:
        with pytest.raises(InputError):
            validated_fleet(parse_scenario(path.read_text()), source=path.name)


def test_a_fleet_needs_the_robust_rule() -> None:
    message = refusal(FIVE.replace("speed = 0.5", "speed = 0.5\nrule = 'rule14'"))
    assert "control.rule: a fleet keeps its robots apart with the robust rule" in message
