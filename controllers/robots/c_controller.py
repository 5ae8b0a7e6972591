"""The paper's controller compiled to native code (C, through the system compiler) for speed.

The closed-loop field (17) is :mod:`controllers.robots.c_field`'s: the path program
printed from its exact sympy expressions (common sub-expression elimination, sympy's
C99 printer) and the composition with the scenario's data (obstacles, gains, the
speed law), which the controller's parameters carry after its own. One library
therefore serves every scenario on a path: a sweep over obstacles, gains, robots
and starts compiles once per path. The controller chain of
:mod:`controllers.robots.differential_drive` (sampled sliding, hysteresis, speed
cap, point-offset feedback linearization, wheel kinematics and saturation) is
written once in C below, line for line the Python one. The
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
from controllers.fields.switching_law import BRAKE_DISTANCE_M, MIN_SPEED_FRACTION, NORMAL_RATE
from controllers.robots.braking_governor import (
    BISECTION_STEPS,
    ELLIPSE_GEOMETRY,
    SCALE_STEPS,
    BrakingGovernor,
)
from controllers.robots.c_build import compile_library
from controllers.robots.c_field import field_source
from controllers.robots.differential_drive import PatrolController

_DOUBLE_P = ctypes.POINTER(ctypes.c_double)

CHAIN_PARAMETERS = (
    "CAP",
    "GAIN",
    "BAND",
    "HYST",
    "OFFSET",
    "RADIUS",
    "HALF_TRACK",
    "WMAX",
    "SWITCHING",
    "SAFETY",
    "LEVEL",
    "KAPPA",
    "COMMIT",
    "GOVERNOR",
    "ALPHA",
    "YAW_MAX",
    "LATERAL_MAX",
    "WHEEL_TOP",
    "PERIOD",
    "SERVO_ERROR",
    "SPEED_ERROR",
    "ERROR_DISTANCE",
    "HEADING_DRIFT",
    "TAIL",
)
"""The chain's own parameters, in order; the field's data follows them, then (with the
braking governor) one :data:`~controllers.robots.braking_governor.ELLIPSE_GEOMETRY` row
per obstacle."""

NPARAM_CHAIN = len(CHAIN_PARAMETERS)
"""Index of the field's data in the controller's parameters (``NPARAM`` of the C)."""

_CHAIN = r"""
/* the chain of controllers.robots.differential_drive, in the same order of operations */
enum { @PARAMETERS@, NPARAM };
enum { F0X, F0Y, KX, KY, PHI, DPHI_X, DPHI_Y, BETA, P, DELTA, DBETA_X, DBETA_Y, DP_X, DP_Y,
       SHIELD, DSHIELD_X, DSHIELD_Y, NFIELD };

/* sqrt(x^2 + y^2): as controllers.fields.switching_law.length (math.hypot is not libm's hypot) */
static double norm2d(double x, double y) { return sqrt(x * x + y * y); }

static void capped(double *ux, double *uy, double cap) {
  double speed = norm2d(*ux, *uy);
  if (speed > cap) { *ux = *ux * cap / speed; *uy = *uy * cap / speed; }
}

/* controllers.fields.switching_law.safety_excess */
static double safety_excess(double ux, double uy, double dbx, double dby, double allowed) {
  return dbx * ux + dby * uy - allowed * norm2d(ux, uy);
}

/* controllers.fields.switching_law.filtered */
static void filtered(double *ux, double *uy, double dbx, double dby, double allowed) {
  double excess = dbx * *ux + dby * *uy - allowed * norm2d(*ux, *uy);
  if (excess <= 0) return;
  double norm2 = dbx * dbx + dby * dby;
  if (norm2 == 0) return;
  double scale = excess / norm2;
  *ux = *ux - scale * dbx; *uy = *uy - scale * dby;
}

/* controllers.fields.switching_law.normal_limited */
static void normal_limited(double *ux, double *uy, double p, double dpx, double dpy) {
  double norm2 = dpx * dpx + dpy * dpy;
  if (norm2 == 0) return;
  double norm = sqrt(norm2);
  double normal = (*ux * dpx + *uy * dpy) / norm;
  double limit = NORMAL_RATE * fabs(p) / norm;
  if (fabs(normal) <= limit) return;
  double excess = (normal - copysign(limit, normal)) / norm;
  *ux = *ux - excess * dpx; *uy = *uy - excess * dpy;
}

