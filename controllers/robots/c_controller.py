"""The paper's controller compiled to native code (C, through the system compiler) for speed.

The closed-loop field (17) is :mod:`controllers.robots.c_field`'s: the path program
printed from its exact sympy expressions (common sub-expression elimination, sympy's
C99 printer) and the composition with the scenario's data (obstacles, gains, the
speed law), which the controller's parameters carry after its own. One library
therefore serves every scenario on a path: a sweep over obstacles, gains, robots
and starts compiles once per path. The controller chain of
:mod:`controllers.robots.differential_drive` (sampled sliding, hysteresis, speed
cap, point-offset feedback linearization, wheel kinematics and saturation) and the
braking governor are written once in C, in ``csrc/patrol_chain.c`` and
``csrc/braking_governor.c`` (package data),
line for line the Python one; every index it reads is named in the layout header
printed from the Python definitions (:mod:`controllers.robots.c_layout`). The
source contains only numbers, arithmetic and ``libm`` calls: nothing a user
typed. It is compiled with ``cc -O2 -ffp-contract=off`` into a shared library
kept in a private cache (:mod:`controllers.robots.c_build`: a 0700 folder of the
user, keyed by the source's SHA-256, each library checked against the hash
recorded when it was built) and loaded with ``ctypes``.

Two entry points:

* ``patrol_command(params, x, y, theta, state, out)``: one command (the
  :class:`NativeController` method ``wheel_command``);
* ``patrol_step(context)``: one control step of one rollout. Each
  :class:`NativeController` owns a context, bound (:meth:`NativeController.bind`)
  to the ``MjData`` arrays it reads (the controlled point's site, the base's
  rotation) and writes (``ctrl``) and to the trajectory log. MuJoCo's control
  callback is :mod:`controllers.robots.c_dispatch`'s dispatcher, which runs the
  step of the context registered for the ``MjData`` being stepped: the
  controller runs inside ``mj_step`` with no Python in the loop, and rollouts in
  threads each run their own controller.

Without a C compiler (or with ``PATROLNAV_NATIVE=0``) :func:`native_controller`
returns ``None`` and callers use the Python controller: the same results bit for
bit (tested), about five times slower. This module never imports mujoco.
"""

from __future__ import annotations

import ctypes
import os
import threading
from pathlib import Path

import numpy as np

from controllers.fields.field_composition import FIELD_HEADER, OBSTACLE_DATA
from controllers.fields.supervisory import FIELD_OUTPUTS
from controllers.robots.braking_governor import ELLIPSE_GEOMETRY, BrakingGovernor
from controllers.robots.c_build import compile_library
from controllers.robots.c_field import field_source
from controllers.robots.c_layout import (
    CHAIN_PARAMETERS,
    COMMAND_OUTPUTS,
    CONTROLLER_STATE,
    LOG_COLUMNS,
    NPARAM_CHAIN,
    layout_header,
    source_text,
)
from controllers.robots.differential_drive import PatrolController
from controllers.robots.moving_controller import MovingPatrolController

__all__ = [
    "CHAIN_PARAMETERS",
    "LOG_COLUMNS",
    "NPARAM_CHAIN",
    "NativeController",
    "controller_source",
    "governor_geometry",
    "governor_parameters",
    "native_controller",
    "native_enabled",
]

_DOUBLE_P = ctypes.POINTER(ctypes.c_double)


def controller_source(controller: PatrolController) -> str:
    """The whole C translation unit: the layout header, the field, the chain.

    ``#include <math.h>``, :func:`~controllers.robots.c_layout.layout_header`, the
    path's field (:func:`~controllers.robots.c_field.field_source`), the governor's
    ``csrc/braking_governor.c``, ``csrc/patrol_chain.c`` and the moving obstacles'
    ``csrc/motions.c`` and ``csrc/moving_chain.c``, and the fleet's ``csrc/fleet_chain.c``
    (one library serves static and moving scenes and fleets on a path).
    """
    program = controller.field.program
    return (
        "#include <math.h>\n"
        + layout_header()
        + field_source(program)
        + "\n"
        + source_text("braking_governor.c")
        + "\n"
        + source_text("patrol_chain.c")
        + "\n"
        + source_text("motions.c")
        + "\n"
        + source_text("moving_chain.c")
        + "\n"
        + source_text("fleet_chain.c")
    )


