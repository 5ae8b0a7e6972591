"""The runs a figure draws, and what ``V = p^2 / 100`` does along them.

:class:`Run` (a trajectory of the controlled point, from a kinematic or a MuJoCo
run: :func:`kinematic_run`, :func:`mujoco_run`), its :class:`Curves` (``beta`` and
``V``), and the verdict on ``V``'s monotonicity to the integrator's precision on
``p`` (:func:`monotone_check`, :class:`MonotoneCheck`) or, for the robot, in words
(:func:`robot_sentence`). Drawn by :mod:`patrolnav_mj.figures.plots`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from controllers.fields.switching_law import Out
from controllers.scenario.resolved import ResolvedScenario
from controllers.sim.filippov import IntegratorOptions

LYAPUNOV_SCALE = 100.0
"""Fig. 6 plots ``V = p^2 / 100``."""

GLOBAL_ERROR_FACTOR = 10.0
"""The integrator's global error on the state, in units of its local tolerance
``rtol |x| + atol``: an adaptive method's error accumulates over the steps."""


@dataclass(frozen=True)
class Run:
    """One trajectory to draw: times ``(K,)`` (s) and the controlled point ``(K, 2)`` (m).

    Attributes:
      label: its name in the legends.
      t: times (s; the kinematic model's time units read as seconds).
      positions: the controlled point.
      modes: the kinematic modes ``(K,)`` (``SLIDING`` marks the sliding arcs) or ``None``.
      reached_at: when the path was reached (s), or ``None``.
    """

    label: str
    t: np.ndarray
    positions: np.ndarray
    modes: np.ndarray | None = None
    reached_at: float | None = None


@dataclass(frozen=True)
class MonotoneCheck:
    """Whether ``V`` decreases along a run, up to the integrator's precision on ``p``.

    Attributes:
      monotone: no step increases ``V`` by more than the precision allows.
      precision_p: the precision ``delta_p`` on ``p`` at each sample ``(K,)``.
      floor: ``V`` below this is the integrator's precision, not dynamics (the figures
        clip there): ``(delta_p on the path)^2 / 100``.
      worst_excess: the largest increase beyond the allowance (``<= 0`` when monotone).
      first_violation_s: the time of the first such increase, or ``None``.
    """

    monotone: bool
    precision_p: np.ndarray
    floor: float
    worst_excess: float
    first_violation_s: float | None

    def sentence(self) -> str:
        """The verdict in words, with the tolerance it used."""
        on_path = float(np.sqrt(self.floor * LYAPUNOV_SCALE))
        if self.monotone:
            return (
                f"V decreases monotonically (within the integrator's precision on p, "
                f"{on_path:.1g} on the path)"
            )
        return (
            f"V is NOT monotone: it rises by {self.worst_excess:.2g} beyond the integrator's "
            f"precision at t = {self.first_violation_s:.4g} s"
        )


def robot_sentence(curve: Curves) -> str:
    """What ``V`` does along a MuJoCo run, in words (the robot's own verdict).

    A sampled robot is not held to the integrator's precision: the sentence says
    whether ``V`` ever rises from one logged step to the next, by how much at most and
    when, beside where it starts and ends.
    """
    rises = np.diff(curve.V)
    start, end = float(curve.V[0]), float(curve.V[-1])
    if len(rises) == 0 or float(rises.max()) <= 0:
        return f"{curve.run.label}: V decreases monotonically ({start:.3g} to {end:.3g})"
    worst = int(np.argmax(rises))
    return (
        f"{curve.run.label}: V falls from {start:.3g} to {end:.3g}, not monotonically: "
        f"it rises by up to {float(rises[worst]):.2g} (t = {float(curve.t[worst + 1]):.3g} s)"
    )


def lyapunov(p: np.ndarray) -> np.ndarray:
    """``V = p^2 / 100`` (Fig. 6) of ``p`` values ``(K,)``."""
    return np.asarray(p, dtype=float) ** 2 / LYAPUNOV_SCALE


