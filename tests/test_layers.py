"""The package's layers import one way only (docs/design.md, 'Layers').

Every module of ``controllers`` and ``patrolnav_mj`` is read with :mod:`ast` (nothing
is imported), and each import of a project module, at any depth (top of the file or
inside a function), must go to the same layer or one below. ``controllers`` never
imports mujoco (nor dm_control): it is the part of the library that knows no physics
engine. The negative controls feed the checker an upward import and a mujoco import
and see it fail.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# Lowest first. A module may import its own layer and any layer before it.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("controllers", "controllers.support"),
    ("controllers.algebra",),
    ("controllers.geometry",),
    ("controllers.fields",),
    ("controllers.robots",),
    ("controllers.scenario",),
    ("controllers.sim",),
    ("controllers.fleet",),
    ("patrolnav_mj.support", "patrolnav_mj.models"),
    ("patrolnav_mj.scenarios", "patrolnav_mj.robots"),
    (
        "patrolnav_mj.mujoco",
        "patrolnav_mj.learning.features",
        "patrolnav_mj.robots.in_scene",
        "patrolnav_mj.robots.report",
    ),
    ("patrolnav_mj.fleets",),
    ("patrolnav_mj.video", "patrolnav_mj.figures"),
    (
        "patrolnav_mj.api",
        "patrolnav_mj.api_inputs",
        "patrolnav_mj.api_fleet",
        "patrolnav_mj.api_safety",
        "patrolnav_mj",
    ),
    ("patrolnav_mj.sweeps", "patrolnav_mj.compare"),
    ("patrolnav_mj.cli", "patrolnav_mj.pytest_plugin", "patrolnav_mj.__main__"),
    ("patrolnav_mj.learning.registration",),
)
ENGINE_MODULES = ("mujoco", "dm_control")


def layer_of(module: str) -> int | None:
    """Index in :data:`LAYERS` of a dotted module name (longest prefix wins), or None."""
    best: tuple[int, int] | None = None
    for index, prefixes in enumerate(LAYERS):
        for prefix in prefixes:
            matches = module == prefix or module.startswith(prefix + ".")
            if matches and (best is None or len(prefix) > best[1]):
                best = (index, len(prefix))
    return None if best is None else best[0]


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[0] == "models":
        parts[0:1] = ["patrolnav_mj", "models"]
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imported_modules(source: str, module: str, is_package: bool) -> list[tuple[int, str]]:
    """``(line, dotted name)`` of every import in a module's source, relative ones resolved."""
    found: list[tuple[int, str]] = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found.extend((node.lineno, alias.name) for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")
                base = base if is_package else base[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join([*base, node.module] if node.module else base)
            else:
                target = node.module or ""
            found.append((node.lineno, target))
            # ``from package import submodule`` imports the submodule
            found.extend((node.lineno, f"{target}.{alias.name}") for alias in node.names)
    return found


def violations(source: str, module: str, is_package: bool = False) -> list[str]:
    """Upward imports and engine imports in one module's source."""
    own = layer_of(module)
    problems = []
    for line, target in imported_modules(source, module, is_package):
        root = target.split(".")[0]
        if module.startswith("controllers") and root in ENGINE_MODULES:
            problems.append(f"{module}:{line} imports {target}: controllers/ knows no engine")
        layer = layer_of(target)
        if own is not None and layer is not None and layer > own:
            problems.append(
                f"{module}:{line} imports {target} (layer {LAYERS[layer][0]}) "
                f"from the lower layer {LAYERS[own][0]}"
            )
    return problems


def project_modules() -> list[Path]:
    files = []
    for folder in ("controllers", "patrolnav_mj", "models"):
        files.extend(sorted((ROOT / folder).rglob("*.py")))
    return files


def test_every_module_has_a_layer():
    missing = [module_name(p) for p in project_modules() if layer_of(module_name(p)) is None]
    assert missing == []


def test_imports_never_run_up_a_layer_and_controllers_never_import_mujoco():
    problems = []
    for path in project_modules():
        problems += violations(
            path.read_text(), module_name(path), is_package=path.name == "__init__.py"
        )
    assert problems == []


@pytest.mark.parametrize(
    ("source", "module", "expected"),
    [
        # an algebra module reaching up to the fields layer
        ("from controllers.fields.switching_law import Out\n", "controllers.algebra.x", "layer"),
        # the same, hidden inside a function and written relative
        ("def f():\n    from ..fields import supervisory\n", "controllers.algebra.x", "layer"),
        # the scenario layer importing the MuJoCo layer
        ("import patrolnav_mj.mujoco.rollout\n", "patrolnav_mj.scenarios.x", "layer"),
        # controllers importing the engine
        ("import mujoco\n", "controllers.sim.x", "engine"),
        ("from dm_control import mjcf\n", "controllers.fields.x", "engine"),
    ],
)
def test_negative_controls_upward_and_engine_imports_are_caught(source, module, expected):
    found = violations(source, module)
    assert found, "the checker missed a forbidden import"
    assert ("knows no engine" in found[0]) == (expected == "engine")


def test_a_downward_import_is_allowed():
    assert (
        violations("from controllers.algebra.algorithm1 import synthesize\n", "controllers.sim.x")
        == []
    )
