/** \file bench_collide.c  Realised restitution of single impacts against dt (see bench_collide.h).
 */
#include "bench_collide.h"

#include "harness.h"

#include "ospack/error.h"
#include "ospack/hertz.h"
#include "ospack/insert.h"
#include "ospack/pour.h"
#include "ospack/real.h"
#include "ospack/rigid.h"
#include "ospack/sim.h"

#include <math.h>
#include <string.h>

void bench_collide_defaults(bench_collide_config *c)
{
  memset(c, 0, sizeof *c);
  const double fr[] = {50, 40, 30, 20, 15, 10}, e[] = {0.2, 0.5, 0.9, 1.0};
  const double v[] = {0.01, 0.03, 0.1, 0.3, 1.0, 0.0 /* v_design */, 3.0};
  c->nfrac = 6;
  memcpy(c->fracs, fr, sizeof fr);
  c->ne = 4;
  memcpy(c->e, e, sizeof e);
  c->nv = 7;
  memcpy(c->v, v, sizeof v);
  c->v_design = 0.0;
  c->stiffness = 0.01;
  c->phases = 8;
  c->ref_frac = 2000.0;
  osp_exec_defaults(&c->exec);
}

int bench_collide_design_speed(double *v)
{
  osp_preset_args a;
  osp_preset_defaults(&a);
  osp_shape sh;
  OSP_TRY(osp_shape_preset(&sh, "trimer", &a));
  osp_params par;
  osp_params_defaults(&par);
  osp_pour_config pc;
  osp_pour_defaults(&pc);
  osp_system *s = NULL;
  double box = pc.box_d * sh.d_volume, ztop = 0.0;
  OSP_TRY(osp_system_create(&s, &sh, pc.particles, box, box, &par));
  int st =
      osp_insert_column(s, sh.volume, s->bound_r + 2.0 * s->rmax, pc.phi_column, pc.seed, &ztop);
  osp_system_destroy(&s);
  *v = sqrt(2.0 * par.g * ztop); /* the pour's choice (pour.c) */
  return st;
}

/* ---- rigid-body kinematics ---------------------------------------------------------------- */

static void quat_axis_angle(double q[4], double ax, double ay, double az, double deg)
{
  double n = sqrt(ax * ax + ay * ay + az * az), h = 0.5 * deg * OSP_PI / 180.0;
  q[0] = cos(h);
  q[1] = sin(h) * ax / n;
  q[2] = sin(h) * ay / n;
  q[3] = sin(h) * az / n;
}

/* The shortest rotation taking unit vector u to unit vector w (not antiparallel). */
static void quat_from_to(double q[4], const double u[3], const double w[3])
{
  double c[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]};
  double q0 = 1.0 + u[0] * w[0] + u[1] * w[1] + u[2] * w[2];
  double n = sqrt(q0 * q0 + c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
  q[0] = q0 / n;
  q[1] = c[0] / n;
  q[2] = c[1] / n;
  q[3] = c[2] / n;
}

static void mat_vec(const double A[9], const double x[3], double y[3])
{
  for (int r = 0; r < 3; r++)
    y[r] = A[3 * r] * x[0] + A[3 * r + 1] * x[1] + A[3 * r + 2] * x[2];
}

/* Space-frame offset r = A o of sphere k of body b and its velocity V + w x r, from the body
 * state (the sphere arrays hold the drift's half-step velocities after a step). */
static void sphere_kinematics(const osp_system *s, int b, int k, double r[3], double v[3])
{
  double A[9];
  osp_quat_to_matrix(s->q0[b], s->q1[b], s->q2[b], s->q3[b], A);
  int i = s->first[b] + k;
  double o[3] = {s->ox[i], s->oy[i], s->oz[i]};
  double wb[3] = {s->Lb1[b] / s->I1[b], s->Lb2[b] / s->I2[b], s->Lb3[b] / s->I3[b]}, w[3];
  mat_vec(A, o, r);
  mat_vec(A, wb, w);
  v[0] = s->VX[b] + w[1] * r[2] - w[2] * r[1];
  v[1] = s->VY[b] + w[2] * r[0] - w[0] * r[2];
  v[2] = s->VZ[b] + w[0] * r[1] - w[1] * r[0];
}

