/* The paper's controller chain (controllers.robots.differential_drive), line for line the
   Python one: the sampled sliding, hysteresis, speed cap, safety filter, point-offset
   feedback linearization, wheel saturation, then the braking governor; the rollout's
   context and control step. `field` (field_composition.c) and `governed`
   (braking_governor.c) come before this file in the translation unit. */
#include <math.h>
#include <stddef.h>
#ifndef PATROL_LAYOUT_H
#include "patrol_layout.h" /* printed by controllers.robots.c_layout */
#endif
#ifndef PATROL_FIELD
static void field(const double *fp, double x, double y, double *out);
#endif
#ifndef PATROL_GOVERNOR
static void governed(const double *prm, double x, double y, double theta, const double *wheels,
                     const double *previous, const double *approach, double *left,
                     double *right, double *braking);
#endif
/* the chain of controllers.robots.differential_drive, in the same order of operations */

/* sqrt(x^2 + y^2): as controllers.fields.switching_law.length (math.hypot is not libm's hypot) */
static double norm2d(double x, double y) { return sqrt(x * x + y * y); }

static void capped(double *ux, double *uy, double cap) {
  double speed = norm2d(*ux, *uy);
  if (speed > cap) { *ux = *ux * cap / speed; *uy = *uy * cap / speed; }
}

/* controllers.fields.switching_law.approach_first: the patrol share shortened where the
   speed cap would stall the approach to the path */
