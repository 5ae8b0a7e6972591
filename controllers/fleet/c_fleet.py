"""The compiled twin of :class:`~controllers.fleet.controller.FleetController`.

It runs ``csrc/fleet_chain.c``.

:class:`NativeFleet` holds, per robot, the compiled moving controller of its
:class:`~controllers.fleet.controller.FleetPatrolController`
(:class:`~controllers.robots.c_moving.MovingNativeController`: its own copy of the
parameters, rates and branch state; its path's library) with the governor's approach speeds
of the fleet (0 for the static obstacles, each other robot's command cap), and one fleet
context (``fleet_bind``) in the first robot's library whose ``fleet_step`` runs the whole
fleet's control step (module docstring of ``csrc/fleet_chain.c``): bound to arrays that
hold each robot's controlled point, base orientation and velocities (MuJoCo's ``MjData``
rows in a rollout, or plain arrays in the tests), it writes each robot's wheel commands into
its ``ctrl`` and logs the control steps. This module never imports mujoco.
"""

from __future__ import annotations

import ctypes
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from controllers.fields.field_composition import FIELD_HEADER
from controllers.fleet.controller import FleetController
from controllers.fleet.field import FleetField
from controllers.robots.c_controller import native_controller
from controllers.robots.c_layout import CHAIN_PARAMETERS, LOG_COLUMNS, NPARAM_CHAIN
from controllers.robots.c_moving import MovingNativeController

_P = ctypes.c_void_p
_LONG = ctypes.c_long


@dataclass(frozen=True)
class MemberArrays:
    """Where one robot's step reads and writes (float64, C order; kept alive by the fleet).

    Attributes:
      site: ``(3,)`` its controlled point's position.
      xmat: ``(9,)`` its base's orientation (row-major).
      qvel: the velocities its wheel dofs index.
      ctrl: the controls its actuators index.
      left, right: its actuators (``ctrl`` indices); left_dof, right_dof: its wheel dofs.
    """

    site: np.ndarray
    xmat: np.ndarray
    qvel: np.ndarray
    ctrl: np.ndarray
    left: int
    right: int
    left_dof: int
    right_dof: int


