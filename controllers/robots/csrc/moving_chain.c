/* The chain among moving obstacles: controllers.robots.moving_controller's
   MovingPatrolController, line for line (the Python and C agree bit for bit, tested).
   At each control step the obstacles' rows of the step's time (motions.c) replace the
   field's rows and the governor's rows in the controller's own copy of its parameters;
   the field on them (field_composition.c) plus the time terms
   (controllers.fields.moving_field.time_terms), the static chain (patrol_chain.c), the
   moving filter (controllers.fields.switching_law.filtered_moving) and the governor
   with each obstacle's edge speed. patrol_chain.c and motions.c come before this file. */
#include <math.h>
#include <stddef.h>
#ifndef PATROL_LAYOUT_H
#include "patrol_layout.h" /* printed by controllers.robots.c_layout */
#endif

/* controllers.fields.moving_field.time_terms: dh/dt, dphi/dt, dbeta/dt at (x, y) for
   g = (gx, gy), on the field rows of fp and their rates (NRATE per obstacle) */
static void time_terms(const double *fp, const double *rates, double x, double y, double gx,
                       double gy, double *out) {
  double ht = 0.0, bt = 0.0, gtx = 0.0, gty = 0.0;
  long count = (long)fp[FCOUNT], barrier = (long)fp[FBARRIER];
  for (long i = 0; i < count; i++) {
    const double *o = fp + FHEAD + NOBSTACLE * i, *r = rates + NRATE * i;
    double dx = x - o[O_MX], dy = y - o[O_MY];
    double e00 = o[O_E00], e01 = o[O_E01], e11 = o[O_E11], c = o[O_WEIGHT];
    double vx = r[R_DMX], vy = r[R_DMY], d00 = r[R_DE00], d01 = r[R_DE01], d11 = r[R_DE11];
    double w = e00 * dx * dx + 2.0 * e01 * dx * dy + e11 * dy * dy - o[O_RHO2];
    double wx = 2.0 * (e00 * dx + e01 * dy), wy = 2.0 * (e01 * dx + e11 * dy);
    double wt = d00 * dx * dx + 2.0 * d01 * dx * dy + d11 * dy * dy - (wx * vx + wy * vy);
    double wtx = 2.0 * (d00 * dx + d01 * dy) - 2.0 * (e00 * vx + e01 * vy);
    double wty = 2.0 * (d01 * dx + d11 * dy) - 2.0 * (e01 * vx + e11 * vy);
    double inv2 = 1.0 / (w * w);
    double inv3 = inv2 / w;
    ht = ht - c * wt * inv2;
    if (i < barrier) {
      bt = bt - wt * inv2;
      gtx = gtx - (wtx * inv2 - 2.0 * wx * wt * inv3);
      gty = gty - (wty * inv2 - 2.0 * wy * wt * inv3);
    }
  }
  out[T_DSHIELD_DT] = ht; out[T_DPHI_DT] = gtx * gx + gty * gy; out[T_DBETA_DT] = bt;
}

/* controllers.fields.switching_law.filtered_moving: grad h . v + dh/dt <= allowed |u| */
static void filtered_moving(double *ux, double *uy, double dbx, double dby, double allowed,
                            double rate) {
  double excess = dbx * *ux + dby * *uy + rate - allowed * norm2d(*ux, *uy);
  if (excess <= 0) return;
  double norm2 = dbx * dbx + dby * dby;
  if (norm2 == 0) return;
  double scale = excess / norm2;
  *ux = *ux - scale * dbx; *uy = *uy - scale * dby;
}

/* the field and its time terms at (x, y) on the rows in prm: out = NFIELD then NTIME values */
void patrol_moving_field(const double *prm, const double *rates, double x, double y,
                         double *out) {
  double pv[NPATH];
  path_field(x, y, pv);
  field_at(prm + NPARAM, x, y, pv, out);
  time_terms(prm + NPARAM, rates, x, y, pv[PATH_GX], pv[PATH_GY], out + NFIELD);
}

/* the rows of time t into prm (the field's and, with the governor, the governor's) and
   rates, from the motion table mt (as many obstacles as the field avoids) */
void patrol_moving_rows(const double *mt, double t, double *prm, double *rates) {
  double *fp = prm + NPARAM;
  long count = (long)fp[FCOUNT];
  if (count != (long)mt[MT_COUNT]) return; /* the Python side checks the counts */
  double *geometry = prm[GOVERNOR] != 0.0 ? fp + FHEAD + NOBSTACLE * count : NULL;
  patrol_motion_rows(mt, t, fp + FHEAD, rates, geometry);
}

/* one command of MovingPatrolController.wheel_command on the rows in prm (approach: per
   obstacle its edge speed) */
void patrol_moving_command(const double *prm, const double *rates, const double *approach,
                           double x, double y, double theta, double *state,
                           const double *wheels, double *out) {
  double v[NFIELD + NTIME], ux, uy;
  patrol_moving_field(prm, rates, x, y, v);
  double sigma = chain_virtual(prm, v, state, &ux, &uy);
  if (prm[SAFETY] != 0.0) {
    double allowed = prm[KAPPA] * (prm[LEVEL] - v[SHIELD]);
    filtered_moving(&ux, &uy, v[DSHIELD_X], v[DSHIELD_Y], allowed, v[NFIELD + T_DSHIELD_DT]);
  }
  chain_wheels(prm, x, y, theta, ux, uy, sigma, state, wheels, approach, out);
}

/* One rollout's moving controller: the static context first (patrol_bind and patrol_calls
   read it), the motion table, the parameters it rewrites, the rates, the edge speeds, the
   physics time step (s): control step k is for t = k dt. */
struct moving_ctx {
  struct patrol_ctx base;
  const double *mt, *approach;
  double *prm, *rates;
  double dt;
};

long moving_ctx_size(void) { return (long)sizeof(struct moving_ctx); }

/* after patrol_bind(&ctx->base, prm, ...) */
void moving_bind(struct moving_ctx *ctx, const double *mt, double *prm, double *rates,
                 const double *approach, double dt) {
  ctx->mt = mt; ctx->prm = prm; ctx->rates = rates; ctx->approach = approach; ctx->dt = dt;
}

static void moving_command(void *owner, double x, double y, double theta,
                           const double *wheels) {
  struct moving_ctx *ctx = (struct moving_ctx *)owner;
  patrol_moving_rows(ctx->mt, (double)ctx->base.calls * ctx->dt, ctx->prm, ctx->rates);
  patrol_moving_command(ctx->prm, ctx->rates, ctx->approach, x, y, theta, ctx->base.state,
                        wheels, ctx->base.last);
}

/* one control step among moving obstacles (patrol_step with the rows of the step's time) */
void moving_step(void *opaque) {
  struct moving_ctx *ctx = (struct moving_ctx *)opaque;
  control_step(&ctx->base, moving_command, opaque);
}