static void approach_first(double F0x, double F0y, double Kx, double Ky, double sigma,
                           double cap, double p, double dpx, double dpy, double rate,
                           double *ux, double *uy) {
  *ux = F0x + sigma * Kx; *uy = F0y + sigma * Ky;
  double norm2 = dpx * dpx + dpy * dpy;
  if (norm2d(*ux, *uy) <= cap || norm2 == 0) return;
  double k = (F0x * dpx + F0y * dpy) / norm2;
  double nx = k * dpx + sigma * Kx, ny = k * dpy + sigma * Ky;
  double bound = fmax(cap, norm2d(nx, ny)) / APPROACH_SHARE;
  if (norm2d(*ux, *uy) <= bound) return;
  double tx = F0x - k * dpx, ty = F0y - k * dpy;
  double norm = sqrt(norm2);
  double limit = rate * fabs(p) / norm;
  if (fabs(k) * norm > limit) {
    k = copysign(limit, k) / norm;
    nx = k * dpx + sigma * Kx; ny = k * dpy + sigma * Ky;
    bound = fmax(cap, norm2d(nx, ny)) / APPROACH_SHARE;
  }
  double a = tx * tx + ty * ty;
  double b = nx * tx + ny * ty;
  double c = nx * nx + ny * ny - bound * bound;
  double s = fmin(1.0, fmax(0.0, (-b + sqrt(b * b - a * c)) / a));
  *ux = nx + s * tx; *uy = ny + s * ty;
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

/* controllers.fields.passing.closing_gate */
static double closing_gate(double tx, double ty, double nx, double ny, double vx, double vy,
                           double speed) {
  if (speed <= 0) return 0.0;
  double scale = PASSING_ONSET * speed;
  double closing = (nx * (speed * tx - vx) + ny * (speed * ty - vy)) / scale;
  double along = (tx * vx + ty * vy) / scale;
  return fmin(1.0, fmax(0.0, closing)) * (1.0 - fmin(1.0, fmax(0.0, along)));
}

/* controllers.fields.passing.passing_filtered: filtered_moving plus the keep-right turn of a
   fleet's robot; view = (share, nx, ny, vx, vy, tx, ty, pace), share > 0 near another robot */
static void passing_filtered(double *ux, double *uy, double dbx, double dby, double allowed,
                             double rate, const double *view) {
  double speed = norm2d(*ux, *uy);
  double norm2 = dbx * dbx + dby * dby;
  if (norm2 == 0) return;
  double vx = *ux, vy = *uy;
  double excess = dbx * *ux + dby * *uy + rate - allowed * speed;
  if (excess > 0) {
    double scale = excess / norm2;
    vx = *ux - scale * dbx; vy = *uy - scale * dby;
  }
  double share = view[0];
  if (share <= 0) { *ux = vx; *uy = vy; return; }
  share = share * closing_gate(view[5], view[6], view[1], view[2], view[3], view[4], view[7]);
  if (share <= 0) { *ux = vx; *uy = vy; return; }
  double norm = sqrt(norm2);
  double ex = dby / norm, ey = -dbx / norm;
  double normal = (vx * dbx + vy * dby) / norm;
  double along = vx * ex + vy * ey;
  double limit = fmin(sqrt(fmax(0.0, speed * speed - normal * normal)), view[7]);
  double wanted = fmax(along, share * limit);
  *ux = vx + (wanted - along) * ex; *uy = vy + (wanted - along) * ey;
}

/* controllers.fields.switching_law.guarded: filter the nominal command, brake from it (a
   fleet's robot: the filter with the keep-right turn, view = prm + PASS_SHARE) */
static void guarded(double *ux, double *uy, double *cap, double shield, double dbx, double dby,
                    double allowed, double level, const double *view) {
  double nux = *ux, nuy = *uy;
  if (view[0] > 0)
    passing_filtered(ux, uy, dbx, dby, allowed, 0.0, view);
  else
    filtered(ux, uy, dbx, dby, allowed);
  *cap = braking_cap(*cap, shield, dbx, dby, level, nux, nuy);
}

/* PatrolController.virtual_command on the field values v: the capped command (ux, uy);
   returns sigma. state[STATE_BRANCH]: the branch in force (0: none yet / sliding);
   state[STATE_COMMITTED]: committed (robust rule) */
static double chain_virtual(const double *prm, const double *v, double *state, double *ux_out,
                            double *uy_out) {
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
    approach_first(F0x, F0y, Kx, Ky, 1.0, cap, v[P], v[DP_X], v[DP_Y], prm[APPROACH_RATE], &ux,
                   &uy);
    if (safety) guarded(&ux, &uy, &cap, v[SHIELD], dbx, dby, allowed, prm[LEVEL], prm + PASS_SHARE);
    capped(&ux, &uy, cap); sigma = 1.0;
  } else {
    double nF0 = dpx * F0x + dpy * F0y;
    double nK = dpx * Kx + dpy * Ky;
    double g2 = dpx * dpx + dpy * dpy;
    int slid = 0;
    if (state[STATE_COMMITTED] == 0.0 && nK > 0 && nF0 + nK > 0 && 0 > nF0 - nK
        && phi * phi < prm[BAND] * prm[BAND] * g2) {
      sigma = -nF0 / nK;
      ux = F0x + sigma * Kx; uy = F0y + sigma * Ky;
      if (!safety || safety_excess(ux, uy, dbx, dby, allowed) < 0) {
        capped(&ux, &uy, cap);
        double pull = prm[GAIN] * phi / g2;
        ux = ux - pull * dpx; uy = uy - pull * dpy;
        if (safety) guarded(&ux, &uy, &cap, v[SHIELD], dbx, dby, allowed, prm[LEVEL], prm + PASS_SHARE);
        capped(&ux, &uy, cap);
        state[STATE_BRANCH] = 0.0;
        slid = 1;
      } else {
        state[STATE_BRANCH] = prm[COMMIT]; state[STATE_COMMITTED] = 1.0;
      }
    }
    if (!slid) {
      double rule = phi <= 0 ? 1.0 : -1.0;
      int clear = phi * phi > prm[HYST] * prm[HYST] * g2;
      if (state[STATE_COMMITTED] != 0.0) {
        if (rule == state[STATE_BRANCH] && clear) state[STATE_COMMITTED] = 0.0;
      } else if (state[STATE_BRANCH] == 0.0 || clear) {
        state[STATE_BRANCH] = rule;
      }
      sigma = state[STATE_BRANCH];
      approach_first(F0x, F0y, Kx, Ky, sigma, cap, v[P], v[DP_X], v[DP_Y], prm[APPROACH_RATE],
                     &ux, &uy);
      if (safety) guarded(&ux, &uy, &cap, v[SHIELD], dbx, dby, allowed, prm[LEVEL], prm + PASS_SHARE);
      capped(&ux, &uy, cap);
    }
  }
  *ux_out = ux; *uy_out = uy;
  return sigma;
}

/* PatrolController.wheel_command after the virtual command (ux, uy): the wheels, saturated,
   and the governor (approach: per obstacle its edge speed, NULL: every obstacle static).
   state[STATE_LEFT], state[STATE_RIGHT]: the governor's last wheel commands; wheels: the
   measured wheel speeds (the governor's input); out: left, right, sigma, braking */