/* controllers.fields.switching_law.braking_cap */
static double braking_cap(double cap, double shield, double dbx, double dby, double level,
                          double ux, double uy) {
  double norm = norm2d(dbx, dby), speed = norm2d(ux, uy);
  if (norm == 0 || speed == 0 || !isfinite(level)) return cap;
  double heading_in = fmax(0.0, (dbx * ux + dby * uy) / (norm * speed));
  double distance = shield > 0 ? shield * (1.0 - shield / level) / norm : 0.0;
  double closeness = 1.0 - fmin(1.0, fmax(0.0, distance / BRAKE_DISTANCE_M));
  return cap * (1.0 - (1.0 - MIN_SPEED_FRACTION) * heading_in * closeness);
}

/* controllers.fields.switching_law.guarded: filter the nominal command, brake from it */
static void guarded(double *ux, double *uy, double *cap, double shield, double dbx, double dby,
                    double allowed, double level) {
  double nux = *ux, nuy = *uy;
  filtered(ux, uy, dbx, dby, allowed);
  *cap = braking_cap(*cap, shield, dbx, dby, level, nux, nuy);
}

/* controllers.robots.braking_governor.ellipse_distance: distance and unit normal */
static double ellipse_distance(double x, double y, const double *geo, double *nx, double *ny) {
  double mx = geo[0], my = geo[1], c = geo[2], s = geo[3], a = geo[4], b = geo[5];
  double dx = x - mx, dy = y - my;
  double u = c * dx + s * dy, v = -s * dx + c * dy;
  double y0 = fabs(u), y1 = fabs(v);
  double z0 = y0 / a, z1 = y1 / b;
  double g = z0 * z0 + z1 * z1 - 1.0;
  double x0, x1;
  if (g <= 0.0) {
    double gu = u / (a * a), gv = v / (b * b);
    double norm = sqrt(gu * gu + gv * gv);
    if (norm == 0.0) { *nx = 1.0; *ny = 0.0; return 0.0; }
    *nx = (c * gu - s * gv) / norm; *ny = (s * gu + c * gv) / norm;
    return 0.0;
  }
  if (y1 == 0.0) { x0 = a; x1 = 0.0; }
  else if (y0 == 0.0) { x0 = 0.0; x1 = b; }
  else {
    double r0 = (a / b) * (a / b);
    double n0 = r0 * z0;
    double s0 = z1 - 1.0;
    double s1 = sqrt(n0 * n0 + z1 * z1) - 1.0;
    double root = s0;
    for (int i = 0; i < BISECTION_STEPS; i++) {
      root = 0.5 * (s0 + s1);
      if (root == s0 || root == s1) break;
      double ratio0 = n0 / (root + r0), ratio1 = z1 / (root + 1.0);
      double value = ratio0 * ratio0 + ratio1 * ratio1 - 1.0;
      if (value > 0.0) s0 = root;
      else if (value < 0.0) s1 = root;
      else break;
    }
    x0 = r0 * y0 / (root + r0);
    x1 = y1 / (root + 1.0);
  }
  double ex = copysign(y0 - x0, u), ey = copysign(y1 - x1, v);
  double distance = sqrt(ex * ex + ey * ey);
  *nx = (c * ex - s * ey) / distance; *ny = (s * ex + c * ey) / distance;
  return distance;
}

/* controllers.robots.braking_governor.ellipse_lower_bound */
static double ellipse_lower_bound(double x, double y, const double *geo) {
  double dx = x - geo[0], dy = y - geo[1];
  double z0 = (geo[2] * dx + geo[3] * dy) / geo[4];
  double z1 = (-geo[3] * dx + geo[2] * dy) / geo[5];
  return geo[5] * (sqrt(z0 * z0 + z1 * z1) - 1.0);
}

