"""One robot's closed loop among the others: the time-varying barrier with live discs.

For robot ``j`` the field is the moving-obstacle field
(:class:`~controllers.fields.moving_field.MovingField`) on its static obstacles and one
disc per other robot ``k``:

    w_jk(x, t) = |x - P_k(t)|^2 - rho_jk^2,    dw_jk/dt = -grad w_jk . V_k,

with ``P_k`` and ``V_k`` (``k``'s controlled point and its velocity) what ``j`` knows of
``k`` at each control step (:meth:`FleetField.track`), not a prescribed motion. The
discs enter the robust rule's shield ``h`` (and ``dh/dt``), with the shield weight of any
``W_i`` (``c = rho^2 ((1 + buffer/rho)^2 - 1)``), so the kept set ``{h <= 1}`` keeps
``|P_j - P_k| >= rho_jk + buffer``; they stay out of the paper's ``beta`` (the header's
``barrier``: the static obstacles only), whose ``K = beta p^2 g`` moves a robot along
the level set of ``p`` round an obstacle: round a robot that patrols the same way it
carried the two side by side along the loop (measured, 20 robots on an ellipse). The spacing term
scales the patrol speed ``v`` of the speed law (the header's ``speed``) by the robot's
factor (:func:`controllers.fleet.phase.speed_factors`). The argument is in
``docs/safety.md``, "A fleet". Units: m, s.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from controllers.fields.field_composition import FIELD_HEADER
from controllers.fields.moving_field import MovingField
from controllers.fields.passing import patrol_side
from controllers.fields.supervisory import SupervisoryField
from controllers.geometry.motions import Motion
from controllers.geometry.moving_obstacles import MovingEllipse
from controllers.geometry.obstacles import Ellipse
from controllers.scenario.resolved import ResolvedScenario

SPEED = FIELD_HEADER.index("speed")
"""Where the speed law's ``v`` sits in the field's header."""

U_P = FIELD_HEADER.index("u_p")
"""Where ``u_p`` sits (the header scaled when the path has no speed law)."""

BARRIER = FIELD_HEADER.index("barrier")
"""Where the count of rows in ``beta`` sits: a fleet's robot's static obstacles."""


def path_side(problem: ResolvedScenario) -> float:
    """The sign that turns ``J' grad p`` into the patrol direction on ``problem``'s path.

    From the path's samples (the certified ones, or the curve's): ``g`` and ``grad p`` of
    the path program, and the sign of the patrol speed (``speed``, else ``u_p``).
    """
    if problem.curve is not None:
        samples = problem.curve.samples(64)
    elif problem.path_samples is not None:
        samples = problem.path_samples
    else:
        from controllers.scenario.path_checks import analyse_path

        samples = analyse_path(problem).samples
    values = np.asarray(problem.field.program.compiled(np.atleast_2d(samples)))
    sign = problem.field.speed if problem.field.speed is not None else problem.field.u_p
    return patrol_side(values[:, 2:4].tolist(), values[:, 9:11].tolist(), sign)


def disc(name: str, center: Sequence[float], radius: float) -> Ellipse:
    """The C-space disc ``|x - center| <= radius`` (an ellipse with ``E = I``)."""
    return Ellipse(
        name=name,
        center=(float(center[0]), float(center[1])),
        E=((1.0, 0.0), (0.0, 1.0)),
        rho=radius,
    )


def still(ellipse: Ellipse) -> MovingEllipse:
    """``ellipse`` that does not move."""
    return MovingEllipse(ellipse, Motion("linear", origin=ellipse.center))


class FleetField(MovingField):
    """Robot ``j``'s field among the other robots (module docstring).

    Args:
      problem: robot ``j``'s own resolved scenario (path, gains, static obstacles).
      others: the other robots' names, their start points ``(M, 2)`` and their discs'
        radii ``rho_jk`` ``(M,)``.
      feed_forward: ``False``: ``dh/dt = 0`` for the discs (the negative control).
    """

    def __init__(
        self,
        problem: ResolvedScenario,
        names: Sequence[str],
        starts: np.ndarray,
        radii: Sequence[float] | np.ndarray,
        *,
        feed_forward: bool = True,
    ) -> None:
        base = problem.field
        discs = tuple(disc(n, c, r) for n, c, r in zip(names, starts, radii, strict=True))
        field = SupervisoryField(
            base.synthesis,
            (*base.obstacles, *discs),
            u_p=base.u_p,
            speed=base.speed,
            delta=base.delta,
            avoidance=base.avoidance,
            rule=base.rule,
            safety_buffer=problem.scenario.control.safety_buffer,
            safety_rate=problem.scenario.control.safety_rate,
        )
        motions = problem.motions if problem.moving else tuple(still(o) for o in base.obstacles)
        super().__init__(field, (*motions, *(still(d) for d in discs)), feed_forward=feed_forward)
        self.has_switching = bool(field.shield_weights)
        self.statics = len(base.obstacles)
        self.radii = np.asarray(radii, float)
        header = list(self._header)
        header[BARRIER] = float(self.statics if self._avoided else 0)  # the discs: h only
        self._header = tuple(header)
        self._base_header = self._header
        self._scaled = SPEED if base.speed is not None else U_P
        self.side = path_side(problem)
        """``+1``/``-1``: the patrol direction is ``side J' grad p`` (:func:`patrol_direction`)."""
        self.track(np.asarray(starts, float), np.zeros((len(discs), 2)))

    @property
    def pace(self) -> float:
        """The patrol speed (m/s) of the last :meth:`track`: ``|v|`` (scaled), else ``|u_p|``."""
        return abs(self._header[self._scaled])

    @property
    def barrier_rows(self) -> float:
        """The rows in ``beta`` (the header's ``barrier``): the static obstacles avoided."""
        return self._base_header[BARRIER]

    @property
    def scaled_entry(self) -> int:
        """The header entry the spacing term scales (``speed`` of the speed law, else ``u_p``)."""
        return self._scaled

    def track(
        self, centers: np.ndarray, velocities: np.ndarray, factor: float = 1.0, t: float = 0.0
    ) -> None:
        """The other robots' points ``(M, 2)`` and velocities ``(M, 2)`` (m, m/s) at ``t``.

        ``factor``: the spacing term's patrol-speed factor of this robot.
        """
        header = list(self._base_header)
        header[self._scaled] = header[self._scaled] * factor
        self._header = tuple(header)
        if not self._avoided:
            self._cached = ((), ())
            return
        statics = self.statics
        weights = self.shield_weights
        rows = [(*m.row(t), c) for m, c in zip(self._avoided[:statics], weights, strict=False)]
        rates = [
            m.rate_row(t) if self.feed_forward else (0.0,) * 5 for m in self._avoided[:statics]
        ]
        for k, ((cx, cy), (vx, vy)) in enumerate(zip(centers, velocities, strict=True)):
            rho = self.radii[k]
            rows.append((float(cx), float(cy), 1.0, 0.0, 1.0, rho * rho, weights[statics + k]))
            rates.append((float(vx), float(vy), 0.0, 0.0, 0.0) if self.feed_forward else (0.0,) * 5)
        self._cached = (tuple(rows), tuple(rates))

    def rows(self, t: float) -> tuple[tuple[tuple[float, ...], ...], tuple[tuple[float, ...], ...]]:
        """The rows of the last :meth:`track` (the discs are where ``j`` last saw them)."""
        return self._cached
