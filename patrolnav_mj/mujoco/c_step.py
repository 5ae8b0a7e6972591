"""The rollout loop's per-step work in C, so that rollouts in threads step in parallel.

:func:`patrolnav_mj.mujoco.rollout.rollout` with the compiled controller calls
``mujoco.mj_step(model, data, nstep)`` for long chunks of steps; inside each step
MuJoCo's control callback (the process-wide dispatcher of
:mod:`controllers.robots.c_dispatch`) runs :data:`_SOURCE`'s ``step_run``: the
compiled controller's ``patrol_step`` and then, for the state of that step, exactly
what the step-by-step loop reads after ``mj_step`` returns:

* the contact sensor (a position-stage sensor: the same value inside the callback
  as after the step) and the robot-obstacle pairs of MuJoCo's contact list;
* every ``CLEARANCE_EVERY`` steps ``mj_geomDistance`` from the chassis to each
  obstacle (the geoms' poses are those of the step's state in both places);
* with ``record_states``, ``qpos`` and ``qvel`` (the state the step starts from);
* at every check step (``WARNING_CHECK_EVERY``) whether the controlled point may be
  stuck (the log's displacement over ``STUCK_TIME_S``, with a margin).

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

Without a C compiler the library is ``None`` and the rollout steps in Python.
"""

from __future__ import annotations

import ctypes
import threading
from collections.abc import Callable
from pathlib import Path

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

STUCK_MARGIN = 1.0 + 1e-6
"""The C step flags a possible stall below ``STUCK_MARGIN`` times the stuck distance; the
replay decides with the loop's own test."""

_SOURCE = r"""
/* patrolnav rollout step, built against MuJoCo @VERSION@ (@INCLUDE@) */
#include <math.h>
#include <string.h>
#include <mujoco/mujoco.h>

typedef void (*step_fn)(void *);
typedef mjtNum (*distance_fn)(const mjModel *, const mjData *, int, int, mjtNum, mjtNum *);

struct step_ctx {
  step_fn inner; void *inner_ctx;
  const mjModel *m; const mjData *d; distance_fn distance;
  const int *robot; long nrobot; const int *obstacle; long nobstacle;
  long sensor, every, calls, contact_steps, npairs, capacity;
  double distmax, clearance;
  double *pairs;
  /* record_states: qpos and qvel of every step (NULL: not recorded) */
  double *qpos_log, *qvel_log; long nq, nv, state_capacity;
  /* the stuck screen on the controller's trajectory log (6 columns) */
  const double *log; long log_capacity, check_every, window, stuck_flag;
  double stuck_limit;
};

long step_ctx_size(void) { return (long)sizeof(struct step_ctx); }

void step_bind(struct step_ctx *c, void *inner, void *inner_ctx, const mjModel *m,
               const mjData *d, void *distance, const int *robot, long nrobot,
               const int *obstacle, long nobstacle, long sensor, long every, double distmax,
               double *pairs, long capacity) {
  memset(c, 0, sizeof(*c));
  c->inner = (step_fn)inner; c->inner_ctx = inner_ctx; c->m = m; c->d = d;
  c->distance = (distance_fn)distance; c->robot = robot; c->nrobot = nrobot;
  c->obstacle = obstacle; c->nobstacle = nobstacle; c->sensor = sensor; c->every = every;
  c->capacity = capacity; c->distmax = distmax; c->clearance = INFINITY; c->pairs = pairs;
}

void step_bind_states(struct step_ctx *c, double *qpos_log, double *qvel_log, long nq,
                      long nv, long state_capacity) {
  c->qpos_log = qpos_log; c->qvel_log = qvel_log; c->nq = nq; c->nv = nv;
  c->state_capacity = state_capacity;
}

void step_bind_stuck(struct step_ctx *c, const double *log, long log_capacity,
                     long check_every, long window, double stuck_limit) {
  c->log = log; c->log_capacity = log_capacity; c->check_every = check_every;
  c->window = window; c->stuck_limit = stuck_limit; c->stuck_flag = 0;
}

static int member(const int *set, long n, int g) {
  for (long i = 0; i < n; i++) if (set[i] == g) return 1;
  return 0;
}

/* counts[0] = steps, [1] = contact steps, [2] = pairs seen (some may not fit the log),
   [3] = the stuck screen fired */
void step_results(const struct step_ctx *c, long *counts, double *clearance) {
  counts[0] = c->calls; counts[1] = c->contact_steps; counts[2] = c->npairs;
  counts[3] = c->stuck_flag;
  *clearance = c->clearance;
}

void step_clear_stuck(struct step_ctx *c) { c->stuck_flag = 0; }

/* one physics step: the controller, then what the step-by-step loop reads after mj_step */
void step_run(void *opaque) {
  struct step_ctx *c = (struct step_ctx *)opaque;
  const mjData *d = c->d;
  long k = c->calls;
  if (c->qpos_log != NULL && k < c->state_capacity) {
    memcpy(c->qpos_log + c->nq * k, d->qpos, sizeof(double) * c->nq);
    memcpy(c->qvel_log + c->nv * k, d->qvel, sizeof(double) * c->nv);
  }
  c->inner(c->inner_ctx);
  if (d->sensordata[c->sensor]) {
    c->contact_steps++;
    for (int i = 0; i < d->ncon; i++) {
      int g1 = d->contact[i].geom[0], g2 = d->contact[i].geom[1];
      int robot1 = member(c->robot, c->nrobot, g1), robot2 = member(c->robot, c->nrobot, g2);
      int obstacle1 = member(c->obstacle, c->nobstacle, g1);
      int obstacle2 = member(c->obstacle, c->nobstacle, g2);
      if ((robot1 && obstacle2) || (robot2 && obstacle1)) {
        if (c->npairs < c->capacity) {
          double *row = c->pairs + 4 * c->npairs;
          row[0] = (double)k; row[1] = g1; row[2] = g2; row[3] = d->contact[i].dist;
        }
        c->npairs++;
      }
    }
  }
  if (c->nobstacle > 0 && k % c->every == 0) {
    double best = c->distmax;
    for (long i = 0; i < c->nobstacle; i++) {
      double x = c->distance(c->m, d, c->robot[0], c->obstacle[i], best, NULL);
      if (x < best) best = x;
    }
    if (best < c->clearance) c->clearance = best;
  }
  if (c->log != NULL && c->check_every > 0 && k % c->check_every == 0 && k >= c->window
      && k < c->log_capacity) {
    const double *now = c->log + 6 * k, *then = c->log + 6 * (k - c->window);
    if (!(hypot(now[0] - then[0], now[1] - then[1]) >= c->stuck_limit)) c->stuck_flag = 1;
  }
  c->calls++;
}
"""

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
            source = _SOURCE.replace("@VERSION@", mujoco.__version__).replace(
                "@INCLUDE@", str(include)
            )
            # the source names the include folder, so the cache key covers it
            path = compile_library(source, include=include) if include.is_dir() else None
            try:
                _LIBRARY.append(None if path is None else StepLibrary(path))
            except (OSError, RuntimeError, AttributeError):
                _LIBRARY.append(None)
        return _LIBRARY[0]


