/* The obstacles' motions at a time: controllers.geometry.motions.Motion (centre_at, turn_at,
   rates) and controllers.geometry.moving_obstacles.MovingEllipse (row, rate_row,
   geometry_row), in the same order of operations (the Python and C agree bit for bit,
   tested). `mt` is the motion table of controllers.robots.c_moving: MT_HEAD entries
   (the count, the feed-forward on or off), NMOTION per obstacle (MOTION_RECORD), then the polylines' waypoints
   (NWAYPOINT each). Units: m, s, rad. */
#include <math.h>
#include <stddef.h>
#ifndef PATROL_LAYOUT_H
#include "patrol_layout.h" /* printed by controllers.robots.c_layout */
#endif

/* Motion._on_polyline: the point at arc length speed t (mod the perimeter) and the leg's
   unit direction */
static void on_polyline(const double *mt, const double *m, double t, double *x, double *y,
                        double *ux, double *uy) {
  double perimeter = m[M_PERIMETER];
  double s = fmod(m[M_SPEED] * t, perimeter);
  if (s < 0) s += perimeter;
  long n = (long)m[M_NPOINTS];
  const double *points = mt + (long)m[M_POINTS];
  for (long k = 0; k < n; k++) {
    const double *a = points + NWAYPOINT * k, *b = points + NWAYPOINT * ((k + 1) % n);
    double length = a[W_LENGTH];
    if (s <= length || k == n - 1) {
      double u = fmin(1.0, s / length);
      *ux = (b[W_X] - a[W_X]) / length; *uy = (b[W_Y] - a[W_Y]) / length;
      *x = a[W_X] + u * (b[W_X] - a[W_X]); *y = a[W_Y] + u * (b[W_Y] - a[W_Y]);
      return;
    }
    s -= length;
  }
}

/* Motion.center_at */
static void motion_center(const double *mt, const double *m, double t, double *x, double *y) {
  long kind = (long)m[M_KIND];
  if (kind == MOTION_LINEAR) {
    *x = m[M_OX] + m[M_VX] * t; *y = m[M_OY] + m[M_VY] * t;
  } else if (kind == MOTION_CIRCLE) {
    double angle = m[M_PHASE] + m[M_FREQUENCY] * t;
    *x = m[M_CX] + m[M_RADIUS] * cos(angle); *y = m[M_CY] + m[M_RADIUS] * sin(angle);
  } else if (kind == MOTION_POLYLINE) {
    double ux, uy;
    on_polyline(mt, m, t, x, y, &ux, &uy);
  } else {
    *x = m[M_OX]; *y = m[M_OY];
  }
}

/* Motion.turn_at */
static double motion_turn(const double *m, double t) {
  return (long)m[M_KIND] == MOTION_ROTATION ? m[M_RATE] * t : 0.0;
}

/* Motion.rates: c'_x, c'_y, theta' */
static void motion_rates(const double *mt, const double *m, double t, double *vx, double *vy,
                         double *omega) {
  long kind = (long)m[M_KIND];
  *omega = 0.0;
  if (kind == MOTION_LINEAR) {
    *vx = m[M_VX]; *vy = m[M_VY];
  } else if (kind == MOTION_CIRCLE) {
    double angle = m[M_PHASE] + m[M_FREQUENCY] * t;
    double rate = m[M_RADIUS] * m[M_FREQUENCY];
    *vx = -rate * sin(angle); *vy = rate * cos(angle);
  } else if (kind == MOTION_POLYLINE) {
    double x, y, ux, uy;
    on_polyline(mt, m, t, &x, &y, &ux, &uy);
    *vx = m[M_SPEED] * ux; *vy = m[M_SPEED] * uy;
  } else {
    *vx = 0.0; *vy = 0.0; *omega = m[M_RATE];
  }
}

/* MovingEllipse._pose: the centre and E = R E0 R' at t (into an OBSTACLE_DATA row) */
static void motion_pose(const double *mt, const double *m, double t, double *o) {
  motion_center(mt, m, t, &o[O_MX], &o[O_MY]);
  double a00 = m[M_E00], a01 = m[M_E01], a11 = m[M_E11];
  double turn = motion_turn(m, t);
  if (turn == 0.0) { o[O_E00] = a00; o[O_E01] = a01; o[O_E11] = a11; return; }
  double c = cos(turn), s = sin(turn);
  o[O_E00] = c * c * a00 - 2.0 * c * s * a01 + s * s * a11;
  o[O_E01] = c * s * (a00 - a11) + (c * c - s * s) * a01;
  o[O_E11] = s * s * a00 + 2.0 * c * s * a01 + c * c * a11;
}

/* obstacle i at t: its field row (MovingEllipse.row and the shield weight), its RATE_ROW
   (MovingEllipse.rate_row) and, unless NULL, the governor's row (geometry_row) */
static void motion_rows(const double *mt, long i, double t, double *o, double *r, double *g) {
  const double *m = mt + MT_HEAD + NMOTION * i;
  motion_pose(mt, m, t, o);
  o[O_RHO2] = m[M_RHO] * m[M_RHO];
  o[O_WEIGHT] = m[M_WEIGHT];
  if (mt[MT_FEED_FORWARD] == 0.0) { /* MovingField(feed_forward=False): no rates */
    r[R_DMX] = 0.0; r[R_DMY] = 0.0; r[R_DE00] = 0.0; r[R_DE01] = 0.0; r[R_DE11] = 0.0;
  } else {
    double vx, vy, omega;
    motion_rates(mt, m, t, &vx, &vy, &omega);
    r[R_DMX] = vx; r[R_DMY] = vy;
    r[R_DE00] = -2.0 * omega * o[O_E01];
    r[R_DE01] = omega * (o[O_E00] - o[O_E11]);
    r[R_DE11] = 2.0 * omega * o[O_E01];
  }
  if (g != NULL) {
    double turn = m[M_ANGLE] + motion_turn(m, t);
    motion_center(mt, m, t, &g[G_MX], &g[G_MY]);
    g[G_COS] = cos(turn); g[G_SIN] = sin(turn); g[G_A] = m[M_A]; g[G_B] = m[M_B];
  }
}

/* every obstacle's rows at t: field rows (NROW apart), rates (NRATE), governor rows
   (NGEOMETRY; geometry NULL: none) */
void patrol_motion_rows(const double *mt, double t, double *rows, double *rates,
                        double *geometry) {
  long count = (long)mt[MT_COUNT];
  for (long i = 0; i < count; i++)
    motion_rows(mt, i, t, rows + NROW * i, rates + NRATE * i,
                geometry == NULL ? NULL : geometry + NGEOMETRY * i);
}

/* obstacle i's mocap pose at t (ObstacleMover.move): pose = (x, y, cos(turn/2), sin(turn/2)) */
void patrol_motion_place(const double *mt, long i, double t, double *pose) {
  const double *m = mt + MT_HEAD + NMOTION * i;
  double x, y;
  motion_center(mt, m, t, &x, &y);
  double half = 0.5 * motion_turn(m, t);
  pose[0] = x; pose[1] = y; pose[2] = cos(half); pose[3] = sin(half);
}
