/** \file pour.c  The pour protocol (see pour.h). */
#include "ospack/pour.h"

#include "ospack/contact.h"
#include "ospack/error.h"
#include "ospack/fileio.h"
#include "ospack/insert.h"
#include "ospack/quench.h"
#include "ospack/real.h"
#include "ospack/rng.h"
#include "ospack/timer.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

const char *const osp_stiffness_by_names[] = {"given", "floor", "impact", "static load", "real E"};
const char *const osp_stop_names[] = {"t_max", "settled", "equilibrium"};

void osp_pour_defaults(osp_pour_config *c)
{
  memset(c, 0, sizeof *c);
  c->particles = 900;
  c->bed_d = 0.0;
  c->phi_bed_guess = 0.65;
  c->insert = OSP_INSERT_RAIN;
  c->layer_d = 40.0;
  c->land_ke = 1e-2;
  c->seed = 1;
  c->box = 0.0;
  c->box_d = 7.2;
  c->phi_column = 0.25;
  c->ke_threshold = 1e-5;
  c->t_max = 1.5;
  c->check_every = 500;
  c->max_overlap = 0.1;
  c->stiffness = 0.0;
  c->stiffness_min = 0.01;
  c->overlap_impact = 0.09;
  c->overlap_static = 0.02;
  c->phi_points = 4000000;
  c->quench = 1;
  c->quench_force = 5e-2;
  c->quench_ke = 1e-4;
  c->fire_every = 5;
  c->fire_tc_frac = 10.0;
  c->dt_adapt = 1;
  osp_exec_defaults(&c->exec);
}

static double bed_height(const osp_system *s)
{
  double top = 0.0;
  for (int i = 0; i < s->nsph; i++) top = fmax(top, s->z[i] + s->r[i]);
  return top;
}

static double potential_energy(const osp_system *s)
{
  double pe = 0.0;
  for (int b = 0; b < s->nbody; b++) pe += s->mass[b] * s->par.g * s->Z[b];
  return pe;
}

static double box_side(const osp_shape *shape, const osp_params *par, const osp_pour_config *cfg)
{
  if (par->cyl_R > 0) return 2.0 * par->cyl_R;
  return cfg->box > 0 ? cfg->box : cfg->box_d * shape->d_volume;
}

static double floor_area(const osp_params *par, double box)
{
  return par->cyl_R > 0 ? OSP_PI * par->cyl_R * par->cyl_R : box * box;
}

int osp_pour_particles(const osp_shape *shape, const osp_params *par, const osp_pour_config *cfg)
{
  if (!(cfg->bed_d > 0)) return cfg->particles;
  double n = cfg->phi_bed_guess * floor_area(par, box_side(shape, par, cfg)) * cfg->bed_d *
             shape->d_bounding / shape->volume;
  return n < 1 ? 1 : (n > 5e6 ? 5000000 : (int)ceil(n));
}

/* The stiffness (2. of pour.h) for a pour of n bodies of mass m at design speed v. */
static void choose_stiffness(const osp_shape *shape, const osp_params *par,
                             const osp_pour_config *cfg, double alpha, int n, double area,
                             double v, osp_pour_result *res)
{
  /* the smallest sphere that can touch anything: a sphere inside another one never does */
  double rmin = INFINITY;
  for (int k = 0; k < shape->n; k++) {
    int buried = 0;
    for (int j = 0; j < shape->n && !buried; j++) {
      double dx = shape->c[k][0] - shape->c[j][0], dy = shape->c[k][1] - shape->c[j][1];
      double dz = shape->c[k][2] - shape->c[j][2];
      buried = j != k && sqrt(dx * dx + dy * dy + dz * dz) + shape->r[k] <= shape->r[j] &&
               (shape->r[k] < shape->r[j] || k > j);
    }
    if (!buried) rmin = fmin(rmin, shape->r[k]);
  }
  double rbig = 0.0;
  for (int k = 0; k < shape->n; k++) rbig = fmax(rbig, shape->r[k]);
  rmin = fmax(rmin, OSP_BUMP_FRAC * rbig); /* bumps: as the health check counts them */
  double m = par->rho * shape->volume;
  double x_peak = 1.0934; /* undamped, if the ODE should fail: deeper, so safe */
  osp_hertz_peak_overlap(alpha, &x_peak);
  double Es1 = par->E / (2.0 * (1.0 - par->nu * par->nu));
  double load = par->rho * par->g * n * shape->volume / area * shape->d_volume * shape->d_volume;
  /* overlaps / rmin at the real E; they scale as s^-2/5 and s^-2/3 */
  double imp1 = osp_hertz_impact_overlap(m, rmin, Es1, x_peak, v) / rmin;
  double st1 = osp_hertz_static_overlap(load, 0.5 * rmin, Es1) / rmin;
  double s;
  if (cfg->stiffness > 0) {
    s = cfg->stiffness;
    res->stiffness_by = OSP_STIFF_GIVEN;
  } else {
    double s_imp = pow(imp1 / cfg->overlap_impact, 2.5);
    double s_st = pow(st1 / cfg->overlap_static, 1.5);
    s = cfg->stiffness_min;
    res->stiffness_by = OSP_STIFF_FLOOR;
    if (s_imp > s) {
      s = s_imp;
      res->stiffness_by = OSP_STIFF_IMPACT;
    }
    if (s_st > s) {
      s = s_st;
      res->stiffness_by = OSP_STIFF_STATIC;
    }
    if (s > 1.0) {
      s = 1.0;
      res->stiffness_by = OSP_STIFF_REAL;
    }
  }
  res->stiffness = s;
  res->v_design = v;
  res->overlap_impact = imp1 * pow(s, -0.4);
  res->overlap_static = st1 * pow(s, -2.0 / 3.0);
}