def monotone_check(
    t: np.ndarray,
    positions: np.ndarray,
    p: np.ndarray,
    grad_p: np.ndarray,
    *,
    rtol: float = IntegratorOptions.rtol,
    atol: float = IntegratorOptions.atol,
) -> MonotoneCheck:
    """Judge whether ``V = p^2/100`` decreases along a run, to the integrator's precision.

    The integrator keeps each state to about ``rtol |x| + atol`` per step and
    ``GLOBAL_ERROR_FACTOR`` times that over the run; through ``|grad p|`` that is a
    precision ``delta_p = |grad p| * GLOBAL_ERROR_FACTOR * (rtol |x| + atol)`` on ``p``.
    A step from ``k`` to ``k + 1`` is an increase of ``V`` only if it exceeds what
    errors of ``delta_p`` at both ends can produce:
    ``((|p_k| + dp_k)^2 - p_k^2 + (|p_k1| + dp_k1)^2 - p_k1^2) / 100``.

    Args:
      t: sample times ``(K,)`` (s).
      positions: the states ``(K, 2)`` (m).
      p: ``p`` at the samples ``(K,)``.
      grad_p: ``dp/dx`` at the samples ``(K, 2)``.
      rtol: the integrator's relative tolerance.
      atol: its absolute tolerance (m).
    """
    p = np.asarray(p, dtype=float)
    size = np.linalg.norm(positions, axis=1)
    precision = np.linalg.norm(grad_p, axis=1) * GLOBAL_ERROR_FACTOR * (rtol * size + atol)
    value = lyapunov(p)
    slack = ((np.abs(p) + precision) ** 2 - p**2) / LYAPUNOV_SCALE
    allowance = slack[:-1] + slack[1:]
    excess = np.diff(value) - allowance
    bad = np.flatnonzero(excess > 0)
    on_path = float(np.median(precision[-max(1, len(precision) // 10) :]))
    return MonotoneCheck(
        monotone=len(bad) == 0,
        precision_p=precision,
        floor=max(on_path**2 / LYAPUNOV_SCALE, 1e-300),
        worst_excess=float(excess.max()) if len(excess) else 0.0,
        first_violation_s=float(t[bad[0] + 1]) if len(bad) else None,
    )


def check_run(problem: ResolvedScenario, run: Run) -> MonotoneCheck:
    """:func:`monotone_check` of a run of ``problem`` with the default integrator tolerances."""
    values = problem.field.batch(run.positions)
    grad = np.column_stack([values[:, Out.DP_X], values[:, Out.DP_Y]])
    return monotone_check(run.t, run.positions, values[:, Out.P], grad)


@dataclass(frozen=True)
class Curves:
    """``beta`` and ``V`` along one run, ready to plot (times ``t > 0`` only)."""

    run: Run
    t: np.ndarray
    beta: np.ndarray
    V: np.ndarray


def curves(problem: ResolvedScenario, run: Run) -> Curves:
    """``beta`` (``sum 1/w_i``; 0 without obstacles) and ``V`` of a run, for ``t > 0``."""
    values = problem.field.batch(run.positions)
    keep = run.t > 0
    beta = values[:, Out.BETA]
    if problem.moving:  # beta(x(t), t): the obstacles where they were at each time
        from patrolnav_mj.figures.moving_traces import moving_beta

        beta = moving_beta(problem, run.t, run.positions)
    return Curves(run, run.t[keep], beta[keep], lyapunov(values[keep, Out.P]))


def kinematic_run(result: Any) -> Run:
    """The :class:`Run` of a :class:`~controllers.sim.kinematic.KinematicRun`."""
    trajectory = result.trajectory
    metrics = result.metrics
    return Run(
        "kinematic closed loop (17)",
        trajectory.t,
        trajectory.positions,
        trajectory.modes,
        metrics.time_to_path_s if metrics.reached_path else None,
    )


def mujoco_run(result: Any) -> Run:
    """The :class:`Run` of a MuJoCo ``RolloutResult`` (the robot's controlled point)."""
    metrics = result.metrics
    return Run(
        "MuJoCo robot (controlled point)",
        result.t,
        result.positions,
        None,
        metrics.time_to_path_s if metrics.reached_path else None,
    )
