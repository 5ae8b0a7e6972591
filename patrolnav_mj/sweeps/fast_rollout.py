"""The MuJoCo rollout for sweeps: ``rollout``'s run, its per-step work moved into C.

The same run as :func:`patrolnav_mj.mujoco.rollout.rollout`, with the per-step work
moved into C so that threads step the physics in parallel.

``rollout`` calls ``mujoco.mj_step`` once per physics step from Python and reads
the contact sensor, the contact list and (every ``CLEARANCE_EVERY`` steps) the
clearance there; each call takes and gives back the GIL, so rollouts in two
threads run little faster than one after the other (``bench/sweep.py``). Here
MuJoCo's control callback (the process-wide dispatcher) runs a small C step
(:data:`_SOURCE`, compiled against MuJoCo's own headers) that calls the compiled
controller's ``patrol_step`` and then does, for the state of that step, exactly
what ``rollout``'s loop does after ``mj_step`` returns: the contact sensor (a
position-stage sensor: the same value inside the callback as after the step),
the robot-obstacle pairs of MuJoCo's contact list, and every ``CLEARANCE_EVERY``
steps ``mj_geomDistance`` from the chassis to each obstacle (the geoms' poses are
those of the step's state in both places). Python then calls
``mj_step(model, data, nstep)`` between the checks that ``rollout`` makes every
``WARNING_CHECK_EVERY`` steps (instability, stuck), which it makes at the same
steps. The metrics are therefore those of ``rollout`` bit for bit (tested,
colliding and stuck runs included), and the four paper scenarios' ``rollout``
outputs are untouched (this module changes nothing there).

Without a C compiler, or without the compiled controller, :func:`fast_rollout`
is ``rollout``.
"""

from __future__ import annotations

import ctypes
import os
import threading
from pathlib import Path
from typing import cast

import mujoco
import numpy as np

from controllers.robots.c_build import compile_library
from controllers.robots.c_controller import LOG_COLUMNS, NativeController, native_controller
from controllers.robots.c_dispatch import dispatcher
from controllers.robots.c_parametric import parametric_controller
from controllers.scenario.resolved import ResolvedScenario
from patrolnav_mj.mujoco.contacts import CLEARANCE_RANGE
from patrolnav_mj.mujoco.controller_setup import (
    compiled_controller_installed,
    control_decimation,
    python_controller,
    set_initial_state,
)
from patrolnav_mj.mujoco.rollout import (
    CLEARANCE_EVERY,
    RolloutResult,
    RunEnd,
    finished_rollout,
    rollout,
)
from patrolnav_mj.mujoco.run_checks import (
    STUCK_TIME_S,
    WARNING_CHECK_EVERY,
    instability,
    stuck_message,
)
from patrolnav_mj.mujoco.scene import SceneModel, build_scene

PAIR_COLUMNS = 4
"""Columns of the contact-pair log: ``(step, robot-side geom, other geom, dist)``."""

_SOURCE = r"""
/* patrolnav sweep step, built against MuJoCo @VERSION@ (@INCLUDE@) */
#include <mujoco/mujoco.h>

typedef void (*step_fn)(void *);
typedef mjtNum (*distance_fn)(const mjModel *, const mjData *, int, int, mjtNum, mjtNum *);

struct sweep_ctx {
  step_fn inner; void *inner_ctx;
  const mjModel *m; const mjData *d; distance_fn distance;
  const int *robot; long nrobot; const int *obstacle; long nobstacle;
  long sensor, every, calls, contact_steps, npairs, capacity;
  double distmax, clearance;
  double *pairs;
};

long sweep_ctx_size(void) { return (long)sizeof(struct sweep_ctx); }

void sweep_bind(struct sweep_ctx *c, void *inner, void *inner_ctx, const mjModel *m,
                const mjData *d, void *distance, const int *robot, long nrobot,
                const int *obstacle, long nobstacle, long sensor, long every, double distmax,
                double *pairs, long capacity) {
  c->inner = (step_fn)inner; c->inner_ctx = inner_ctx; c->m = m; c->d = d;
  c->distance = (distance_fn)distance; c->robot = robot; c->nrobot = nrobot;
  c->obstacle = obstacle; c->nobstacle = nobstacle; c->sensor = sensor; c->every = every;
  c->calls = 0; c->contact_steps = 0; c->npairs = 0; c->capacity = capacity;
  c->distmax = distmax; c->clearance = INFINITY; c->pairs = pairs;
}

static int member(const int *set, long n, int g) {
  for (long i = 0; i < n; i++) if (set[i] == g) return 1;
  return 0;
}

/* counts[0] = steps, [1] = contact steps, [2] = pairs seen (some may not fit the log) */
void sweep_results(const struct sweep_ctx *c, long *counts, double *clearance) {
  counts[0] = c->calls; counts[1] = c->contact_steps; counts[2] = c->npairs;
  *clearance = c->clearance;
}

/* one physics step: the controller, then what rollout's loop reads after mj_step */
void sweep_step(void *opaque) {
  struct sweep_ctx *c = (struct sweep_ctx *)opaque;
  const mjData *d = c->d;
  long k = c->calls;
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
  c->calls++;
}
"""

