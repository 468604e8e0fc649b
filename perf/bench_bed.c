/** \file bench_bed.c  Benchmark beds: soft template pour, tiling, real-stiffness rebuild (see
 *  bench_bed.h), and the LAMMPS writer used by the side-by-side comparison. */
#include "bench_bed.h"

#include "ospack/alloc.h"
#include "ospack/contact.h"
#include "ospack/error.h"
#include "ospack/fileio.h"
#include "ospack/pour.h"
#include "ospack/rigid.h"
#include "ospack/timer.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#ifdef _OPENMP
#include <omp.h>
#endif

void bench_template_defaults(bench_template_config *c)
{
  c->particles = 300;
  c->seed = 1;
  c->box_d = 4.2;
  c->stiffness = 0.01;
  c->dt_frac = 20.0;
  c->t_max = 0.4;
  c->column_phi = 0.3;
  c->ramp_E[0] = 0.1;
  c->ramp_time[0] = 0.03;
  c->ramp_E[1] = 1.0;
  c->ramp_time[1] = 0.02;
  osp_exec_defaults(&c->exec);
}

void bench_template_free(bench_template *t)
{
  osp_free(&t->X);
  osp_free(&t->Y);
  osp_free(&t->Z);
  osp_free(&t->q);
  t->nbody = 0;
}

static int template_pour(bench_template *t, const osp_shape *shape, const bench_template_config *c)
{
  if (shape) {
    t->shape = *shape;
  } else {
    osp_preset_args a;
    osp_preset_defaults(&a);
    OSP_TRY(osp_shape_preset(&t->shape, "trimer", &a));
  }
  osp_params par;
  osp_params_defaults(&par);
  par.dt_frac = c->dt_frac;
  osp_pour_config pc;
  osp_pour_defaults(&pc);
  pc.particles = c->particles;
  pc.seed = c->seed;
  pc.box_d = c->box_d;
  pc.stiffness = c->stiffness;
  pc.t_max = c->t_max;
  pc.phi_column = c->column_phi;
  pc.phi_points = 20000;
  pc.exec = c->exec;
  osp_pour_result res;
  osp_sim *sim = NULL;
  double t0 = osp_wtime();
  int st = osp_pour_run(&t->shape, &par, &pc, &res, &sim);
  if (!sim) return st; /* the pour itself failed */
  /* a bed too thin for the phi slab is still a good template */
  t->phi = st == OSP_OK ? res.phi.phi : 0.0;
  osp_system *s = sim->sys;
  /* stiffness ramp: each stage lets the overlaps of the previous one relax, so the final bed
   * is settled at the real stiffness instead of springing apart when E jumps 100-fold */
  st = OSP_OK;
  for (int k = 0; k < BENCH_RAMP_STAGES && !st; k++) {
    if (!(c->ramp_time[k] > 0)) continue;
    double E = par.E * c->ramp_E[k];
    st = osp_hertz_init(&s->hertz, E, par.nu, par.e);
    if (st) break;
    s->par.E = E;
    double tc = osp_hertz_contact_time(0.5 * s->mass[0], 0.5 * s->rmax, s->hertz.E_star, 1.0);
    s->dt = tc / c->dt_frac;
    long n = (long)ceil(c->ramp_time[k] / s->dt);
    st = osp_sim_run(sim, n);
    if (!st) st = osp_sim_check(sim, 0.1);
    t->steps += n;
  }
  t->seconds = osp_wtime() - t0;
  if (st) {
    osp_sim_destroy(&sim);
    return st;
  }
  t->nbody = s->nbody;
  t->L = s->lx;
  t->steps += res.steps;
  t->seed = c->seed;
  t->ke_mgd = osp_system_kinetic_energy(s) / s->nbody / (s->mass[0] * par.g * t->shape.d_bounding);
  t->X = osp_alloc((size_t)t->nbody, sizeof(double));
  t->Y = osp_alloc((size_t)t->nbody, sizeof(double));
  t->Z = osp_alloc((size_t)t->nbody, sizeof(double));
  t->q = osp_alloc((size_t)4 * t->nbody, sizeof(double));
  if (!t->X || !t->Y || !t->Z || !t->q) {
    bench_template_free(t);
    osp_sim_destroy(&sim);
    return OSP_ERROR(OSP_ENOMEM, "out of memory for the template bed");
  }
  for (int b = 0; b < s->nbody; b++) {
    int k = s->id[b]; /* original order: independent of the Morton permutation */
    t->X[k] = s->X[b];
    t->Y[k] = s->Y[b];
    t->Z[k] = s->Z[b];
    t->q[4 * k + 0] = s->q0[b];
    t->q[4 * k + 1] = s->q1[b];
    t->q[4 * k + 2] = s->q2[b];
    t->q[4 * k + 3] = s->q3[b];
  }
  osp_sim_destroy(&sim);
  osp_error_clear();
  return OSP_OK;
}

int bench_template_pour(bench_template *t, const osp_shape *shape, const bench_template_config *c)
{
  memset(t, 0, sizeof *t);
#ifdef _OPENMP
  int nthr = omp_get_max_threads();
  omp_set_num_threads(1);
#endif
  int st = template_pour(t, shape, c);
#ifdef _OPENMP
  omp_set_num_threads(nthr);
#endif
  return st;
}