class BoundStep:
    """One rollout's C step: its context, bound to the ``MjData`` and the logs.

    Attributes:
      step_address, context_address: what the dispatcher runs for this ``MjData``.
      pairs: ``(capacity, 4)`` contact-pair log (rows ``< counts[2]`` are filled).
    """

    def __init__(
        self,
        library: StepLibrary,
        compiled: NativeController,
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


class Snapshot:
    """What a chunk changes, to roll it back.

    MuJoCo's integration state, its warning counters (not part of the state), the C
    step's and the controller's contexts and the branch state.
    """

    SPEC = mujoco.mjtState.mjSTATE_INTEGRATION

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, step: BoundStep) -> None:
        self._model, self._data, self._step = model, data, step
        self._state = np.empty(mujoco.mj_stateSize(model, self.SPEC))
        warning = data.warning
        self._arrays = (
            warning.number,
            warning.lastinfo,
            step.context,
            *step.compiled.rollout_state,
        )
        self._saved = tuple(np.empty_like(array) for array in self._arrays)

    def take(self) -> None:
        """Remember the present."""
        mujoco.mj_getState(self._model, self._data, self._state, self.SPEC)
        for saved, array in zip(self._saved, self._arrays, strict=True):
            saved[:] = array

    def restore(self) -> None:
        """Return to the remembered present."""
        mujoco.mj_setState(self._model, self._data, self._state, self.SPEC)
        for saved, array in zip(self._saved, self._arrays, strict=True):
            array[:] = saved


def run_chunks(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    step: BoundStep,
    steps: int,
    check: Callable[[int], bool],
    check_every: int,
    on_progress: Callable[[int], None] | None = None,
) -> int:
    """Step ``steps`` times in chunks; returns how many steps ran (fewer: a check stopped it).

    ``check(k)`` is the step-by-step loop's check after step ``k`` (``True``: stop). Every
    chunk but the last ends on a check step, so a chunk whose checks all pass ends
    clean (no warning: they are cumulative) and the next one starts from a state the
    loop would also have continued from. A chunk that ends with a warning, a
    non-finite state or the stuck flag is replayed from its snapshot one check
    interval at a time, calling ``check`` at each check step.
    """
    snapshot = Snapshot(model, data, step)
    warnings, qpos, qvel = data.warning.number, data.qpos, data.qvel
    done = 0
    while done < steps:
        # the chunk's last step is the first check step at least CHUNK_STEPS on
        last = ((done + CHUNK_STEPS) // check_every) * check_every
        end = min(steps, last + 1)
        snapshot.take()
        mujoco.mj_step(model, data, nstep=end - done)
        flagged = step.results()[3]
        clean = not warnings.any() and np.isfinite(qpos).all() and np.isfinite(qvel).all()
        if clean and not flagged:
            done = end
            if on_progress is not None:
                on_progress(done)
            continue
        snapshot.restore()
        while done < end:
            # the next step the loop checks after: a multiple of check_every, or the last
            target = min(end - 1, -(-done // check_every) * check_every)
            mujoco.mj_step(model, data, nstep=target - done + 1)
            done = target + 1
            if target % check_every == 0 and check(target):
                return done
        step.clear_stuck_flag()  # a false alarm of the screen: the loop's own test passed
        if on_progress is not None:
            on_progress(done)
    return done
