/** \file bench_drift.c  Energy drift of a bed with the damping off, and the approach speeds and
 *  static contacts over a pour (see bench_drift.h). */
#include "bench_drift.h"

#include "bench_bed.h"
#include "harness.h"

#include "ospack/alloc.h"
#include "ospack/error.h"
#include "ospack/hertz.h"
#include "ospack/insert.h"
#include "ospack/phi.h"
#include "ospack/pour.h"
#include "ospack/real.h"
#include "ospack/sim.h"
#include "ospack/timer.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static inline void min_image(const osp_system *s, double *dx, double *dy)
{
  if (!s->periodic) return;
  *dx -= s->lx * rint(*dx / s->lx);
  *dy -= s->ly * rint(*dy / s->ly);
}

double bench_elastic_energy(const osp_system *s, const osp_neigh *nl, long *contacts)
{
  const double c43 = (4.0 / 3.0) * s->hertz.E_star;
  double el = 0.0;
  long nc = 0;
  for (int i = 0; i < s->nsph; i++) {
    for (int k = nl->start[i]; k < nl->start[i + 1]; k++) {
      int j = nl->list[k];
      double dx = s->x[i] - s->x[j], dy = s->y[i] - s->y[j], dz = s->z[i] - s->z[j];
      min_image(s, &dx, &dy);
      double delta = s->r[i] + s->r[j] - sqrt(dx * dx + dy * dy + dz * dz);
      if (delta <= 0.0) continue;
      double kn = c43 * sqrt(s->r[i] * s->r[j] / (s->r[i] + s->r[j]));
      el += 0.4 * kn * delta * delta * sqrt(delta);
      nc++;
    }
    double df = s->r[i] - s->z[i]; /* the floor: R* = r */
    if (df > 0.0) {
      el += 0.4 * c43 * sqrt(s->r[i]) * df * df * sqrt(df);
      nc++;
    }
    if (!s->periodic) {
      double ex = s->x[i] - s->cyl_R, ey = s->y[i] - s->cyl_R;
      double dw = s->r[i] + sqrt(ex * ex + ey * ey) - s->cyl_R;
      if (dw > 0.0) {
        el += 0.4 * c43 * sqrt(s->r[i]) * dw * dw * sqrt(dw);
        nc++;
      }
    }
  }
  if (contacts) *contacts = nc;
  return el;
}

static double gravitational_energy(const osp_system *s)
{
  double pe = 0.0;
  for (int b = 0; b < s->nbody; b++)
    pe += s->mass[b] * s->par.g * s->Z[b];
  return pe;
}

double bench_total_energy(const osp_system *s, const osp_neigh *nl)
{
  return osp_system_kinetic_energy(s) + gravitational_energy(s) + bench_elastic_energy(s, nl, NULL);
}

/* ---- drift -------------------------------------------------------------------------------- */

void bench_drift_defaults(bench_drift_config *c)
{
  memset(c, 0, sizeof *c);
  const double fr[] = {50, 40, 30, 20, 15, 10};
  c->nfrac = 6;
  memcpy(c->fracs, fr, sizeof fr);
  c->particles = 300;
  c->box_d = 4.2;
  c->settle = 1.0;
  c->t_run = 0.5;
  c->samples = 200;
  c->real = 1;
  osp_exec_defaults(&c->exec);
}

enum { NSTATE = 13 }; /* X Y Z q0 q1 q2 q3 VX VY VZ Lb1 Lb2 Lb3 */

/* A bed: the body states in original order, and what it was made with. */
typedef struct bed {
  const char *name;
  osp_shape shape;
  int n;
  double L;         //!< periodic box side [m]
  double E;         //!< Young's modulus in use [Pa]
  double t_contact; //!< t_c(v_design) at E [s]
  double *st;       //!< [NSTATE n]
} bed;

static int bed_capture(bed *bd, const osp_system *s)
{
  bd->n = s->nbody;
  bd->L = s->lx;
  bd->st = malloc((size_t)NSTATE * s->nbody * sizeof *bd->st);
  if (!bd->st) return OSP_ERROR(OSP_ENOMEM, "out of memory for the bed state");
  for (int b = 0; b < s->nbody; b++) {
    double *p = bd->st + (size_t)NSTATE * s->id[b];
    const double v[NSTATE] = {s->X[b],   s->Y[b],   s->Z[b],  s->q0[b], s->q1[b],
                              s->q2[b],  s->q3[b],  s->VX[b], s->VY[b], s->VZ[b],
                              s->Lb1[b], s->Lb2[b], s->Lb3[b]};
    memcpy(p, v, sizeof v);
  }
  return OSP_OK;
}