/* Layer sizes of the rain: the fewest layers of at most layer_d d_volume at phi_column, the
 * bodies dealt out evenly (the first ones one more). */
static int rain_layers(const osp_pour_config *cfg, const osp_shape *shape, double area, int n)
{
  if (cfg->insert == OSP_INSERT_COLUMN) return 1;
  double per = floor(cfg->phi_column * area * cfg->layer_d * shape->d_volume / shape->volume);
  if (per < 1) per = 1;
  double L = ceil(n / per);
  return L < 1 ? 1 : (L > n ? n : (int)L);
}

static int layer_end(int n, int layers, int k) /* bodies of layers 0..k */
{
  int base = n / layers, extra = n % layers;
  return (k + 1) * base + (k + 1 < extra ? k + 1 : extra);
}

/* Insert layer k (bodies [b0, b1)) above the bed of bodies [0, b0), activating them, in a
 * column of the height phi_column gives times *stretch.  Where random insertion jams before
 * that packing fraction (elongated bodies, a narrow cylinder) the column is stretched by 1.5
 * and the layer inserted again, up to 8 times; *stretch keeps the factor for the later layers
 * and for the design speed (a later layer that stretches it further lands faster than the
 * stiffness was chosen for; the health check still watches its overlaps). */
static int insert_layer(osp_system *s, const osp_shape *shape, const osp_pour_config *cfg,
                        int b0, int b1, osp_rng *rng, double *bed_top, double *z_top,
                        double *stretch)
{
  double gap = s->bound_r + 2.0 * s->rmax;
  *bed_top = b0 > 0 ? bed_height(s) : 0.0;
  s->nbody = b1;
  s->nsph = s->first[b1 - 1] + s->count[b1 - 1];
  double H = osp_insert_height(s, b1 - b0, shape->volume, cfg->phi_column);
  for (int tries = 0;; tries++) {
    int st = osp_insert_layer(s, b0, b1, *bed_top + gap, H * *stretch, rng, z_top);
    if (st != OSP_EFAILED || tries == 8) return st;
    osp_error_clear();
    *stretch *= 1.5;
  }
}

/* dt_adapt: the step before the quench, at the contact time of a bound on the approach speed
 * of any contact in progress / dt_frac, at most cap.
 *
 * Two spheres meet at most at the sum of their speeds, and gravity adds at most g t to each over
 * t = 3 looks: b = 2 |v|max + 6 g t_look bounds the speed of a contact beginning before the next
 * look.  A contact lasts its own contact time t_c(u) = C u^(-1/5), so one that began at a look
 * t0 < t and is still going at t had u <= b(t0) and u < U(t - t0) = (C / (t - t0))^5: the step
 * at t is chosen for max(b(t), max over past looks of min(b(t0), U(t - t0))), never for the
 * speed a contact has slowed to at its deepest. */
#define ADAPT_LOOKS 256
typedef struct adapt_dt {
  double m, rmax, Estar, frac, cap, C; /* C = t_c(1 m/s) [s] */
  double t0[ADAPT_LOOKS], b[ADAPT_LOOKS];
  int n, head;
} adapt_dt;