_LONG = ctypes.c_long
_P = ctypes.c_void_p


class _SweepLibrary:
    """The compiled sweep step and the address of MuJoCo's ``mj_geomDistance``."""

    def __init__(self, path: Path) -> None:
        self.library = ctypes.CDLL(str(path))
        self.library.sweep_ctx_size.restype = _LONG
        self.library.sweep_bind.argtypes = [_P, _P, _P, _P, _P, _P, _P, _LONG, _P, _LONG,
                                            _LONG, _LONG, ctypes.c_double, _P, _LONG]  # fmt: skip
        self.library.sweep_bind.restype = None
        self.library.sweep_results.argtypes = [_P, _P, _P]
        self.library.sweep_results.restype = None
        self.context_size = int(self.library.sweep_ctx_size())
        step = ctypes.cast(self.library.sweep_step, _P).value
        engine = ctypes.CDLL(_libmujoco())
        distance = ctypes.cast(engine.mj_geomDistance, _P).value
        if step is None or distance is None:
            raise RuntimeError("the sweep step library has no entry points")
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
_LIBRARY: list[_SweepLibrary | None] = []


def sweep_library() -> _SweepLibrary | None:
    """The compiled sweep step (built once, in the private cache), or ``None``."""
    with _LOCK:
        if not _LIBRARY:
            include = _mujoco_folder() / "include"
            source = _SOURCE.replace("@VERSION@", mujoco.__version__).replace(
                "@INCLUDE@", str(include)
            )
            previous = os.environ.get("CPATH")
            os.environ["CPATH"] = str(include) + (os.pathsep + previous if previous else "")
            try:
                path = compile_library(source) if include.is_dir() else None
            finally:
                if previous is None:
                    os.environ.pop("CPATH", None)
                else:
                    os.environ["CPATH"] = previous
            try:
                _LIBRARY.append(None if path is None else _SweepLibrary(path))
            except (OSError, RuntimeError, AttributeError):
                _LIBRARY.append(None)
        return _LIBRARY[0]


class _Installed:
    """What the dispatcher runs for this rollout: the sweep step on its own context."""

    def __init__(self, step_address: int, context_address: int) -> None:
        self.step_address = step_address
        self.context_address = context_address