/* (r x n) . I^-1 (r x n) of body b for a contact at sphere offset r (space frame) along n. */
static double rotational_compliance(const osp_system *s, int b, const double r[3],
                                    const double n[3])
{
  double A[9];
  osp_quat_to_matrix(s->q0[b], s->q1[b], s->q2[b], s->q3[b], A);
  double c[3] = {r[1] * n[2] - r[2] * n[1], r[2] * n[0] - r[0] * n[2], r[0] * n[1] - r[1] * n[0]};
  double cb[3];
  for (int k = 0; k < 3; k++)
    cb[k] = A[k] * c[0] + A[3 + k] * c[1] + A[6 + k] * c[2]; /* A^T c */
  return cb[0] * cb[0] / s->I1[b] + cb[1] * cb[1] / s->I2[b] + cb[2] * cb[2] / s->I3[b];
}

static int body_of_id(const osp_system *s, int id)
{
  for (int b = 0; b < s->nbody; b++)
    if (s->id[b] == id) return b;
  return -1;
}

/* ---- one impact --------------------------------------------------------------------------- */

/* The first contact of an impact: the sphere of each body that touches first, and the normal. */
typedef struct first_contact {
  int ci;      //!< sphere of body 0 (within the body)
  int cj;      //!< sphere of body 1 (within the body); -1: the floor
  double n[3]; //!< contact normal, from j to i (+z for the floor)
} first_contact;

/* Body 0 falling onto the floor at v, its first sphere to touch reaching it at t_touch. */
static void place_on_floor(osp_system *s, int n, double v, double t_touch, first_contact *fc)
{
  double t_first = INFINITY;
  s->X[0] = s->Y[0] = 0.025;
  s->Z[0] = 0.02;
  s->VZ[0] = -v;
  for (int k = 0; k < n; k++) {
    double r[3], u[3];
    sphere_kinematics(s, 0, k, r, u);
    double t = (s->Z[0] + r[2] - s->r[k]) / v;
    if (t < t_first) t_first = t, fc->ci = k;
  }
  s->Z[0] -= v * (t_first - t_touch);
}

/* Bodies 0 and 1 approaching along x at v (body 1 offset by ic->offset), the first pair of
 * spheres to touch meeting at t_touch.  Returns 0 if the bodies never touch. */
static int place_pair(osp_system *s, const bench_impact_case *ic, int n, double v, double t_touch,
                      first_contact *fc)
{
  double t_first = INFINITY;
  s->X[0] = 0.02;
  s->Y[0] = 0.025;
  s->Z[0] = 0.02;
  s->X[1] = 0.02 + 4.0 * s->bound_r;
  s->Y[1] = 0.025 + ic->offset[1];
  s->Z[1] = 0.02 + ic->offset[2];
  s->VX[0] = 0.5 * v;
  s->VX[1] = -0.5 * v;
  const double w[3] = {-v, 0.0, 0.0}; /* velocity of body 1 relative to body 0 */
  double dstar[3] = {0, 0, 0};
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) {
      double ri[3], rj[3], u[3];
      sphere_kinematics(s, 0, i, ri, u);
      sphere_kinematics(s, 1, j, rj, u);
      double p[3] = {s->X[1] + rj[0] - s->X[0] - ri[0], s->Y[1] + rj[1] - s->Y[0] - ri[1],
                     s->Z[1] + rj[2] - s->Z[0] - ri[2]};
      double R = s->r[i] + s->r[n + j];
      double pw = p[0] * w[0] + p[1] * w[1] + p[2] * w[2], ww = w[0] * w[0];
      double disc = pw * pw - ww * (p[0] * p[0] + p[1] * p[1] + p[2] * p[2] - R * R);
      if (disc < 0.0) continue;
      double t = (-pw - sqrt(disc)) / ww;
      if (t > 0.0 && t < t_first) {
        t_first = t, fc->ci = i, fc->cj = j;
        for (int k = 0; k < 3; k++)
          dstar[k] = p[k] + w[k] * t; /* from i to j at the touch */
      }
    }
  if (!isfinite(t_first)) return 0;
  double dn = sqrt(dstar[0] * dstar[0] + dstar[1] * dstar[1] + dstar[2] * dstar[2]);
  for (int k = 0; k < 3; k++)
    fc->n[k] = -dstar[k] / dn; /* from j to i */
  s->X[1] += w[0] * (t_first - t_touch);
  return 1;
}