static void adapt_init(adapt_dt *a, const osp_system *s, double m, double frac, double cap)
{
  a->m = m;
  a->rmax = s->rmax;
  a->Estar = s->hertz.E_star;
  a->frac = frac;
  a->cap = cap;
  a->C = osp_hertz_contact_time(0.5 * m, 0.5 * s->rmax, s->hertz.E_star, 1.0);
  a->n = a->head = 0;
}

static double adapt_next(adapt_dt *a, const osp_system *s, double t, int every)
{
  double v2 = 0.0; /* a NaN is passed over, as fmax would (the health check catches it) */
#pragma omp simd reduction(max : v2)
  for (int i = 0; i < s->nsph; i++) {
    const double w = s->vx[i] * s->vx[i] + s->vy[i] * s->vy[i] + s->vz[i] * s->vz[i];
    v2 = w > v2 ? w : v2;
  }
  double b = 2.0 * sqrt(v2) + 2.0 * s->par.g * 3.0 * every * s->dt;
  double B = b;
  int keep = 0; /* the looks that can still matter, oldest first, compacted in place */
  for (int k = 0; k < a->n; k++) {
    int i = (a->head + k) % ADAPT_LOOKS;
    double u = a->C / (t - a->t0[i]);
    u = u * u * u * u * u;
    double c = fmin(a->b[i], u);
    if (!(u > b)) continue; /* no contact of that look can outlast this bound */
    B = fmax(B, c);
    int j = (a->head + keep++) % ADAPT_LOOKS;
    a->t0[j] = a->t0[i];
    a->b[j] = a->b[i];
  }
  a->n = keep;
  if (a->n == ADAPT_LOOKS) { /* the oldest goes: its contacts have long ended */
    a->head = (a->head + 1) % ADAPT_LOOKS;
    a->n--;
  }
  int j = (a->head + a->n++) % ADAPT_LOOKS;
  a->t0[j] = t;
  a->b[j] = b;
  if (!(B > 0)) return a->cap;
  double dt = a->C * pow(B, -0.2) / a->frac;
  return dt < a->cap ? dt : a->cap;
}

static void add_timers(osp_pour_result *res, const osp_sim *sim)
{
  for (int t = 0; t < OSP_T_COUNT; t++) res->timers[t] += sim->timer[t];
  res->neighbour_builds += sim->nl->builds;
}

static int check_config(const osp_pour_config *cfg)
{
  if (!(cfg->stiffness >= 0 && cfg->stiffness <= 1))
    return OSP_ERROR(OSP_ERANGE, "stiffness scale %g must be in [0, 1] (0: chosen by the pour)", cfg->stiffness);
  if (cfg->stiffness == 0 &&
      !(cfg->stiffness_min > 0 && cfg->stiffness_min <= 1 && cfg->overlap_impact > 0 &&
        cfg->overlap_static > 0))
    return OSP_ERROR(OSP_ERANGE, "the stiffness rule needs a floor in (0, 1] and overlap targets > 0");
  if (cfg->insert != OSP_INSERT_RAIN && cfg->insert != OSP_INSERT_COLUMN)
    return OSP_ERROR(OSP_EINVAL, "unknown insertion mode %d", cfg->insert);
  if (cfg->insert == OSP_INSERT_RAIN && !(cfg->layer_d > 0 && cfg->land_ke > 0))
    return OSP_ERROR(OSP_ERANGE, "rain needs a layer height and a landing threshold > 0");
  if (!(cfg->phi_column > 0.0 && cfg->phi_column < 0.5))
    return OSP_ERROR(OSP_ERANGE, "column packing fraction %g must be in (0, 0.5)", cfg->phi_column);
  return OSP_OK;
}

/* A pour in progress: the simulation, the layers still to come, the clock and the end rules. */
typedef struct pour_run {
  const osp_shape *shape;
  const osp_pour_config *cfg;
  osp_params par;       /* the parameters with the stiffness of the start */
  osp_pour_result *res;
  osp_system *s;
  osp_sim *sim;
  osp_rng rng;
  int n, layers, layer;
  double box, area, d, m, stretch;
  double bed_top, ztop;  /* the bed under the last layer, the last layer's top */
  double t_layer, t_fall;/* insertion of the last layer, its fall time */
  double pe_init;        /* the bodies' potential energies at their insertion */
  double ke_thr, land_thr, quench_thr, f_eq, t_eq;
  /* simulated time: t_base at step step_base, dt constant since (quench and dt_adapt change it) */
  double t_base;
  long step_base, since_check;
  int adapt, quench, stop;
  adapt_dt adapt_state;
  osp_fire fire;
} pour_run;

