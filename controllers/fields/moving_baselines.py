"""The gvf-cbf baseline with time-varying barriers: the CBF's ``dh/dt`` term.

Among moving obstacles (:mod:`controllers.geometry.moving_obstacles`) the barrier of
obstacle ``i`` is ``h_i(x, t) = w_i(x, t) - c_i`` and the control barrier condition of
the single integrator becomes

    grad_x h_i . u + dh_i/dt >= -alpha h_i      (dh_i/dt = dw_i/dt at fixed x),

so each row of the exact QP (:func:`controllers.fields.cbf.barrier_filter`) is
``(grad w_i, -alpha (w_i - c_i) - dw_i/dt)``. :class:`MovingGuidingVectorField` is
:class:`~controllers.fields.baseline_laws.GuidingVectorField` with these rows at
``time`` (the rollout sets it before each command, as for the paper's controller).
``time_term = False`` drops ``dw_i/dt`` (the negative control). It has no C twin: on a
moving scene it runs in Python, in the step-by-step loop (the paper's law takes the C
loop, :mod:`patrolnav_mj.mujoco.rollout`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from controllers.fields.baseline_laws import GuidingVectorField
from controllers.fields.cbf import barrier_filter
from controllers.geometry.moving_obstacles import MovingEllipse


@dataclass
class MovingGuidingVectorField(GuidingVectorField):
    """gvf-cbf among moving obstacles (module docstring).

    Args (besides ``GuidingVectorField``'s; its ``obstacles`` are those at ``t = 0``):
      motions: one moving ellipse per obstacle.
      time: the time (s) of the next command.
      time_term: include ``dw_i/dt`` (``False``: the negative control).
    """

    motions: Sequence[MovingEllipse] = ()
    time: float = 0.0
    time_term: bool = True
    _scratch: np.ndarray = field(default_factory=lambda: np.zeros(2), init=False, repr=False)

    def command(self, x: float, y: float) -> tuple[float, float]:
        """The filtered command at ``time`` (m/s)."""
        ux, uy = self.reference(x, y)
        if self.alpha is None or not self.motions:
            return ux, uy
        point = self._scratch
        point[0], point[1] = x, y
        levels = self.levels or (0.0,) * len(self.motions)
        rows = []
        for moving, level in zip(self.motions, levels, strict=True):
            w = float(moving.w(point, self.time))
            wx, wy = (float(v) for v in moving.gradient(point, self.time))
            rate = float(moving.time_derivative(point, self.time)) if self.time_term else 0.0
            rows.append((wx, wy, -self.alpha * (w - level) - rate))
        fx, fy, feasible = barrier_filter(ux, uy, rows)
        if not feasible:
            self.infeasible_steps += 1
        return fx, fy