/* A simulation of the bed at parameters par and time step dt, with the execution settings ex. */
static int bed_sim(const bed *bd, const osp_params *par, const osp_exec *ex, double dt,
                   osp_sim **sim)
{
  osp_system *s = NULL;
  OSP_TRY(osp_system_create(&s, &bd->shape, bd->n, bd->L, bd->L, par));
  for (int b = 0; b < bd->n; b++) {
    const double *p = bd->st + (size_t)NSTATE * b;
    s->X[b] = p[0], s->Y[b] = p[1], s->Z[b] = p[2];
    s->q0[b] = p[3], s->q1[b] = p[4], s->q2[b] = p[5], s->q3[b] = p[6];
    s->VX[b] = p[7], s->VY[b] = p[8], s->VZ[b] = p[9];
    s->Lb1[b] = p[10], s->Lb2[b] = p[11], s->Lb3[b] = p[12];
  }
  s->dt = dt;
  int st = osp_sim_create(sim, s, ex);
  if (st) osp_system_destroy(&s);
  return st;
}

/* The soft bed: a pour at the pour's defaults (E x 0.01, dt_frac 50) of c->particles trimers. */
static int soft_bed(const bench_drift_config *c, bed *bd, double *v_design, double *seconds)
{
  osp_preset_args a;
  osp_preset_defaults(&a);
  OSP_TRY(osp_shape_preset(&bd->shape, "trimer", &a));
  osp_params par;
  osp_params_defaults(&par);
  osp_pour_config pc;
  osp_pour_defaults(&pc);
  pc.particles = c->particles;
  pc.box_d = c->box_d;
  pc.t_max = c->settle;
  pc.phi_points = 20000;
  pc.exec = c->exec;
  osp_pour_result res;
  osp_sim *sim = NULL;
  double t0 = osp_wtime();
  int st = osp_pour_run(&bd->shape, &par, &pc, &res, &sim);
  if (!sim) return st;
  osp_error_clear(); /* a bed too thin for the phi slab is still a bed */
  *seconds = osp_wtime() - t0;
  bd->name = "soft";
  bd->E = sim->sys->par.E;
  bd->t_contact = res.t_contact;
  *v_design = par.g * res.t_fall; /* the free-fall speed the pour chose dt at */
  st = bed_capture(bd, sim->sys);
  osp_sim_destroy(&sim);
  return st;
}

/* The real-stiffness bed: the benchmark template (E x 0.01 pour, ramp to the real E), relaxed
 * with the damping on for 0.02 s. */
static int real_bed(const bench_drift_config *c, const bed *soft, double v_design, bed *bd,
                    double *seconds)
{
  double t0 = osp_wtime();
  bench_template_config tc;
  bench_template_defaults(&tc);
  tc.particles = soft->n;
  tc.exec = c->exec;
  bench_template t;
  OSP_TRY(bench_template_pour(&t, &soft->shape, &tc));
  bd->name = "real E";
  bd->shape = t.shape;
  bd->n = t.nbody;
  bd->L = t.L;
  osp_params par;
  osp_params_defaults(&par);
  bd->E = par.E;
  bd->st = calloc((size_t)NSTATE * t.nbody, sizeof *bd->st);
  if (!bd->st) {
    bench_template_free(&t);
    return OSP_ERROR(OSP_ENOMEM, "out of memory for the bed state");
  }
  for (int b = 0; b < t.nbody; b++) {
    double *p = bd->st + (size_t)NSTATE * b;
    p[0] = t.X[b], p[1] = t.Y[b], p[2] = t.Z[b];
    memcpy(p + 3, t.q + 4 * b, 4 * sizeof(double));
  }
  bench_template_free(&t);
  osp_hertz h;
  OSP_TRY(osp_hertz_init(&h, par.E, par.nu, par.e));
  const double m = par.rho * bd->shape.volume;
  double rmax = 0.0;
  for (int k = 0; k < bd->shape.n; k++)
    rmax = fmax(rmax, bd->shape.r[k]);
  bd->t_contact = osp_hertz_contact_time(0.5 * m, 0.5 * rmax, h.E_star, v_design);
  osp_sim *sim = NULL;
  OSP_TRY(bed_sim(bd, &par, &c->exec, bd->t_contact / 50.0, &sim));
  int st = osp_sim_run(sim, (long)ceil(0.02 / sim->sys->dt));
  if (!st) st = osp_sim_check(sim, 0.1);
  if (!st) {
    free(bd->st);
    st = bed_capture(bd, sim->sys);
  }
  osp_sim_destroy(&sim);
  *seconds = osp_wtime() - t0;
  return st;
}

