"""Issue 23 item 13: huge, tiny and deeply nested numbers are one line naming file and key.

Each case was a traceback (numpy's OverflowError of ``uniform`` over the doubles' range,
``OverflowError`` in ``Ellipse.from_axes``, ``int too large to convert to float``,
``RecursionError`` in tomllib) or, for ``semi_major = 1e-300``, a line naming neither the
file nor the key. Now: exit 2, one line naming both, nothing written, before any work.
Negative controls: the same keys with ordinary values are accepted.
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest

import patrolnav_mj as pn
from controllers.support.errors import InputError
from patrolnav_mj.cli import main
from patrolnav_mj.sweeps.spec import parse_spec
from tests.hardening_helpers import snapshot

BIG = "9" * 401
DEEP = "[" * 20_000 + "]" * 20_000
SPEC_HEAD = 'name = "s"\nbase = "paper-fig1"\n'
OBSTACLES = "[obstacles]\ncount = 1\nsemi_major = {major}\ndistance = {distance}\n"

SPECS = [
    (
        "uniform over the doubles",
        SPEC_HEAD + '[axes]\n"start.x" = { uniform = [-1.7e308, 1.7e308] }\n',
        "axes.start.x.uniform[0]",
    ),
    ("semi_major 1e300", SPEC_HEAD + OBSTACLES.format(major="1e300", distance=3), "semi_major"),
    ("semi_major 1e-300", SPEC_HEAD + OBSTACLES.format(major="1e-300", distance=3), "semi_major"),
    ("401-digit duration", SPEC_HEAD + f"duration_s = {BIG}\n", "duration_s"),
    ("401-digit distance", SPEC_HEAD + OBSTACLES.format(major=0.5, distance=BIG), "distance"),
    ("401-digit seed", SPEC_HEAD + f"seed = {BIG}\n", "seed"),
    ("401-digit grid value", SPEC_HEAD + f'[axes]\n"control.u_p" = [1, {BIG}]\n', "u_p[1]"),
    ("nested 20000 deep", SPEC_HEAD + f"description = {DEEP}\n", "nested too deeply"),
]


@pytest.mark.parametrize(("label", "text", "key"), SPECS, ids=[s[0] for s in SPECS])
def test_a_spec_with_an_extreme_number_is_one_line(tmp_path, capsys, label, text, key):
    spec = tmp_path / "spec.toml"
    spec.write_text(text)
    before = snapshot(tmp_path)
    begin = time.process_time()
    assert main(["sweep", str(spec), "-o", str(tmp_path / "out"), "-q"]) == 2
    assert time.process_time() - begin < 5  # refused while reading: no expansion, no run
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and "Error:" not in err, err
    assert str(spec) in err and key in err, err
    assert snapshot(tmp_path) == before


def test_ordinary_values_of_the_same_keys_are_accepted():
    for text in (
        SPEC_HEAD + '[axes]\n"start.x" = { uniform = [-1e9, 1e9] }\n',
        SPEC_HEAD + OBSTACLES.format(major="0.001", distance=3),
        SPEC_HEAD + OBSTACLES.format(major="1000", distance=10**9),
        SPEC_HEAD + "seed = 9223372036854775807\n",
    ):
        parse_spec(text)
    # shallow nesting reaches the type check (not the depth limit)
    with pytest.raises(InputError, match="description: expected a string"):
        parse_spec(SPEC_HEAD + "description = [[[]]]\n")


@pytest.fixture(scope="module")
def fig1_text() -> str:
    from patrolnav_mj.scenarios.files import dump_scenario, load_builtin

    return dump_scenario(load_builtin("paper-fig1"))


def _replace(text: str, old: str, new: str) -> str:
    assert old in text
    return text.replace(old, new, 1)


SCENARIOS = [
    ("401-digit float key", lambda t: _replace(t, "duration_s = 20.0", f"duration_s = {BIG}"),
     "duration_s"),
    ("401-digit integer key", lambda t: _replace(t, "width = 640", f"width = {BIG}"),
     "render.width"),
    ("401-digit list item", lambda t: _replace(t, "x = ", f"x = {BIG}\n# "), "start.x"),
    ("nested 20000 deep", lambda t: t + f"\n[extra]\nv = {DEEP}\n", "nested too deeply"),
]  # fmt: skip


@pytest.mark.parametrize(("label", "edit", "key"), SCENARIOS, ids=[s[0] for s in SCENARIOS])
def test_a_scenario_file_with_an_extreme_number_is_one_line(
    tmp_path, capsys, fig1_text, label, edit, key
):
    scenario = tmp_path / "s.toml"
    scenario.write_text(edit(fig1_text))
    before = snapshot(tmp_path)
    for argv in (["validate", str(scenario)], ["run", str(scenario), "--kinematic", "-q"]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err, err
        assert str(scenario) in err and key in err, err
    assert snapshot(tmp_path) == before
    # negative control: the file unedited validates
    scenario.write_text(fig1_text)
    assert main(["validate", str(scenario)]) == 0
    capsys.readouterr()


@pytest.mark.parametrize(
    ("key", "value"),
    [("duration_s", 10**400), ("duration_s", float("1e308") * 10), ("render", {"width": 10**400})],
)
def test_the_python_api_names_the_key(key, value):
    document = {"name": "s", "path": {"expressions": ["x^2 + y^2 - 1"]}, key: value}
    with pytest.raises(InputError, match=key):
        pn.validate(document)


def test_the_python_api_refuses_deep_nesting_by_key():
    deep: list = []
    for _ in range(20_000):
        deep = [deep]
    document = {"name": "s", "path": {"expressions": deep}}
    with pytest.raises(InputError, match=r"nested more than 32.*path\.expressions"):
        pn.validate(document)


def test_cli_numbers_out_of_range_are_one_line(tmp_path, capsys):
    assert main(["run", "paper-fig1", "--kinematic", "--duration", BIG, "-q"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--duration" in err, err
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC_HEAD)
    assert main(["sweep", str(spec), "-o", str(tmp_path / "o"), "--workers", BIG]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--workers" in err, err
    assert not (tmp_path / "o").exists() and Path(spec).exists()
