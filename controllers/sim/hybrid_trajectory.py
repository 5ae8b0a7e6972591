"""The records of a hybrid (Filippov) run: modes, events, segments, the trajectory, options.

What :func:`controllers.sim.filippov.simulate` returns and takes: the mode numbers
(branches ``+1``/``-1``, sliding ``0``, the robust rule's committed branches
``+2``/``-2``), an :class:`Event` where the mode changes, one :class:`Segment` per
mode with its dense output, the :class:`HybridTrajectory` of them, and the
integrator's :class:`IntegratorOptions` (tolerances, speed limit, work budget).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from scipy.integrate import OdeSolution

from controllers.support.errors import InputError

BRANCH_PLUS = 1
BRANCH_MINUS = -1
SLIDING = 0
COMMITTED_PLUS = 2
"""Robust rule: branch +1 held on the side ``phi > 0`` where rule (14) says -1."""
COMMITTED_MINUS = -2
"""Robust rule: branch -1 held on the side ``phi <= 0`` where rule (14) says +1."""


def branch_sign(mode: int) -> int:
    """The switching sign ``sigma`` of a branch or committed mode (+-1)."""
    return 1 if mode > 0 else -1


NON_FINITE_VALUES = (math.nan,) * 9 + (1.0, math.nan, math.nan)


class SimulationError(RuntimeError):
    """The simulation could not continue (Zeno switching, non-finite state, delta <= 0)."""


@dataclass(frozen=True)
class Event:
    """A mode change or an obstacle entry.

    ``kind``: ``"cross"`` (transversal crossing of ``phi = 0``), ``"slide_in"``,
    ``"slide_out"``, ``"commit"`` (robust rule: a committed branch entered instead of
    sliding into the barrier constraint), ``"release"`` (back to rule (14)), or
    ``"enter_obstacle"`` (with ``obstacle`` its index).
    """

    t: float
    kind: str
    position: tuple[float, float]
    obstacle: int | None = None


@dataclass
class Segment:
    """One mode interval with its dense output."""

    t0: float
    t1: float
    mode: int
    solution: OdeSolution
    steps: np.ndarray


class IvpResult(Protocol):
    """What :func:`simulate` reads of ``solve_ivp``'s result (scipy ships no types for it).

    ``status``: -1 failed, 0 reached the end of the interval, 1 a terminal event.
    """

    t: np.ndarray
    y: np.ndarray
    sol: OdeSolution
    t_events: list[np.ndarray]
    y_events: list[np.ndarray]
    status: int
    message: str


@dataclass
class HybridTrajectory:
    """A simulated run: mode segments, events and samples.

    Attributes:
      t: sample times ``(K,)``, paper time units (solver steps, a uniform grid of
        ``sample_dt`` and every event, merged and sorted).
      states: lift states ``(K, d)``.
      positions: the controlled point ``(K, 2)``.
      modes: ``(K,)``: +1, -1, 0 (sliding) or +-2 (committed, robust rule) in force right
        after each sample.
      velocities: the controlled point's velocity ``(K, 2)`` (the command ``u``; the
        feedback linearization makes it exact for the unicycle too).
      headings: ``(K,)`` rad (direction of motion for the point model).
    """

    segments: list[Segment]
    events: list[Event]
    t: np.ndarray = field(default_factory=lambda: np.empty(0))
    states: np.ndarray = field(default_factory=lambda: np.empty((0, 0)))
    positions: np.ndarray = field(default_factory=lambda: np.empty((0, 2)))
    modes: np.ndarray = field(default_factory=lambda: np.empty(0, dtype=int))
    velocities: np.ndarray = field(default_factory=lambda: np.empty((0, 2)))
    headings: np.ndarray = field(default_factory=lambda: np.empty(0))

    def count(self, kind: str) -> int:
        """Number of events of ``kind``."""
        return sum(1 for event in self.events if event.kind == kind)

    @property
    def sliding_time(self) -> float:
        """Total time spent sliding on ``phi = 0``."""
        return float(sum(s.t1 - s.t0 for s in self.segments if s.mode == SLIDING))

    def state_at(self, times: np.ndarray) -> np.ndarray:
        """Dense-output states at arbitrary times ``(M,)`` within the run -> ``(M, d)``."""
        times = np.asarray(times, float)
        dimension = self.segments[0].solution(self.segments[0].t0).shape[0]
        out = np.empty((len(times), dimension))
        starts = np.array([s.t0 for s in self.segments])
        index = np.clip(np.searchsorted(starts, times, side="right") - 1, 0, len(starts) - 1)
        for k in np.unique(index):
            mask = index == k
            segment = self.segments[k]
            out[mask] = segment.solution(np.clip(times[mask], segment.t0, segment.t1)).T
        return out


@dataclass(frozen=True)
class IntegratorOptions:
    """Accuracy and safety settings of :func:`simulate`.

    Attributes:
      rtol, atol: solve_ivp tolerances (relative; absolute in path units).
      speed_limit: ``v_max`` for the command (path units per time unit) or ``None``.
      sliding_gain: ``k`` of the drift correction while sliding (1 / time unit).
      sample_dt: spacing of the uniform output grid (time units).
      max_events: guard against Zeno behaviour.
      max_evaluations: the budget of one simulation, in right-hand-side evaluations: a
        run that needs more (a cusp, an obstacle a hair from the path: the steps
        collapse) stops with a :class:`SimulationError` saying so, which the command
        line reports as ``unstable`` (exit status 6), instead of running for minutes.
        It counts work, not seconds, so the verdict is the same on a loaded machine
        (an ordinary 20 s run takes 2 000 - 5 000 evaluations; the budget allows about
        100 s of a collapsing run on a quiet machine).
    """

    rtol: float = 1e-10
    atol: float = 1e-12
    speed_limit: float | None = None
    sliding_gain: float = 20.0
    sample_dt: float = 0.01
    max_events: int = 20000
    max_evaluations: int = 1_000_000

    def __post_init__(self) -> None:
        if not (0 < self.rtol < 1 and self.atol > 0):
            raise InputError(f"bad tolerances rtol={self.rtol}, atol={self.atol}")
        if self.speed_limit is not None and not (
            math.isfinite(self.speed_limit) and self.speed_limit > 0
        ):
            raise InputError(f"speed_limit must be > 0 (got {self.speed_limit})")
        if not self.sample_dt > 0:
            raise InputError(f"sample_dt must be > 0 (got {self.sample_dt})")