/* Effective mass of the first contact, alone, along its normal, and the m* of the damping. */
static void contact_masses(const osp_system *s, int nb, const first_contact *fc, bench_impact *out)
{
  double r[3], u[3];
  sphere_kinematics(s, 0, fc->ci, r, u);
  double c = 1.0 / s->mass[0] + rotational_compliance(s, 0, r, fc->n);
  if (nb == 2) {
    sphere_kinematics(s, 1, fc->cj, r, u);
    c += 1.0 / s->mass[1] + rotational_compliance(s, 1, r, fc->n);
  }
  out->m_eff = 1.0 / c;
  out->m_star = nb == 2 ? 1.0 / (1.0 / s->mass[0] + 1.0 / s->mass[1]) : s->mass[0];
}

/* Closing speed of the first-touch pair along the normal: (v_j - v_i) . n (bodies by id: the
 * simulation may reorder them). */
static double normal_speed(const osp_system *s, int nb, const first_contact *fc)
{
  double r[3], vi[3], vj[3] = {0, 0, 0}, un = 0.0;
  sphere_kinematics(s, body_of_id(s, 0), fc->ci, r, vi);
  if (nb == 2) sphere_kinematics(s, body_of_id(s, 1), fc->cj, r, vj);
  for (int k = 0; k < 3; k++)
    un += (vj[k] - vi[k]) * fc->n[k];
  return un;
}

/* 1 if a sphere carries a force; with `mark`, every such sphere is noted in touched[id n + k]. */
static int any_force(const osp_system *s, int nb, int n, int mark, int *touched)
{
  int any = 0;
  for (int b = 0; b < nb; b++) {
    int id = s->id[b];
    for (int k = 0; k < n; k++) {
      int i = s->first[b] + k;
      if (s->fx[i] != 0.0 || s->fy[i] != 0.0 || s->fz[i] != 0.0) {
        any = 1;
        if (mark) touched[id * n + k] = 1;
      }
    }
  }
  return any;
}

/* The most spheres of one body noted in touched. */
static int most_touched(const int *touched, int nb, int n)
{
  int most = 0;
  for (int b = 0; b < nb; b++) {
    int c = 0;
    for (int k = 0; k < n; k++)
      c += touched[b * n + k];
    if (c > most) most = c;
  }
  return most;
}

/* What the watch of an impact shares. */
typedef struct impact_watch {
  first_contact fc;
  int nb, n;                      //!< bodies, spheres per body
  double ke0;                     //!< kinetic energy before the impact [J]
  int state;                      //!< 0 before the first contact, 1 in it, 2 after it
  long stop_at;                   //!< steps to run at most
  int touched[2 * OSP_SHAPE_MAX]; //!< [id n + k]: sphere k of body id touched in the first episode
} impact_watch;

/* Step until the first contact episode has ended (and, for a rigid body, 3 contact durations
 * more, to count the episodes that follow) or the step limit: the steps, touches, realised
 * restitution and energy ratio of the first episode into out. */
static int watch_impact(osp_sim *sim, impact_watch *iw, bench_impact *out)
{
  const osp_system *s = sim->sys;
  const int nb = iw->nb, n = iw->n;
  const double un0 = out->vn;
  int in_contact_prev = 0;
  for (long step = 0; step < iw->stop_at; step++) {
    int st = osp_sim_run(sim, 1);
    if (st) return st;
    int any = any_force(s, nb, n, iw->state < 2, iw->touched);
    if (iw->state == 0 && any) {
      iw->state = 1;
      out->first_touch = most_touched(iw->touched, nb, n);
    }
    if (iw->state == 1) {
      if (any) {
        out->steps++;
      } else {
        iw->state = 2;
        out->episodes = 1;
        out->e_n = -normal_speed(s, nb, &iw->fc) / un0;
        out->energy_ratio = osp_system_kinetic_energy(s) / iw->ke0;
        /* a rigid body may come back: watch 3 contact durations more (not for spheres) */
        if (n == 1) break;
        iw->stop_at = step + 1 + 3 * (out->steps + 10);
      }
    } else if (iw->state == 2 && any && !in_contact_prev) {
      out->episodes++;
    }
    in_contact_prev = any;
  }
  return OSP_OK;
}

