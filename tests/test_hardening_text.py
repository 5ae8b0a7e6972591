"""Text and inputs (issue 11): ASCII-only expressions, no control characters in names, a
BOM accepted, bounded reads of scenario files, one-line errors for out-of-range numbers.

Each case asserts the exit status, exactly one line on stderr (no traceback), a time
bound, and that the folder is unchanged; each class has a negative control that is
accepted.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import pytest

from controllers.algebra.expressions import ExpressionError, parse_polynomial, parse_variables
from patrolnav_mj.cli import main
from patrolnav_mj.scenarios.files import dump_scenario, load_builtin
from tests.hardening_helpers import snapshot

TIME_BOUND_S = 10.0
BASE = dump_scenario(load_builtin("paper-fig3"))  # a circle with three obstacles
assert 'expressions = ["x^2 + y^2 - 1"]' in BASE and 'name = "W1"' in BASE


def variant(old: str, new: str) -> str:
    assert old in BASE, old
    return BASE.replace(old, new, 1)


PATH = 'expressions = ["x^2 + y^2 - 1"]'
DELTA = "delta = 1.0"

# (label, scenario text, fragment of the one line)
REFUSED = [
    ("fullwidth x", variant(PATH, 'expressions = ["\uff58^2 + y^2 - 1"]'), "U+FF58"),
    ("math italic x", variant(PATH, 'expressions = ["\U0001d465^2 + y^2 - 1"]'), "U+1D465"),
    ("cyrillic x", variant(PATH, 'expressions = ["\u0445^2 + y^2 - 1"]'), "U+0445"),
    ("fullwidth digit", variant(PATH, 'expressions = ["x^\uff12 + y^2 - 1"]'), "position 3"),
    ("rtl override in path", variant(PATH, 'expressions = ["x^2 + y^2 - 1\u202e"]'), "U+202E"),
    (
        "non-ascii variable",
        variant('variables = ["x", "y"]', 'variables = ["x", "\uff59"]'),
        "U+FF59",
    ),
    ("fullwidth in obstacle w", BASE.replace("(x", "(\uff58", 1), "U+FF58"),
    ("delta 1e400", variant(DELTA, 'delta = "1e400"'), "out of range"),
    ("path 1e400", variant(PATH, 'expressions = ["1e400*x^2 + y^2 - 1"]'), "out of range"),
    ("tiny literal", variant(PATH, 'expressions = ["1e-999999999*x^2 + y^2 - 1"]'), "out of range"),
    (
        "tower of powers",
        variant(PATH, 'expressions = ["((10^32)^32)^32*x^2 + y^2 - 1"]'),
        "too large",
    ),
    ("coefficient grows", variant(PATH, 'expressions = ["(1e100*x)^2 + y^2 - 1"]'), "out of range"),
    ("ansi escape in name", variant('name = "paper-fig3"', 'name = "a\\u001b[31mb"'), "U+001B"),
    (
        "newline in description",
        BASE.replace('description = "', 'description = "a\\nb', 1),
        "U+000A",
    ),
    ("tab in name", variant('name = "paper-fig3"', 'name = "a\\tb"'), "U+0009"),
    ("rtl override in obstacle", variant('name = "W1"', 'name = "W\\u202e1"'), "U+202E"),
    ("bell in description", BASE.replace('description = "', 'description = "\\u0007', 1), "U+0007"),
    ("line separator", BASE.replace('description = "', 'description = "\\u2028', 1), "U+2028"),
    ("bom in the middle", "\ufeff" + BASE.replace("[path]", "\ufeff[path]"), "invalid TOML"),
]


@pytest.mark.parametrize(("label", "text", "fragment"), REFUSED, ids=[c[0] for c in REFUSED])
def test_bad_text_is_one_line_before_any_work(tmp_path, capsys, monkeypatch, label, text, fragment):
    scenario = tmp_path / "scene.toml"
    scenario.write_text(text, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    before = snapshot(tmp_path)
    start = time.monotonic()
    status = main(["validate", str(scenario)])
    elapsed = time.monotonic() - start
    captured = capsys.readouterr()
    assert status == 2, captured
    assert captured.err.count("\n") == 1 and "Traceback" not in captured.err, captured.err
    assert fragment in captured.err, captured.err
    assert "\x1b" not in captured.err and "\u202e" not in captured.err  # escaped, not raw
    assert captured.out == ""
    assert elapsed < TIME_BOUND_S
    assert snapshot(tmp_path) == before


ACCEPTED = [
    ("plain", BASE),
    ("bom at the start", "\ufeff" + BASE),
    (
        "unicode letters in a description",
        BASE.replace('description = "', 'description = "caf\u00e9 ', 1),
    ),
    ("large but fine coefficient", variant(PATH, 'expressions = ["1e-6*x^2 + 1e-6*y^2 - 1e-6"]')),
    ("multi-line expression", variant(PATH, 'expressions = ["""(x^2 +\n y^2 - 1)"""]')),
]


@pytest.mark.parametrize(("label", "text"), ACCEPTED, ids=[c[0] for c in ACCEPTED])
def test_negative_controls_are_accepted(tmp_path, capsys, label, text):
    scenario = tmp_path / "scene.toml"
    scenario.write_text(text, encoding="utf-8")
    status = main(["validate", str(scenario)])
    captured = capsys.readouterr()
    assert status == 0, captured.err
    assert "OK" in captured.out


def test_the_message_names_the_character_and_its_position():
    x, y = parse_variables("x,y")
    with pytest.raises(ExpressionError) as caught:
        parse_polynomial("x^2 + \uff59^2 - 1", (x, y))
    message = str(caught.value)
    assert "'\uff59'" in message and "U+FF59 FULLWIDTH LATIN SMALL LETTER Y" in message
    assert "position 7" in message
    assert parse_polynomial("x^2 + y^2 - 1", (x, y)) == x**2 + y**2 - 1  # negative control


# -- bounded reads: devices, FIFOs, directories, oversize --------------------------------


MEMORY_LIMIT = 4 << 30
"""Address space of the subprocesses below: a regression reading /dev/zero fails fast."""


def _limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))


def _cli(args: list[str], cwd: Path, timeout: float = 30) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "patrolnav_mj", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=cwd,
        preexec_fn=_limit_memory,
    )


def _fifo(folder: Path) -> str:
    os.mkfifo(folder / "scene.toml")
    return str(folder / "scene.toml")


def _directory(folder: Path) -> str:
    (folder / "scene.toml").mkdir()
    return str(folder / "scene.toml")


def _oversize(folder: Path) -> str:
    (folder / "big.toml").write_bytes(b"#" * 1_000_001)
    return str(folder / "big.toml")


BOUNDED = [
    ("zero device", lambda folder: "/dev/zero", "not a regular file (a character device)"),
    ("fifo without a writer", _fifo, "not a regular file (a FIFO)"),
    ("directory", _directory, "not a regular file (a directory)"),
    ("over the size limit", _oversize, "file too large"),
]


@pytest.mark.parametrize(("label", "make", "fragment"), BOUNDED, ids=[c[0] for c in BOUNDED])
def test_scenario_files_are_read_bounded(tmp_path, label, make, fragment):
    """In a subprocess with a timeout: a hang here would be the bug itself."""
    path = make(tmp_path)
    before = snapshot(tmp_path)
    start = time.monotonic()
    process = _cli(["run", path, "--kinematic", "--json", "out.json"], tmp_path)
    assert time.monotonic() - start < 30
    assert process.returncode == 2, process.stderr
    assert process.stderr.count("\n") == 1 and "Traceback" not in process.stderr
    assert fragment in process.stderr, process.stderr
    assert snapshot(tmp_path) == before


def test_a_fifo_with_a_writer_is_still_refused(tmp_path):
    """Even with data flowing, a FIFO is not read (its size is unknown, it may never end)."""
    fifo = tmp_path / "scene.toml"
    os.mkfifo(fifo)
    writer = subprocess.Popen(["sh", "-c", f"cat /dev/zero > '{fifo}'"])
    try:
        process = _cli(["validate", str(fifo)], tmp_path)
        err = process.stderr
        assert process.returncode == 2 and "a FIFO" in err and err.count("\n") == 1, err
    finally:
        writer.kill()
        writer.wait()
