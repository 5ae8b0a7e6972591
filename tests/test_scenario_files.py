"""Scenario files: the format, round trips, and many malformed files, each with its own message."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from patrolnav_mj.cli import main
from patrolnav_mj.scenarios.files import builtin_names, dump_scenario, load_builtin, parse_scenario

BASE = textwrap.dedent(
    """\
    name = "t"
    duration_s = 2.0

    [path]
    expressions = ["x^2 + y^2 - 1"]

    [[obstacles]]
    name = "W1"
    w = "0.5*(x-3.5)^2 + 0.25*y^2 - 1"
    """
)


def with_lines(*lines, base=BASE, drop=()):
    """BASE with top-level lines inserted first and some lines dropped."""
    kept = [line for line in base.splitlines() if not any(line.startswith(d) for d in drop)]
    return "\n".join([*lines, *kept]) + "\n"


def replace(old, new):
    assert old in BASE
    return BASE.replace(old, new)


MALFORMED = [
    ("not toml", 'name = "t\n', "invalid TOML"),
    ("missing name", with_lines(drop=('name = "t"',)), "missing key 'name'"),
    ("missing path", 'name = "t"\n', "missing section [path]"),
    (
        "unknown top key",
        with_lines("duraton_s = 3"),
        "duraton_s: unknown key (did you mean 'duration_s'?)",
    ),
    (
        "unknown control key",
        BASE + "[control]\nu_P = 1.0\n",
        "control.u_P: unknown key (did you mean 'u_p'?)",
    ),
    (
        "unknown obstacle key",
        replace('name = "W1"', 'name = "W1"\nradius = 2'),
        "obstacles[0].radius: unknown key",
    ),
    (
        "wrong type u_p",
        BASE + '[control]\nu_p = "fast"\n',
        'control.u_p: expected a number, got "fast"',
    ),
    ("nan", BASE + "[control]\nu_p = nan\n", "control.u_p: expected a finite number, got nan"),
    (
        "inf duration",
        replace("duration_s = 2.0", "duration_s = inf"),
        "duration_s: expected a finite number",
    ),
    (
        "negative duration",
        replace("duration_s = 2.0", "duration_s = -1.0"),
        "duration_s: must be in (0, 3600]",
    ),
    (
        "huge duration",
        replace("duration_s = 2.0", "duration_s = 1e6"),
        "duration_s: must be in (0, 3600], got 1000000.0",
    ),
    (
        "empty expressions",
        replace('expressions = ["x^2 + y^2 - 1"]', "expressions = []"),
        "path.expressions: expected a non-empty list",
    ),
    (
        "expressions not a list",
        replace('expressions = ["x^2 + y^2 - 1"]', 'expressions = "x^2+y^2-1"'),
        "path.expressions: expected a list",
    ),
    (
        "syntax error",
        replace("x^2 + y^2 - 1", "x^2 + + - 1 )"),
        "path.expressions[0]: syntax error",
    ),
    (
        "hostile call",
        replace("x^2 + y^2 - 1", "__import__('os').system('touch pwned')"),
        "path.expressions[0]: function calls are not allowed",
    ),
    (
        "unknown variable",
        replace("x^2 + y^2 - 1", "x^2 + z^2 - 1"),
        "path.expressions[0]: unknown name 'z'",
    ),
    (
        "non-real path",
        replace("x^2 + y^2 - 1", "x^2 + y^2 + 1"),
        "has no real point near the scene",
    ),
    ("not a curve", replace("x^2 + y^2 - 1", "x^2 + y^2"), "is not a curve"),
    ("constant path", replace("x^2 + y^2 - 1", "3"), "is a constant: the path is empty"),
    (
        "two expressions",
        replace('expressions = ["x^2 + y^2 - 1"]', 'expressions = ["x^2 + y^2 - 1", "x - y"]'),
        "the closed loop needs one expression in two variables",
    ),
    (
        "bad variable",
        replace(
            'expressions = ["x^2 + y^2 - 1"]',
            'expressions = ["x^2 + y^2 - 1"]\nvariables = ["x", "1y"]',
        ),
        "path.variables: bad variable name '1y'",
    ),
    (
        "hyperbola",
        replace("0.5*(x-3.5)^2 + 0.25*y^2 - 1", "(x-3.5)^2 - y^2 - 1"),
        "obstacles[0] (W1): obstacle 'W1': the quadratic part of w is not positive definite",
    ),
    (
        "empty ellipse",
        replace("0.5*(x-3.5)^2 + 0.25*y^2 - 1", "(x-3.5)^2 + y^2 + 1"),
        "the region w <= 0 has no interior",
    ),
    (
        "cubic obstacle",
        replace("0.5*(x-3.5)^2 + 0.25*y^2 - 1", "x^3 + y^2 - 1"),
        "w must be quadratic",
    ),
    (
        "w and center",
        replace('name = "W1"', 'name = "W1"\ncenter = [3.5, 0.0]\nsemi_axes = [1.0, 1.0]'),
        "give either w or center and semi_axes, not both",
    ),
    (
        "center without axes",
        replace('w = "0.5*(x-3.5)^2 + 0.25*y^2 - 1"', "center = [3.5, 0.0]"),
        "missing semi_axes",
    ),
    (
        "negative semi axis",
        replace(
            'w = "0.5*(x-3.5)^2 + 0.25*y^2 - 1"', "center = [3.5, 0.0]\nsemi_axes = [-1.0, 1.0]"
        ),
        "semi-axes must be finite and > 0",
    ),
    (
        "three semi axes",
        replace(
            'w = "0.5*(x-3.5)^2 + 0.25*y^2 - 1"', "center = [3.5, 0.0]\nsemi_axes = [1.0, 1.0, 1.0]"
        ),
        "obstacles[0].semi_axes: expected 2 values, got 3",
    ),
    (
        "bad space",
        replace('name = "W1"', 'name = "W1"\nspace = "hyperspace"'),
        "space: expected 'cspace' or 'physical', got 'hyperspace'",
    ),
    (
        "duplicate names",
        BASE + '\n[[obstacles]]\nname = "W1"\nw = "(x+3)^2 + (y+3)^2 - 1"\n',
        "obstacles: name 'W1' is used twice",
    ),
    (
        "assumption 1",
        replace("0.5*(x-3.5)^2 + 0.25*y^2 - 1", "(x-1)^2 + y^2 - 0.25"),
        "obstacles[0] (W1): Assumption 1 violated: the obstacle meets the path near",
    ),
    (
        "start inside",
        BASE + "[start]\nx = 3.5\ny = 0.0\n",
        "start: the start (3.5, 0) is inside obstacle 'W1'",
    ),
    ("start singular", BASE + "[start]\nx = 0.0\ny = 0.0\n", "from the singular set"),
    ("negative delta", BASE + "[control]\ndelta = -1.0\n", "control.delta: must be in (0, 1000]"),
    ("delta not positive", BASE + '[control]\ndelta = "x"\n', "control.delta: 'x' is not positive"),
    ("huge u_p", BASE + "[control]\nu_p = 1e9\n", "control.u_p: must satisfy |u_p| <= 1000"),
    ("zero offset", BASE + "[robot]\noffset = 0.0\n", "robot.offset: out of range, got 0.0"),
    ("robot too wide", BASE + "[robot]\ntrack_width = 0.5\n", "the wheels (track_width 0.5"),
    (
        # reach 1.42 + 0.06 + 0.02 exceeds W1's smaller semi-axis sqrt(2); at footprint 1.3
        # a physical ellipse 1 cm thick still fits (issue 22, item 4: tests/test_thin_obstacles.py)
        "robot too big for W",
        BASE + "[robot]\nfootprint_radius = 1.42\ntrack_width = 0.2\n",
        "is too thin for a robot of reach",
    ),
    (
        "render width string",
        BASE + '[render]\nwidth = "wide"\n',
        'render.width: expected an integer, got "wide"',
    ),
    ("odd render size", BASE + "[render]\nwidth = 641\n", "render.width must be even"),
    (
        "unknown camera",
        BASE + '[render]\ncamera = "drone"\n',
        "render.camera: unknown camera 'drone'",
    ),
    (
        "obstacles not tables",
        with_lines("obstacles = 3", base=BASE.split("[[obstacles]]")[0]),
        "obstacles: expected [[obstacles]] tables",
    ),
    ("control not a table", with_lines("control = 3"), "control: expected a [control] table"),
    ("start x bool", BASE + "[start]\nx = true\n", "start.x: expected a number, got true"),
    (
        "negative control rate",
        BASE + "[control]\ncontrol_rate_hz = -5.0\n",
        "control.control_rate_hz: must be in (0, 10000]",
    ),
    (
        "long name",
        replace('name = "t"', f'name = "{"n" * 90}"'),
        "name: must be 1 to 80 characters",
    ),
    (
        "bad obstacle name",
        replace('name = "W1"', 'name = "W 1/.."'),
        "name may only use letters, digits",
    ),
]


@pytest.mark.parametrize(("label", "text", "fragment"), MALFORMED, ids=[m[0] for m in MALFORMED])
def test_malformed_scenario_is_rejected_with_its_message(tmp_path, capsys, label, text, fragment):
    scenario = tmp_path / "bad.toml"
    scenario.write_text(text)
    metrics = tmp_path / "out.json"
    trajectory = tmp_path / "out.csv"
    status = main(
        ["run", str(scenario), "--kinematic", "--json", str(metrics), "--csv", str(trajectory)]
    )
    err = capsys.readouterr().err
    assert status == 2, label
    assert err.count("\n") == 1 and "Traceback" not in err
    assert fragment in err, err
    assert str(scenario) in err  # the message names the file
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]  # no output created
    assert main(["validate", str(scenario)]) == 2
    capsys.readouterr()


def test_the_table_has_distinct_messages():
    assert len(MALFORMED) >= 30
    assert len({fragment for _, _, fragment in MALFORMED}) == len(MALFORMED)


def test_missing_and_binary_files(tmp_path, capsys):
    assert main(["validate", str(tmp_path / "none.toml")]) == 2
    assert "cannot read" in capsys.readouterr().err
    binary = tmp_path / "b.toml"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    assert main(["validate", str(binary)]) == 2
    assert "not UTF-8" in capsys.readouterr().err


def test_hostile_expression_is_never_evaluated(tmp_path, capsys):
    marker = tmp_path / "pwned"
    text = replace("x^2 + y^2 - 1", f"__import__('pathlib').Path('{marker}').touch()")
    scenario = tmp_path / "evil.toml"
    scenario.write_text(text)
    assert main(["validate", str(scenario)]) == 2
    assert not marker.exists()
    capsys.readouterr()


@pytest.mark.parametrize("name", builtin_names())
def test_builtins_round_trip_through_toml(name):
    scenario = load_builtin(name)
    assert parse_scenario(dump_scenario(scenario)) == scenario


def test_physical_and_axes_obstacles_and_validate_output(tmp_path, capsys):
    scenario = tmp_path / "mine.toml"
    scenario.write_text(
        textwrap.dedent(
            """\
            name = "mine"
            description = "an ellipse patrol with a physical crate"
            [path]
            expressions = ["x^2/4 + y^2 - 1"]
            [[obstacles]]
            name = "crate"
            center = [0.0, 2.5]
            semi_axes = [0.6, 0.3]
            angle_deg = 30.0
            space = "physical"
            [start]
            x = 4.0
            y = 2.0
            theta_deg = 180.0
            [control]
            delta = "1 + x^2/10"
            """
        )
    )
    assert main(["validate", str(scenario)]) == 0
    out = capsys.readouterr().out
    assert "OK" in out and "crate" in out and "[physical]" in out
    # the C-space ellipse encloses the crate grown by R + l + margin = 0.2
    assert "semi-axes (0.8" in out
    assert main(["run", str(scenario), "--kinematic", "--duration", "3"]) == 0
    round_tripped = parse_scenario(dump_scenario(parse_scenario(scenario.read_text())))
    assert round_tripped == parse_scenario(scenario.read_text())


def test_interrupted_write_leaves_old_or_new_never_partial(tmp_path):
    # a real subprocess streams a long CSV; SIGINT arrives while its temporary file is written
    import signal
    import time

    target = tmp_path / "trajectory.csv"
    target.write_text("old complete file\n")
    command = [
        sys.executable, "-m", "patrolnav_mj", "run", "paper-fig1", "--kinematic",
        "--duration", "3000", "--csv", str(target),
    ]  # fmt: skip
    process = subprocess.Popen(command, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    seen_temporary = False
    while time.monotonic() < deadline and process.poll() is None:
        if any(p.name.startswith(".trajectory.csv.") for p in tmp_path.iterdir()):
            seen_temporary = True
            process.send_signal(signal.SIGINT)
            break
        time.sleep(0.0005)
    _, err = process.communicate(timeout=120)
    assert seen_temporary, "the write phase was never observed"
    assert process.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    assert target.read_text() == "old complete file\n"  # interrupted mid-write: the old file
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trajectory.csv"]  # temporary removed


def test_sigkill_mid_write_never_leaves_a_partial_target(tmp_path):
    # SIGKILL allows no cleanup: the target is simply never created (a hidden temporary remains)
    import signal
    import time

    target = tmp_path / "t.csv"
    command = [
        sys.executable, "-m", "patrolnav_mj", "run", "paper-fig1", "--kinematic",
        "--duration", "3000", "--csv", str(target),
    ]  # fmt: skip
    process = subprocess.Popen(command, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and process.poll() is None:
        if any(p.name.startswith(".t.csv.") for p in tmp_path.iterdir()):
            process.send_signal(signal.SIGKILL)
            break
        time.sleep(0.0005)
    process.wait(timeout=60)
    assert process.returncode == -signal.SIGKILL
    assert not target.exists()


def test_the_readme_example_is_a_valid_scenario(tmp_path, capsys):
    import re
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    block = re.search(r"## Scenario files.*?```toml\n(.*?)```", readme, re.S).group(1)
    scenario = tmp_path / "readme.toml"
    scenario.write_text(block)
    assert main(["validate", str(scenario)]) == 0
    assert "crate" in capsys.readouterr().out
    assert main(["run", str(scenario), "--kinematic", "--duration", "2"]) == 0
