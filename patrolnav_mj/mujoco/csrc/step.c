/* patrolnav rollout step (patrolnav_mj/mujoco/c_step.py); built against the installed
   MuJoCo's headers: its version and include folder are in the build cache's key */
#include <math.h>
#include <string.h>
#include <mujoco/mujoco.h>

typedef void (*step_fn)(void *);
typedef mjtNum (*distance_fn)(const mjModel *, const mjData *, int, int, mjtNum, mjtNum *);
/* the controller library's patrol_motion_place(table, obstacle, t, (x, y, cos, sin)) */
typedef void (*place_fn)(const double *, long, double, double *);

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
  /* the clearance's lower bounds: per obstacle (cx, cy, a, b, cos, sin) of an ellipse
     whose vertical cylinder holds it (NULL: no bounds, every distance computed) */
  const double *bounds; double tolerance; long distance_calls;
  /* the clearance is measured from robot[0 .. nclear - 1] (1: the shipped chassis) */
  long nclear;
  /* moving obstacles: the mocap bodies' contact sensors (sensordata addresses) */
  const int *sensors; long nsensor;
  /* and their poses: mocap body mocap[j] follows obstacle j of the motion table */
  place_fn place; const double *table; const int *mocap; long nmocap;
  double dt, *mocap_pos, *mocap_quat;
  /* a fleet: per geom its robot (>= 0), OBSTACLE_OWNER or -1; every contact is scanned and
     a pair counts between a robot and an obstacle or two robots (NULL: a lone robot) */
  const int *owner; long ngeom;
};

#define OBSTACLE_OWNER (-2)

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
  c->nclear = nrobot > 0 ? 1 : 0;
}

void step_bind_clearance_geoms(struct step_ctx *c, long nclear) {
  c->nclear = nclear < c->nrobot ? nclear : c->nrobot;
}

void step_bind_bounds(struct step_ctx *c, const double *bounds, double tolerance) {
  c->bounds = bounds; c->tolerance = tolerance;
}

/* a lower bound (m) on the distance from robot geom robot[r] to obstacle i (-inf: none) */
double clearance_bound_of(const struct step_ctx *c, long i, long r) {
  const double *e = c->bounds + 6 * i, *p = c->d->geom_xpos + 3 * c->robot[r];
  double dx = p[0] - e[0], dy = p[1] - e[1];
  double u = dx * e[4] + dy * e[5], v = dy * e[4] - dx * e[5];
  double s = sqrt((u / e[2]) * (u / e[2]) + (v / e[3]) * (v / e[3]));
  if (!(s >= 1.0)) return -INFINITY; /* the centre inside the ellipse (or NaN): no bound */
  double scaled = (s - 1.0) * e[3], radial = hypot(dx, dy) - e[2];
  return (radial > scaled ? radial : scaled) - c->m->geom_rbound[c->robot[r]];
}

/* the same for the chassis, robot[0] */
double clearance_bound(const struct step_ctx *c, long i) { return clearance_bound_of(c, i, 0); }

long step_distance_calls(const struct step_ctx *c) { return c->distance_calls; }

/* moving obstacles: more contact sensors (a contact step: any of them) */
void step_bind_sensors(struct step_ctx *c, const int *sensors, long nsensor) {
  c->sensors = sensors; c->nsensor = nsensor;
}

/* moving obstacles: after step k, mocap body mocap[j] is put at its pose at (k + 1) dt, where
   the next step's kinematics see it (the step-by-step loop puts it there before that step) */
void step_bind_mocap(struct step_ctx *c, void *place, const double *table, const int *mocap,
                     long nmocap, double dt, double *mocap_pos, double *mocap_quat) {
  c->place = (place_fn)place; c->table = table; c->mocap = mocap;
  c->nmocap = nmocap; c->dt = dt; c->mocap_pos = mocap_pos; c->mocap_quat = mocap_quat;
}

/* a fleet: the geoms' owners (patrolnav_mj.fleet.rollout) */
void step_bind_owners(struct step_ctx *c, const int *owner, long ngeom) {
  c->owner = owner; c->ngeom = ngeom;
}

