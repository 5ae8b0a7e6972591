"""The baseline feedback laws of a resolved scenario (``[control] law``, ``bench compare``).

Each is registered in :data:`controllers.scenario.law_registry.LAWS` (its builder
below); :func:`baseline_law` builds any registered baseline, a test's own included.

A baseline patrols in the paper's direction (the tangent ``g`` of Algorithm 1) at the
speed the paper's law patrols the same path (``[control] speed`` when set, else the
median of ``|u_p g|`` on the path), so a comparison asks the same of every law; the
CBF keeps the robust rule's safety buffer (``docs/baselines.md``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypedDict

import numpy as np
import sympy as sp

from controllers.fields.baseline_laws import (
    GuidingVectorField,
    PotentialField,
    VirtualLaw,
    buffer_levels,
)
from controllers.fields.moving_baselines import MovingGuidingVectorField
from controllers.fields.switching_law import Out
from controllers.geometry.obstacles import Ellipse
from controllers.scenario.law_registry import LAWS, PAPER_LAW, LawSetting
from controllers.scenario.resolved import ResolvedScenario
from controllers.support.errors import InputError


def path_points(problem: ResolvedScenario, count: int = 256) -> np.ndarray:
    """Points on the path ``(M, 2)``: the certified samples, or Newton feet of a ring."""
    if problem.path_samples is not None and len(problem.path_samples):
        return problem.path_samples
    x0, y0 = problem.start_point
    angles = np.linspace(0.0, 2.0 * np.pi, count, endpoint=False)
    radius = max(1.0, float(np.hypot(x0, y0)))
    ring = np.stack([radius * np.cos(angles), radius * np.sin(angles)], axis=1)
    feet = problem.geometry.project(ring)
    return feet[np.all(np.isfinite(feet), axis=1)]


def requested_speed(problem: ResolvedScenario, cap: float | None = None) -> float:
    """The patrol speed (m/s) the paper's law runs the path at (``K = 0`` on the path)."""
    control = problem.scenario.control
    if control.speed is not None:
        speed = abs(float(control.speed))
    else:
        values = problem.field.batch(path_points(problem))
        speed = float(np.median(np.hypot(values[:, Out.F0X], values[:, Out.F0Y])))
    return speed if cap is None else min(speed, cap)


def patrol_direction(problem: ResolvedScenario) -> int:
    """``+1`` when ``(dp/dy, -dp/dx)`` points along the paper's ``g``, else ``-1``."""
    samples = path_points(problem)
    gradient = problem.geometry.gradient(samples)
    tangent = problem.geometry.tangent(samples)
    rotated = np.stack([gradient[:, 1], -gradient[:, 0]], axis=1)
    return 1 if float(np.nanmean(np.sum(rotated * tangent, axis=1))) >= 0 else -1


def baseline_law(problem: ResolvedScenario, name: str, cap: float | None = None) -> VirtualLaw:
    """The registered baseline ``name`` for ``problem``; speed capped at ``cap``."""
    entry = LAWS.entry(name)
    if entry.builder is None:
        raise InputError(f"law {PAPER_LAW!r} is the paper's own chain, not a baseline")
    setting = LawSetting(
        problem=problem,
        speed=requested_speed(problem, cap),
        direction=patrol_direction(problem),
        cap=cap,
    )
    return entry.builder(setting)


class _Common(TypedDict):
    p: sp.Expr
    variables: Sequence[sp.Symbol]
    obstacles: Sequence[Ellipse]
    speed: float
    direction: int


def _common(setting: LawSetting) -> _Common:
    """What every baseline reads, the obstacles only where the scene avoids them.

    ``[control] avoidance = false`` or ``--no-avoidance``: none, as for the paper's law.
    """
    problem = setting.problem
    return _Common(
        p=problem.polynomials[0],
        variables=problem.variables,
        obstacles=problem.obstacles if problem.field.avoidance else (),
        speed=setting.speed,
        direction=setting.direction,
    )


@LAWS.add("gvf", description="the guiding vector field alone (no obstacle handling)")
def _gvf(setting: LawSetting) -> VirtualLaw:
    return GuidingVectorField(**_common(setting), alpha=None, name="gvf")


@LAWS.add("gvf-cbf", description="the guiding vector field behind the exact CBF filter")
def _gvf_cbf(setting: LawSetting) -> VirtualLaw:
    problem = setting.problem
    common = _common(setting)
    levels = buffer_levels(common["obstacles"], problem.scenario.control.safety_buffer)
    if problem.moving and common["obstacles"]:  # the time-varying barriers, with dh/dt
        return MovingGuidingVectorField(
            **common, levels=levels, name="gvf-cbf", motions=problem.motions
        )
    return GuidingVectorField(**common, levels=levels, name="gvf-cbf")


@LAWS.add("potential", description="an artificial potential field")
def _potential(setting: LawSetting) -> VirtualLaw:
    return PotentialField(**_common(setting))


BASELINE_LAWS = LAWS.baselines()
"""The built-in baselines (the registry's :meth:`~LawRegistry.baselines` sees later ones too)."""
