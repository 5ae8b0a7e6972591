/* The fleet's control step: controllers.fleet.controller's FleetController and
   FleetPatrolController, line for line (the Python and C agree, tested). At each control
   step, from the robots' points and headings of that instant: the points' velocities since
   the last control step, the shared loop's phases, the slot errors and the speed factors
   (controllers.fleet.phase), then for each robot in order the others' discs into its own
   copy of its parameters (field rows, rates, governor rows) and its command
   (fleet_command). patrol_chain.c and moving_chain.c come before this file. A robot on its
   own path has its own library: the step calls each robot's fleet_command through a
   pointer (the layout is the same in every library). */
#include <math.h>
#include <stddef.h>
#ifndef PATROL_LAYOUT_H
#include "patrol_layout.h" /* printed by controllers.robots.c_layout */
#endif

#define FLEET_MAX 32 /* patrolnav_mj.scenarios.files.MAX_ROBOTS */

/* controllers.fields.passing.disc_view: (share, nx, ny, vx, vy) of the discs (rows from
   `first` on, their rates) at (x, y) into view */
static void disc_view(const double *fp, const double *rates, long first, double x, double y,
                      double dsx, double dsy, double *view) {
  double gx = 0.0, gy = 0.0, total = 0.0, vx = 0.0, vy = 0.0;
  long count = (long)fp[FCOUNT];
  for (long i = first; i < count; i++) {
    const double *o = fp + FHEAD + NOBSTACLE * i, *r = rates + NRATE * i;
    double dx = x - o[O_MX], dy = y - o[O_MY];
    double w = dx * dx + dy * dy - o[O_RHO2];
    double inv2 = 1.0 / (w * w);
    double tx = o[O_WEIGHT] * 2.0 * dx * inv2, ty = o[O_WEIGHT] * 2.0 * dy * inv2;
    gx = gx - tx; gy = gy - ty;
    double size = norm2d(tx, ty);
    total = total + size;
    vx = vx + size * r[R_DMX]; vy = vy + size * r[R_DMY];
  }
  double discs = norm2d(gx, gy), rest = norm2d(dsx - gx, dsy - gy), both = discs + rest;
  if (both <= 0 || discs <= 0) {
    view[0] = view[1] = view[2] = view[3] = view[4] = 0.0;
    return;
  }
  view[0] = discs / both; view[1] = gx / discs; view[2] = gy / discs;
  view[3] = vx / total; view[4] = vy / total;
}

/* controllers.fields.passing.patrol_direction: into t[0], t[1] */
static void patrol_direction(double dpx, double dpy, double side, double *t) {
  double norm = norm2d(dpx, dpy);
  if (norm == 0) { t[0] = t[1] = 0.0; return; }
  t[0] = -side * dpy / norm; t[1] = side * dpx / norm;
}

/* controllers.fields.passing.passing_share */
static double passing_share(double discs, double shield, double norm, double level) {
  if (norm == 0 || discs <= 0) return 0.0;
  double distance = shield > 0 ? shield * (1.0 - shield / level) / norm : 0.0;
  return discs * (1.0 - fmin(1.0, fmax(0.0, distance / BRAKE_DISTANCE_M)));
}

/* one command of a fleet's robot (FleetPatrolController.wheel_command) on the rows in prm:
   the field and its time terms, the keep-right view into prm[PASS_SHARE ..], the chain, the
   moving filter with the turn, the wheels and the governor (approach: per row its speed) */
void fleet_command(double *prm, const double *rates, const double *approach, long statics,
                   long scaled, double x, double y, double theta, double *state,
                   const double *wheels, double *out) {
  double v[NFIELD + NTIME], ux, uy;
  patrol_moving_field(prm, rates, x, y, v);
  double *view = prm + PASS_SHARE;
  view[0] = view[1] = view[2] = view[3] = view[4] = view[5] = view[6] = view[7] = 0.0;
  if (prm[SAFETY] != 0.0) {
    disc_view(prm + NPARAM, rates, statics, x, y, v[DSHIELD_X], v[DSHIELD_Y], view);
    view[0] = passing_share(view[0], v[SHIELD], norm2d(v[DSHIELD_X], v[DSHIELD_Y]), prm[LEVEL]);
    patrol_direction(v[DP_X], v[DP_Y], prm[PASS_SIDE], view + 5);
    view[7] = fabs(prm[NPARAM + scaled]);
  }
  double sigma = chain_virtual(prm, v, state, &ux, &uy);
  if (prm[SAFETY] != 0.0) {
    double allowed = prm[KAPPA] * (prm[LEVEL] - v[SHIELD]);
    passing_filtered(&ux, &uy, v[DSHIELD_X], v[DSHIELD_Y], allowed, v[NFIELD + T_DSHIELD_DT],
                     view);
  }
  view[0] = view[1] = view[2] = view[3] = view[4] = view[5] = view[6] = view[7] = 0.0;
  chain_wheels(prm, x, y, theta, ux, uy, sigma, state, wheels, approach, out);
}