/* controllers.robots.braking_governor.BrakingGovernor.certified */
static int certified(const double *prm, const double *geo, long count, double x, double y,
                     double theta, const double *wheels, double cl, double cr,
                     const double *bounds, double *exact, int *known) {
  double r = prm[RADIUS], half = prm[HALF_TRACK];
  double ratio = prm[OFFSET] * r / (2.0 * half);
  double turning = r / (2.0 * half);
  double es = prm[SERVO_ERROR];
  double forward = 0.5 * r * (cl + cr);
  double lateral = ratio * (cr - cl);
  double norm = sqrt(forward * forward + lateral * lateral);
  double fw = 0.5 * r * (wheels[0] + wheels[1]);
  double lw = ratio * (wheels[1] - wheels[0]);
  double measured = sqrt(fw * fw + lw * lw);
  double yaw = fabs(turning * (cr - cl));
  double yaw_now = fmax(yaw, fabs(turning * (wheels[1] - wheels[0])));
  double largest = fmax(fabs(cl), fabs(cr));
  double step = prm[ALPHA] * prm[PERIOD];
  double n = 0.0, braking = 0.0;
  if (largest > 0.0) {
    double q = step / largest;
    n = ceil(largest / step) - 1.0;
    braking = n - q * n * (n + 1.0) * 0.5;
  }
  double travel = prm[PERIOD] * (fmax(measured, norm) + norm * braking);
  double error = fmin(prm[PERIOD] * prm[SPEED_ERROR] * (n + 2.0), prm[ERROR_DISTANCE]) + prm[TAIL];
  double reach = travel + error;
  double spread = 1.0;
  if (norm > 0.0) {
    double gap = sqrt((fw - forward) * (fw - forward) + (lw - lateral) * (lw - lateral));
    double duration = prm[PERIOD] * (n + 2.0) + es / prm[ALPHA];
    double drift = fmin((r * es / half) * duration, prm[HEADING_DRIFT]);
    double turn = prm[PERIOD] * (yaw_now + yaw * braking) + drift;
    spread = (gap + prm[SPEED_ERROR]) / norm + turn;
  }
  double c = cos(theta), s = sin(theta);
  double vx = forward * c - lateral * s, vy = forward * s + lateral * c;
  for (long i = 0; i < count; i++) {
    const double *g = geo + NGEOMETRY * i;
    if (bounds[i] > reach) continue;
    if (!known[i]) {
      exact[3 * i] = ellipse_distance(x, y, g, &exact[3 * i + 1], &exact[3 * i + 2]);
      known[i] = 1;
    }
    double distance = exact[3 * i], nx = exact[3 * i + 1], ny = exact[3 * i + 2];
    double closing = 1.0;
    if (spread < 1.0) closing = fmin(1.0, fmax(0.0, -(nx * vx + ny * vy) / norm) + spread);
    if (distance <= travel * closing + error) return 0;
  }
  return 1;
}

/* controllers.robots.braking_governor.BrakingGovernor.command: out[3] = braking (1/0) */
static void governed(const double *prm, double x, double y, double theta, const double *wheels,
                     const double *previous, double *left, double *right, double *braking) {
  long count = (long)prm[NPARAM + NHEADER - 1];
  const double *geo = prm + NPARAM + NHEADER + NROW * count;
  double l = *left, rr = *right;
  double top = fmax(fabs(l), fabs(rr));
  if (top > prm[WHEEL_TOP]) {
    double scale = prm[WHEEL_TOP] / top;
    l = l * scale; rr = rr * scale;
  }
  double yaw = prm[RADIUS] * (rr - l) / (2.0 * prm[HALF_TRACK]);
  if (fabs(yaw) > prm[YAW_MAX]) {
    double scale = prm[YAW_MAX] / fabs(yaw);
    l = l * scale; rr = rr * scale; yaw = yaw * scale;
  }
  double lateral = fabs(0.5 * prm[RADIUS] * (l + rr) * yaw);
  if (lateral > prm[LATERAL_MAX]) {
    double scale = sqrt(prm[LATERAL_MAX] / lateral);
    l = l * scale; rr = rr * scale;
  }
  /* the distances depend on P alone: computed once a step, the exact ones when needed */
  long slots = count > 0 ? count : 1;
  double bounds[slots], exact[3 * slots];
  int known[slots];
  for (long i = 0; i < count; i++) {
    bounds[i] = ellipse_lower_bound(x, y, geo + NGEOMETRY * i);
    known[i] = 0;
  }
  for (int k = 0; k < SCALE_STEPS + 1; k++) {
    if (certified(prm, geo, count, x, y, theta, wheels, l, rr, bounds, exact, known)) {
      *left = l; *right = rr; *braking = 0.0;
      return;
    }
    l = 0.5 * l; rr = 0.5 * rr;
  }
  double largest = fmax(fabs(previous[0]), fabs(previous[1]));
  double step = prm[ALPHA] * prm[PERIOD];
  if (largest <= step) { *left = 0.0; *right = 0.0; }
  else {
    double scale = 1.0 - step / largest;
    *left = previous[0] * scale; *right = previous[1] * scale;
  }
  *braking = 1.0;
}

