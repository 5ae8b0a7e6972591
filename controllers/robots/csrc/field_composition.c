/* The field of the closed loop (17) at one point: controllers.fields.field_composition's
   scalar_field, in the same order of operations (the Python and C agree bit for bit, tested).
   `path_field` (the path program, printed per path by controllers.robots.c_field) comes
   before this file in the translation unit; `fp` is the field's data (FIELD_HEADER, then
   OBSTACLE_DATA per obstacle). */
#include <math.h>
#ifndef PATROL_LAYOUT_H
#include "patrol_layout.h" /* printed by controllers.robots.c_layout */
#endif
#ifndef PATROL_PATH_FIELD
static void path_field(double x, double y, double *out);
#endif
/* controllers.fields.field_composition.compose on the path program's values pv, in the
   same order of operations */
static void field_at(const double *fp, double x, double y, const double *pv, double *out) {
  double fx = pv[PATH_FX], fy = pv[PATH_FY], gx = pv[PATH_GX], gy = pv[PATH_GY];
  double gxx = pv[PATH_DGX_X], gxy = pv[PATH_DGX_Y], gyx = pv[PATH_DGY_X], gyy = pv[PATH_DGY_Y];
  double p = pv[PATH_P], dpx = pv[PATH_DP_X], dpy = pv[PATH_DP_Y];
  double delta = fp[FDELTA] * pv[PATH_DELTA];
  double beta = 0.0, bx = 0.0, by = 0.0, hxx = 0.0, hxy = 0.0, hyy = 0.0;
  double sh = 0.0, shx = 0.0, shy = 0.0;
  long count = (long)fp[FCOUNT], barrier = (long)fp[FBARRIER];
  for (long i = 0; i < count; i++) {
    const double *o = fp + FHEAD + NOBSTACLE * i;
    double dx = x - o[O_MX], dy = y - o[O_MY];
    double e00 = o[O_E00], e01 = o[O_E01], e11 = o[O_E11], c = o[O_WEIGHT];
    double w = e00 * dx * dx + 2.0 * e01 * dx * dy + e11 * dy * dy - o[O_RHO2];
    double wx = 2.0 * (e00 * dx + e01 * dy), wy = 2.0 * (e01 * dx + e11 * dy);
    double inv = 1.0 / w, inv2 = inv * inv, inv3 = inv2 * inv;
    if (i < barrier) { /* a fleet's robot: the other robots' discs are in the shield only */
      beta += inv;
      bx -= wx * inv2; by -= wy * inv2;
      hxx += 2.0 * wx * wx * inv3 - 2.0 * e00 * inv2;
      hxy += 2.0 * wx * wy * inv3 - 2.0 * e01 * inv2;
      hyy += 2.0 * wy * wy * inv3 - 2.0 * e11 * inv2;
    }
    sh += c * inv; shx -= c * wx * inv2; shy -= c * wy * inv2;
  }
  double f0x, f0y;
  if (fp[FSPEED_LAW] != 0.0) {
    double grad2 = dpx * dpx + dpy * dpy;
    double length = sqrt(gx * gx + gy * gy);
    double patrol = fp[FSPEED] * grad2 / (length * (grad2 + fp[FTAPER] * p * p));
    double normal = delta * (dpx * fx + dpy * fy) / grad2;
    f0x = normal * dpx + patrol * gx;
    f0y = normal * dpy + patrol * gy;
  } else {
    f0x = delta * fx + fp[FU_P] * gx;
    f0y = delta * fy + fp[FU_P] * gy;
  }
  double k = beta * p * p;
  out[F0X] = f0x; out[F0Y] = f0y; out[KX] = k * gx; out[KY] = k * gy;
  out[PHI] = bx * gx + by * gy;
  out[DPHI_X] = hxx * gx + hxy * gy + bx * gxx + by * gyx;
  out[DPHI_Y] = hxy * gx + hyy * gy + bx * gxy + by * gyy;
  out[BETA] = beta; out[P] = p; out[DELTA] = delta;
  out[DBETA_X] = bx; out[DBETA_Y] = by; out[DP_X] = dpx; out[DP_Y] = dpy;
  out[SHIELD] = sh; out[DSHIELD_X] = shx; out[DSHIELD_Y] = shy;
}

/* controllers.fields.field_composition.scalar_field */
static void field(const double *fp, double x, double y, double *out) {
  double pv[NPATH];
  path_field(x, y, pv);
  field_at(fp, x, y, pv, out);
}
#define PATROL_FIELD