/* Least-squares slope of y against x. */
static double slope(const double *x, const double *y, int n)
{
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (int k = 0; k < n; k++)
    sx += x[k], sy += y[k], sxx += x[k] * x[k], sxy += x[k] * y[k];
  double den = n * sxx - sx * sx;
  return den > 0 ? (n * sxy - sx * sy) / den : 0.0;
}

static int drift_bed(const bench_drift_config *c, const bed *bd, FILE *out, FILE *csv)
{
  osp_params par;
  osp_params_defaults(&par);
  par.E = bd->E;
  par.e = 1.0; /* damping off */
  const double m = par.rho * bd->shape.volume, mgd = bd->n * m * par.g * bd->shape.d_bounding;
  double *tk = malloc((size_t)(c->samples + 1) * sizeof *tk),
         *ek = malloc((size_t)(c->samples + 1) * sizeof *ek);
  if (!tk || !ek) {
    free(tk);
    free(ek);
    return OSP_ERROR(OSP_ENOMEM, "out of memory for the energy samples");
  }
  int st = OSP_OK;
  for (int f = 0; f < c->nfrac && !st; f++) {
    const double dt = bd->t_contact / c->fracs[f];
    osp_sim *sim = NULL;
    if ((st = bed_sim(bd, &par, &c->exec, dt, &sim)) != OSP_OK) break;
    osp_system *s = sim->sys;
    long contacts;
    const double el0 = bench_elastic_energy(s, sim->nl, &contacts),
                 ke0 = osp_system_kinetic_energy(s);
    const double e0 = ke0 + gravitational_energy(s) + el0;
    const long total = (long)ceil(c->t_run / dt),
               chunk = total / c->samples > 0 ? total / c->samples : 1;
    int ns = 0;
    tk[ns] = 0.0;
    ek[ns++] = 0.0;
    double t0 = osp_wtime();
    const char *fail = NULL;
    for (long done = 0; done + chunk <= total && ns <= c->samples; done += chunk) {
      int rs = osp_sim_run(sim, chunk);
      if (!rs) rs = osp_sim_check(sim, 0.1);
      if (rs) {
        fail = "unstable";
        osp_error_clear();
        break;
      }
      tk[ns] = s->step * dt;
      ek[ns] = (bench_total_energy(s, sim->nl) - e0) / mgd;
      if (csv)
        fprintf(csv, "%s,%g,%.6e,%lld,%.6e,%.10e,%.10e,%.10e,%.10e\n", bd->name, c->fracs[f], dt,
                (long long)s->step, tk[ns], osp_system_kinetic_energy(s) / mgd,
                gravitational_energy(s) / mgd, bench_elastic_energy(s, sim->nl, NULL) / mgd,
                ek[ns]);
      ns++;
    }
    double wall = osp_wtime() - t0;
    double mx[3] = {0, 0, 0};
    for (int k = 0; k < ns; k++)
      for (int q = 0; q < 3; q++)
        if (tk[k] <= c->t_run * (q == 0 ? 0.25 : q == 1 ? 0.5 : 1.0) * (1 + 1e-9))
          mx[q] = fmax(mx[q], fabs(ek[k]));
    double rate = slope(tk, ek, ns); /* N m g d per second */
    fprintf(out,
            "  %-7s %5g %8.3f %8ld %7.2f %10.3e %10.3e  %9.2e %9.2e %9.2e  %+10.2e %+10.2e %+10.2e "
            "%6ld %6.1f%s\n",
            bd->name, c->fracs[f], 1e6 * dt, (long)s->step, c->t_run, el0 / mgd, ke0 / mgd, mx[0],
            mx[1], mx[2], rate, rate * mgd / e0, el0 > 0 ? rate * mgd / el0 : 0.0, contacts, wall,
            fail ? "  unstable" : "");
    osp_sim_destroy(&sim);
  }
  free(tk);
  free(ek);
  return st;
}