int bench_impact_run(const bench_impact_case *ic, const osp_params *par_in, const osp_exec *ex,
                     double v, double dt, double phase, bench_impact *out)
{
  memset(out, 0, sizeof *out);
  osp_params par = *par_in;
  par.g = 0.0;
  const osp_shape *sh = ic->shape;
  const int nb = ic->nbody, n = sh->n;
  osp_system *s = NULL;
  OSP_TRY(osp_system_create(&s, sh, nb, 0.05, 0.05, &par));
  for (int b = 0; b < nb; b++) {
    s->q0[b] = ic->q[b][0];
    s->q1[b] = ic->q[b][1];
    s->q2[b] = ic->q[b][2];
    s->q3[b] = ic->q[b][3];
  }
  const double t_touch = (1.0 + phase) * dt;
  impact_watch iw = {.fc = {0, -1, {0, 0, 1}}, .nb = nb, .n = n};
  if (nb == 1) {
    place_on_floor(s, n, v, t_touch, &iw.fc);
  } else if (!place_pair(s, ic, n, v, t_touch, &iw.fc)) {
    osp_system_destroy(&s);
    return OSP_ERROR(OSP_EINVAL, "impact case '%s': the bodies never touch", ic->name);
  }
  contact_masses(s, nb, &iw.fc, out);
  s->dt = dt;
  osp_sim *sim = NULL;
  int st = osp_sim_create(&sim, s, ex);
  if (st) {
    osp_system_destroy(&s);
    return st;
  }
  iw.ke0 = osp_system_kinetic_energy(s);
  const double un0 = normal_speed(s, nb, &iw.fc);
  out->vn = un0;
  /* expected contact steps (elastic, at this speed and effective mass) bound the run */
  const double rstar = 1.0 / (1.0 / s->r[iw.fc.ci] + (nb == 2 ? 1.0 / s->r[n + iw.fc.cj] : 0.0));
  double tc = osp_hertz_contact_time(out->m_eff, rstar, s->hertz.E_star, fmax(un0, 1e-12));
  iw.stop_at = 10 + (long)(20.0 * tc / dt + 4.0 * t_touch / dt);
  st = watch_impact(sim, &iw, out);
  out->touched = most_touched(iw.touched, nb, n); /* at least the most spheres of one body */
  osp_sim_destroy(&sim);
  if (st) return st;
  if (iw.state < 2)
    return OSP_ERROR(OSP_EFAILED, "impact case '%s': the first contact %s within %ld steps",
                     ic->name, iw.state == 0 ? "did not begin" : "did not end", iw.stop_at);
  return OSP_OK;
}

/* ---- the suite ---------------------------------------------------------------------------- */

typedef struct phase_stats {
  double mean, min, max, worst; //!< e_n over the phases; worst: the signed largest |e_n/e - 1|
  double energy, steps;         //!< mean energy ratio and contact steps
  bench_impact first;           //!< the first phase's impact (geometry, touches)
  int touched_max, episodes_max;
} phase_stats;

/* Every phase of one impact at (v, dt) (c->phases of them, simulated with c->exec); CSV lines
 * when csv is set. */
static int run_phases(const bench_collide_config *c, const bench_impact_case *ic,
                      const osp_params *par, double v, double v_design, double frac, double dt,
                      double e_against, const char *geometry, FILE *csv, phase_stats *ps)
{
  const int phases = c->phases;
  memset(ps, 0, sizeof *ps);
  ps->min = INFINITY;
  ps->max = -INFINITY;
  for (int k = 0; k < phases; k++) {
    bench_impact im;
    OSP_TRY(bench_impact_run(ic, par, &c->exec, v, dt, (k + 0.5) / phases, &im));
    if (k == 0) ps->first = im;
    ps->mean += im.e_n / phases;
    ps->energy += im.energy_ratio / phases;
    ps->steps += (double)im.steps / phases;
    ps->min = fmin(ps->min, im.e_n);
    ps->max = fmax(ps->max, im.e_n);
    double err = im.e_n / e_against - 1.0;
    if (fabs(err) > fabs(ps->worst)) ps->worst = err;
    if (im.touched > ps->touched_max) ps->touched_max = im.touched;
    if (im.episodes > ps->episodes_max) ps->episodes_max = im.episodes;
    if (csv)
      fprintf(csv, "%s,%s,%.3f,%.6g,%.4f,%.6g,%.4f,%.6e,%.8f,%.6e,%.8f,%.6g,%.6f,%ld,%d,%d,%d\n",
              geometry, ic->name, par->e, v, v / v_design, frac, (k + 0.5) / phases, dt, im.e_n,
              im.e_n / par->e - 1.0, im.energy_ratio, im.vn, im.m_eff / im.m_star, im.steps,
              im.touched, im.first_touch, im.episodes);
  }
  return OSP_OK;
}

