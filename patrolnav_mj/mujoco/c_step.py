"""The rollout loop's per-step work in C, so that rollouts in threads step in parallel.

:func:`patrolnav_mj.mujoco.rollout.rollout` with the compiled controller calls
``mujoco.mj_step(model, data, nstep)`` for long chunks of steps; inside each step
MuJoCo's control callback (the process-wide dispatcher of
:mod:`controllers.robots.c_dispatch`) runs ``step_run`` of ``csrc/step.c``
(:func:`source_text`): the compiled controller's ``patrol_step`` and then, for the
state of that step, exactly what the step-by-step loop reads after ``mj_step`` returns:

* the contact sensor (a position-stage sensor: the same value inside the callback
  as after the step) and the robot-obstacle pairs of MuJoCo's contact list;
* every ``CLEARANCE_EVERY`` steps the clearance: ``mj_geomDistance`` from the chassis
  to each obstacle (the geoms' poses are those of the step's state in both places),
  skipped where a cheap lower bound proves it cannot change the result (below);
* with ``record_states``, ``qpos`` and ``qvel`` (the state the step starts from);
* at every check step (``WARNING_CHECK_EVERY``) whether the controlled point may be
  stuck (the log's displacement over ``STUCK_TIME_S``, with a margin);
* moving obstacles (:meth:`BoundStep.bind_moving`): the mocap bodies' contact sensors
  count too, and after step ``k`` each body goes to its pose of ``(k + 1) dt``, where the
  next step's kinematics read it (the pose of ``ObstacleMover.move``, bit for bit; a
  chunk's snapshot holds the mocap poses).

The GIL is free for the whole chunk. The loop's checks (a MuJoCo warning or a
non-finite state: ``unstable``; no progress: ``stuck``) stop a run at the first
check step that fails, which a chunk may run past: so each chunk starts from a
snapshot (MuJoCo's integration state, the two C contexts and the controller's
branch state), and a chunk that ends with a warning, a non-finite state or the
C step's stuck flag is rolled back and replayed with the step-by-step checks,
one check interval at a time. MuJoCo is deterministic for a given integration
state, so the replay is the same run; a chunk that ends clean had no failing
check inside (warnings are counted cumulatively, and a non-finite state raises
one at the next step). The metrics are those of the step-by-step loop bit for
bit (tested: ok, colliding, stuck and unstable runs).

**The clearance's skips.** The step-by-step loop takes, at each clearance step ``k``,
``best = distmax`` and for each obstacle ``i`` in order ``x_i = D(i, best)``
(``mj_geomDistance`` with cutoff ``best``), ``best = min(best, x_i)``; the run's clearance
is the minimum of ``best`` over the steps. The C step computes a lower bound ``L_i`` on
the chassis' (signed) distance to obstacle ``i`` and

1. skips step ``k`` whole when ``L_i >= clearance + tol`` for every ``i`` (``clearance``:
   the minimum so far), and otherwise
2. skips obstacle ``i`` when ``L_i >= best + tol`` (``best``: the step's so far);

``tol`` is :data:`CLEARANCE_BOUND_TOLERANCE` (1 mm). Both give the loop's clearance bit
for bit. ``D`` returns the distance between two points of the two convex hulls (GJK's
witness points; ``distmax`` when that is not below ``distmax``), so
``D(i, best) >= min(best, d_i) - e`` with ``d_i`` the true distance and ``e`` rounding
(far below 1 mm). In (2), ``d_i >= L_i >= best + tol`` gives ``x_i = best``: ``best``
is unchanged, so every later call gets the cutoff it gets in the loop and returns the
same value. In (1), every ``x_i >= min(best, clearance)`` and ``best`` starts at
``distmax >= clearance``, so the step's ``best`` is at least ``clearance`` and the
minimum is unchanged (no call is made, so no cutoff differs).

**The bound.** The chassis lies in its bounding ball (centre ``geom_xpos``, radius
``geom_rbound``, MuJoCo's own); the obstacle, the convex hull of its mesh, lies in
the vertical cylinder over an ellipse ``E`` (centre ``m``, semi-axes ``a >= b``),
checked on the mesh's vertices at bind time
(:func:`patrolnav_mj.mujoco.contacts.clearance_bounds`). With ``p`` the ball's centre
projected on the floor and ``s = sqrt((u/a)^2 + (v/b)^2)`` its scaled radius in ``E``'s
axes: for ``s >= 1``, the planar distance from ``p`` to ``E`` is at least ``|p - m| - a``
(``E`` lies in the disc of radius ``a``) and at least ``(s - 1) b`` (``E + disc((s-1) b)``
lies in ``s E``, the Minkowski sum of ``E`` and ``(s - 1) E`` which holds that disc,
and ``p`` is on the boundary of ``s E``); the distance from the ball to the cylinder is
that planar distance less the radius, and the chassis and the obstacle are at least as
far apart (and, overlapping, at most as deep: separating the ball and the cylinder
separates what they hold). So ``L = max(|p - m| - a, (s - 1) b) - rbound`` is a lower
bound on the signed distance. For ``s < 1`` (the centre over the ellipse) there is no
bound (``-inf``: nothing skipped), nor for an obstacle whose mesh does not fit an
ellipse or sits on a mocap body (NaN: a moving one is never skipped, tested).
``tests/test_c_step_clearance_bound.py`` checks ``L`` against the exact
distances along runs that touch and slide along obstacles, and that a bound 5 cm too
tight is caught.

Without a C compiler the library is ``None`` and the rollout steps in Python.
"""

