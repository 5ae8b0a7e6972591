/* The braking governor (controllers.robots.braking_governor), line for line the Python one:
   the exact distance to an ellipse and its cheap lower bound, the certificate of a command
   (static obstacles over the braking manoeuvre, moving ones until the next certificate),
   the halving, the refinement, the moving fallback and the braking. prm is the
   controller's parameters (CHAIN_PARAMETERS, the field's data, then NGEOMETRY per obstacle). */
#include <math.h>
#include <stddef.h>
#ifndef PATROL_LAYOUT_H
#include "patrol_layout.h" /* printed by controllers.robots.c_layout */
#endif

/* A moving obstacle's exact distance is skipped (C only) where the cheap lower bound exceeds
   the widest gap by this (m): the gap with any closing part (<= 1) is no wider (rounding
   is monotone), and the computed distance is within rounding (~1e-15 m) of the bound or
   above it, so Python's comparison with the exact distance gives the same verdict. */
#define MOVING_BOUND_MARGIN 1e-9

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

/* controllers.robots.braking_governor.BrakingGovernor.certified; approach: per obstacle its
   edge speed (NULL: all static); standing: over the static obstacles alone (_standing) */
static int certified(const double *prm, const double *geo, long count, double x, double y,
                     double theta, const double *wheels, double cl, double cr,
                     const double *bounds, double *exact, int *known, const double *approach,
                     int standing) {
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
    if (approach != NULL && approach[i] > 0.0) {
      if (standing) continue;
      /* BrakingGovernor._clear_of_moving: P does not drive into it before the next one */
      double horizon = 2.0 * prm[PERIOD];
      double widest = horizon * (fmax(measured, norm) + prm[SPEED_ERROR] + approach[i])
                      + prm[TAIL]; /* the gap with the closing part at its largest, 1 */
      if (bounds[i] > widest + MOVING_BOUND_MARGIN) continue; /* clear: Python's verdict */
      if (!known[i]) {
        exact[3 * i] = ellipse_distance(x, y, g, &exact[3 * i + 1], &exact[3 * i + 2]);
        known[i] = 1;
      }
      double closing = 1.0;
      if (norm > 0.0 && spread < 1.0)
        closing = fmin(1.0, fmax(0.0, -(exact[3 * i + 1] * vx + exact[3 * i + 2] * vy) / norm)
                                 + spread);
      double gap = horizon * (fmax(measured, norm) * closing + prm[SPEED_ERROR] + approach[i])
                   + prm[TAIL];
      if (!(exact[3 * i] > gap)) return 0;
      continue;
    }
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

/* controllers.robots.braking_governor.BrakingGovernor.command: *braking = 1 or 0 */
static void governed(const double *prm, double x, double y, double theta, const double *wheels,
                     const double *previous, const double *approach, double *left,
                     double *right, double *braking) {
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
  double l0 = l, r0 = rr; /* the turn-limited target */
  /* the distances depend on P alone: computed once a step, the exact ones when needed */
  long slots = count > 0 ? count : 1;
  double bounds[slots], exact[3 * slots];
  int known[slots];
  for (long i = 0; i < count; i++) {
    bounds[i] = ellipse_lower_bound(x, y, geo + NGEOMETRY * i);
    known[i] = 0;
  }
  for (int k = 0; k < SCALE_STEPS + 1; k++) {
    if (certified(prm, geo, count, x, y, theta, wheels, l, rr, bounds, exact, known, approach,
                  0)) {
      double low = 1.0, high = 2.0; /* certified at low x (l, rr), not at high x */
      if (k > 0) {
        for (int j = 0; j < REFINE_STEPS; j++) {
          double middle = 0.5 * (low + high);
          if (certified(prm, geo, count, x, y, theta, wheels, l * middle, rr * middle, bounds,
                        exact, known, approach, 0))
            low = middle;
          else
            high = middle;
        }
      }
      *left = l * low; *right = rr * low; *braking = 0.0;
      return;
    }
    l = 0.5 * l; rr = 0.5 * rr;
  }
  /* a moving obstacle: the law's manoeuvre where the obstacles that stand still certify it */
  int moving = 0;
  for (long i = 0; approach != NULL && i < count; i++) moving |= approach[i] > 0.0;
  if (moving && certified(prm, geo, count, x, y, theta, wheels, l0, r0, bounds, exact, known,
                          approach, 1)) {
    *left = l0; *right = r0; *braking = 0.0;
    return;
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
#define PATROL_GOVERNOR