typedef void (*fleet_command_fn)(double *prm, const double *rates, const double *approach,
                                 long statics, long scaled, double x, double y, double theta,
                                 double *state, const double *wheels, double *out);

/* one robot of the fleet: its library's fleet_command, its parameters (rewritten), rates,
   approach speeds, branch state, the MjData arrays it reads and writes */
struct fleet_member {
  fleet_command_fn command;
  double *prm, *rates, *state;
  const double *approach, *site, *xmat, *qvel, *radii;
  double *ctrl;
  long left, right, left_dof, right_dof, statics, scaled, shared;
  double base; /* the header entry the factor scales, at factor 1 */
  double last[NCMD];
};

/* the shared loop (controllers.fleet.phase.LoopTable): npoints samples (x, y), their arc */
struct fleet_loop {
  const double *points, *arc;
  long npoints, star, reversed;
  double length, cx, cy, gain, share, speed;
};

struct fleet_ctx {
  struct fleet_member m[FLEET_MAX];
  struct fleet_loop loop;
  long n, decimation, calls, capacity, steps, has_loop;
  double period;
  double px[FLEET_MAX], py[FLEET_MAX], vx[FLEET_MAX], vy[FLEET_MAX];
  double factor[FLEET_MAX];
  int seen;
  /* per control step and robot: x, y, theta, sigma, left, right (NLOG), and the factor */
  double *log, *factors;
};

long fleet_ctx_size(void) { return (long)sizeof(struct fleet_ctx); }

void fleet_bind(struct fleet_ctx *c, long n, long decimation, double period, double *log,
                double *factors, long capacity) {
  c->n = n < FLEET_MAX ? n : FLEET_MAX; c->decimation = decimation; c->period = period;
  c->log = log; c->factors = factors; c->capacity = capacity;
  c->calls = 0; c->steps = 0; c->seen = 0; c->has_loop = 0;
  for (long j = 0; j < FLEET_MAX; j++) c->factor[j] = 1.0;
}

void fleet_bind_member(struct fleet_ctx *c, long j, void *command, double *prm, double *rates,
                       const double *approach, double *state, const double *site,
                       const double *xmat, const double *qvel, double *ctrl, long left,
                       long right, long left_dof, long right_dof, long statics, long scaled,
                       long shared, const double *radii) {
  struct fleet_member *m = &c->m[j];
  m->radii = radii;
  m->command = (fleet_command_fn)command; m->prm = prm; m->rates = rates;
  m->approach = approach; m->state = state; m->site = site; m->xmat = xmat; m->qvel = qvel;
  m->ctrl = ctrl; m->left = left; m->right = right; m->left_dof = left_dof;
  m->right_dof = right_dof; m->statics = statics; m->scaled = scaled; m->shared = shared;
  m->base = prm[NPARAM + scaled];
  m->last[CMD_LEFT] = m->last[CMD_RIGHT] = 0.0; m->last[CMD_SIGMA] = 1.0;
  m->last[CMD_BRAKING] = 0.0;
}

void fleet_bind_loop(struct fleet_ctx *c, const double *points, const double *arc, long npoints,
                     double length, long star, long reversed, double cx, double cy, double gain,
                     double share, double speed) {
  struct fleet_loop *l = &c->loop;
  l->points = points; l->arc = arc; l->npoints = npoints; l->length = length; l->star = star;
  l->reversed = reversed; l->cx = cx; l->cy = cy; l->gain = gain; l->share = share;
  l->speed = speed;
  c->has_loop = 1;
}