static int sphere_tables(const bench_collide_config *c, const osp_params *base, double v_design,
                         FILE *out, FILE *csv)
{
  osp_preset_args a;
  osp_preset_defaults(&a);
  osp_shape sph;
  OSP_TRY(osp_shape_preset(&sph, "sphere", &a));
  bench_impact_case cases[2] = {
      {"sphere-sphere", &sph, 2, {{1, 0, 0, 0}, {1, 0, 0, 0}}, {0, 0, 0}, 0},
      {"sphere-floor", &sph, 1, {{1, 0, 0, 0}, {1, 0, 0, 0}}, {0, 0, 0}, 0},
  };
  const double m = base->rho * sph.volume;
  osp_hertz h;
  OSP_TRY(osp_hertz_init(&h, base->E, base->nu, 0.5));
  const double tcd = osp_hertz_contact_time(0.5 * m, 0.5 * sph.r[0], h.E_star, v_design);
  fprintf(out,
          "Head-on impacts of spheres (a = %.3g mm, m = %.4g kg): dt = t_c(v_design) / frac, "
          "t_c(v_design) = %.4g us (m* = m/2, R* = a/2).\n",
          1e3 * sph.r[0], m, 1e6 * tcd);
  fprintf(
      out,
      "Cell: the worst relative error of the realised e over %d first-touch phases, %%; "
      "'ref' = dt = t_c / %g.  t_c(v)/dt = frac (v_design/v)^(1/5), x 2^(1/5) on the floor.\n\n",
      c->phases, c->ref_frac);
  for (int g = 0; g < 2; g++)
    for (int ie = 0; ie < c->ne; ie++) {
      osp_params par = *base;
      par.e = c->e[ie];
      fprintf(out, "  %s, e = %.2f\n  %8s %8s", cases[g].name, par.e, "v [m/s]", "v/v_des");
      for (int f = 0; f < c->nfrac; f++)
        fprintf(out, "  frac %-4g", c->fracs[f]);
      fprintf(out, "  %9s  %s\n", "ref", "steps in contact at each frac (mean)");
      for (int iv = 0; iv < c->nv; iv++) {
        double v = c->v[iv] > 0 ? c->v[iv] : v_design;
        fprintf(out, "  %8.3g %8.3f", v, v / v_design);
        double steps[BENCH_COLLIDE_MAX];
        for (int f = 0; f <= c->nfrac; f++) {
          double frac = f < c->nfrac ? c->fracs[f] : c->ref_frac;
          phase_stats ps;
          OSP_TRY(run_phases(c, &cases[g], &par, v, v_design, frac, tcd / frac, par.e, "sphere",
                             csv, &ps));
          if (f < c->nfrac) steps[f] = ps.steps;
          fprintf(out, f < c->nfrac ? "  %+9.3f" : "  %+9.4f", 100.0 * ps.worst);
        }
        fprintf(out, "  ");
        for (int f = 0; f < c->nfrac; f++)
          fprintf(out, " %.0f", steps[f]);
        fprintf(out, "\n");
      }
      fprintf(out, "\n");
    }
  return OSP_OK;
}