static int in_contact(const struct step_ctx *c, const mjData *d) {
  if (c->owner != NULL) return d->ncon > 0;
  if (d->sensordata[c->sensor]) return 1;
  for (long i = 0; i < c->nsensor; i++)
    if (d->sensordata[c->sensors[i]]) return 1;
  return 0;
}

/* the moving obstacles' mocap bodies at time t (ObstacleMover.move) */
static void place_mocap(const struct step_ctx *c, double t) {
  double pose[4];
  for (long j = 0; j < c->nmocap; j++) {
    c->place(c->table, j, t, pose);
    double *p = c->mocap_pos + 3 * c->mocap[j], *q = c->mocap_quat + 4 * c->mocap[j];
    p[0] = pose[0]; p[1] = pose[1]; p[2] = 0.0;
    q[0] = pose[2]; q[1] = 0.0; q[2] = 0.0; q[3] = pose[3];
  }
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
  if (in_contact(c, d)) {
    c->contact_steps++;
    int counted = 0;
    for (int i = 0; i < d->ncon; i++) {
      int g1 = d->contact[i].geom[0], g2 = d->contact[i].geom[1];
      int pair;
      if (c->owner != NULL) {
        int o1 = g1 >= 0 && g1 < c->ngeom ? c->owner[g1] : -1;
        int o2 = g2 >= 0 && g2 < c->ngeom ? c->owner[g2] : -1;
        pair = (o1 >= 0 && o2 == OBSTACLE_OWNER) || (o2 >= 0 && o1 == OBSTACLE_OWNER)
               || (o1 >= 0 && o2 >= 0 && o1 != o2);
      } else {
        int robot1 = member(c->robot, c->nrobot, g1), robot2 = member(c->robot, c->nrobot, g2);
        int obstacle1 = member(c->obstacle, c->nobstacle, g1);
        int obstacle2 = member(c->obstacle, c->nobstacle, g2);
        pair = (robot1 && obstacle2) || (robot2 && obstacle1);
      }
      if (pair) {
        counted = 1;
        if (c->npairs < c->capacity) {
          double *row = c->pairs + 4 * c->npairs;
          row[0] = (double)k; row[1] = g1; row[2] = g2; row[3] = d->contact[i].dist;
        }
        c->npairs++;
      }
    }
    if (c->owner != NULL && !counted) c->contact_steps--; /* a fleet: floor contacts only */
  }
  if (c->nobstacle > 0 && k % c->every == 0) {
    /* skip the step when every obstacle is provably no nearer than the clearance so far,
       and, in a step computed, each obstacle provably no nearer than the step's best
       (c_step.py: CLEARANCE_BOUND_TOLERANCE; NaN bounds never skip) */
    int near = c->bounds == NULL;
    for (long r = 0; r < c->nclear && !near; r++)
      for (long i = 0; i < c->nobstacle && !near; i++)
        if (!(clearance_bound_of(c, i, r) >= c->clearance + c->tolerance)) near = 1;
    if (near) {
      double best = c->distmax;
      for (long r = 0; r < c->nclear; r++) {
        for (long i = 0; i < c->nobstacle; i++) {
          if (c->bounds != NULL && clearance_bound_of(c, i, r) >= best + c->tolerance) continue;
          double x = c->distance(c->m, d, c->robot[r], c->obstacle[i], best, NULL);
          c->distance_calls++;
          if (x < best) best = x;
        }
      }
      if (best < c->clearance) c->clearance = best;
    }
  }
  if (c->log != NULL && c->check_every > 0 && k % c->check_every == 0 && k >= c->window
      && k < c->log_capacity) {
    const double *now = c->log + 6 * k, *then = c->log + 6 * (k - c->window);
    if (!(hypot(now[0] - then[0], now[1] - then[1]) >= c->stuck_limit)) c->stuck_flag = 1;
  }
  if (c->nmocap > 0) place_mocap(c, (double)(k + 1) * c->dt);
  c->calls++;
}