from __future__ import annotations

import ctypes
import threading
from importlib import resources
from pathlib import Path
from typing import Protocol

import mujoco
import numpy as np

from controllers.robots.c_build import compile_library
from controllers.robots.c_controller import NativeController

PAIR_COLUMNS = 4
"""Columns of the contact-pair log: ``(step, geom 1, geom 2, dist)`` in the contact's order."""

PAIRS_PER_STEP = 4
"""Room in the contact-pair log per physics step (a run that needs more is rerun in Python)."""

CHUNK_STEPS = 2000
"""Physics steps per ``mj_step(nstep)`` call between two snapshots."""

CLEARANCE_BOUND_TOLERANCE = 1e-3
"""Margin (m) by which a lower bound must clear a distance before that distance is skipped."""

OBSTACLE_OWNER = -2
"""A fleet's owner table: the entry of an obstacle geom (``csrc/step.c``)."""

STUCK_MARGIN = 1.0 + 1e-6
"""The C step flags a possible stall below ``STUCK_MARGIN`` times the stuck distance; the
replay decides with the loop's own test."""


def source_text() -> str:
    """The C source of the step (package data, ``csrc/step.c``), its placeholders unfilled."""
    return resources.files("patrolnav_mj.mujoco").joinpath("csrc", "step.c").read_text()


_LONG = ctypes.c_long
_P = ctypes.c_void_p


class StepLibrary:
    """The compiled step and the address of MuJoCo's ``mj_geomDistance``."""

    def __init__(self, path: Path) -> None:
        self.library = ctypes.CDLL(str(path))
        self.library.step_ctx_size.restype = _LONG
        self.library.step_bind.argtypes = [_P, _P, _P, _P, _P, _P, _P, _LONG, _P, _LONG,
                                           _LONG, _LONG, ctypes.c_double, _P, _LONG]  # fmt: skip
        self.library.step_bind.restype = None
        self.library.step_bind_states.argtypes = [_P, _P, _P, _LONG, _LONG, _LONG]
        self.library.step_bind_states.restype = None
        self.library.step_bind_stuck.argtypes = [_P, _P, _LONG, _LONG, _LONG, ctypes.c_double]
        self.library.step_bind_stuck.restype = None
        self.library.step_results.argtypes = [_P, _P, _P]
        self.library.step_results.restype = None
        self.library.step_clear_stuck.argtypes = [_P]
        self.library.step_clear_stuck.restype = None
        self.library.step_bind_bounds.argtypes = [_P, _P, ctypes.c_double]
        self.library.step_bind_bounds.restype = None
        self.library.step_bind_clearance_geoms.argtypes = [_P, _LONG]
        self.library.step_bind_clearance_geoms.restype = None
        self.library.clearance_bound.argtypes = [_P, _LONG]
        self.library.clearance_bound.restype = ctypes.c_double
        self.library.step_distance_calls.argtypes = [_P]
        self.library.step_distance_calls.restype = _LONG
        self.library.step_bind_sensors.argtypes = [_P, _P, _LONG]
        self.library.step_bind_sensors.restype = None
        self.library.step_bind_mocap.argtypes = [_P, _P, _P, _P, _LONG, ctypes.c_double, _P, _P]
        self.library.step_bind_mocap.restype = None
        self.library.step_bind_owners.argtypes = [_P, _P, _LONG]
        self.library.step_bind_owners.restype = None
        self.context_size = int(self.library.step_ctx_size())
        step = ctypes.cast(self.library.step_run, _P).value
        engine = ctypes.CDLL(_libmujoco())
        distance = ctypes.cast(engine.mj_geomDistance, _P).value
        if step is None or distance is None:
            raise RuntimeError("the rollout step library has no entry points")
        self.step_address: int = step
        self.distance_address: int = distance