static int trimer_table(const bench_collide_config *c, const osp_params *base, double v_design,
                        FILE *out, FILE *csv)
{
  osp_preset_args a;
  osp_preset_defaults(&a);
  osp_shape tri;
  OSP_TRY(osp_shape_preset(&tri, "trimer", &a));
  const double px[3] = {1, 0, 0}, mx[3] = {-1, 0, 0}, mz[3] = {0, 0, -1};
  enum { NCASE = 11 };
  bench_impact_case cs[NCASE];
  /* the trimer's plane is the body's 1-2 plane, sphere 0 on the +1 axis (shape.c); each case
   * names the part that meets the floor or the other body */
  const double roll[3] = {cos(OSP_PI / 6), sin(OSP_PI / 6), 0};
  cs[0] = (bench_impact_case){"floor: apex down", &tri, 1, {{0}}, {0}, 0};
  quat_from_to(cs[0].q[0], px, mz);
  cs[1] = (bench_impact_case){"floor: apex rolled 30", &tri, 1, {{0}}, {0}, 0};
  quat_from_to(cs[1].q[0], roll, mz); /* plane vertical, sphere 0 30 deg from the bottom */
  cs[2] = (bench_impact_case){"floor: apex tilted 25", &tri, 1, {{0}}, {0}, 0};
  quat_axis_angle(cs[2].q[0], 0, 1, 0, 25); /* plane tilted 25 deg, sphere 0 lowest */
  cs[3] = (bench_impact_case){"floor: apex tilted 40", &tri, 1, {{0}}, {0}, 0};
  quat_axis_angle(cs[3].q[0], 0, 1, 0, 40);
  cs[4] = (bench_impact_case){"floor: edge down", &tri, 1, {{0}}, {0}, 2};
  quat_from_to(cs[4].q[0], mx, mz); /* plane vertical, spheres 1 and 2 lowest */
  cs[5] = (bench_impact_case){"floor: edge tilted 25", &tri, 1, {{0}}, {0}, -1};
  quat_axis_angle(cs[5].q[0], 0, 1, 0, -25); /* spheres 1 and 2 lowest, off the centre */
  cs[6] = (bench_impact_case){"floor: flat", &tri, 1, {{1, 0, 0, 0}}, {0}, 3};
  cs[7] = (bench_impact_case){"pair: apex-apex", &tri, 2, {{1, 0, 0, 0}, {0, 0, 0, 1}}, {0}, 0};
  cs[8] = (bench_impact_case){"pair: apex-edge", &tri, 2, {{1, 0, 0, 0}, {1, 0, 0, 0}}, {0}, -1};
  cs[9] = (bench_impact_case){"pair: oblique 1", &tri, 2, {{0}}, {0, 1.2e-3, -0.6e-3}, 0};
  quat_axis_angle(cs[9].q[0], 0.2, 1, 0.3, 40);
  quat_axis_angle(cs[9].q[1], 1, -0.5, 0.7, 70);
  cs[10] = (bench_impact_case){"pair: oblique 2", &tri, 2, {{0}}, {0, -2.0e-3, 1.5e-3}, 0};
  quat_axis_angle(cs[10].q[0], 1, 1, 0, 100);
  quat_axis_angle(cs[10].q[1], 0, 1, -1, 35);
  const double m = base->rho * tri.volume;
  osp_hertz h;
  OSP_TRY(osp_hertz_init(&h, base->E, base->nu, 0.5));
  const double tcd = osp_hertz_contact_time(0.5 * m, 0.5 * a.a, h.E_star, v_design);
  fprintf(
      out,
      "Trimer impacts (delta = %.2f a, m = %.4g kg) at v_design = %.3f m/s (the falling body's "
      "speed, or the pair's relative speed along x), dt = t_c(v_design) / frac, t_c = %.4g us.\n",
      a.delta, m, v_design, 1e6 * tcd);
  fprintf(out,
          "m_eff/m*: effective mass of the first contact alone along its normal over the m* the "
          "damping "
          "uses (k symmetric contacts at once: 1/k).\ne_pred = e of the scaled ODE with alpha "
          "sqrt(m* / m_eff); e_ref at dt = t_c / %g; vn = normal approach speed.  Cells: worst "
          "error of e "
          "against e_ref over %d phases, %%.\n\n",
          c->ref_frac, c->phases);
  for (int ie = 0; ie < c->ne; ie++) {
    osp_params par = *base;
    par.e = c->e[ie];
    fprintf(out, "  e = %.2f\n  %-22s %5s %6s %7s %8s %8s %8s %8s", par.e, "case", "touch", "vn",
            "m_eff/m*", "e_pred", "e_ref", "ref/e-1", "E ratio");
    for (int f = 0; f < c->nfrac; f++)
      fprintf(out, "  frac %-4g", c->fracs[f]);
    fprintf(out, "  %s\n", "steps at frac");
    for (int k = 0; k < NCASE; k++) {
      phase_stats ref;
      OSP_TRY(run_phases(c, &cs[k], &par, v_design, v_design, c->ref_frac, tcd / c->ref_frac,
                         par.e, "trimer", csv, &ref));
      double meff = ref.first.m_eff / ref.first.m_star;
      if (cs[k].symmetric > 1) meff = 1.0 / cs[k].symmetric;
      char pred[16] = "-";
      if (cs[k].symmetric >= 0 && (ref.touched_max == 1 || cs[k].symmetric > 1)) {
        double ep;
        osp_hertz hh;
        OSP_TRY(osp_hertz_init(&hh, par.E, par.nu, par.e));
        OSP_TRY(osp_hertz_restitution(hh.alpha / sqrt(meff), 1, &ep, NULL));
        snprintf(pred, sizeof pred, "%.4f", ep);
      }
      fprintf(out, "  %-22s %2d/%-2d %6.3f %8.3f %8s %8.4f %+8.3f %8.4f", cs[k].name,
              ref.first.first_touch, ref.touched_max, ref.first.vn, meff, pred, ref.mean,
              100.0 * (ref.mean / par.e - 1.0), ref.energy);
      double steps[BENCH_COLLIDE_MAX];
      for (int f = 0; f < c->nfrac; f++) {
        phase_stats ps;
        OSP_TRY(run_phases(c, &cs[k], &par, v_design, v_design, c->fracs[f], tcd / c->fracs[f],
                           ref.mean, "trimer", csv, &ps));
        steps[f] = ps.steps;
        fprintf(out, "  %+9.3f", 100.0 * ps.worst);
      }
      fprintf(out, "  ");
      for (int f = 0; f < c->nfrac; f++)
        fprintf(out, " %.0f", steps[f]);
      fprintf(out, "%s\n", ref.episodes_max > 1 ? "  (a second contact follows)" : "");
    }
    fprintf(out, "\n");
  }
  fprintf(out, "touch: spheres touching at the first contact step / in the whole first episode.\n");
  return OSP_OK;
}

