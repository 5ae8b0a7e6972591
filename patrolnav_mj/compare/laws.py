"""The laws ``bench compare`` runs, built for one resolved scenario.

* ``paper``: the paper's law with the robust rule (the default of this package);
* ``paper-rule14``: the paper's law with rule (14) alone (``rule = "paper"``);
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

from controllers.fields.baseline_laws import VirtualLaw
from controllers.robots.law_controller import LawController
from controllers.scenario.laws import BASELINE_LAWS
from controllers.scenario.laws import baseline_law as scenario_baseline_law
from controllers.scenario.laws import requested_speed as scenario_speed
from controllers.scenario.resolved import ResolvedScenario, resolve
from controllers.support.errors import InputError
from patrolnav_mj.mujoco.controller_setup import python_controller

PAPER_LAWS = ("paper", "paper-rule14")
LAWS = (*PAPER_LAWS, *BASELINE_LAWS)
"""Every law name ``bench compare`` knows."""


def speed_cap(problem: ResolvedScenario) -> float:
    """The command cap every law gets (m/s): the MuJoCo chain's (75 % of ``r w_max``)."""
    return python_controller(problem).speed_cap


def requested_speed(problem: ResolvedScenario) -> float:
    """The speed (m/s) the paper's law patrols the path at, capped like every law."""
    return scenario_speed(problem, speed_cap(problem))


def baseline_law(problem: ResolvedScenario, name: str) -> VirtualLaw:
    """A baseline law for ``problem`` (``name`` in :data:`BASELINE_LAWS`)."""
    return scenario_baseline_law(problem, name, speed_cap(problem))


def paper_problem(problem: ResolvedScenario, name: str) -> ResolvedScenario:
    """The scenario resolved for one of the paper's laws (``name`` in :data:`PAPER_LAWS`)."""
    rule = {"paper": "robust", "paper-rule14": "paper"}.get(name)
    if rule is None:
        raise InputError(f"unknown law {name!r} (choose from {', '.join(LAWS)})")
    control = problem.scenario.control
    if control.rule == rule and control.law == "paper":
        return problem
    control = dataclasses.replace(control, rule=rule, law="paper")
    resolved = resolve(dataclasses.replace(problem.scenario, control=control))
    if problem.path_samples is not None:
        resolved = resolved.with_path_samples(problem.path_samples)
    return resolved


def law_controller(problem: ResolvedScenario, law: VirtualLaw) -> LawController:
    """The shared differential-drive chain driven by ``law``."""
    paper = python_controller(problem)
    return LawController(law, paper.drive, paper.offset, paper.speed_cap)