def _mujoco_folder() -> Path:
    return Path(mujoco.__file__).resolve().parent


def _libmujoco() -> str:
    """The MuJoCo shared library the bindings load (``libmujoco.so.<version>``)."""
    folder = _mujoco_folder()
    candidates = sorted(folder.glob("libmujoco.so*")) + sorted(folder.glob("libmujoco*.dylib"))
    if not candidates:
        raise RuntimeError(f"no libmujoco in {folder}")
    return str(candidates[0])


_LOCK = threading.Lock()
_LIBRARY: list[StepLibrary | None] = []


def step_library() -> StepLibrary | None:
    """The compiled step (built once, in the private cache), or ``None``."""
    with _LOCK:
        if not _LIBRARY:
            include = _mujoco_folder() / "include"
            key = f"mujoco {mujoco.__version__}"  # the headers it is built against
            path = (
                compile_library(source_text(), include=include, build_key=key)
                if include.is_dir()
                else None
            )
            try:
                _LIBRARY.append(None if path is None else StepLibrary(path))
            except (OSError, RuntimeError, AttributeError):
                _LIBRARY.append(None)
        return _LIBRARY[0]


class SteppedController(Protocol):
    """What the C step runs each physics step: a step function and its context's address.

    ``rollout_state``: the arrays a chunk's snapshot restores.
    """

    step_address: int
    context_address: int

    @property
    def rollout_state(self) -> tuple[np.ndarray, ...]:
        """The arrays a chunk's snapshot restores."""
        ...


