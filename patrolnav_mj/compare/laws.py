"""The laws ``bench compare`` runs, built for one resolved scenario.

* ``paper``: the paper's law with the robust rule (the default of this package);
* ``paper-rule14``: the paper's law with rule (14) alone (``rule = "rule14"``);
* ``gvf``: the guiding vector field alone (no obstacle handling: a control);
* ``gvf-cbf``: the guiding vector field behind the exact CBF filter, keeping the
  robust rule's safety buffer from every ``W_i``;
* ``potential``: the artificial potential field.

The baselines are the scenario's own (:mod:`controllers.scenario.laws`, the same as
``[control] law``): they patrol in the paper's direction at the speed the paper's law
patrols the same path, and every law is capped at the MuJoCo chain's speed.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Sequence
from typing import overload

from controllers.fields.baseline_laws import VirtualLaw
from controllers.robots.law_controller import LawController
from controllers.scenario.law_registry import LAWS as SCENARIO_LAWS
from controllers.scenario.law_registry import PAPER_LAW
from controllers.scenario.laws import baseline_law as scenario_baseline_law
from controllers.scenario.laws import requested_speed as scenario_speed
from controllers.scenario.resolved import ResolvedScenario, resolve
from controllers.support.errors import InputError
from patrolnav_mj.mujoco.controller_setup import python_controller

PAPER_LAWS = ("paper", "paper-rule14")


class _CompareLaws(Sequence[str]):
    """:data:`PAPER_LAWS`, then every registered baseline (a live sequence)."""

    def _names(self) -> tuple[str, ...]:
        return (*PAPER_LAWS, *SCENARIO_LAWS.baselines())

    def __iter__(self) -> Iterator[str]:
        return iter(self._names())

    def __len__(self) -> int:
        return len(self._names())

    @overload
    def __getitem__(self, index: int) -> str: ...

    @overload
    def __getitem__(self, index: slice) -> Sequence[str]: ...

    def __getitem__(self, index: int | slice) -> str | Sequence[str]:
        return self._names()[index]


LAWS: Sequence[str] = _CompareLaws()
"""Every law name ``bench compare`` knows: the paper's two rules and the registry's baselines
(:data:`controllers.scenario.law_registry.LAWS`, a test's own law included)."""


def speed_cap(problem: ResolvedScenario) -> float:
    """The command cap every law gets (m/s): the MuJoCo chain's (75 % of ``r w_max``)."""
    return python_controller(problem).speed_cap


def requested_speed(problem: ResolvedScenario) -> float:
    """The speed (m/s) the paper's law patrols the path at, capped like every law."""
    return scenario_speed(problem, speed_cap(problem))


def baseline_law(problem: ResolvedScenario, name: str) -> VirtualLaw:
    """A registered baseline law for ``problem``, capped like every law."""
    return scenario_baseline_law(problem, name, speed_cap(problem))


def paper_problem(problem: ResolvedScenario, name: str) -> ResolvedScenario:
    """The scenario resolved for one of the paper's laws (``name`` in :data:`PAPER_LAWS`)."""
    rule = {"paper": "robust", "paper-rule14": "rule14"}.get(name)
    if rule is None:
        raise InputError(f"unknown law {name!r} (choose from {', '.join(LAWS)})")
    control = problem.scenario.control
    if control.rule == rule and control.law == PAPER_LAW:
        return problem
    control = dataclasses.replace(control, rule=rule, law=PAPER_LAW)
    resolved = resolve(dataclasses.replace(problem.scenario, control=control))
    if problem.path_samples is not None:
        resolved = resolved.with_path_samples(problem.path_samples)
    return resolved


def law_controller(problem: ResolvedScenario, law: VirtualLaw) -> LawController:
    """The shared differential-drive chain driven by ``law``."""
    paper = python_controller(problem)
    return LawController(law, paper.drive, paper.offset, paper.speed_cap)