typedef struct zkey {
  double z;
  long idx;
} zkey;

static int cmp_zkey(const void *a, const void *b)
{
  const zkey *p = a, *q = b;
  if (p->z != q->z) return p->z < q->z ? -1 : 1;
  return (p->idx > q->idx) - (p->idx < q->idx);
}

static int cmp_long(const void *a, const void *b)
{
  long x = *(const long *)a, y = *(const long *)b;
  return (x > y) - (x < y);
}

int bench_bed_create(osp_sim **out, const bench_template *t, int particles, const osp_params *par_in,
                     const osp_exec *ex, long relax, bench_bed_info *info)
{
  *out = NULL;
  memset(info, 0, sizeof *info);
  if (t->nbody < 1) return OSP_ERROR(OSP_EINVAL, "empty template bed");
  if (particles < 1) return OSP_ERROR(OSP_ERANGE, "a bed needs at least one particle");
  double t0 = osp_wtime();
  long k = (particles + t->nbody - 1) / t->nbody; /* tiles needed */
  int nx = (int)ceil(sqrt((double)k));
  int ny = (int)((k + nx - 1) / nx);
  long total = (long)nx * ny * t->nbody;
  zkey *key = malloc((size_t)total * sizeof *key);
  long *keep = malloc((size_t)particles * sizeof *keep);
  if (!key || !keep) {
    free(key);
    free(keep);
    return OSP_ERROR(OSP_ENOMEM, "out of memory tiling %ld bodies", total);
  }
  for (long i = 0; i < total; i++) {
    key[i].z = t->Z[i % t->nbody];
    key[i].idx = i;
  }
  qsort(key, (size_t)total, sizeof *key, cmp_zkey);
  for (int i = 0; i < particles; i++) keep[i] = key[i].idx;
  free(key);
  qsort(keep, (size_t)particles, sizeof *keep, cmp_long); /* tile order */

  osp_params par;
  if (par_in) par = *par_in;
  else osp_params_defaults(&par);
  osp_system *s = NULL;
  int st = osp_system_create(&s, &t->shape, particles, nx * t->L, ny * t->L, &par);
  if (st) {
    free(keep);
    return st;
  }
  for (int b = 0; b < particles; b++) {
    long i = keep[b], tile = i / t->nbody, src = i % t->nbody;
    int ix = (int)(tile / ny), iy = (int)(tile % ny);
    s->X[b] = t->X[src] + ix * t->L;
    s->Y[b] = t->Y[src] + iy * t->L;
    s->Z[b] = t->Z[src];
    s->q0[b] = t->q[4 * src + 0];
    s->q1[b] = t->q[4 * src + 1];
    s->q2[b] = t->q[4 * src + 2];
    s->q3[b] = t->q[4 * src + 3];
  }
  free(keep);
  /* the reference benchmark's time step: t_c (m* = m/2, R* = rmax/2, v = 1 m/s) / 50 */
  double tc = osp_hertz_contact_time(0.5 * s->mass[0], 0.5 * s->rmax, s->hertz.E_star, 1.0);
  s->dt = par.dt > 0 ? par.dt : tc / 50.0;
  osp_sim *sim = NULL;
  st = osp_sim_create(&sim, s, ex);
  if (st) {
    osp_system_destroy(&s);
    return st;
  }
  if (relax > 0) {
    st = osp_sim_run(sim, relax);
    if (!st) st = osp_sim_check(sim, 0.1);
    if (st) {
      osp_sim_destroy(&sim);
      return st;
    }
  }
  memset(sim->timer, 0, sizeof sim->timer);
  memset(sim->calls, 0, sizeof sim->calls);
  info->nx = nx;
  info->ny = ny;
  info->particles = s->nbody;
  info->spheres = s->nsph;
  info->lx = s->lx;
  info->ly = s->ly;
  info->dt = s->dt;
  info->pairs = (long)sim->nl->npairs;
  info->contacts = osp_contact_count(s, sim->nl);
  info->seconds = osp_wtime() - t0;
  *out = sim;
  return OSP_OK;
}

double bench_bytes_per_sphere(const osp_sim *sim, double *system, double *neigh, double *cells)
{
  const osp_system *s = sim->sys;
  double n = s->nsph > 0 ? s->nsph : 1;
  double bs = osp_system_bytes_per_sphere(s);
  /* half list: start per sphere; list, pi (ints) per allocated pair; the build's cell-ordered
   * copies and per-thread buffers; the pair loop's cross pairs, candidates and packed rows */
  double bn = (double)(osp_neigh_bytes(sim->nl) + osp_pairplan_bytes(sim->plan)) / n;
  double bc = (2.0 * sim->cells->cap_sph * sizeof(int) + (double)sim->cells->cap_cell * sizeof(int)) / n;
  if (system) *system = bs;
  if (neigh) *neigh = bn;
  if (cells) *cells = bc;
  return bs + bn + bc;
}