/* One collision of the scaled ODE of hertz.h (x = delta / delta0, s = t v0 / delta0, closing
 * speed 1 at the touch) with the engine's update: kick by h/2, drift by h, force at x_{n+1}
 * from the speed the sphere has after the drift (the half-step speed u_{n+1/2}), kick by h/2.
 * predict = 1: the force takes the speed predicted for the full step, u_{n+1/2} + (h/2) a_n,
 * instead.  The touch falls at `phase` of a step. */
static double scaled_restitution(double alpha, double h, double phase, int predict)
{
  double x = -phase * h, u = 1.0, a = 0.0; /* x is the overlap; u = dx/ds, closing > 0 */
  int touched = 0;
  for (long n = 0; n < 100000000L; n++) {
    double uh = u + 0.5 * h * a;
    x += h * uh;
    double vf = predict ? uh + 0.5 * h * a : uh;
    a = 0.0;
    if (x > 0.0) {
      double f = x * sqrt(x) + alpha * sqrt(sqrt(x)) * vf;
      a = f > 0.0 ? -f : 0.0;
    }
    u = uh + 0.5 * h * a;
    if (a != 0.0)
      touched = 1;
    else if (touched)
      return -u;
  }
  return NAN;
}

/* The engine's head-on sphere pair against the scaled ODE stepped the engine's way and with a
 * predicted speed in the damping: which part of the error the half-step speed makes. */