/* controllers.fleet.phase.positive_mod */
static double positive_mod(double value, double period) {
  double out = fmod(value, period);
  if (out < 0) out += period;
  if (out >= period) out = 0.0;
  return out;
}

#define TWO_PI (2.0 * 3.141592653589793)

/* controllers.fleet.phase.LoopTable.phase_of */
static double phase_of(const struct fleet_loop *l, double x, double y) {
  long count = l->npoints;
  const double *arc = l->arc, *pt = l->points;
  if (l->star) {
    double angle = atan2(y - l->cy, x - l->cx);
    double turn = positive_mod(angle, TWO_PI) / TWO_PI * (double)count;
    if (l->reversed) turn = positive_mod((double)count - turn, (double)count);
    long index = (long)floor(turn);
    if (index > count - 1) index = count - 1;
    double share = turn - (double)index;
    double after = index + 1 < count ? arc[index + 1] : l->length;
    return positive_mod(arc[index] + share * (after - arc[index]), l->length);
  }
  long nearest = 0;
  double least = INFINITY;
  for (long k = 0; k < count; k++) {
    double dx = pt[2 * k] - x, dy = pt[2 * k + 1] - y, d2 = dx * dx + dy * dy;
    if (d2 < least) { least = d2; nearest = k; }
  }
  double best = INFINITY, phase = 0.0;
  long firsts[2] = {(nearest - 1 + count) % count, nearest};
  for (int s = 0; s < 2; s++) {
    long first = firsts[s], second = (first + 1) % count;
    double ax = pt[2 * first], ay = pt[2 * first + 1];
    double lx = pt[2 * second] - ax, ly = pt[2 * second + 1] - ay;
    double leg2 = lx * lx + ly * ly;
    double share = leg2 > 0 ? ((x - ax) * lx + (y - ay) * ly) / leg2 : 0.0;
    share = fmin(1.0, fmax(0.0, share));
    double mx = x - (ax + share * lx), my = y - (ay + share * ly), miss = mx * mx + my * my;
    if (miss < best) { best = miss; phase = arc[first] + share * sqrt(leg2); }
  }
  return positive_mod(phase, l->length);
}

/* controllers.fleet.controller.spacing_factors (slot_errors, speed_factors) */
static void spacing_factors(struct fleet_ctx *c) {
  long shared[FLEET_MAX], count = 0;
  double phases[FLEET_MAX], offsets[FLEET_MAX];
  for (long j = 0; j < c->n; j++) c->factor[j] = 1.0;
  if (!c->has_loop) return;
  const struct fleet_loop *l = &c->loop;
  for (long j = 0; j < c->n; j++)
    if (c->m[j].shared) { shared[count] = j; phases[count] = phase_of(l, c->px[j], c->py[j]); count++; }
  if (count == 0) return;
  double spacing = l->length / (double)count;
  for (long a = 0; a < count; a++) {
    long rank = 0;
    for (long b = 0; b < count; b++)
      if (phases[b] < phases[a] || (phases[b] == phases[a] && b < a)) rank++;
    offsets[a] = phases[a] - (double)rank * spacing;
  }
  double sines = 0.0, cosines = 0.0;
  for (long a = 0; a < count; a++) {
    double angle = TWO_PI * offsets[a] / l->length;
    sines += sin(angle); cosines += cos(angle);
  }
  double reference = atan2(sines, cosines) * l->length / TWO_PI, half = l->length / 2;
  for (long a = 0; a < count; a++) {
    double error = positive_mod(offsets[a] - reference + half, l->length) - half;
    double correction = l->gain * error / fabs(l->speed);
    c->factor[shared[a]] = 1.0 - fmin(l->share, fmax(-l->share, correction));
  }
}

/* controllers.fields.passing.responsibility: robot j's share of the pair's closing */
static double responsibility(double x, double y, double vx, double vy, double ox, double oy,
                             double wx, double wy) {
  double dx = ox - x, dy = oy - y, distance = norm2d(dx, dy);
  if (distance == 0) return 0.5;
  double mine = (dx * vx + dy * vy) / distance / fmax(norm2d(vx, vy), REAR_SPEED);
  double theirs = -(dx * wx + dy * wy) / distance / fmax(norm2d(wx, wy), REAR_SPEED);
  return fmin(1.0, fmax(0.0, 0.5 + 0.5 * (mine - theirs)));
}