static double run_time(const pour_run *p)
{
  return p->t_base + (double)(p->s->step - p->step_base) * p->s->dt;
}

static void set_dt(pour_run *p, double dt)
{
  if (dt == p->s->dt) return;
  p->t_base = run_time(p);
  p->step_base = p->s->step;
  p->s->dt = dt;
}

/* The system, its first layer, the stiffness for the fall of the first layer's top at most
 * (the same for every seed), the time step for its actual fall, and the simulation. */
static int pour_setup(pour_run *p, const osp_params *par_in)
{
  const osp_pour_config *cfg = p->cfg;
  const osp_shape *shape = p->shape;
  osp_pour_result *res = p->res;
  p->par = *par_in;
  p->d = shape->d_bounding;
  p->box = box_side(shape, par_in, cfg);
  p->area = floor_area(par_in, p->box);
  double s0 = cfg->stiffness > 0 ? cfg->stiffness : cfg->stiffness_min;
  p->par.E = par_in->E * s0;
  OSP_TRY(osp_system_create(&p->s, shape, p->n, p->box, p->box, &p->par));
  osp_system *s = p->s;
  p->layers = rain_layers(cfg, shape, p->area, p->n);
  osp_rng_seed(&p->rng, cfg->seed);
  p->stretch = 1.0;
  OSP_TRY(insert_layer(s, shape, cfg, 0, layer_end(p->n, p->layers, 0), &p->rng, &p->bed_top,
                       &p->ztop, &p->stretch));
  const osp_params *par = &p->par;
  p->m = s->mass[0];
  double z_most = s->bound_r + 2.0 * s->rmax +
                  p->stretch * osp_insert_height(s, s->nbody, shape->volume, cfg->phi_column) +
                  s->bound_r;
  double v_most = par->v_impact > 0 ? par->v_impact : sqrt(2.0 * par->g * z_most);
  double v = par->v_impact > 0 ? par->v_impact : sqrt(2.0 * par->g * p->ztop);
  if (!(v > 0)) v = 1.0;
  if (!(v_most > 0)) v_most = 1.0;
  choose_stiffness(shape, par_in, cfg, s->hertz.alpha, p->n, p->area, v_most, res);
  if (res->stiffness != s0) {
    s->par.E = par_in->E * res->stiffness;
    OSP_TRY(osp_hertz_init(&s->hertz, s->par.E, s->par.nu, s->par.e));
  }
  res->t_contact = osp_hertz_contact_time(0.5 * p->m, 0.5 * s->rmax, s->hertz.E_star, v);
  s->dt = par->dt > 0 ? par->dt : res->t_contact / par->dt_frac;
  res->dt = s->dt;
  p->adapt = cfg->dt_adapt && !(par->dt > 0);
  const double dt_cap = fmax(s->dt, res->t_contact / cfg->fire_tc_frac);
  res->dt_min = res->dt_max = s->dt;
  adapt_init(&p->adapt_state, s, s->mass[0], par->dt_frac, dt_cap);
  if (cfg->on_start) OSP_TRY(cfg->on_start(cfg->on_start_ctx, s));
  p->pe_init = potential_energy(s);
  OSP_TRY(osp_sim_create(&p->sim, s, &cfg->exec));
  p->t_fall = par->g > 0 ? sqrt(2.0 * (p->ztop - p->bed_top) / par->g) : 0.0;
  const double mgd = p->m * par->g * p->d;
  p->ke_thr = cfg->ke_threshold * mgd;
  p->land_thr = cfg->land_ke * mgd;
  p->quench_thr = cfg->quench_ke * mgd;
  p->f_eq = cfg->quench_force * p->m * par->g;
  p->t_eq = p->f_eq * p->d;
  p->stop = OSP_STOP_TIME;
  return OSP_OK;
}

/* Steps up to the next look: every fire_every steps in the quench or with dt_adapt (the step
 * re-chosen), else to the next check. */
static int pour_steps(pour_run *p)
{
  const osp_pour_config *cfg = p->cfg;
  long chunk = p->quench || p->adapt ? cfg->fire_every : cfg->check_every - p->since_check;
  if (chunk > cfg->check_every - p->since_check) chunk = cfg->check_every - p->since_check;
  OSP_TRY(osp_sim_run(p->sim, chunk));
  p->since_check += chunk;
  if (p->quench) {
    set_dt(p, osp_fire_look(&p->fire, p->s));
    p->res->quench_steps += chunk;
  } else if (p->adapt) {
    set_dt(p, adapt_next(&p->adapt_state, p->s, run_time(p), cfg->fire_every));
  }
  p->res->dt_min = fmin(p->res->dt_min, p->s->dt);
  p->res->dt_max = fmax(p->res->dt_max, p->s->dt);
  return OSP_OK;
}