int bench_drift_run(const bench_drift_config *c, FILE *out, FILE *csv)
{
  bench_print_config(out, "bench drift", bench_threads());
  bed soft = {0}, real = {0};
  double v_design = 0.0, sec = 0.0;
  OSP_TRY(soft_bed(c, &soft, &v_design, &sec));
  fprintf(out,
          "  soft bed: %d trimers poured for %.2f s (the pour's defaults: E x 0.01, dt_frac 50), "
          "box %.1f mm, "
          "%.1f s; v_design %.3f m/s, t_c %.4g us\n",
          soft.n, c->settle, 1e3 * soft.L, sec, v_design, 1e6 * soft.t_contact);
  int st = OSP_OK;
  if (c->real) {
    st = real_bed(c, &soft, v_design, &real, &sec);
    if (!st)
      fprintf(out,
              "  real-E bed: the benchmark template (%d trimers, ramped to E = %.3g Pa), relaxed "
              "0.02 s with "
              "e = 0.5, %.1f s; t_c(v_design) %.4g us\n",
              real.n, real.E, sec, 1e6 * real.t_contact);
  }
  fprintf(
      out,
      "  then e = 1 (no damping), g = %.2f; energies in units of N m g d (d = %.2f mm); drift = "
      "least-squares slope of the error over the run\n\n",
      9.81, 1e3 * soft.shape.d_bounding);
  if (csv) fprintf(csv, "bed,dt_frac,dt_s,step,t_s,kinetic,gravitational,elastic,error\n");
  fprintf(out, "  %-7s %5s %8s %8s %7s %10s %10s  %29s  %32s %6s %6s\n", "bed", "frac", "dt [us]",
          "steps", "t [s]", "E_el(0)", "KE(0)", "max |error| to T/4, T/2, T",
          "drift /s: N m g d, /E_tot, /E_el", "cont.", "wall");
  if (!st) st = drift_bed(c, &soft, out, csv);
  if (!st && c->real) st = drift_bed(c, &real, out, csv);
  free(soft.st);
  free(real.st);
  return st;
}

/* ---- approach ----------------------------------------------------------------------------- */

void bench_approach_defaults(bench_approach_config *c)
{
  memset(c, 0, sizeof *c);
  c->particles = 900;
  c->seed = 1;
  c->dt_frac = 50;
  c->t_max = 1.5;
  c->window = 0.05;
  c->every = 5;
  c->adaptive = 0;
  c->phi_points = 4000000;
  osp_exec_defaults(&c->exec);
  const double fr[] = {50, 40, 30, 20, 15, 10};
  c->nfrac = 6;
  memcpy(c->fracs, fr, sizeof fr);
}

