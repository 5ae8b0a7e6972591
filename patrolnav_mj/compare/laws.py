"""The laws ``bench compare`` runs, built for one resolved scenario.

* ``paper``: the paper's law with the robust rule (the default of this package);
* ``paper-rule14``: the paper's law with rule (14) alone (``rule = "paper"``);
* ``gvf``: the guiding vector field alone (no obstacle handling: a control);
* ``gvf-cbf``: the guiding vector field behind the exact CBF filter, keeping the
  robust rule's safety buffer from every ``W_i``;
* ``potential``: the artificial potential field.

Every baseline patrols in the paper's direction (the tangent ``g`` of Algorithm 1)
at the speed the paper's law patrols the same path, so the comparison asks the
same of every law; every law is capped at the same speed as the MuJoCo chain.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from controllers.fields.baseline_laws import (
    GuidingVectorField,
    PotentialField,
    VirtualLaw,
    buffer_levels,
)
from controllers.fields.switching_law import Out
from controllers.robots.law_controller import LawController
from controllers.scenario.resolved import ResolvedScenario, resolve
from controllers.support.errors import InputError
from patrolnav_mj.mujoco.controller_setup import python_controller
from patrolnav_mj.scenarios.validation import path_samples

PAPER_LAWS = ("paper", "paper-rule14")
BASELINE_LAWS = ("gvf", "gvf-cbf", "potential")
LAWS = (*PAPER_LAWS, *BASELINE_LAWS)
"""Every law name ``bench compare`` knows."""


def speed_cap(problem: ResolvedScenario) -> float:
    """The command cap every law gets (m/s): the MuJoCo chain's (75 % of ``r w_max``)."""
    return python_controller(problem).speed_cap


def requested_speed(problem: ResolvedScenario) -> float:
    """The speed (m/s) the paper's law patrols the path at: median ``|u_p g|`` on it, capped."""
    samples = path_samples(problem)
    values = problem.field.batch(samples)
    speeds = np.hypot(values[:, Out.F0X], values[:, Out.F0Y])  # K = sigma beta p^2 g = 0 on V
    return float(min(np.median(speeds), speed_cap(problem)))


def patrol_direction(problem: ResolvedScenario) -> int:
    """``+1`` when ``(dp/dy, -dp/dx)`` points along the paper's ``g``, else ``-1``."""
    samples = path_samples(problem)
    gradient = problem.geometry.gradient(samples)
    tangent = problem.geometry.tangent(samples)
    rotated = np.stack([gradient[:, 1], -gradient[:, 0]], axis=1)
    return 1 if float(np.nanmean(np.sum(rotated * tangent, axis=1))) >= 0 else -1


def baseline_law(problem: ResolvedScenario, name: str) -> VirtualLaw:
    """A baseline law for ``problem`` (``name`` in :data:`BASELINE_LAWS`)."""
    common = {
        "p": problem.polynomials[0],
        "variables": problem.variables,
        "obstacles": problem.obstacles,
        "speed": requested_speed(problem),
        "direction": patrol_direction(problem),
    }
    if name == "gvf":
        return GuidingVectorField(**common, alpha=None, name="gvf")
    if name == "gvf-cbf":
        levels = buffer_levels(problem.obstacles, problem.scenario.control.safety_buffer)
        return GuidingVectorField(**common, levels=levels, name="gvf-cbf")
    if name == "potential":
        return PotentialField(**common)
    raise InputError(f"unknown law {name!r} (choose from {', '.join(LAWS)})")


def paper_problem(problem: ResolvedScenario, name: str) -> ResolvedScenario:
    """The scenario resolved for one of the paper's laws (``name`` in :data:`PAPER_LAWS`)."""
    rule = {"paper": "robust", "paper-rule14": "paper"}.get(name)
    if rule is None:
        raise InputError(f"unknown law {name!r} (choose from {', '.join(LAWS)})")
    if problem.scenario.control.rule == rule:
        return problem
    control = dataclasses.replace(problem.scenario.control, rule=rule)
    resolved = resolve(dataclasses.replace(problem.scenario, control=control))
    if problem.path_samples is not None:
        resolved = resolved.with_path_samples(problem.path_samples)
    return resolved


def law_controller(problem: ResolvedScenario, law: VirtualLaw) -> LawController:
    """The shared differential-drive chain driven by ``law``."""
    paper = python_controller(problem)
    return LawController(law, paper.drive, paper.offset, paper.speed_cap)
