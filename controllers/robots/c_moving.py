"""The compiled twin of :class:`~controllers.robots.moving_controller.MovingPatrolController`.

The same library as the static controller (:mod:`controllers.robots.c_controller`: one per
path) holds the moving obstacles' C: ``csrc/motions.c`` (each motion's centre, turn and
rates at a time, and from them the field's row, its rate row and the governor's row of
each obstacle: :class:`~controllers.geometry.motions.Motion` and
:class:`~controllers.geometry.moving_obstacles.MovingEllipse`) and ``csrc/moving_chain.c``
(the time terms of :func:`~controllers.fields.moving_field.time_terms`, the moving filter
of :func:`~controllers.fields.switching_law.filtered_moving`, the governor with each
obstacle's edge speed, and the control step). At each control step ``k`` (``t = k dt``)
the rows of time ``t`` replace the rows in the controller's own copy of its parameters,
then the chain runs on them: the arithmetic of the Python controller in the same order,
so the two agree bit for bit (``tests/test_moving_c_twin.py``).

The motion table (:func:`motion_table`) is ``(MT_HEAD + NMOTION n + NWAYPOINT m,)``
floats: the count, one :data:`~controllers.robots.c_layout.MOTION_RECORD` per obstacle
the field avoids, then the polylines' waypoints (:data:`~controllers.robots.c_layout.WAYPOINT`).
The numbers a motion keeps (``2 pi / P``, a polyline's leg lengths and perimeter, the
ellipse's axes and edge speed) are computed once here, in Python, as the Python motion
computes them. This module never imports mujoco.
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from controllers.fields.field_composition import FIELD_HEADER, OBSTACLE_DATA
from controllers.fields.moving_field import TIME_OUTPUTS
from controllers.fields.supervisory import FIELD_OUTPUTS
from controllers.geometry.motions import KINDS
from controllers.geometry.moving_obstacles import RATE_ROW, MovingEllipse
from controllers.robots.braking_governor import ELLIPSE_GEOMETRY
from controllers.robots.c_controller import NativeController
from controllers.robots.c_layout import (
    CHAIN_PARAMETERS,
    MOTION_HEADER,
    MOTION_RECORD,
    NPARAM_CHAIN,
    WAYPOINT,
)
from controllers.robots.moving_controller import MovingPatrolController

__all__ = ["MOTION_HEAD", "MotionRows", "MovingNativeController", "motion_table"]

MOTION_HEAD = len(MOTION_HEADER)
"""Entries of the motion table before the records (``MT_HEAD``): the count and whether the
rates are fed forward (1; 0: the rate rows are zero, ``MovingField(feed_forward=False)``)."""

_DOUBLE_P = ctypes.POINTER(ctypes.c_double)


def motion_table(
    motions: Sequence[MovingEllipse], weights: Sequence[float], *, feed_forward: bool = True
) -> np.ndarray:
    """The C's motion table of ``motions`` with their shield weights ``c_i`` (module docstring).

    ``feed_forward=False``: the rate rows are zero (the negative control of
    :class:`~controllers.fields.moving_field.MovingField`). Returns ``(2 +
    len(MOTION_RECORD) n + len(WAYPOINT) m,)`` floats (``m``: the polylines' waypoints,
    all together).
    """
    if len(weights) != len(motions):
        raise ValueError("one shield weight per moving obstacle")
    header = {"count": float(len(motions)), "feed_forward": 1.0 if feed_forward else 0.0}
    if tuple(header) != MOTION_HEADER:
        raise RuntimeError("the motion table's header is not MOTION_HEADER")
    records: list[float] = list(header.values())
    points: list[float] = []
    start = MOTION_HEAD + len(MOTION_RECORD) * len(motions)
    for moving, weight in zip(motions, weights, strict=True):
        motion = moving.motion
        (e00, e01), (_, e11) = moving.start.E
        a, b, angle = moving.start.semi_axes()
        waypoints = motion.waypoints if motion.kind == "polyline" else ()
        record = {
            "kind": KINDS.index(motion.kind),
            "ox": motion.origin[0],
            "oy": motion.origin[1],
            "vx": motion.velocity[0],
            "vy": motion.velocity[1],
            "cx": motion.center[0],
            "cy": motion.center[1],
            "radius": motion.radius,
            "frequency": motion.angular_frequency,
            "phase": motion.phase,
            "speed": motion.speed,
            "perimeter": motion.perimeter,
            "rate": motion.rate,
            "npoints": len(waypoints),
            "points": start + len(points),
            "e00": e00,
            "e01": e01,
            "e11": e11,
            "rho": moving.start.rho,
            "weight": weight,
            "a": a,
            "b": b,
            "angle": angle,
            "approach": moving.edge_speed(0.0),
        }
        if tuple(record) != MOTION_RECORD:  # the C reads them by these names, in this order
            raise RuntimeError("the motion record is not MOTION_RECORD")
        records += [float(value) for value in record.values()]
        for k, here in enumerate(waypoints):
            there = waypoints[(k + 1) % len(waypoints)]
            # Motion._leg's length, the same operation
            points += [here[0], here[1], math.hypot(there[0] - here[0], there[1] - here[1])]
    table = np.array(records + points, dtype=float)
    if len(table) != start + len(points) or len(points) % len(WAYPOINT):
        raise RuntimeError("the motion table does not have the C's layout")
    return table


class MotionRows:
    """The C's rows of a motion table at a time (for the tests and the mocap poses).

    Args:
      library: a loaded controller library (``NativeController.library``).
      table: :func:`motion_table`.
    """

    def __init__(self, library: ctypes.CDLL, table: np.ndarray) -> None:
        self.library = library
        self.table = np.ascontiguousarray(table, dtype=float)
        self.count = int(self.table[0])
        library.patrol_motion_rows.argtypes = [_DOUBLE_P, ctypes.c_double, _DOUBLE_P, _DOUBLE_P,
                                               _DOUBLE_P]  # fmt: skip
        library.patrol_motion_rows.restype = None
        library.patrol_motion_place.argtypes = [_DOUBLE_P, ctypes.c_long, ctypes.c_double,
                                                _DOUBLE_P]  # fmt: skip
        library.patrol_motion_place.restype = None

    def rows(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(field rows (n, 7), rate rows (n, 5), governor rows (n, 6))`` at ``t`` (s)."""
        n = max(self.count, 1)
        rows = np.zeros((n, len(OBSTACLE_DATA)))
        rates = np.zeros((n, len(RATE_ROW)))
        geometry = np.zeros((n, len(ELLIPSE_GEOMETRY)))
        table, *outputs = (a.ctypes.data_as(_DOUBLE_P) for a in (self.table, rows, rates, geometry))
        self.library.patrol_motion_rows(table, t, *outputs)
        return rows[: self.count], rates[: self.count], geometry[: self.count]

    def place(self, index: int, t: float) -> np.ndarray:
        """Obstacle ``index``'s mocap pose at ``t``: ``(x, y, cos(turn/2), sin(turn/2))``."""
        pose = np.zeros(4)
        self.library.patrol_motion_place(
            self.table.ctypes.data_as(_DOUBLE_P), index, t, pose.ctypes.data_as(_DOUBLE_P)
        )
        return pose