static int scheme_table(const bench_collide_config *c, const osp_params *base, double v_design,
                        FILE *out)
{
  osp_preset_args a;
  osp_preset_defaults(&a);
  osp_shape sph;
  OSP_TRY(osp_shape_preset(&sph, "sphere", &a));
  bench_impact_case pair = {"sphere-sphere", &sph, 2, {{1, 0, 0, 0}, {1, 0, 0, 0}}, {0, 0, 0}, 0};
  double e1, s_c;
  OSP_TRY(osp_hertz_restitution(0.0, 1, &e1,
                                &s_c)); /* scaled elastic duration: t_c = s_c delta0 / v0 */
  const double m = base->rho * sph.volume;
  fprintf(out,
          "Where the error comes from: the head-on sphere pair at v_design (the engine) against "
          "the scaled "
          "collision ODE stepped the engine's way (damping from the half-step speed) and with the "
          "speed "
          "predicted for the full step, u_{n+1/2} + (h/2) a_n (h = %.4f / frac).  Mean error of e "
          "over %d "
          "phases, %%.\n\n",
          s_c, c->phases);
  fprintf(out, "  %5s %6s %10s %12s %12s\n", "e", "frac", "engine", "ODE, engine", "ODE, predict");
  for (int ie = 0; ie < c->ne; ie++) {
    osp_params par = *base;
    par.e = c->e[ie];
    osp_hertz h;
    OSP_TRY(osp_hertz_init(&h, par.E, par.nu, par.e));
    const double tcd = osp_hertz_contact_time(0.5 * m, 0.5 * sph.r[0], h.E_star, v_design);
    for (int f = 0; f < c->nfrac; f++) {
      phase_stats ps;
      OSP_TRY(run_phases(c, &pair, &par, v_design, v_design, c->fracs[f], tcd / c->fracs[f],
                         par.e, "sphere", NULL, &ps));
      double se = 0.0, sp = 0.0;
      for (int k = 0; k < c->phases; k++) {
        se += scaled_restitution(h.alpha, s_c / c->fracs[f], (k + 0.5) / c->phases, 0) / c->phases;
        sp += scaled_restitution(h.alpha, s_c / c->fracs[f], (k + 0.5) / c->phases, 1) / c->phases;
      }
      fprintf(out, "  %5.2f %6g %+10.3f %+12.3f %+12.3f\n", par.e, c->fracs[f],
              100.0 * (ps.mean / par.e - 1.0), 100.0 * (se / par.e - 1.0),
              100.0 * (sp / par.e - 1.0));
    }
  }
  /* the fraction each e needs: scan t_c/dt down from 1000 in steps of 2 % and keep the last
   * one before the first failure (worst error over 64 phases, or the phase mean, above 1 %) */
  fprintf(out,
          "\n  t_c/dt needed for |e/e_req - 1| <= 1%% at every t_c/dt above it (scaled ODE, the "
          "engine's "
          "scheme, 64 phases; a scan down from 1000 in steps of 2 %%, floor 5), a sphere pair at "
          "its design "
          "speed (the floor needs 2^(-1/5) of it, an impact at speed v (v/v_design)^(1/5) of it):\n"
          "  %5s %8s %12s %12s\n",
          "e", "alpha", "worst phase", "phase mean");
  char buf[32];
  const double emin[] = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9};
  for (int ie = 0; ie < 9; ie++) {
    double alpha, need[2] = {0, 0};
    OSP_TRY(osp_hertz_alpha(emin[ie], &alpha));
    int ok[2] = {1, 1};
    for (double fr = 1000.0; fr >= 5.0 && (ok[0] || ok[1]); fr /= 1.02) {
      double worst = 0.0, mean = 0.0;
      for (int k = 0; k < 64; k++) {
        double err = scaled_restitution(alpha, s_c / fr, (k + 0.5) / 64, 0) / emin[ie] - 1.0;
        worst = fmax(worst, fabs(err));
        mean += err / 64;
      }
      if (ok[0] && worst > 0.01) ok[0] = 0;
      if (ok[1] && fabs(mean) > 0.01) ok[1] = 0;
      for (int w = 0; w < 2; w++)
        if (ok[w]) need[w] = fr;
    }
    fprintf(out, "  %5.2f %8.4f %12.1f %12s\n", emin[ie], alpha, need[0],
            ok[1] ? "< 5" : (snprintf(buf, sizeof buf, "%.1f", need[1]), buf));
  }
  fprintf(out, "\n");
  return OSP_OK;
}

int bench_collide_run(const bench_collide_config *c, FILE *out, FILE *csv)
{
  double v_design = c->v_design;
  if (!(v_design > 0)) OSP_TRY(bench_collide_design_speed(&v_design));
  osp_params par;
  osp_params_defaults(&par);
  par.E *= c->stiffness;
  bench_print_config(out, "bench collide", 1);
  fprintf(out,
          "  material E = %.4g Pa (x %g), nu = %.2f, rho = %.0f kg/m^3; g = 0 during the impacts\n",
          par.E, c->stiffness, par.nu, par.rho);
  fprintf(out, "  v_design = %.4f m/s%s\n\n", v_design,
          c->v_design > 0 ? ""
                          : " (free fall from the default 900-trimer pour's column top, seed 1)");
  if (csv)
    fprintf(csv,
            "geometry,case,e_req,v_m_s,v_over_vdesign,dt_frac,phase,dt_s,e_n,e_over_ereq_minus_1,"
            "energy_ratio,vn_m_s,m_eff_over_mstar,steps_contact,touched,first_touch,episodes\n");
  OSP_TRY(sphere_tables(c, &par, v_design, out, csv));
  OSP_TRY(scheme_table(c, &par, v_design, out));
  OSP_TRY(trimer_table(c, &par, v_design, out, csv));
  return OSP_OK;
}