/* The health check: overlaps, and no more kinetic energy than the falls have released. */
static int pour_health(pour_run *p, double *ke, double *pe)
{
  double deepest = 0.0;
  int st = osp_sim_check_overlap(p->sim, p->cfg->max_overlap, &deepest);
  p->res->overlap_seen = fmax(p->res->overlap_seen, deepest);
  *ke = osp_system_kinetic_energy(p->s);
  *pe = potential_energy(p->s);
  if (!st && *ke > 1.5 * (p->pe_init - *pe) + 1e-3 * p->pe_init)
    st = OSP_ERROR(OSP_EUNSTABLE,
                   "kinetic energy %.3g J exceeds the energy released by falling at step "
                   "%lld: the simulation is unstable",
                   *ke, (long long)p->s->step);
  return st;
}

/* The bed has landed (or had t_max to): the next layer above it, in a new simulation of more
 * bodies. */
static int pour_next_layer(pour_run *p, double t, double pe)
{
  add_timers(p->res, p->sim);
  p->s = osp_sim_release(&p->sim);
  p->layer++;
  OSP_TRY(insert_layer(p->s, p->shape, p->cfg, layer_end(p->n, p->layers, p->layer - 1),
                       layer_end(p->n, p->layers, p->layer), &p->rng, &p->bed_top, &p->ztop,
                       &p->stretch));
  OSP_TRY(osp_sim_create(&p->sim, p->s, &p->cfg->exec));
  p->pe_init += potential_energy(p->s) - pe;
  p->t_layer = t;
  p->t_fall = p->par.g > 0 ? sqrt(2.0 * (p->ztop - p->bed_top) / p->par.g) : 0.0;
  return OSP_OK;
}

/* After the last layer's fall: 1 when the bed is at rest (by the quench's force, torque and
 * kinetic-energy rule, or by the kinetic energy without it); the quench begins once the
 * impacts are over. */
static int pour_at_rest(pour_run *p, double t, double kep)
{
  const osp_pour_config *cfg = p->cfg;
  if (p->quench) {
    double fmax_b, tmax_b;
    osp_system_max_load(p->s, &fmax_b, &tmax_b);
    if (fmax_b < p->f_eq && tmax_b < p->t_eq && osp_system_max_kinetic_energy(p->s) < p->ke_thr) {
      p->stop = OSP_STOP_EQUILIBRIUM;
      return 1;
    }
  } else if (kep < p->ke_thr) {
    p->stop = OSP_STOP_KINETIC;
    return 1;
  } else if (cfg->quench && kep < p->quench_thr) {
    p->quench = 1;
    osp_fire_init(&p->fire, p->s->dt,
                  fmax(1.0, p->res->t_contact / cfg->fire_tc_frac / p->s->dt));
    p->res->t_quench = t;
  }
  return 0;
}

/* Step to the end: every check_every steps the health check, the progress report, then the
 * next layer once the bed has landed, or after the last layer the end rules and t_max. */
static int pour_loop(pour_run *p)
{
  const osp_pour_config *cfg = p->cfg;
  long last_steps = 0;
  double last_wall = osp_wtime();
  for (;;) {
    OSP_TRY(pour_steps(p));
    if (p->since_check < cfg->check_every) continue;
    p->since_check = 0;
    double ke, pe;
    OSP_TRY(pour_health(p, &ke, &pe));
    double t = run_time(p), kep = ke / p->s->nbody;
    if (cfg->progress) {
      double now = osp_wtime();
      cfg->progress(cfg->progress_ctx, t, kep, bed_height(p->s),
                    (p->s->step - last_steps) / fmax(now - last_wall, 1e-9));
      last_steps = p->s->step;
      last_wall = now;
    }
    int fallen = t > p->t_layer + p->t_fall, last = p->layer + 1 == p->layers;
    if (!last && fallen && (kep < p->land_thr || t >= p->t_layer + cfg->t_max)) {
      OSP_TRY(pour_next_layer(p, t, pe));
      continue;
    }
    if (last && fallen && pour_at_rest(p, t, kep)) return OSP_OK;
    if (last && t >= p->t_layer + cfg->t_max) return OSP_OK;
  }
}