static void chain_wheels(const double *prm, double x, double y, double theta, double ux,
                         double uy, double sigma, double *state, const double *wheels,
                         const double *approach, double *out) {
  double c = cos(theta), s = sin(theta);
  double speed = ux * c + uy * s, omega = (-ux * s + uy * c) / prm[OFFSET];
  double left = (speed - omega * prm[HALF_TRACK]) / prm[RADIUS];
  double right = (speed + omega * prm[HALF_TRACK]) / prm[RADIUS];
  double largest = fmax(fabs(left), fabs(right));
  if (largest > prm[WMAX]) {
    double scale = prm[WMAX] / largest;
    left = left * scale; right = right * scale;
  }
  out[CMD_BRAKING] = 0.0;
  if (prm[GOVERNOR] != 0.0) {
    governed(prm, x, y, theta, wheels, state + STATE_LEFT, approach, &left, &right,
             &out[CMD_BRAKING]);
    state[STATE_LEFT] = left; state[STATE_RIGHT] = right;
  }
  out[CMD_LEFT] = left; out[CMD_RIGHT] = right; out[CMD_SIGMA] = sigma;
}

/* one command of the static chain (PatrolController.wheel_command) */
void patrol_command(const double *prm, double x, double y, double theta,
                    double *state, const double *wheels, double *out) {
  double v[NFIELD], ux, uy;
  field(prm + NPARAM, x, y, v);
  double sigma = chain_virtual(prm, v, state, &ux, &uy);
  chain_wheels(prm, x, y, theta, ux, uy, sigma, state, wheels, NULL, out);
}

/* One rollout's context: which MjData arrays the step reads and writes, the branch
   state, the trajectory log. Allocated by the caller (patrol_ctx_size bytes), one per
   rollout, so any number of rollouts run at once (in threads) without sharing state. */
struct patrol_ctx {
  const double *prm, *site, *xmat, *qvel;
  double *ctrl, *state, *log;
  long left, right, left_dof, right_dof, decimation, capacity, calls;
  double last[NCMD];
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
  ctx->last[CMD_LEFT] = ctx->last[CMD_RIGHT] = 0.0; ctx->last[CMD_SIGMA] = 1.0; ctx->last[CMD_BRAKING] = 0.0;
}

long patrol_calls(const struct patrol_ctx *ctx) { return ctx->calls; }

/* the field alone: the outputs of controllers.fields.supervisory.FIELD_OUTPUTS (for the tests) */
void patrol_field(const double *prm, double x, double y, double *out) {
  field(prm + NPARAM, x, y, out);
}

/* One control step of one rollout: MuJoCo's control callback (through the dispatcher of
   controllers.robots.c_dispatch) calls it inside mj_step, after the kinematics of the
   current state; it logs the state and (every `decimation` calls) the command. */
typedef void (*command_fn)(void *owner, double x, double y, double theta, const double *wheels);

static void control_step(struct patrol_ctx *ctx, command_fn command, void *owner) {
  double x = ctx->site[0], y = ctx->site[1];
  double theta = atan2(ctx->xmat[3], ctx->xmat[0]);
  if (ctx->calls % ctx->decimation == 0) {
    double wheels[2] = {ctx->qvel[ctx->left_dof], ctx->qvel[ctx->right_dof]};
    command(owner, x, y, theta, wheels);
    ctx->ctrl[ctx->left] = ctx->last[CMD_LEFT];
    ctx->ctrl[ctx->right] = ctx->last[CMD_RIGHT];
  }
  if (ctx->calls < ctx->capacity) {
    double *row = ctx->log + NLOG * ctx->calls;
    row[LOG_X] = x; row[LOG_Y] = y; row[LOG_THETA] = theta; row[LOG_SIGMA] = ctx->last[CMD_SIGMA];
    row[LOG_LEFT] = ctx->ctrl[ctx->left]; row[LOG_RIGHT] = ctx->ctrl[ctx->right];
  }
  ctx->calls++;
}

static void static_command(void *owner, double x, double y, double theta,
                           const double *wheels) {
  struct patrol_ctx *ctx = (struct patrol_ctx *)owner;
  patrol_command(ctx->prm, x, y, theta, ctx->state, wheels, ctx->last);
}

void patrol_step(void *opaque) { control_step((struct patrol_ctx *)opaque, static_command, opaque); }