class MovingNativeController(NativeController):
    """The compiled :class:`MovingPatrolController` (module docstring).

    Attributes (besides :class:`NativeController`'s):
      time: the time (s) :meth:`wheel_command` and :meth:`field_values` are for (a rollout's
        control step uses ``k dt`` instead, from its own count).
      table: the motion table of the obstacles the field avoids.
    """

    def __init__(self, controller: MovingPatrolController, library_path: Path) -> None:
        super().__init__(controller, library_path)
        timed = controller.timed
        if timed is None:
            raise ValueError("a MovingNativeController needs the moving field")
        count = int(self.params[NPARAM_CHAIN + len(FIELD_HEADER) - 1])
        avoided = timed.motions if count else ()
        if len(avoided) != count:
            raise RuntimeError("the moving field avoids other obstacles than the data holds")
        self.params[CHAIN_PARAMETERS.index("SWITCHING")] = 1.0 if timed.has_switching else 0.0
        self.table = motion_table(
            avoided, controller.field.shield_weights, feed_forward=timed.feed_forward
        )
        self._rates = np.zeros(len(RATE_ROW) * max(count, 1))
        self._approach = np.array([m.edge_speed(0.0) for m in avoided] or [0.0])
        self.time = 0.0
        library = self.library
        library.moving_ctx_size.restype = ctypes.c_long
        size = int(library.moving_ctx_size())
        self._context = np.zeros(-(-size // 8))  # this rollout's own context (8-byte aligned)
        self.context_address = int(self._context.ctypes.data)
        step_address = ctypes.cast(library.moving_step, ctypes.c_void_p).value
        if step_address is None:
            raise RuntimeError(f"{library_path}: moving_step has no address")
        self.step_address = step_address
        library.moving_bind.argtypes = [ctypes.c_void_p, _DOUBLE_P, _DOUBLE_P, _DOUBLE_P,
                                        _DOUBLE_P, ctypes.c_double]  # fmt: skip
        library.moving_bind.restype = None
        library.patrol_moving_rows.argtypes = [_DOUBLE_P, ctypes.c_double, _DOUBLE_P, _DOUBLE_P]
        library.patrol_moving_rows.restype = None
        library.patrol_moving_command.argtypes = [_DOUBLE_P, _DOUBLE_P, _DOUBLE_P,
                                                  ctypes.c_double, ctypes.c_double,
                                                  ctypes.c_double, _DOUBLE_P, _DOUBLE_P,
                                                  _DOUBLE_P]  # fmt: skip
        library.patrol_moving_command.restype = None
        library.patrol_moving_field.argtypes = [_DOUBLE_P, _DOUBLE_P, ctypes.c_double,
                                                ctypes.c_double, _DOUBLE_P]  # fmt: skip
        library.patrol_moving_field.restype = None
        self._table_p = self.table.ctypes.data_as(_DOUBLE_P)
        self._rates_p = self._rates.ctypes.data_as(_DOUBLE_P)
        self._approach_p = self._approach.ctypes.data_as(_DOUBLE_P)

    @property
    def place_address(self) -> int:
        """Address of ``patrol_motion_place(table, i, t, pose)`` (the C step's mocap poses)."""
        address = ctypes.cast(self.library.patrol_motion_place, ctypes.c_void_p).value
        if address is None:
            raise RuntimeError("patrol_motion_place has no address")
        return address

    def _rows_at(self, t: float) -> None:
        self.library.patrol_moving_rows(self._table_p, t, self._params_p, self._rates_p)

    def wheel_command(
        self, x: float, y: float, theta: float, wheels: tuple[float, float] = (0.0, 0.0)
    ) -> tuple[float, float, float]:
        """``(w_left, w_right, sigma)`` at :attr:`time`, as the Python controller's."""
        self._wheels[0], self._wheels[1] = wheels
        self._rows_at(self.time)
        self.library.patrol_moving_command(
            self._params_p, self._rates_p, self._approach_p, x, y, theta,
            self._state_p, self._wheels_p, self._out_p,
        )  # fmt: skip
        left, right, sigma, braking = self._out
        self.braking = bool(braking)
        return float(left), float(right), float(sigma)

    def field_values(self, x: float, y: float) -> np.ndarray:
        """The field's outputs (``FIELD_OUTPUTS``, then ``TIME_OUTPUTS``) at :attr:`time`."""
        self._rows_at(self.time)
        out = np.zeros(len(FIELD_OUTPUTS) + len(TIME_OUTPUTS))
        self.library.patrol_moving_field(
            self._params_p, self._rates_p, x, y, out.ctypes.data_as(_DOUBLE_P)
        )
        return out

    def bind(
        self,
        site: np.ndarray,
        xmat: np.ndarray,
        ctrl: np.ndarray,
        left: int,
        right: int,
        log: np.ndarray,
        decimation: int,
        qvel: np.ndarray | None = None,
        wheel_dofs: tuple[int, int] = (0, 0),
        timestep: float = 0.0,
    ) -> None:
        """:meth:`NativeController.bind`; ``timestep``: the physics step (s), the motions' clock.

        Control step ``k`` is for ``t = k timestep`` (the step-by-step loop's ``k * dt``).
        """
        if not (math.isfinite(timestep) and timestep > 0):
            raise ValueError(f"a moving controller needs the physics time step (got {timestep})")
        super().bind(site, xmat, ctrl, left, right, log, decimation, qvel, wheel_dofs, timestep)
        self.library.moving_bind(
            self.context_address,
            self._table_p,
            self._params_p,
            self._rates_p,
            self._approach_p,
            timestep,
        )
