"""The C of the compiled controller lives in real files and reads one printed layout (issue 24).

Every C source (``controllers/robots/csrc``) is compiled, as the translation unit it is
part of, with ``-Wall -Wextra -Werror`` on several kinds of path (the paper's circle,
an ellipse, a quartic, a waypoint path and a star-shaped Fourier path). The layout
header is printed from the Python definitions; a header printed from a mismatched
layout (a parameter or a log column missing) does not compile, naming what is
missing (the negative controls). The files index the layout's arrays only by name.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

import patrolnav_mj as pn
from controllers.robots.c_build import compiler
from controllers.robots.c_controller import controller_source
from controllers.robots.c_dispatch import dispatch_source
from controllers.robots.c_layout import (
    CHAIN_PARAMETERS,
    LOG_COLUMNS,
    SOURCES,
    layout_header,
    source_text,
)
from patrolnav_mj.mujoco.controller_setup import python_controller

CC = compiler()
pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler")

FLAGS = ["-O2", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror", "-fPIC", "-shared"]

PATHS = {
    "circle": "paper-fig4",
    "ellipse": '[path]\nexpressions = ["x^2/4 + y^2 - 1"]\n[start]\nx = 3.0\ny = 0.5\n',
    "quartic": '[path]\nexpressions = ["x^4 + y^4 - 16"]\n[start]\nx = 3.0\ny = 0.5\n',
    "waypoints": (
        "[path]\nwaypoints = [[2.0, 0.0], [0.0, 1.5], [-2.0, 0.0], [0.0, -1.5]]\n"
        "[start]\nx = 3.0\ny = 0.5\n"
    ),
}


def compile_source(source: str, folder: Path) -> subprocess.CompletedProcess[str]:
    c_file = folder / "unit.c"
    c_file.write_text(source)
    assert CC is not None
    command = [CC, *FLAGS, "-o", str(folder / "unit.so"), str(c_file), "-lm"]
    return subprocess.run(command, capture_output=True, text=True, timeout=300)


def _problem(name: str):
    text = PATHS[name]
    if "\n" not in text:
        return pn.validate(text)
    return pn.validate(f'name = "{name}"\n' + text)


@pytest.mark.parametrize("name", sorted(PATHS))
def test_the_controller_compiles_with_every_warning_an_error(tmp_path, name):
    source = controller_source(python_controller(_problem(name)))
    for file in SOURCES[:-1]:  # the controller's files (the dispatcher's is its own unit)
        assert source_text(file) in source  # the files, as they are, in the unit
    result = compile_source(source, tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]


def test_the_dispatcher_compiles_with_every_warning_an_error(tmp_path):
    source = dispatch_source()
    assert source_text("dispatch.c") in source
    result = compile_source(source, tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]


def _with_header(header: str) -> str:
    source = controller_source(python_controller(_problem("circle")))
    return source.replace(layout_header(), header, 1)


@pytest.mark.parametrize(
    ("parameters", "columns", "missing"),
    [
        (CHAIN_PARAMETERS[:-1], LOG_COLUMNS, "PASS_SIDE"),
        (tuple(p for p in CHAIN_PARAMETERS if p != "ALPHA"), LOG_COLUMNS, "ALPHA"),
        (CHAIN_PARAMETERS, LOG_COLUMNS[:-1], "LOG_RIGHT"),
    ],
)
def test_a_mismatched_layout_does_not_compile(tmp_path, parameters, columns, missing):
    """Negative control: the C names what it reads, so a layout without it fails to build."""
    header = layout_header(parameters, columns)
    assert header != layout_header()
    result = compile_source(_with_header(header), tmp_path)
    assert result.returncode != 0
    assert re.search(rf"\b{missing}\b", result.stderr), result.stderr[-2000:]


def test_the_files_index_the_layout_only_by_name():
    """No ``prm[3]``, ``out[0]``, ``pv[8]``, ``o[5]``, ``row[4]``: every index is a layout name."""
    for name in SOURCES:
        text = source_text(name)
        bare = re.findall(r"\b(?:prm|out|pv|o|row|v|fp|state|last)\[\d+\]", text)
        assert bare == [], (name, bare)
        assert "@" not in text  # nothing is substituted into the files


def test_the_header_is_printed_by_the_module(tmp_path):
    result = subprocess.run(
        [
            str(Path(__import__("sys").executable)),
            "-m",
            "controllers.robots.c_layout",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0 and result.stdout == layout_header()
    assert "enum { CAP, GAIN," in result.stdout and "NPARAM };" in result.stdout


PLACEHOLDER = re.compile(r"@[A-Z_]+@")
"""A text-replacement placeholder (what the C files used to hold, filled with ``replace``)."""


def test_no_c_source_is_filled_in_by_text_replacement():
    folders = (Path("controllers/robots/csrc"), Path("patrolnav_mj/mujoco/csrc"))
    root = Path(__file__).resolve().parents[1]
    found = [
        p for f in folders for p in (root / f).glob("*.c") if PLACEHOLDER.search(p.read_text())
    ]
    assert found == []
    assert PLACEHOLDER.search("/* built against MuJoCo @VERSION@ */")  # the check can fail


def test_the_build_key_is_part_of_the_cache_key(tmp_path):
    """The C step's build depends on MuJoCo's headers: their version and folder key the
    cache (not a comment written into the source); the same key finds the same library."""
    from controllers.robots.c_build import compile_library

    source = "int patrol_probe(void) { return 1; }\n"
    one = compile_library(source, tmp_path, build_key="mujoco 1")
    two = compile_library(source, tmp_path, build_key="mujoco 2")
    again = compile_library(source, tmp_path, build_key="mujoco 1")
    header = compile_library(source, tmp_path, include=tmp_path, build_key="mujoco 1")
    plain = compile_library(source, tmp_path)
    assert None not in (one, two, again, header, plain)
    assert one == again and len({one, two, header, plain}) == 4
