"""Your own robot (issue 25): a negative control for each error, one line naming the element.

Each control edits one of the test robots of ``tests/robots/`` (``tests/test_own_robot.py``
runs them unedited) so exactly one thing is wrong, and checks the message.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from controllers.scenario.config import RobotConfig
from controllers.support.errors import InputError
from patrolnav_mj.robots.config import configured
from patrolnav_mj.robots.inference import infer
from patrolnav_mj.scenarios.files import load_builtin
from patrolnav_mj.scenarios.validation import validated_problem

ROOT = Path(__file__).resolve().parents[1]
ROBOTS = ROOT / "tests" / "robots"
SHIPPED = ROOT / "models" / "robot.xml"
HINTS = {"sideways": {"forward": "-y"}}


def _variant(tmp_path: Path, name: str, old: str, new: str) -> str:
    text = (ROBOTS / f"{name}.xml").read_text()
    assert old in text
    file = tmp_path / f"{name}-variant.xml"
    file.write_text(text.replace(old, new))
    return str(file)


MOTOR_A = '<velocity name="motor_a" joint="hinge_a" gear="-1" kv="1"'
LIMITS_A = 'ctrlrange="-35 35" forcerange="-0.25 0.25"/>\n    <velocity name="motor_b"'
NEGATIVE = [
    ("sideways", '<freejoint name="root"/>', "", {"forward": "-y"}, "no free joint"),
    ("backwards", "<actuator>", "<actuator/><!--", {}, "no pair of wheels found"),
    (
        "skid4",
        '<general name="rr_m" class="wheel" joint="rr_j"/>',
        "",
        {},
        "ambiguous wheels: 2 on the left (fl_j, rl_j), 1 on the right (fr_j)",
    ),
    ("sideways", "forward", "forward", {}, "ambiguous heading: a positive speed drives wheels"),
    (
        "backwards",
        'pos="0 -0.09 -0.043"',
        'pos="0 -0.09 -0.053"',
        {},
        "wheels not on the floor: wheel 'hinge_a' (geom 'tyre_a') is 10 mm above",
    ),
    (
        "sideways",
        'vertex="-0.06 -0.05 0  0.06 -0.05 0  0 0.06 0  0 0 0.03"',
        'file="hood.stl"',
        {"forward": "-y"},
        "mesh 'hood': file 'hood.stl' not found",
    ),
    (
        "motorbot",
        'damping="0.006" armature="0.0001"/>\n        <geom name="tyre_l"',
        'armature="0.0001"/>\n        <geom name="tyre_l"',
        {},
        "torque motor 'drive_l': its joint has no damping",
    ),
    (
        "motorbot",
        '<motor name="drive_l" joint="axle_l" ctrlrange="-0.3 0.3"/>',
        '<motor name="drive_l" joint="axle_l"/>',
        {},
        "torque motor 'drive_l' has no torque limit",
    ),
    (
        "backwards",
        MOTOR_A,
        '<position name="motor_a" joint="hinge_a" gear="-1" kp="1"',
        {},
        "actuator 'motor_a' is not a velocity servo",
    ),
    ("skid4", 'integrator="implicitfast"', 'integrator="RK4"', {}, "integrator RK4 is not"),
    (
        "backwards",
        LIMITS_A,
        LIMITS_A.replace('ctrlrange="-35 35" ', ""),
        {},
        "actuator 'motor_a' has no ctrlrange",
    ),
]


@pytest.mark.parametrize(("name", "old", "new", "hints", "message"), NEGATIVE)
def test_each_error_is_one_line_naming_the_element(
    tmp_path: Path, name: str, old: str, new: str, hints: dict[str, str], message: str
) -> None:
    if old.startswith("<actuator>"):
        new = "<actuator/><!--"
        path = _variant(tmp_path, name, "<actuator>", new)
        Path(path).write_text(Path(path).read_text().replace("</actuator>", "-->"))
    else:
        path = _variant(tmp_path, name, old, new)
    with pytest.raises(InputError) as error:
        infer(path, **hints)  # type: ignore[arg-type]
    assert message in str(error.value)
    assert "\n" not in str(error.value)


def test_the_negative_controls_pass_unchanged() -> None:
    for name, _, _, hints, _ in NEGATIVE:
        infer(str(ROBOTS / f"{name}.xml"), **(hints or HINTS.get(name, {})))  # type: ignore[arg-type]


def test_a_robot_too_big_for_the_obstacles_is_refused(tmp_path: Path) -> None:
    path = _variant(tmp_path, "backwards", 'size="0.13 0.025"', 'size="0.9 0.025"')
    robot = configured(RobotConfig(mjcf=path), folder=None, given=set())
    with pytest.raises(InputError, match="too thin for a robot of reach R \\+ l \\+ margin"):
        validated_problem(dataclasses.replace(load_builtin("paper-fig4"), robot=robot))


def test_sizes_read_from_the_model_may_not_be_set_too(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"robot\.wheel_radius: read from robot\.mjcf"):
        configured(RobotConfig(mjcf=str(SHIPPED)), folder=None, given={"wheel_radius"})
    with pytest.raises(InputError, match="no such file"):
        configured(RobotConfig(mjcf=str(tmp_path / "none.xml")), folder=None, given=set())


def test_hints_name_joints_or_actuators_and_are_checked(tmp_path: Path) -> None:
    skid = str(ROBOTS / "skid4.xml")
    by_joint = infer(skid, left_wheels=("fl_j", "rl_j"), right_wheels=("fr_j", "rr_j"))
    by_actuator = infer(skid, left_wheels=("fl_m", "rl_m"), right_wheels=("fr_m", "rr_m"))
    assert by_joint == by_actuator == infer(skid)
    with pytest.raises(InputError, match=r"robot\.left_wheels: wheel 'fr_j' is on the other side"):
        infer(skid, left_wheels=("fl_j", "fr_j"), right_wheels=("rl_j", "rr_j"))
    with pytest.raises(InputError, match="no joint or joint actuator 'nope'"):
        infer(skid, left_wheels=("nope",), right_wheels=("fr_j",))
    with pytest.raises(InputError, match="give both left_wheels and right_wheels"):
        infer(skid, left_wheels=("fl_j",))
    with pytest.raises(InputError, match="base_body: no body 'deck'"):
        infer(skid, base_body="deck")
    staggered = _variant(tmp_path, "backwards", 'pos="0.11 0 -0.01"', 'pos="0.11 0.03 -0.01"')
    with pytest.raises(InputError, match="wheels are 30 mm apart along the heading"):
        infer(staggered)
    single = _variant(tmp_path, "sideways", '<velocity name="starboard_drive"', "<!--")
    Path(single).write_text(
        Path(single).read_text().replace('0.2"/>\n  </actuator>', '0.2"/>-->\n  </actuator>')
    )
    with pytest.raises(InputError, match="one driven wheel \\('port_axle'\\) only"):
        infer(single, forward="-y")