class NativeFleet:
    """The compiled fleet step (module docstring).

    Args:
      commander: the Python fleet (its controllers give the compiled ones' parameters).
      decimation: physics steps per control step (``fleet_step`` runs the controllers at
        every ``decimation``-th call).
      capacity: control steps the log holds.

    Raises:
      RuntimeError: no C compiler (the caller falls back to Python).
    """

    def __init__(self, commander: FleetController, decimation: int, capacity: int) -> None:
        fleet = commander.fleet
        self.commander = commander
        self.members: list[MovingNativeController] = []
        for j, controller in enumerate(commander.controllers):
            compiled = native_controller(controller)
            if not isinstance(compiled, MovingNativeController):
                raise RuntimeError("the fleet's step needs the compiled controllers")
            governor = controller.governor
            if governor is not None:
                compiled._approach[:] = np.asarray(governor.approach, float)
            self.members.append(compiled)
            del j
        self.library = self.members[0].library
        library = self.library
        library.fleet_ctx_size.restype = _LONG
        self._context = np.zeros(-(-int(library.fleet_ctx_size()) // 8))
        self.context_address = int(self._context.ctypes.data)
        step = ctypes.cast(library.fleet_step, _P).value
        if step is None:
            raise RuntimeError("fleet_step has no address")
        self.step_address: int = step
        self.decimation = int(decimation)
        n = fleet.size
        self.log = np.zeros((capacity, n, len(LOG_COLUMNS)))
        """Per control step and robot: :data:`~controllers.robots.c_layout.LOG_COLUMNS`."""
        self.factors = np.ones((capacity, n))
        """Per control step and robot: the spacing term's factor."""
        library.fleet_bind.argtypes = [_P, _LONG, _LONG, ctypes.c_double, _P, _P, _LONG]
        library.fleet_bind.restype = None
        library.fleet_bind(
            self.context_address,
            n,
            self.decimation,
            commander.period,
            int(self.log.ctypes.data),
            int(self.factors.ctypes.data),
            capacity,
        )
        library.fleet_steps.argtypes = [_P]
        library.fleet_steps.restype = _LONG
        self._keep: list[object] = []
        loop = fleet.loop
        if loop is not None:
            points = np.ascontiguousarray(loop.points, dtype=float)
            arc = np.ascontiguousarray(loop.arc, dtype=float)
            self._keep += [points, arc]
            control = fleet.scenario.control
            settings = fleet.scenario.fleet
            centre = loop.curve.center if loop.curve is not None else (0.0, 0.0)
            library.fleet_bind_loop.argtypes = [_P, _P, _P, _LONG, ctypes.c_double, _LONG,
                                                _LONG, *(ctypes.c_double,) * 5]  # fmt: skip
            library.fleet_bind_loop.restype = None
            library.fleet_bind_loop(
                self.context_address,
                int(points.ctypes.data),
                int(arc.ctypes.data),
                len(points),
                loop.length,
                1 if loop.curve is not None else 0,
                1 if loop.reversed else 0,
                float(centre[0]),
                float(centre[1]),
                settings.spacing_gain,
                settings.speed_share,
                float(control.speed if control.speed is not None else 1.0),
            )

    def bind(self, arrays: Sequence[MemberArrays]) -> None:
        """Point each robot's step at its arrays (the branch states start afresh)."""
        commander = self.commander
        for j, (compiled, where) in enumerate(zip(self.members, arrays, strict=True)):
            for array in (where.site, where.xmat, where.qvel, where.ctrl):
                if array.dtype != np.float64 or not array.flags.c_contiguous:
                    raise ValueError("the fleet step needs C-contiguous float64 arrays")
            compiled.reset()
            field = commander.fields[j]
            assert isinstance(field, FleetField)
            compiled.params[CHAIN_PARAMETERS.index("PASS_SIDE")] = field.side
            barrier = NPARAM_CHAIN + FIELD_HEADER.index("barrier")
            compiled.params[barrier] = field.barrier_rows
            library = compiled.library
            command = ctypes.cast(library.fleet_command, _P).value
            if command is None:
                raise RuntimeError("fleet_command has no address")
            self._keep += [where]
            bind = self.library.fleet_bind_member
            others = [k for k in range(commander.fleet.size) if k != j]
            radii = np.ascontiguousarray(commander.fleet.radii()[j, others], dtype=float)
            self._keep += [radii]
            bind.argtypes = [_P, _LONG, _P, _P, _P, _P, _P, _P, _P, _P, _P, *(_LONG,) * 7, _P]
            bind.restype = None
            bind(
                self.context_address,
                j,
                command,
                int(compiled.params.ctypes.data),
                int(compiled._rates.ctypes.data),
                int(compiled._approach.ctypes.data),
                int(compiled._state.ctypes.data),
                int(where.site.ctypes.data),
                int(where.xmat.ctypes.data),
                int(where.qvel.ctypes.data),
                int(where.ctrl.ctypes.data),
                where.left,
                where.right,
                where.left_dof,
                where.right_dof,
                field.statics,
                field.scaled_entry,
                1 if commander.fleet.members[j].shared else 0,
                int(radii.ctypes.data),
            )

    @property
    def steps(self) -> int:
        """Control steps run so far."""
        return int(self.library.fleet_steps(self.context_address))

    def step(self) -> None:
        """One call of ``fleet_step`` (a physics step's control callback; for the tests)."""
        function = self.library.fleet_step
        function.argtypes = [_P]
        function.restype = None
        function(self.context_address)

    @property
    def rollout_state(self) -> tuple[np.ndarray, ...]:
        """The arrays a chunk's snapshot must restore (contexts, parameters, states)."""
        arrays: list[np.ndarray] = [self._context]
        for compiled in self.members:
            arrays += [compiled.params, compiled._rates, compiled._state]
        return tuple(arrays)
