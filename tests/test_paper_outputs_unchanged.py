"""The four paper scenarios' trajectory files are byte-identical to the reference release.

The SHA-256 digests below are of ``patrolnav run paper-figK --csv`` (MuJoCo),
``--kinematic`` and ``--kinematic --model unicycle`` on this project's reference
machine (x86-64, the versions of ``constraints.txt``). Refactoring must not change a
byte; a change to the physics or the law must change the digests on purpose, in
the same commit, saying why.

History: first taken before the layered restructuring (issue 12), unchanged through
it. Changed on purpose in 0.2.0 (issue 15): the field is the path program composed
with the obstacles as data (``controllers/fields/field_composition.py``), which
rounds differently from the per-scenario sympy program; the twelve runs' metrics
agree with 0.1.0's to 1e-8 relative (reach times, clearances, switch counts and
final states equal as printed), and the MuJoCo trajectories to 1e-7 m. Changed on
purpose in 0.3.0 (issue 22) for the MuJoCo runs of ``paper-fig2`` .. ``paper-fig4``
only: the robust controller ends in the braking governor
(``controllers/robots/braking_governor.py``), which slows the robot where braking
could not stop it before ``W1`` (they start 9 cm from it): the path is reached at
10.0 - 10.2 s instead of 8.8 - 9.1 s, the patrol is the same circle at 0.998 m/s.
``paper-fig1`` (no obstacle: no governor) and every kinematic file are unchanged.
Changed on purpose in 0.4.1 for the same three MuJoCo runs: the governor refines the
first certified half of the speed by bisection (``REFINE_STEPS``) where it used to
halve, so the robots slow less before ``W1``: the path is reached at 8.9 - 9.2 s
(instead of 10.0 - 10.2 s), the patrol is the same circle at 0.998 m/s.

Floating-point results can differ in the last bit on another CPU or libm, so this
is an opt-in check (``-m slow``), not part of the default suite.
"""

from __future__ import annotations

import hashlib

import pytest

from patrolnav_mj.cli import main

DIGESTS = {
    ("paper-fig1", "mujoco"): "a21f7df3497a4153ef2582b68825d88903c6e4884862e123b425159ed89d57e1",
    ("paper-fig2", "mujoco"): "2c7b288ae58f6c178960f203a0eb4742fccd971e8b956d611c909d8ddb8caa7d",
    ("paper-fig3", "mujoco"): "cd47e54bcdacd2cd676cdbcbe064c6b5b50c3692d60456c2d266625db2ac9882",
    ("paper-fig4", "mujoco"): "180128a1f5ee146066766312658314695ecea017e700b58a4b8132aea55820ba",
    (
        "paper-fig1",
        "integrator",
    ): "7dd4a3bc12729a7ffac40fe527a8f307abb8cbc07b97fbe7afc4b72f0cca07a0",
    (
        "paper-fig2",
        "integrator",
    ): "342f1866d7f87bd6155301815e662ba508bdd4c50d6679132e0e094bf9f023ec",
    (
        "paper-fig3",
        "integrator",
    ): "c24710709e824a5b7b122fc72414706d6c9776cf613a8ea7e99945146ab8b85e",
    (
        "paper-fig4",
        "integrator",
    ): "abb74bba7616ab15b37e8326d7bd6ab8256a166bf4dfd53807bef35e300a2ef4",
    ("paper-fig1", "unicycle"): "b88a40d104090fde64b2b24d0b3bb0157f16e3dde474e1d04824b5be5faf9a6f",
    ("paper-fig2", "unicycle"): "5cc011fe63322d58676cdf5e27867cbeb422db4a6a6d52c2f396dc61b9c4c4d0",
    ("paper-fig3", "unicycle"): "26f48184324ed1589c811f0431397a2ec81a3812342f68f48c50690282c00d0e",
    ("paper-fig4", "unicycle"): "52802e16dd55c6aace598aac48a94d1005937bc7af1124bb4173230affb454ee",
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