class BoundStep:
    """One rollout's C step: its context, bound to the ``MjData`` and the logs.

    Attributes:
      step_address, context_address: what the dispatcher runs for this ``MjData``.
      pairs: ``(capacity, 4)`` contact-pair log (rows ``< counts[2]`` are filled).
    """

    def __init__(
        self,
        library: StepLibrary,
        compiled: NativeController | SteppedController,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        robot_geoms: tuple[int, ...],
        obstacle_geoms: tuple[int, ...],
        contact_sensor: int,
        clearance_every: int,
        clearance_range: float,
        steps: int,
    ) -> None:
        self.library = library
        self.compiled = compiled
        self._model = model
        self._robot = np.ascontiguousarray(robot_geoms, dtype=np.intc)
        self._obstacles = np.ascontiguousarray(obstacle_geoms, dtype=np.intc)
        capacity = PAIRS_PER_STEP * (steps + 1)
        self.pairs = np.empty((capacity, PAIR_COLUMNS))  # only the filled rows are read
        self.context = np.zeros(-(-library.context_size // 8))
        """This rollout's C context (8-byte words)."""
        self.context_address = int(self.context.ctypes.data)
        self.step_address = library.step_address
        self._keep: tuple[np.ndarray, ...] = ()
        library.library.step_bind(
            self.context_address,
            compiled.step_address,
            compiled.context_address,
            model._address,
            data._address,
            library.distance_address,
            int(self._robot.ctypes.data),
            len(self._robot),
            int(self._obstacles.ctypes.data),
            len(self._obstacles),
            contact_sensor,
            clearance_every,
            clearance_range,
            int(self.pairs.ctypes.data),
            capacity,
        )

    def record_states(self, qpos_log: np.ndarray, qvel_log: np.ndarray) -> None:
        """Write ``qpos``/``qvel`` of every step into ``(K, nq)`` and ``(K, nv)`` arrays."""
        for array in (qpos_log, qvel_log):
            if array.dtype != np.float64 or not array.flags.c_contiguous:
                raise ValueError("record_states needs C-contiguous float64 arrays")
        self._keep += (qpos_log, qvel_log)
        self.library.library.step_bind_states(
            self.context_address,
            int(qpos_log.ctypes.data),
            int(qvel_log.ctypes.data),
            qpos_log.shape[1],
            qvel_log.shape[1],
            min(len(qpos_log), len(qvel_log)),
        )

    def screen_stuck(self, log: np.ndarray, check_every: int, window: int, limit: float) -> None:
        """Flag check steps where the log's point moved less than ``limit`` over ``window``."""
        self._keep += (log,)
        self.library.library.step_bind_stuck(
            self.context_address, int(log.ctypes.data), len(log), check_every, window, limit
        )

    def measure_clearance_from(self, count: int) -> None:
        """Measure the clearance from the first ``count`` robot geoms (default 1: the chassis)."""
        self.library.library.step_bind_clearance_geoms(self.context_address, count)

    def bound_clearance(self, bounds: np.ndarray, tolerance: float) -> None:
        """Skip distances the ellipses ``bounds`` ``(nobstacle, 6)`` prove cannot matter.

        ``bounds``: :func:`patrolnav_mj.mujoco.contacts.clearance_bounds` (NaN rows: no
        bound); ``tolerance`` (m): the margin of each skip (:data:`CLEARANCE_BOUND_TOLERANCE`;
        a negative one makes the skips wrong, for the tests' negative control).
        """
        table = np.ascontiguousarray(bounds, dtype=np.float64)
        if table.shape != (len(self._obstacles), 6):
            raise ValueError(f"bounds must be ({len(self._obstacles)}, 6), got {table.shape}")
        self._keep += (table,)
        self.library.library.step_bind_bounds(
            self.context_address, int(table.ctypes.data), tolerance
        )

    def bind_moving(
        self,
        sensors: list[int],
        place_address: int,
        table: np.ndarray,
        mocap: list[int],
        data: mujoco.MjData,
    ) -> None:
        """Moving obstacles' contact sensors (``sensordata`` addresses) and mocap poses.

        ``table``: :func:`controllers.robots.c_moving.motion_table`, obstacle ``j`` for mocap
        body ``mocap[j]``; ``place_address``: the controller library's ``patrol_motion_place``.
        The caller puts the bodies at their ``t = 0`` poses before the first step.
        """
        readings = np.ascontiguousarray(sensors, dtype=np.intc)
        motions = np.ascontiguousarray(table, dtype=np.float64)
        bodies = np.ascontiguousarray(mocap, dtype=np.intc)
        if int(motions[0]) != len(bodies) or data.mocap_pos.shape[0] <= max(mocap, default=-1):
            raise ValueError("one motion per mocap body of the model")
        self._keep += (readings, motions, bodies, data.mocap_pos, data.mocap_quat)
        library, context = self.library.library, self.context_address
        library.step_bind_sensors(context, int(readings.ctypes.data), len(readings))
        addresses = (int(a.ctypes.data) for a in (motions, bodies))
        poses = (int(a.ctypes.data) for a in (data.mocap_pos, data.mocap_quat))
        library.step_bind_mocap(
            context, place_address, *addresses, len(bodies), self._model.opt.timestep, *poses
        )

    def bind_owners(self, owners: np.ndarray) -> None:
        """A fleet: per geom its robot (``>= 0``), ``OBSTACLE_OWNER`` or ``-1`` ``(ngeom,)``.

        Every contact is then scanned (no sensor gates it) and a pair is logged between a
        robot and an obstacle or between two robots; a contact step is a step with one.
        """
        table = np.ascontiguousarray(owners, dtype=np.intc)
        if table.shape != (self._model.ngeom,):
            raise ValueError(f"one owner per geom ({self._model.ngeom}), got {table.shape}")
        self._keep += (table,)
        self.library.library.step_bind_owners(
            self.context_address, int(table.ctypes.data), len(table)
        )

    def lower_bounds(self) -> np.ndarray:
        """``(nobstacle,)``: the C step's lower bounds (m) on the chassis' distances, now."""
        return np.array(
            [
                self.library.library.clearance_bound(self.context_address, i)
                for i in range(len(self._obstacles))
            ]
        )

    def distance_calls(self) -> int:
        """How many ``mj_geomDistance`` calls the C step made so far."""
        return int(self.library.library.step_distance_calls(self.context_address))

    def clear_stuck_flag(self) -> None:
        """Lower the stuck screen's flag."""
        self.library.library.step_clear_stuck(self.context_address)

    def results(self) -> tuple[int, int, int, bool, float]:
        """``(steps, contact steps, pairs seen, stuck flag, clearance)`` so far."""
        counts = np.zeros(4, dtype=np.int_)
        best = ctypes.c_double()
        self.library.library.step_results(
            self.context_address, int(counts.ctypes.data), ctypes.addressof(best)
        )
        return int(counts[0]), int(counts[1]), int(counts[2]), bool(counts[3]), best.value
