"""The four paper scenarios' trajectory files are byte-identical to the reference release.

The SHA-256 digests below are of ``patrolnav run paper-figK --csv`` (MuJoCo),
``--kinematic`` and ``--kinematic --model unicycle`` as written before the layered
restructuring (issue 12), on this project's reference machine (x86-64, the
versions of ``constraints.txt``). Refactoring must not change a byte; a change
to the physics or the law must change the digests on purpose, in the same commit.

Floating-point results can differ in the last bit on another CPU or libm, so this
is an opt-in check (``-m slow``), not part of the default suite.
"""

from __future__ import annotations

import hashlib

import pytest

from patrolnav_mj.cli import main

DIGESTS = {
    ("paper-fig1", "mujoco"): "6c2d7af8eab284da703c7c22e6f3c5904f36ae90edb8accc76e0f984da899e11",
    ("paper-fig2", "mujoco"): "dac63d624cf724b41307f3b29b55adbc8958d69fa7b487a006cf76754d25a67d",
    ("paper-fig3", "mujoco"): "24b268826efacbcd939c675f1eec71024530eee7bfce26a0b231dee1a9233271",
    ("paper-fig4", "mujoco"): "32128b7ca2049b390cb7f4dea88fdf7e293f9c81e923bc4b3aa84acda532f835",
    (
        "paper-fig1",
        "integrator",
    ): "71f5c397d76d1b0b71cf97409403dded4e6dc022f9958e354866a36119f181ea",
    (
        "paper-fig2",
        "integrator",
    ): "7562f26876f5a32da8ac15f226022e66fe9732a02b29ef5ebcdd68a6e7d4fb37",
    (
        "paper-fig3",
        "integrator",
    ): "585b9349433d88ba9949388cc0bc1955ad8c9a928b21ca85808cc3871a1fce3b",
    (
        "paper-fig4",
        "integrator",
    ): "15991bdf7553f76801bab64135eae596e618d69eacedf8a9e76b3a7a29ded061",
    ("paper-fig1", "unicycle"): "ea759e018f396632f3477ebdd64dc82c139a833540a6f7de0781739d0d7aef65",
    ("paper-fig2", "unicycle"): "c5bdfe86e569d79c243e4b1edbbcb8d084f1161d4ae6e76a458a1b6f9e615fce",
    ("paper-fig3", "unicycle"): "a6e1b79e8e16ecf61f5231178923ef01b564677bc42befa8d2f636ce19d979bd",
    ("paper-fig4", "unicycle"): "b136821cf19e3db0483f51a991a1ea1d85fccb4bdaf93da0f0c8bc67e8b509c0",
}

ARGUMENTS = {
    "mujoco": [],
    "integrator": ["--kinematic"],
    "unicycle": ["--kinematic", "--model", "unicycle"],
}


@pytest.mark.slow
@pytest.mark.parametrize(("name", "mode"), sorted(DIGESTS))
def test_paper_trajectory_files_are_byte_identical(name, mode, tmp_path):
    path = tmp_path / f"{name}-{mode}.csv"
    status = main(["run", name, "-q", "--exit-zero", "--csv", str(path), *ARGUMENTS[mode]])
    assert status == 0
    assert hashlib.sha256(path.read_bytes()).hexdigest() == DIGESTS[(name, mode)]


@pytest.mark.slow
def test_a_changed_byte_changes_the_digest(tmp_path):
    """Negative control: the comparison is sensitive to one character of the file."""
    path = tmp_path / "fig1.csv"
    assert main(["run", "paper-fig1", "-q", "--kinematic", "--csv", str(path)]) == 0
    data = bytearray(path.read_bytes())
    data[-2] = ord("9") if data[-2] != ord("9") else ord("8")
    assert hashlib.sha256(bytes(data)).hexdigest() != DIGESTS[("paper-fig1", "integrator")]