/* controllers.fleet.controller.stopping_reach: how far robot m's P may still go braking now */
static double stopping_reach(const struct fleet_member *m, double speed) {
  const double *prm = m->prm;
  if (prm[GOVERNOR] == 0.0) return 0.0;
  double ramp = prm[PERIOD] + prm[WHEEL_TOP] / (2.0 * prm[ALPHA]);
  double top = prm[RADIUS] * prm[WHEEL_TOP];
  double share = fmin(1.0, speed / top);
  double window = 2.0 * prm[PERIOD] + share * prm[WHEEL_TOP] / prm[ALPHA];
  double error = fmin(prm[SPEED_ERROR] * window, prm[ERROR_DISTANCE]);
  return speed * ramp + error + prm[TAIL];
}

/* one physics step of the fleet (MuJoCo's control callback, through the dispatcher) */
void fleet_step(void *opaque) {
  struct fleet_ctx *c = (struct fleet_ctx *)opaque;
  if (c->calls % c->decimation == 0) {
    double theta[FLEET_MAX];
    for (long j = 0; j < c->n; j++) {
      const struct fleet_member *m = &c->m[j];
      double x = m->site[0], y = m->site[1];
      c->vx[j] = c->seen ? (x - c->px[j]) / c->period : 0.0;
      c->vy[j] = c->seen ? (y - c->py[j]) / c->period : 0.0;
      c->px[j] = x; c->py[j] = y;
      theta[j] = atan2(m->xmat[3], m->xmat[0]);
    }
    c->seen = 1;
    spacing_factors(c);
    double reach[FLEET_MAX];
    for (long k = 0; k < c->n; k++) reach[k] = stopping_reach(&c->m[k], norm2d(c->vx[k], c->vy[k]));
    for (long j = 0; j < c->n; j++) {
      struct fleet_member *m = &c->m[j];
      double *fp = m->prm + NPARAM;
      long count = (long)fp[FCOUNT];
      fp[m->scaled] = m->base * c->factor[j];
      double *geometry = m->prm[GOVERNOR] != 0.0 ? fp + FHEAD + NOBSTACLE * count : NULL;
      long row = m->statics;
      for (long k = 0; k < c->n && count > 0; k++) {
        if (k == j) continue;
        double *o = fp + FHEAD + NOBSTACLE * row, *r = m->rates + NRATE * row;
        o[O_MX] = c->px[k]; o[O_MY] = c->py[k];
        double seen = responsibility(c->px[j], c->py[j], c->vx[j], c->vy[j], c->px[k], c->py[k],
                                     c->vx[k], c->vy[k]);
        r[R_DMX] = c->vx[k] * seen; r[R_DMY] = c->vy[k] * seen;
        if (geometry != NULL) { /* the disc grown by k's stopping reach (docs/fleet.md) */
          double *g = geometry + NGEOMETRY * row;
          g[G_MX] = c->px[k]; g[G_MY] = c->py[k];
          g[G_A] = g[G_B] = m->radii[row - m->statics] + reach[k];
        }
        row++;
      }
      double wheels[2] = {m->qvel[m->left_dof], m->qvel[m->right_dof]};
      m->command(m->prm, m->rates, m->approach, m->statics, m->scaled, c->px[j], c->py[j],
                 theta[j], m->state, wheels, m->last);
      m->ctrl[m->left] = m->last[CMD_LEFT];
      m->ctrl[m->right] = m->last[CMD_RIGHT];
      if (c->steps < c->capacity) {
        double *out = c->log + NLOG * (c->steps * c->n + j);
        out[LOG_X] = c->px[j]; out[LOG_Y] = c->py[j]; out[LOG_THETA] = theta[j];
        out[LOG_SIGMA] = m->last[CMD_SIGMA]; out[LOG_LEFT] = m->last[CMD_LEFT];
        out[LOG_RIGHT] = m->last[CMD_RIGHT];
        c->factors[c->steps * c->n + j] = c->factor[j];
      }
    }
    c->steps++;
  }
  c->calls++;
}

long fleet_steps(const struct fleet_ctx *c) { return c->steps; }