def fast_rollout(
    problem: ResolvedScenario,
    *,
    duration: float | None = None,
    scene: SceneModel | None = None,
    parametric: bool = False,
) -> RolloutResult:
    """:func:`patrolnav_mj.mujoco.rollout.rollout` (same arguments, same result), faster.

    Args:
      problem: the resolved scenario.
      duration: simulated seconds; default the scenario's ``duration_s``.
      scene: a prebuilt scene (default: built from ``problem``).
      parametric: the controller compiled once per path, obstacles and gains as data
        (:mod:`controllers.robots.c_parametric`; no compile per scenario, the field equal
        to rounding, not bit for bit); the per-scenario compile where it does not apply.

    Returns:
      The :class:`RolloutResult` of ``rollout``: ``t (K,)`` s, ``positions (K, 2)`` m, ...,
      the same metrics bit for bit (``parametric``: to rounding).
    """
    scene = scene or build_scene(problem)
    if problem.scenario.control.law != "paper":  # a baseline law runs in Python
        return rollout(problem, duration=duration, scene=scene)
    library = sweep_library()
    python = python_controller(problem)
    compiled: NativeController | None = None
    if library is not None and parametric:
        compiled = parametric_controller(python)
    if library is not None and compiled is None:
        compiled = native_controller(python)
    dispatch = dispatcher() if compiled is not None else None
    if problem.start_problems or library is None or compiled is None or dispatch is None:
        return rollout(problem, duration=duration, scene=scene)
    model = scene.model
    data = mujoco.MjData(model)
    set_initial_state(scene, data, problem)
    duration = problem.scenario.duration_s if duration is None else float(duration)
    dt = model.opt.timestep
    steps = max(1, round(duration / dt))
    decimation = control_decimation(problem, model)
    log = np.zeros((steps + 1, len(LOG_COLUMNS)))
    site = data.site_xpos[scene.control_site]
    xmat = data.xmat[scene.base_body]
    compiled.bind(site, xmat, data.ctrl, scene.left_actuator, scene.right_actuator, log, decimation)
    robot = np.ascontiguousarray(scene.robot_geoms, dtype=np.intc)
    obstacles = np.ascontiguousarray(scene.obstacle_geoms, dtype=np.intc)
    capacity = 4 * (steps + 1)
    pairs = np.empty((capacity, PAIR_COLUMNS))  # only the rows the C step fills are read
    context = np.zeros(-(-library.context_size // 8))
    context_address = int(context.ctypes.data)
    library.library.sweep_bind(
        context_address,
        compiled.step_address,
        compiled.context_address,
        model._address,
        data._address,
        library.distance_address,
        int(robot.ctypes.data),
        len(robot),
        int(obstacles.ctypes.data),
        len(obstacles),
        int(model.sensor_adr[scene.contact_sensor]),
        CLEARANCE_EVERY,
        CLEARANCE_RANGE,
        int(pairs.ctypes.data),
        capacity,
    )
    stuck_window = max(1, round(STUCK_TIME_S / dt))
    status, message = "ok", ""
    done = 0
    installed = _Installed(library.step_address, context_address)
    warnings, qpos, qvel = data.warning.number, data.qpos, data.qvel  # views, read each check
    # the dispatcher needs only the step and its context: the sweep step, which runs the controller
    with compiled_controller_installed(dispatch, data, cast(NativeController, installed)):
        while done < steps:
            # the next step that rollout's loop checks after: 0, 50, 100, ... or the last
            target = min(steps - 1, -(-done // WARNING_CHECK_EVERY) * WARNING_CHECK_EVERY)
            mujoco.mj_step(model, data, nstep=target - done + 1)
            done = target + 1
            if target % WARNING_CHECK_EVERY == 0:
                # rollout's instability check, its message only when something is wrong
                healthy = not warnings.any() and np.isfinite(qpos).all() and np.isfinite(qvel).all()
                problem_text = "" if healthy else instability(model, data)
                if problem_text:
                    status, message = "unstable", f"t = {target * dt:.3f} s: {problem_text}"
                    break
                message = stuck_message(log, target, stuck_window, dt)
                if message:
                    status = "stuck"
                    break
    counts = np.zeros(3, dtype=np.int_)
    best = ctypes.c_double()
    library.library.sweep_results(context_address, int(counts.ctypes.data), ctypes.addressof(best))
    if int(counts[0]) != done:
        raise RuntimeError(f"the sweep step ran {int(counts[0])} times for {done} physics steps")
    contact_steps = int(counts[1])
    clearance = best.value
    contacts = _contacts(model, pairs[: min(int(counts[2]), capacity)], dt)
    end = RunEnd(contacts, contact_steps, clearance, status, message)
    return finished_rollout(problem, scene, data, log, done, end, native=True)


def _contacts(
    model: mujoco.MjModel, pairs: np.ndarray, dt: float
) -> list[tuple[float, str, str, float]]:
    """``(t, geom, geom, dist)`` rows of the pair log, named as ``rollout`` names them."""

    def name(geom: int) -> str:
        return mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, geom) or str(geom)

    return [
        (int(step) * dt, name(int(g1)), name(int(g2)), float(dist)) for step, g1, g2, dist in pairs
    ]