/* state[0]: the branch in force (0: none yet / sliding); state[1]: committed (robust rule);
   state[2], state[3]: the governor's last wheel commands;
   wheels: the measured wheel speeds (the governor's input); out: left, right, sigma, braking */
void patrol_command(const double *prm, double x, double y, double theta,
                    double *state, const double *wheels, double *out) {
  double v[NFIELD];
  field(prm + NPARAM, x, y, v);
  double F0x = v[F0X], F0y = v[F0Y], Kx = v[KX], Ky = v[KY], phi = v[PHI];
  normal_limited(&F0x, &F0y, v[P], v[DP_X], v[DP_Y]);
  double dpx = v[DPHI_X], dpy = v[DPHI_Y];
  double cap = prm[CAP], ux, uy, sigma;
  int safety = prm[SAFETY] != 0.0;
  double allowed = 0.0, dbx = 0.0, dby = 0.0;
  if (safety) {
    allowed = prm[KAPPA] * (prm[LEVEL] - v[SHIELD]);
    dbx = v[DSHIELD_X]; dby = v[DSHIELD_Y];
  }
  if (prm[SWITCHING] == 0.0) {
    ux = F0x + Kx; uy = F0y + Ky;
    if (safety) guarded(&ux, &uy, &cap, v[SHIELD], dbx, dby, allowed, prm[LEVEL]);
    capped(&ux, &uy, cap); sigma = 1.0;
  } else {
    double nF0 = dpx * F0x + dpy * F0y;
    double nK = dpx * Kx + dpy * Ky;
    double g2 = dpx * dpx + dpy * dpy;
    int slid = 0;
    if (state[1] == 0.0 && nK > 0 && nF0 + nK > 0 && 0 > nF0 - nK
        && phi * phi < prm[BAND] * prm[BAND] * g2) {
      sigma = -nF0 / nK;
      ux = F0x + sigma * Kx; uy = F0y + sigma * Ky;
      if (!safety || safety_excess(ux, uy, dbx, dby, allowed) < 0) {
        capped(&ux, &uy, cap);
        double pull = prm[GAIN] * phi / g2;
        ux = ux - pull * dpx; uy = uy - pull * dpy;
        if (safety) guarded(&ux, &uy, &cap, v[SHIELD], dbx, dby, allowed, prm[LEVEL]);
        capped(&ux, &uy, cap);
        state[0] = 0.0;
        slid = 1;
      } else {
        state[0] = prm[COMMIT]; state[1] = 1.0;
      }
    }
    if (!slid) {
      double rule = phi <= 0 ? 1.0 : -1.0;
      int clear = phi * phi > prm[HYST] * prm[HYST] * g2;
      if (state[1] != 0.0) {
        if (rule == state[0] && clear) state[1] = 0.0;
      } else if (state[0] == 0.0 || clear) {
        state[0] = rule;
      }
      sigma = state[0];
      ux = F0x + sigma * Kx; uy = F0y + sigma * Ky;
      if (safety) guarded(&ux, &uy, &cap, v[SHIELD], dbx, dby, allowed, prm[LEVEL]);
      capped(&ux, &uy, cap);
    }
  }
  double c = cos(theta), s = sin(theta);
  double speed = ux * c + uy * s, omega = (-ux * s + uy * c) / prm[OFFSET];
  double left = (speed - omega * prm[HALF_TRACK]) / prm[RADIUS];
  double right = (speed + omega * prm[HALF_TRACK]) / prm[RADIUS];
  double largest = fmax(fabs(left), fabs(right));
  if (largest > prm[WMAX]) {
    double scale = prm[WMAX] / largest;
    left = left * scale; right = right * scale;
  }
  out[3] = 0.0;
  if (prm[GOVERNOR] != 0.0) {
    governed(prm, x, y, theta, wheels, state + 2, &left, &right, &out[3]);
    state[2] = left; state[3] = right;
  }
  out[0] = left; out[1] = right; out[2] = sigma;
}

/* One rollout's context: which MjData arrays the step reads and writes, the branch
   state, the trajectory log. Allocated by the caller (patrol_ctx_size bytes), one per
   rollout, so any number of rollouts run at once (in threads) without sharing state. */
struct patrol_ctx {
  const double *prm, *site, *xmat, *qvel;
  double *ctrl, *state, *log;
  long left, right, left_dof, right_dof, decimation, capacity, calls;
  double last[4];
};

long patrol_ctx_size(void) { return (long)sizeof(struct patrol_ctx); }