/* The result of a finished pour, and phi measured. */
static int pour_finish(pour_run *p, double t0, double t1)
{
  osp_pour_result *res = p->res;
  const osp_system *s = p->s;
  add_timers(res, p->sim);
  res->particles = s->nbody;
  res->spheres = s->nsph;
  res->layers = p->layers;
  res->column_stretch = p->stretch;
  res->box = p->box;
  res->t_fall = p->t_layer + p->t_fall;
  res->alpha = s->hertz.alpha;
  res->ke_threshold = p->ke_thr;
  res->steps = s->step;
  res->stop = p->stop;
  res->settled = p->stop != OSP_STOP_TIME;
  res->ke_per_particle = osp_system_kinetic_energy(s) / s->nbody;
  res->step_seconds = t1 - t0;
  res->sphere_steps_per_second = (double)s->nsph * s->step / fmax(t1 - t0, 1e-9);
  int st = osp_phi_measure(s, p->shape->volume, p->d, p->cfg->phi_points, &res->phi);
  res->phi_measured = st == OSP_OK;
  return st;
}

int osp_pour_run(const osp_shape *shape, const osp_params *par_in, const osp_pour_config *cfg,
                 osp_pour_result *res, osp_sim **keep)
{
  double wall0 = osp_wtime();
  memset(res, 0, sizeof *res);
  if (keep) *keep = NULL;
  pour_run p;
  memset(&p, 0, sizeof p);
  p.shape = shape;
  p.cfg = cfg;
  p.res = res;
  p.n = osp_pour_particles(shape, par_in, cfg);
  if (p.n < 1) return OSP_ERROR(OSP_ERANGE, "need at least one particle");
  OSP_TRY(check_config(cfg));
  int st = pour_setup(&p, par_in);
  double t0 = osp_wtime();
  if (!st) st = pour_loop(&p);
  if (p.s) res->sim_time = run_time(&p);
  if (p.quench) {
    res->fire_looks = p.fire.looks;
    res->fire_stops = p.fire.stops;
  }
  double t1 = osp_wtime();
  if (st) {
    if (p.sim) osp_sim_destroy(&p.sim);
    else osp_system_destroy(&p.s);
    return st;
  }
  st = pour_finish(&p, t0, t1);
  res->wall_seconds = osp_wtime() - wall0;
  if (keep) *keep = p.sim; /* handed over even when the bed was too thin to measure */
  else osp_sim_destroy(&p.sim);
  return st;
}

int osp_pour_write_dump(const osp_sim *sim, const char *path)
{
  const osp_system *s = sim->sys;
  osp_afile af;
  OSP_TRY(osp_afile_open(&af, path));
  FILE *fp = af.fp;
  double ztop = 0.0;
  for (int i = 0; i < s->nsph; i++) ztop = fmax(ztop, s->z[i] + s->r[i]);
  fprintf(fp, "ITEM: TIMESTEP\n%lld\nITEM: NUMBER OF ATOMS\n%d\n", (long long)s->step, s->nsph);
  fprintf(fp, "ITEM: BOX BOUNDS %s %s fm\n", s->periodic ? "pp" : "ff", s->periodic ? "pp" : "ff");
  fprintf(fp, "0 %.12g\n0 %.12g\n0 %.12g\n", s->lx, s->ly, ztop);
  fprintf(fp, "ITEM: ATOMS id mol type x y z radius\n");
  /* spheres in original body order, so dumps of the same pour compare line by line */
  int *where = malloc((size_t)s->nbody * sizeof *where);
  if (!where) {
    osp_afile_abort(&af);
    return OSP_ERROR(OSP_ENOMEM, "out of memory writing the dump");
  }
  for (int b = 0; b < s->nbody; b++) where[s->id[b]] = b;
  int sid = 0;
  for (int ob = 0; ob < s->nbody; ob++) {
    int b = where[ob];
    for (int k = 0; k < s->count[b]; k++) {
      int i = s->first[b] + k;
      double x = s->x[i], y = s->y[i];
      if (s->periodic) {
        x -= s->lx * floor(x / s->lx);
        y -= s->ly * floor(y / s->ly);
      }
      fprintf(fp, "%d %d 1 %.12g %.12g %.12g %.12g\n", ++sid, ob + 1, x, y,
              s->z[i], s->r[i]);
    }
  }
  free(where);
  return osp_afile_commit(&af);
}
