"""Docs that cannot drift (issue 24, item 5): the design table and the paper map are checked.

* ``docs/design.md``'s layer table names every module of the two packages, in the row of
  its layer, and every row's layer is one of ``tests/test_layers.py``'s layers (so a new
  module, or a moved one, fails here until the table says where it is);
* ``docs/paper.md`` maps every numbered result the code relies on (Assumption 1,
  Proposition 1, Theorem 1, Algorithm 1, equations (4), (14), (17)) to a file that
  exists and names a function or class defined in it.

Negative controls: a table missing a module, and a paper map pointing at a function
that does not exist, are caught by the same checkers.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

from tests.test_layers import LAYERS

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("controllers", "patrolnav_mj")


def table_rows(text: str) -> list[tuple[list[str], list[str]]]:
    """``(layers, modules)`` of each row of the "Layers" table (names inside backticks)."""
    section = text.split("## Layers", 1)[1].split("\n## ", 1)[0]
    rows = []
    for line in section.splitlines():
        cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
        if len(cells) < 3 or not cells[0].startswith("`"):
            continue
        layers = re.findall(r"`([\w.]+)`", cells[0])
        modules = re.findall(r"`([\w/.*]+)`", cells[2])
        rows.append((layers, modules))
    return rows


def package_modules() -> list[str]:
    """Dotted names of every module of the two packages (no ``__init__``/``__main__``)."""
    names = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            if path.name in ("__init__.py", "__main__.py"):
                continue
            names.append(".".join(path.relative_to(ROOT).with_suffix("").parts))
    return names


def missing_from_table(text: str, modules: list[str]) -> list[str]:
    """The modules the table does not name in their layer's row."""
    rows = table_rows(text)
    missing = []
    for module in modules:
        best: tuple[int, list[str]] | None = None
        for layers, names in rows:
            for layer in layers:
                inside = module == layer or module.startswith(layer + ".")
                if inside and (best is None or len(layer) > best[0]):
                    best = (len(layer), names)
        short = module.rsplit(".", 1)[-1]
        if best is None or short not in best[1]:
            missing.append(module)
    return missing


def test_the_design_table_names_every_module_in_its_layer():
    text = (ROOT / "docs" / "design.md").read_text()
    assert missing_from_table(text, package_modules()) == []


def test_every_row_is_a_layer_of_the_layer_test():
    known = {prefix for layer in LAYERS for prefix in layer}
    text = (ROOT / "docs" / "design.md").read_text()
    for layers, _ in table_rows(text):
        for layer in layers:
            assert layer in known or any(k.startswith(layer + ".") for k in known), layer


def test_a_table_missing_a_module_is_caught():
    """Negative control: the same check on the table without one module's name."""
    text = (ROOT / "docs" / "design.md").read_text()
    broken = text.replace("`braking_governor`", "`governor`", 1)
    before = set(missing_from_table(text, package_modules()))
    after = set(missing_from_table(broken, package_modules()))
    assert after - before == {"controllers.robots.braking_governor"}


PAPER_RESULTS = (
    "Assumption 1",
    "Proposition 1",
    "Theorem 1",
    "Algorithm 1",
    "(4)",
    "(14)",
    "(17)",
)


def defined_names(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            names.add(node.name)
        elif isinstance(node, ast.Assign):
            names.update(t.id for t in node.targets if isinstance(t, ast.Name))
    return names


def broken_references(text: str) -> list[str]:
    """``path.py`` ``name`` pairs on a line of the map whose name the file does not define."""
    problems = []
    for line in text.splitlines():
        for path_text, name in re.findall(r"`([\w/]+\.py)`[^`|]*?`(\w+)(?:\(\))?`", line):
            path = ROOT / path_text
            if not path.exists():
                problems.append(f"{path_text}: no such file")
            elif name not in defined_names(path):
                problems.append(f"{path_text}: no {name}")
    return problems


def test_the_paper_map_covers_the_results_the_code_relies_on():
    text = (ROOT / "docs" / "paper.md").read_text()
    text = text.split("## Map", 1)[1].split("\n## ", 1)[0]
    for result in PAPER_RESULTS:
        assert result in text, result
    assert broken_references(text) == []


def test_a_map_pointing_at_a_missing_function_is_caught():
    """Negative control."""
    line = "| (17) | `controllers/fields/supervisory.py` `no_such_function` |"
    assert broken_references(line) == ["controllers/fields/supervisory.py: no no_such_function"]


MAX_MODULE_LINES = 420
"""No module of the two packages is longer (issue 24: small modules with one job)."""


def long_modules(limit: int = MAX_MODULE_LINES) -> list[str]:
    """``path (lines)`` of every module of the two packages over ``limit`` lines."""
    found = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            count = len(path.read_text().splitlines())
            if count > limit:
                found.append(f"{path.relative_to(ROOT)} ({count})")
    return found


def test_no_module_is_over_420_lines():
    assert long_modules() == []


def test_a_long_module_is_caught():
    """Negative control: a lower limit finds the longest modules."""
    assert long_modules(300)