void patrol_bind(struct patrol_ctx *ctx, const double *prm, const double *site,
                 const double *xmat, const double *qvel, double *ctrl, long left, long right,
                 long left_dof, long right_dof, double *state, double *log, long capacity,
                 long decimation) {
  ctx->prm = prm; ctx->site = site; ctx->xmat = xmat; ctx->qvel = qvel; ctx->ctrl = ctrl;
  ctx->left = left; ctx->right = right; ctx->left_dof = left_dof; ctx->right_dof = right_dof;
  ctx->state = state; ctx->log = log;
  ctx->capacity = capacity; ctx->decimation = decimation; ctx->calls = 0;
  ctx->last[0] = ctx->last[1] = 0.0; ctx->last[2] = 1.0; ctx->last[3] = 0.0;
}

long patrol_calls(const struct patrol_ctx *ctx) { return ctx->calls; }

/* the field alone: the outputs of controllers.fields.supervisory.FIELD_OUTPUTS (for the tests) */
void patrol_field(const double *prm, double x, double y, double *out) {
  field(prm + NPARAM, x, y, out);
}

/* One control step of one rollout: MuJoCo's control callback (through the dispatcher of
   controllers.robots.c_dispatch) calls it inside mj_step, after the kinematics of the
   current state; it logs the state and (every `decimation` calls) the command. */
void patrol_step(void *opaque) {
  struct patrol_ctx *ctx = (struct patrol_ctx *)opaque;
  double x = ctx->site[0], y = ctx->site[1];
  double theta = atan2(ctx->xmat[3], ctx->xmat[0]);
  if (ctx->calls % ctx->decimation == 0) {
    double wheels[2] = {ctx->qvel[ctx->left_dof], ctx->qvel[ctx->right_dof]};
    patrol_command(ctx->prm, x, y, theta, ctx->state, wheels, ctx->last);
    ctx->ctrl[ctx->left] = ctx->last[0];
    ctx->ctrl[ctx->right] = ctx->last[1];
  }
  if (ctx->calls < ctx->capacity) {
    double *row = ctx->log + 6 * ctx->calls;
    row[0] = x; row[1] = y; row[2] = theta; row[3] = ctx->last[2];
    row[4] = ctx->ctrl[ctx->left]; row[5] = ctx->ctrl[ctx->right];
  }
  ctx->calls++;
}
"""

_CHAIN = _CHAIN.replace("@PARAMETERS@", ", ".join(CHAIN_PARAMETERS))

LOG_COLUMNS = ("x", "y", "theta", "sigma", "left", "right")
"""Columns of the trajectory log the callback fills (one row per physics step)."""


def controller_source(controller: PatrolController) -> str:
    """The whole C translation unit."""
    constants = (
        f"#define NHEADER {len(FIELD_HEADER)}\n"
        f"#define NROW {len(OBSTACLE_DATA)}\n"
        f"#define NGEOMETRY {len(ELLIPSE_GEOMETRY)}\n"
        f"#define BISECTION_STEPS {BISECTION_STEPS}\n"
        f"#define SCALE_STEPS {SCALE_STEPS}\n"
        f"#define BRAKE_DISTANCE_M {BRAKE_DISTANCE_M!r}\n"
        f"#define MIN_SPEED_FRACTION {MIN_SPEED_FRACTION!r}\n"
        f"#define NORMAL_RATE {NORMAL_RATE!r}\n"
    )
    program = controller.field.program
    return "#include <math.h>\n" + constants + "\n" + field_source(program) + "\n" + _CHAIN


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
        self.params = np.array(
            [
                controller.speed_cap,
                controller.sliding_gain,
                controller.band,
                controller.hysteresis,
                controller.offset,
                drive.wheel_radius,
                0.5 * drive.track_width,
                drive.max_wheel_speed,
                1.0 if controller.field.has_switching else 0.0,
                0.0 if safety is None else 1.0,
                0.0 if safety is None else safety.level,
                0.0 if safety is None else safety.rate,
                controller.field.commit_sign,
                *governor_parameters(controller.governor),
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
        self._state = np.zeros(4)
        self._out = np.zeros(4)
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
        out = self._out
        self.braking = bool(out[3])
        return float(out[0]), float(out[1]), float(out[2])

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
    ) -> None:
        """Point this controller's context at ``MjData`` arrays and a log ``(capacity, 6)``.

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
    """The compiled twin of ``controller``, or ``None`` (no compiler, or disabled)."""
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
    return NativeController(controller, library)