static int cmp_double(const void *a, const void *b)
{
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

typedef struct speeds {
  double *v;
  long n, cap;
} speeds;

static int speeds_add(speeds *sp, double v)
{
  if (sp->n == sp->cap) {
    long cap = sp->cap ? 2 * sp->cap : 4096;
    double *nv = realloc(sp->v, (size_t)cap * sizeof *nv);
    if (!nv) return OSP_ERROR(OSP_ENOMEM, "out of memory for the impact speeds");
    sp->v = nv;
    sp->cap = cap;
  }
  sp->v[sp->n++] = v;
  return OSP_OK;
}

/* Impacts within the next `horizon` seconds: listed pairs and floor contacts that close at vn
 * and are less than vn x horizon apart. */
static int look(const osp_system *s, const osp_neigh *nl, double horizon, speeds *sp)
{
  for (int i = 0; i < s->nsph; i++) {
    for (int k = nl->start[i]; k < nl->start[i + 1]; k++) {
      int j = nl->list[k];
      double dx = s->x[i] - s->x[j], dy = s->y[i] - s->y[j], dz = s->z[i] - s->z[j];
      min_image(s, &dx, &dy);
      double d = sqrt(dx * dx + dy * dy + dz * dz), gap = d - s->r[i] - s->r[j];
      if (gap <= 0.0) continue;
      double vn =
          ((s->vx[j] - s->vx[i]) * dx + (s->vy[j] - s->vy[i]) * dy + (s->vz[j] - s->vz[i]) * dz) /
          d;
      if (vn > 0.0 && gap < vn * horizon) OSP_TRY(speeds_add(sp, vn));
    }
    double gap = s->z[i] - s->r[i], vn = -s->vz[i];
    if (gap > 0.0 && vn > 0.0 && gap < vn * horizon) OSP_TRY(speeds_add(sp, vn));
  }
  return OSP_OK;
}

/* The stiffest static oscillation: the linearised stiffness k = (3/2) kn delta^{1/2} of each
 * contact, omega^2 = k / m* of the stiffest single contact, and the Gershgorin bound
 * 2 max_b sum_c k_c / m_b; the deepest overlap / radius. */
static void static_contacts(const osp_system *s, const osp_neigh *nl, double *w_single,
                            double *w_bound, double *deepest, double *ksum)
{
  const double c43 = (4.0 / 3.0) * s->hertz.E_star;
  double ws = 0.0, dp = 0.0;
  for (int b = 0; b < s->nbody; b++)
    ksum[b] = 0.0;
  for (int i = 0; i < s->nsph; i++) {
    for (int k = nl->start[i]; k < nl->start[i + 1]; k++) {
      int j = nl->list[k];
      double dx = s->x[i] - s->x[j], dy = s->y[i] - s->y[j], dz = s->z[i] - s->z[j];
      min_image(s, &dx, &dy);
      double delta = s->r[i] + s->r[j] - sqrt(dx * dx + dy * dy + dz * dz);
      if (delta <= 0.0) continue;
      double kl = 1.5 * c43 * sqrt(s->r[i] * s->r[j] / (s->r[i] + s->r[j])) * sqrt(delta);
      ksum[s->body[i]] += kl;
      ksum[s->body[j]] += kl;
      ws = fmax(ws, kl * (s->invm[i] + s->invm[j]));
      dp = fmax(dp, delta / fmin(s->r[i], s->r[j]));
    }
    double df = s->r[i] - s->z[i];
    if (df > 0.0) {
      double kl = 1.5 * c43 * sqrt(s->r[i]) * sqrt(df);
      ksum[s->body[i]] += kl;
      ws = fmax(ws, kl * s->invm[i]);
      dp = fmax(dp, df / s->r[i]);
    }
  }
  double wb = 0.0;
  for (int b = 0; b < s->nbody; b++)
    wb = fmax(wb, 2.0 * ksum[b] / s->mass[b]);
  *w_single = sqrt(ws);
  *w_bound = sqrt(wb);
  *deepest = dp;
}

/* What the steps of one approach run share: the pour, its stop rule, the state of the stepping
 * and the totals over the windows. */
typedef struct approach_run {
  const bench_approach_config *c;
  FILE *out, *csv;
  osp_shape sh;
  osp_params par;     //!< at the pour's stiffness and c->dt_frac
  osp_pour_config pc; //!< the default pour (stop rule, insertion)
  double stiffness;   //!< E scale of the default pour for the trimer
  double box, ztop;   //!< box side, column top [m]
  osp_system *s;
  osp_sim *sim;
  double m, v_design, Es; //!< body mass [kg], free-fall speed [m/s], E* [Pa]
  double tc, dt, mgd;     //!< t_c(v_design), the fixed dt [s]; m g d [J]
  double *ksum;           //!< [nbody] contact stiffness sums (static_contacts)
  speeds sp;              //!< impact speeds of the current window
  double t_check;         //!< simulated time between checks of the stop rule [s]
  double t_fall;          //!< free-fall time from the column top [s]
  double ke_thr;          //!< kinetic energy per particle under which it settles [J]
  long per_window;        //!< checks per table row
  double g_add;           //!< what gravity adds to two approach speeds over three chunks [m/s]
  double t;               //!< simulated time [s]
  long checks;            //!< checks done
  double bound;           //!< bound on the next chunk's approach speeds [m/s]
  int settled, stop;
  double fixed_steps, w_all, v_all;
  double adapt[BENCH_DRIFT_MAX], adapt_v[BENCH_DRIFT_MAX], adapt_c[BENCH_DRIFT_MAX];
  long above_all, impacts_all, beyond;
  double beyond_worst, dt_min, dt_max;
  double t_wall; //!< wall time of the stepping [s]
} approach_run;

/* The default pour of the trimer: its stiffness, the insertion and the time step of pour.c. */
static int approach_setup(approach_run *A)
{
  const bench_approach_config *c = A->c;
  osp_preset_args a;
  osp_preset_defaults(&a);
  OSP_TRY(osp_shape_preset(&A->sh, "trimer", &a));
  osp_params_defaults(&A->par);
  osp_pour_defaults(&A->pc);
  /* the stiffness the default pour chooses for the trimer: the rule's floor (pour.h) */
  A->stiffness = A->pc.stiffness > 0 ? A->pc.stiffness : A->pc.stiffness_min;
  A->par.E *= A->stiffness;
  A->par.dt_frac = c->dt_frac;
  A->box = A->pc.box_d * A->sh.d_volume;
  osp_system *s = NULL;
  OSP_TRY(osp_system_create(&s, &A->sh, c->particles, A->box, A->box, &A->par));
  int st = osp_insert_column(s, A->sh.volume, s->bound_r + 2.0 * s->rmax, A->pc.phi_column, c->seed,
                             &A->ztop);
  if (st) {
    osp_system_destroy(&s);
    return st;
  }
  A->m = s->mass[0];
  A->v_design = sqrt(2.0 * A->par.g * A->ztop);
  A->Es = s->hertz.E_star;
  A->tc = osp_hertz_contact_time(0.5 * A->m, 0.5 * s->rmax, A->Es, A->v_design);
  A->dt = A->tc / A->par.dt_frac;
  A->mgd = A->m * A->par.g * A->sh.d_bounding;
  s->dt = A->dt;
  osp_sim *sim = NULL;
  if ((st = osp_sim_create(&sim, s, &c->exec)) != OSP_OK) {
    osp_system_destroy(&s);
    return st;
  }
  A->s = s;
  A->sim = sim;
  return OSP_OK;
}

/* The pour's stop rule: every check_every steps of the fixed dt (the same simulated time with
 * a re-chosen dt), settled when t > t_fall and KE per particle < ke_threshold m g d, else at
 * t >= t_max; table rows every whole number of checks nearest `window`.  The causal bound on
 * the approach speeds of the next chunk: twice the fastest sphere at a look, plus what gravity
 * adds to both over three chunks. */
static void approach_stop_rule(approach_run *A)
{
  const bench_approach_config *c = A->c;
  A->t_check = A->pc.check_every * A->dt;
  A->t_fall = sqrt(2.0 * A->ztop / A->par.g);
  A->ke_thr = A->pc.ke_threshold * A->mgd;
  A->per_window = lround(fmax(1.0, c->window / A->t_check));
  A->g_add = 2.0 * A->par.g * 3.0 * c->every * A->dt;
  A->bound = A->g_add;
  A->dt_min = INFINITY;
}

static void approach_header(const approach_run *A)
{
  const bench_approach_config *c = A->c;
  FILE *out = A->out;
  fprintf(out,
          "  pour: %d trimers, box %.1f mm, E x %g, column top %.1f mm, v_design %.3f m/s, "
          "t_c %.4g us, dt = t_c / %g = %.4g us; impacts looked for every %d steps\n\n",
          c->particles, 1e3 * A->box, A->stiffness, 1e3 * A->ztop, A->v_design, 1e6 * A->tc,
          A->par.dt_frac, 1e6 * A->dt, c->every);
  static const char *const head[2][14] = {
      {"t [s]", "impacts", "v_max", "v_99", "v_50", "v>vdes", "2|v|max", "KE/mgd", "contacts",
       "deepest", "w_1 dt", "w_bnd dt", "tc(vmax)", "pi/w_bnd"},
      {"", "", "[m/s]", "[m/s]", "[m/s]", "", "[m/s]", "", "", "[r]", "", "", "[us]", "[us]"}};
  for (int h = 0; h < 2; h++)
    fprintf(out, "  %6s %7s %7s %7s %7s %7s %7s %9s %8s %8s %7s %8s %9s %9s\n", head[h][0],
            head[h][1], head[h][2], head[h][3], head[h][4], head[h][5], head[h][6], head[h][7],
            head[h][8], head[h][9], head[h][10], head[h][11], head[h][12], head[h][13]);
  if (A->csv)
    fprintf(A->csv, "t_s,impacts,v_max,v_99,v_50,above_v_design,twice_max_sphere_speed,ke_per_mgd,"
                    "contacts,deepest_over_r,omega_single,omega_bound,tc_vmax_s,dt_s\n");
}

/* One chunk of `every` steps (with the fixed dt, no further than the next check), the look at
 * the impacts within the next chunk, and the bound on its approach speeds (*wbound: the
 * window's largest); with `adaptive` the next chunk's dt is t_c(bound) / dt_frac. */
static int approach_chunk(approach_run *A, double *wbound)
{
  const bench_approach_config *c = A->c;
  osp_system *s = A->s;
  speeds *sp = &A->sp;
  long k = c->every;
  if (!c->adaptive) { /* the fixed dt: exactly check_every steps per check */
    long left = (A->checks + 1) * (long)A->pc.check_every - (long)s->step;
    k = left < k ? left : k;
  }
  const double h = s->dt;
  int st = osp_sim_run(A->sim, k);
  A->t += k * h;
  long before = sp->n;
  if (!st) st = look(s, A->sim->nl, c->every * h, sp);
  /* the chunk just run, had dt been re-chosen at the look before it */
  const double tcb = osp_hertz_contact_time(0.5 * A->m, 0.5 * s->rmax, A->Es, A->bound);
  for (int f = 0; f < c->nfrac; f++)
    A->adapt_c[f] += k * h / (tcb / c->fracs[f]);
  for (long i = before; i < sp->n; i++)
    if (sp->v[i] > A->bound) {
      A->beyond++;
      A->beyond_worst = fmax(A->beyond_worst, sp->v[i] / A->bound);
    }
  double vs = 0.0;
  for (int i = 0; i < s->nsph; i++)
    vs = fmax(vs, s->vx[i] * s->vx[i] + s->vy[i] * s->vy[i] + s->vz[i] * s->vz[i]);
  A->bound = 2.0 * sqrt(vs) + A->g_add;
  *wbound = fmax(*wbound, A->bound);
  if (c->adaptive) { /* the next chunk at t_c(bound) / frac */
    s->dt = osp_hertz_contact_time(0.5 * A->m, 0.5 * s->rmax, A->Es, A->bound) / A->par.dt_frac;
    A->dt_min = fmin(A->dt_min, s->dt);
    A->dt_max = fmax(A->dt_max, s->dt);
  }
  return st;
}

/* The chunks up to the next check, then the check: the overlaps, and the stop rule. */
static int approach_check(approach_run *A, double *wbound)
{
  const double t_end = (A->checks + 1) * A->t_check;
  int st = OSP_OK;
  while (A->t < t_end * (1.0 - 1e-12) && !st)
    st = approach_chunk(A, wbound);
  A->checks++;
  if (!st) st = osp_sim_check(A->sim, A->pc.max_overlap);
  if (st) return st;
  double kep = osp_system_kinetic_energy(A->s) / A->s->nbody;
  if (A->t > A->t_fall && kep < A->ke_thr) A->settled = A->stop = 1;
  if (A->t >= A->c->t_max) A->stop = 1;
  return OSP_OK;
}

/* The row of the window that began at w0: its impacts, and the contacts at its end; then the
 * steps of this window at a dt re-chosen from its own (hindsight) largest approach speed,
 * alone and capped by its stiffest static oscillation, for each resolution. */
static void approach_row(approach_run *A, double w0, double wbound)
{
  const bench_approach_config *c = A->c;
  const osp_system *s = A->s;
  const double m = A->m, mgd = A->mgd, dt = A->dt, t = A->t;
  speeds *sp = &A->sp;
  if (sp->n > 0)
    qsort(sp->v, (size_t)sp->n, sizeof *sp->v, cmp_double); /* no impacts yet: no array */
  double vmax = sp->n ? sp->v[sp->n - 1] : 0.0,
         v99 = sp->n ? sp->v[(long)(0.99 * (sp->n - 1))] : 0.0;
  double v50 = sp->n ? sp->v[(sp->n - 1) / 2] : 0.0;
  long above = 0;
  for (long q = 0; q < sp->n; q++)
    above += sp->v[q] > A->v_design;
  double w1, wb, deep;
  static_contacts(s, A->sim->nl, &w1, &wb, &deep, A->ksum);
  long contacts;
  bench_elastic_energy(s, A->sim->nl, &contacts);
  double tcv = vmax > 0 ? osp_hertz_contact_time(0.5 * m, 0.5 * s->rmax, A->Es, vmax) : INFINITY;
  double ke = osp_system_kinetic_energy(s) / s->nbody / mgd;
  fprintf(A->out,
          "  %6.3f %7ld %7.3f %7.3f %7.3f %7ld %7.3f %9.2e %8ld %8.4f %7.4f %8.4f %9.1f %9.1f\n", t,
          sp->n, vmax, v99, v50, above, wbound, ke, contacts, deep, w1 * dt, wb * dt, 1e6 * tcv,
          1e6 * OSP_PI / wb);
  if (A->csv)
    fprintf(A->csv, "%.6f,%ld,%.6e,%.6e,%.6e,%ld,%.6e,%.6e,%ld,%.6e,%.6e,%.6e,%.6e,%.6e\n", t,
            sp->n, vmax, v99, v50, above, wbound, ke, contacts, deep, w1, wb, tcv, s->dt);
  const double span = t - w0;
  A->fixed_steps += span / dt;
  for (int f = 0; f < c->nfrac; f++) {
    A->adapt[f] += span / (fmin(tcv, OSP_PI / wb) / c->fracs[f]);
    A->adapt_v[f] += span / (tcv / c->fracs[f]);
  }
  A->w_all = fmax(A->w_all, wb);
  A->v_all = fmax(A->v_all, vmax);
  A->above_all += above;
  A->impacts_all += sp->n;
}

/* The checks of one window, then its row. */
static int approach_window(approach_run *A)
{
  const double w0 = A->t;
  double wbound = 0.0;
  A->sp.n = 0;
  int st = OSP_OK;
  for (long q = 0; q < A->per_window && !A->stop && !st; q++)
    st = approach_check(A, &wbound);
  if (!st) approach_row(A, w0, wbound);
  return st;
}

/* The totals, and the steps a re-chosen dt would have taken (or, with `adaptive`, the range of
 * the dt it took). */
static void approach_summary(const approach_run *A)
{
  const bench_approach_config *c = A->c;
  FILE *out = A->out;
  const double fixed_steps = A->fixed_steps;
  fprintf(out,
          "\n  %ld impacts in %.2f s, the fastest at %.3f m/s (%.2f v_design), %ld above "
          "v_design; stiffest static bound w dt = %.4f; %.1f s wall\n",
          A->impacts_all, c->t_max, A->v_all, A->v_all / A->v_design, A->above_all,
          A->w_all * A->dt, A->t_wall);
  fprintf(out, "  w_1: the stiffest single contact, sqrt(k / m*); w_bnd: sqrt(2 max_b sum_c k_c / "
               "m_b) (Gershgorin); k = (3/2) kn delta^(1/2)\n");
  fprintf(out,
          "  2|v|max: twice the fastest sphere at a look + 2 g x 3 chunks, a bound on the next "
          "chunk's approach speeds; %ld impacts exceeded the bound of the look before them "
          "(worst %.2fx)\n",
          A->beyond, A->beyond_worst);
  if (c->adaptive) {
    fprintf(out, "  dt re-chosen after every look as t_c(2|v|max) / %g: %.4g to %.4g us\n",
            A->par.dt_frac, 1e6 * A->dt_min, 1e6 * A->dt_max);
    return;
  }
  fprintf(out,
          "  steps of this pour with dt re-chosen as t_c(v) / frac, against %.0f at the fixed "
          "dt = t_c(v_design) / %g (ratio in brackets):\n",
          fixed_steps, A->par.dt_frac);
  fprintf(out, "  %6s %22s %22s %26s\n", "frac", "v = 2|v|max (causal)", "v = window's v_max",
          "same, dt <= pi/w_bnd/frac");
  for (int f = 0; f < c->nfrac; f++)
    fprintf(out, "  %6g %15.0f (%4.2f) %15.0f (%4.2f) %19.0f (%4.2f)\n", c->fracs[f], A->adapt_c[f],
            A->adapt_c[f] / fixed_steps, A->adapt_v[f], A->adapt_v[f] / fixed_steps, A->adapt[f],
            A->adapt[f] / fixed_steps);
}

/* phi of the bed as it stands (when asked for) and the result line. */
static int approach_result(const approach_run *A)
{
  const bench_approach_config *c = A->c;
  osp_phi_result phi = {0};
  int st = OSP_OK;
  if (c->phi_points > 0)
    st = osp_phi_measure(A->s, A->sh.volume, A->sh.d_bounding, c->phi_points, &phi);
  if (!st)
    fprintf(A->out,
            "\nresult: seed %llu dt_frac %g %s steps %lld t %.4f %s phi %.6f phi_com %.6f\n",
            (unsigned long long)c->seed, A->par.dt_frac, c->adaptive ? "adaptive" : "fixed",
            (long long)A->s->step, A->t, A->settled ? "settled" : "t_max", phi.phi, phi.phi_com);
  return st;
}

int bench_approach_run(const bench_approach_config *c, FILE *out, FILE *csv)
{
  bench_print_config(out, "bench approach", bench_threads());
  approach_run A = {.c = c, .out = out, .csv = csv};
  OSP_TRY(approach_setup(&A));
  approach_stop_rule(&A);
  int st = OSP_OK;
  A.ksum = malloc((size_t)A.s->nbody * sizeof *A.ksum);
  if (!A.ksum) st = OSP_ERROR(OSP_ENOMEM, "out of memory");
  approach_header(&A);
  double t_wall = osp_wtime();
  while (!A.stop && !st)
    st = approach_window(&A);
  A.t_wall = osp_wtime() - t_wall;
  if (!st) {
    approach_summary(&A);
    st = approach_result(&A);
  }
  free(A.sp.v);
  free(A.ksum);
  osp_sim_destroy(&A.sim);
  return st;
}
