"""`patrolnav synth`: exact JSON, readable text, one-line errors with exit status 2."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
import sympy as sp
from sympy.parsing.sympy_parser import parse_expr

from patrolnav_mj.cli import main


def _run(capsys, *argv):
    status = main(list(argv))
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def test_json_is_exact_and_parses_back(capsys):
    status, out, err = _run(capsys, "synth", "x^2 + y^2 - 1", "--json")
    assert status == 0 and err == ""
    document = json.loads(out)
    assert document["vars"] == ["x", "y"]
    for key in ("vars", "p", "Lambda", "f", "g", "singular_set", "D_V"):
        assert key in document
    x, y = sp.symbols("x y")
    names = {"x": x, "y": y}
    # test-only: the strings are our own output, parsed back to compare exactly
    f = [parse_expr(e, local_dict=names) for e in document["f"]]
    p = x**2 + y**2 - 1
    assert sp.expand(2 * f[0] + x * p) == 0 and sp.expand(2 * f[1] + y * p) == 0
    assert [parse_expr(e, local_dict=names) for e in document["g"][0]] == [-y, x]
    assert parse_expr(document["Lambda"][0][0], local_dict=names) == x**2 + y**2
    assert document["D_V"]["c"] == 1.0 and document["D_V"]["c_exact"] == "1"
    assert document["singular_set"]["real_points"] == [[0.0, 0.0]]


def test_text_output_is_readable(capsys):
    status, out, _ = _run(capsys, "synth", "x^2/4 + y^2 - 1")
    assert status == 0
    assert "Lambda" in out and "g[:, 1]" in out and "D_V" in out


def test_vars_option_orders_the_variables(capsys):
    status, out, _ = _run(capsys, "synth", "X^2 + Y^2 - 1", "--vars", "X,Y", "--json")
    assert status == 0
    assert json.loads(out)["vars"] == ["X", "Y"]


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["synth", "__import__('os')"], "function calls are not allowed"),
        (["synth", "x^2 + q"], "unknown name 'q'"),
        (["synth", "x^2+y^2-1", "--vars", "x,,y"], "bad variable name"),
        (["synth", "3"], "nonzero constant"),
        (["synth"], "required: EXPR"),
        (["synth", "x", "--bogus"], "unrecognized arguments"),
        (["nonsense"], "invalid choice"),
    ],
)
def test_bad_input_is_one_line_and_status_2(capsys, argv, fragment):
    status, out, err = _run(capsys, *argv)
    assert status == 2
    assert out == ""
    assert err.count("\n") == 1 and fragment in err
    assert "Traceback" not in err


def test_console_script_in_a_subprocess():
    process = subprocess.run(
        [sys.executable, "-m", "patrolnav_mj", "synth", "x.real"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert process.returncode == 2
    assert process.stderr.strip().splitlines() == [
        "patrolnav: error: expression 1 ('x.real'): attribute access is not allowed"
    ]