class NativeController:
    """The compiled controller, with the interface of the Python ``PatrolController``.

    Attributes:
      library: the loaded ``ctypes.CDLL`` (shared by every controller of the same field).
      context_address, step_address: this controller's own context and ``patrol_step``
        (see :meth:`bind`); no state is shared between controllers, so rollouts in
        threads do not interfere.
    """

    def __init__(self, controller: PatrolController, library_path: Path) -> None:
        self.library = ctypes.CDLL(str(library_path))
        drive = controller.drive
        safety = controller.field.safety
        governed = CHAIN_PARAMETERS[
            CHAIN_PARAMETERS.index("GOVERNOR") : CHAIN_PARAMETERS.index("TAIL") + 1
        ]
        chain = {
            "CAP": controller.speed_cap,
            "GAIN": controller.sliding_gain,
            "BAND": controller.band,
            "HYST": controller.hysteresis,
            "OFFSET": controller.offset,
            "RADIUS": drive.wheel_radius,
            "HALF_TRACK": 0.5 * drive.track_width,
            "WMAX": drive.max_wheel_speed,
            "SWITCHING": 1.0 if controller.field.has_switching else 0.0,
            "SAFETY": 0.0 if safety is None else 1.0,
            "LEVEL": 0.0 if safety is None else safety.level,
            "KAPPA": 0.0 if safety is None else safety.rate,
            "COMMIT": controller.field.commit_sign,
            "APPROACH_RATE": controller.approach_rate,
            **dict(zip(governed, governor_parameters(controller.governor), strict=True)),
            "PASS_SHARE": 0.0,
            "PASS_NX": 0.0,
            "PASS_NY": 0.0,
            "PASS_VX": 0.0,
            "PASS_VY": 0.0,
            "PASS_TX": 0.0,
            "PASS_TY": 0.0,
            "PASS_PACE": 0.0,
            "PASS_SIDE": 0.0,
        }
        if tuple(chain) != CHAIN_PARAMETERS:  # the C reads them by these names, in this order
            raise RuntimeError("the controller's parameters are not CHAIN_PARAMETERS")
        self.params = np.array(
            [
                *chain.values(),
                *controller.field.data,
                *governor_geometry(controller.governor),
            ]
        )
        data = controller.field.data
        count = int(data[len(FIELD_HEADER) - 1])
        geometry = len(ELLIPSE_GEOMETRY) * count if controller.governor is not None else 0
        if controller.governor is not None and len(controller.governor.obstacles) != count:
            raise RuntimeError("the governor guards other obstacles than the field avoids")
        if (
            len(self.params) != NPARAM_CHAIN + len(data) + geometry
            or len(data) != len(FIELD_HEADER) + len(OBSTACLE_DATA) * count
        ):
            # the C reads exactly this layout (its obstacle count is the header's last entry)
            raise RuntimeError("the controller's parameters do not have the C's layout")
        self._state = np.zeros(len(CONTROLLER_STATE))
        self._out = np.zeros(len(COMMAND_OUTPUTS))
        self._wheels = np.zeros(2)
        self.braking = False
        """Whether the governor braked at the last :meth:`wheel_command`."""
        command = self.library.patrol_command
        command.argtypes = [_DOUBLE_P, ctypes.c_double, ctypes.c_double, ctypes.c_double,
                            _DOUBLE_P, _DOUBLE_P, _DOUBLE_P]  # fmt: skip
        command.restype = None
        self._command = command
        self._params_p = self.params.ctypes.data_as(_DOUBLE_P)
        self._state_p = self._state.ctypes.data_as(_DOUBLE_P)
        self._out_p = self._out.ctypes.data_as(_DOUBLE_P)
        self._wheels_p = self._wheels.ctypes.data_as(_DOUBLE_P)
        bind = self.library.patrol_bind
        long = ctypes.c_long
        bind.argtypes = [ctypes.c_void_p, _DOUBLE_P, _DOUBLE_P, _DOUBLE_P, _DOUBLE_P, _DOUBLE_P,
                         long, long, long, long, _DOUBLE_P, _DOUBLE_P, long, long]  # fmt: skip
        bind.restype = None
        self._bind = bind
        self.library.patrol_calls.restype = ctypes.c_long
        self.library.patrol_calls.argtypes = [ctypes.c_void_p]
        self.library.patrol_ctx_size.restype = ctypes.c_long
        size = int(self.library.patrol_ctx_size())
        self._context = np.zeros(-(-size // 8))  # this rollout's own context (8-byte aligned)
        self.context_address = int(self._context.ctypes.data)
        """Address of this controller's context: the argument of ``patrol_step``."""
        step_address = ctypes.cast(self.library.patrol_step, ctypes.c_void_p).value
        if step_address is None:  # a NULL function pointer: the library is broken
            raise RuntimeError(f"{library_path}: patrol_step has no address")
        self.step_address = step_address
        """Address of ``patrol_step(void *context)``, one control step (see :meth:`bind`)."""
        self._bound: tuple[np.ndarray, ...] = ()

    def reset(self) -> None:
        """Forget the branch in force (and the commitment)."""
        self._state[:] = 0.0

    def wheel_command(
        self, x: float, y: float, theta: float, wheels: tuple[float, float] = (0.0, 0.0)
    ) -> tuple[float, float, float]:
        """``(w_left, w_right, sigma)``, as :meth:`PatrolController.wheel_command`."""
        self._wheels[0], self._wheels[1] = wheels
        self._command(self._params_p, x, y, theta, self._state_p, self._wheels_p, self._out_p)
        left, right, sigma, braking = self._out
        self.braking = bool(braking)
        return float(left), float(right), float(sigma)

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
        """Point this controller's context at ``MjData`` arrays and a log ``(capacity, 6)``.

        ``timestep``: the physics step (s); only the moving twin reads it
        (:class:`~controllers.robots.c_moving.MovingNativeController`, the motions' clock).

        ``site``/``xmat`` are views of the controlled point's ``site_xpos`` row and the
        base's ``xmat`` row, ``qvel`` the ``MjData``'s velocities with the wheel joints'
        ``wheel_dofs`` (read by the governor; ``None``: zero speeds) (float64, C order);
        the arrays must outlive the rollout
        (references are kept). ``patrol_step(context_address)`` then runs one control
        step on them: :mod:`controllers.robots.c_dispatch` calls it from MuJoCo's control
        callback for the ``MjData`` it was registered with.
        """
        if qvel is None:
            qvel, wheel_dofs = np.zeros(1), (0, 0)
        for array in (site, xmat, ctrl, log, qvel):
            if array.dtype != np.float64 or not array.flags.c_contiguous:
                raise ValueError("bind needs C-contiguous float64 arrays")
        if not all(0 <= dof < len(qvel) for dof in wheel_dofs):
            raise ValueError("the wheel dofs must index qvel")
        self.reset()
        self._bound = (site, xmat, ctrl, log, qvel)
        del timestep  # static obstacles: the controller has no clock
        self._bind(
            self.context_address,
            self._params_p,
            site.ctypes.data_as(_DOUBLE_P),
            xmat.ctypes.data_as(_DOUBLE_P),
            qvel.ctypes.data_as(_DOUBLE_P),
            ctrl.ctypes.data_as(_DOUBLE_P),
            left,
            right,
            wheel_dofs[0],
            wheel_dofs[1],
            self._state_p,
            log.ctypes.data_as(_DOUBLE_P),
            log.shape[0],
            decimation,
        )

    def field_values(self, x: float, y: float) -> np.ndarray:
        """The compiled field (the entries of ``FIELD_OUTPUTS``) at one point."""
        out = np.zeros(len(FIELD_OUTPUTS))
        function = self.library.patrol_field
        function.argtypes = [_DOUBLE_P, ctypes.c_double, ctypes.c_double, _DOUBLE_P]
        function.restype = None
        function(self._params_p, x, y, out.ctypes.data_as(_DOUBLE_P))
        return out

    @property
    def rollout_state(self) -> tuple[np.ndarray, np.ndarray]:
        """The arrays a control step changes: its context and the branch state (to roll back)."""
        return self._context, self._state

    @property
    def calls(self) -> int:
        """How many control steps ran since :meth:`bind`."""
        return int(self.library.patrol_calls(self.context_address))


def governor_parameters(governor: BrakingGovernor | None) -> tuple[float, ...]:
    """The chain's governor entries: ``GOVERNOR ... TAIL`` of :data:`CHAIN_PARAMETERS`."""
    if governor is None:
        return (0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    return (
        1.0,
        governor.wheel_accel,
        governor.max_yaw_rate,
        governor.max_lateral_accel,
        governor.max_wheel_speed,
        governor.period,
        governor.servo_error,
        governor.speed_error,
        governor.error_distance,
        governor.heading_drift,
        governor.tail,
    )


def governor_geometry(governor: BrakingGovernor | None) -> tuple[float, ...]:
    """The governor's obstacle rows, flat (after the field's data)."""
    if governor is None:
        return ()
    return tuple(value for row in governor.obstacles for value in row)


def native_enabled() -> bool:
    """False when ``PATROLNAV_NATIVE=0`` asks for the Python controller."""
    return os.environ.get("PATROLNAV_NATIVE", "1") != "0"


_LOCK = threading.Lock()
_KEY_LOCKS: dict[str, threading.Lock] = {}
_LIBRARIES: dict[str, Path | None] = {}
"""Compiled library per path program (its key): one per path, whatever the obstacles and gains."""


def native_controller(controller: PatrolController) -> NativeController | None:
    """The compiled twin of ``controller``, or ``None`` (no compiler, or disabled).

    A :class:`~controllers.robots.moving_controller.MovingPatrolController` gets its
    moving twin (:class:`~controllers.robots.c_moving.MovingNativeController`), the same
    library.
    """
    if not native_enabled():
        return None
    key = controller.field.program.key
    with _LOCK:  # one lock per path: compiles of different paths run at the same time
        lock = _KEY_LOCKS.setdefault(key, threading.Lock())
    with lock:
        if key not in _LIBRARIES:
            _LIBRARIES[key] = compile_library(controller_source(controller))
        library = _LIBRARIES[key]
    if library is None:
        return None
    if isinstance(controller, MovingPatrolController):
        from controllers.robots.c_moving import MovingNativeController  # it builds on this one

        return MovingNativeController(controller, library)
    return NativeController(controller, library)
