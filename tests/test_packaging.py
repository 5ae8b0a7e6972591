"""A plain (non-editable) install works from any directory: code, models and scenarios ship."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    target = tmp_path_factory.mktemp("site")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--quiet",
            "--no-deps",
            "--target",
            str(target),
            str(ROOT),
        ],
        check=True,
        capture_output=True,
        cwd=tmp_path_factory.mktemp("build-cwd"),
    )
    return target


def _run_installed(target, code, cwd):
    env = dict(os.environ, PYTHONPATH=str(target))
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=cwd, check=False
    )


def test_wheel_runs_from_another_directory(installed, tmp_path):
    code = (
        "import sys, patrolnav_mj, controllers;"
        f"assert patrolnav_mj.__file__.startswith({str(installed)!r}), patrolnav_mj.__file__;"
        f"assert controllers.__file__.startswith({str(installed)!r});"
        "from patrolnav_mj.cli import main; sys.exit(main(['synth', 'x^2+y^2-1', '--json']))"
    )
    process = _run_installed(installed, code, tmp_path)
    assert process.returncode == 0, process.stderr
    assert '"Lambda"' in process.stdout


def test_console_script_is_installed(installed):
    script = installed / "bin" / "patrolnav"
    assert script.exists()
    assert "patrolnav_mj.cli" in script.read_text()


def test_data_files_ship_in_the_wheel(installed, tmp_path):
    code = (
        "import importlib.resources as r;"
        "models = sorted(p.name for p in r.files('patrolnav_mj.models').iterdir());"
        "scenarios = sorted(p.name for p in r.files('patrolnav_mj.scenarios.builtin').iterdir());"
        "print(' '.join(models)); print(' '.join(scenarios))"
    )
    process = _run_installed(installed, code, tmp_path)
    assert process.returncode == 0, process.stderr
    models, scenarios = process.stdout.splitlines()
    for name in REQUIRED_MODEL_FILES:
        assert name in models.split()
    for name in REQUIRED_SCENARIO_FILES:
        assert name in scenarios.split()


REQUIRED_MODEL_FILES = ("robot.xml", "scene.xml", "README.md")
REQUIRED_SCENARIO_FILES = tuple(f"paper-fig{k}.toml" for k in range(1, 5))


def test_installed_wheel_builds_a_mujoco_scene(installed, tmp_path):
    code = (
        "from patrolnav_mj.scenarios.files import load_builtin;"
        "from patrolnav_mj.scenarios.validation import validated_problem;"
        "from patrolnav_mj.mujoco.scene import build_scene;"
        "print(build_scene(validated_problem(load_builtin('paper-fig4'))).model.ngeom)"
    )
    process = _run_installed(installed, code, tmp_path)
    assert process.returncode == 0, process.stderr
    assert int(process.stdout) > 20


def test_the_install_ships_every_sub_package_and_py_typed_but_not_bench(installed):
    """Every layer sub-package is installed, with the typing marker; the benchmarks are not."""
    shipped = {
        str(p.parent.relative_to(installed)).replace(os.sep, ".")
        for p in installed.rglob("__init__.py")
    }
    in_repo = {
        str(p.parent.relative_to(ROOT)).replace(os.sep, ".")
        for folder in ("controllers", "patrolnav_mj")
        for p in (ROOT / folder).rglob("__init__.py")
    }
    assert in_repo <= shipped, in_repo - shipped
    assert not (installed / "bench").exists()
    assert (installed / "controllers" / "py.typed").exists()
    assert (installed / "patrolnav_mj" / "py.typed").exists()
    assert (installed / "patrolnav_mj" / "models" / "robot.xml").exists()


def test_the_c_sources_ship_and_the_installed_controller_compiles(installed, tmp_path):
    """The controller's and the C step's C files are package data: a wheel's rollout runs in C."""
    from controllers.robots.c_build import compiler

    code = (
        "import importlib.resources as r;"
        "print(' '.join(sorted(p.name for p in r.files('controllers.robots').joinpath('csrc')"
        ".iterdir())));"
        "print(' '.join(sorted(p.name for p in r.files('patrolnav_mj.mujoco').joinpath('csrc')"
        ".iterdir())));"
        "import patrolnav_mj as pn;"
        "from patrolnav_mj.mujoco.rollout import rollout;"
        "print(rollout(pn.validate('paper-fig1'), duration=0.1).native)"
    )
    process = _run_installed(installed, code, tmp_path)
    assert process.returncode == 0, process.stderr
    robots, mujoco, native = process.stdout.splitlines()
    assert {"field_composition.c", "patrol_chain.c", "dispatch.c"} <= set(robots.split())
    assert "step.c" in mujoco.split()
    assert native == str(compiler() is not None)
