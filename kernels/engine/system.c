/** \file system.c  Allocation, permutation and whole-system sums of the SoA system. */
#include "ospack/system.h"

#include "ospack/alloc.h"
#include "ospack/error.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

void osp_params_defaults(osp_params *p)
{
  memset(p, 0, sizeof *p);
  p->E = 1.3e9;
  p->nu = 0.35;
  p->rho = 1180.0;
  p->e = 0.5;
  p->g = 9.81;
  p->skin = 0.0;
  p->dt = 0.0;
  p->dt_frac = 20.0;
  p->v_impact = 0.0;
  p->sort_every = 10;
  p->cyl_R = 0.0;
}

/* The sphere and body arrays, listed once so allocation, freeing and permutation agree. */
#define SPHERE_DOUBLES(F_)                                                                      \
  F_(x) F_(y) F_(z) F_(vx) F_(vy) F_(vz) F_(fx) F_(fy) F_(fz) F_(r) F_(invm) F_(ox) F_(oy) F_(oz) F_(x0)    \
      F_(y0) F_(z0)
#define BODY_DOUBLES(F_)                                                                        \
  F_(X) F_(Y) F_(Z) F_(VX) F_(VY) F_(VZ) F_(q0) F_(q1) F_(q2) F_(q3) F_(Lb1) F_(Lb2) F_(Lb3) F_(FX) F_(FY)   \
      F_(FZ) F_(TX) F_(TY) F_(TZ) F_(mass) F_(I1) F_(I2) F_(I3)  \
      F_(iI1) F_(iI2) F_(iI3)
#define BODY_INTS(F_) F_(first) F_(count) F_(id) F_(flag)

int osp_system_create(osp_system **out, const osp_shape *shape, int nbody, double lx, double ly,
                      const osp_params *par)
{
  *out = NULL;
  if (nbody < 1) return OSP_ERROR(OSP_EINVAL, "a system needs at least one body (got %d)", nbody);
  if (!(shape->n >= 1 && shape->n <= OSP_SHAPE_MAX))
    return OSP_ERROR(OSP_EINVAL, "shape has %d spheres", shape->n);
  if ((long long)nbody * shape->n > 200000000LL)
    return OSP_ERROR(OSP_ERANGE, "%d bodies x %d spheres is more than 2e8 spheres", nbody, shape->n);
  if (!(lx > 0 && ly > 0 && isfinite(lx) && isfinite(ly)))
    return OSP_ERROR(OSP_EINVAL, "box %g x %g must be positive", lx, ly);
  if (!(shape->volume > 0) || !(shape->inertia[0] > 0))
    return OSP_ERROR(OSP_EINVAL, "shape '%s' has no volume or no inertia", shape->name);
  osp_system *s = calloc(1, sizeof *s);
  if (!s) return OSP_ERROR(OSP_ENOMEM, "out of memory for the system");
  s->par = *par;
  s->lx = lx;
  s->ly = ly;
  s->periodic = par->cyl_R > 0 ? 0 : 1;
  s->cyl_R = par->cyl_R;
  s->nbody = nbody;
  s->nsph = nbody * shape->n;
  int ok = 1;
#define ALLOC_S(f) ok &= (s->f = osp_alloc((size_t)s->nsph, sizeof(double))) != NULL;
#define ALLOC_B(f) ok &= (s->f = osp_alloc((size_t)s->nbody, sizeof(double))) != NULL;
#define ALLOC_BI(f) ok &= (s->f = osp_alloc((size_t)s->nbody, sizeof(int))) != NULL;
  SPHERE_DOUBLES(ALLOC_S)
  BODY_DOUBLES(ALLOC_B)
  BODY_INTS(ALLOC_BI)
  ok &= (s->body = osp_alloc((size_t)s->nsph, sizeof(int))) != NULL;
  if (!ok) {
    osp_system_destroy(&s);
    return OSP_ERROR(OSP_ENOMEM, "out of memory for %d spheres", nbody * shape->n);
  }
  int st = osp_hertz_init(&s->hertz, par->E, par->nu, par->e);
  if (st) {
    osp_system_destroy(&s);
    return st;
  }
  double m = par->rho * shape->volume;
  double rmax = 0.0, bound = 0.0;
  for (int k = 0; k < shape->n; k++) {
    double d = sqrt(shape->c[k][0] * shape->c[k][0] + shape->c[k][1] * shape->c[k][1] +
                    shape->c[k][2] * shape->c[k][2]) + shape->r[k];
    if (d > bound) bound = d;
    if (shape->r[k] > rmax) rmax = shape->r[k];
  }
  s->rmax = rmax;
  s->bound_r = bound;
  s->nmax = shape->n;
  for (int b = 0; b < nbody; b++) {
    s->mass[b] = m;
    s->I1[b] = m * shape->inertia[0];
    s->I2[b] = m * shape->inertia[1];
    s->I3[b] = m * shape->inertia[2];
    s->iI1[b] = 1.0 / s->I1[b];
    s->iI2[b] = 1.0 / s->I2[b];
    s->iI3[b] = 1.0 / s->I3[b];
    s->q0[b] = 1.0;
    s->first[b] = b * shape->n;
    s->count[b] = shape->n;
    s->id[b] = b;
    for (int k = 0; k < shape->n; k++) {
      int i = b * shape->n + k;
      s->ox[i] = shape->c[k][0];
      s->oy[i] = shape->c[k][1];
      s->oz[i] = shape->c[k][2];
      s->r[i] = shape->r[k];
      s->invm[i] = 1.0 / m;
      s->body[i] = b;
    }
  }
  *out = s;
  return OSP_OK;
}

void osp_system_destroy(osp_system **sys)
{
  osp_system *s = *sys;
  if (!s) return;
#define FREE_F(f) osp_free(&s->f);
  SPHERE_DOUBLES(FREE_F)
  BODY_DOUBLES(FREE_F)
  BODY_INTS(FREE_F)
  osp_free(&s->body);
  free(s);
  *sys = NULL;
}

double osp_system_kinetic_energy(const osp_system *s)
{
  double ke = 0.0;
  for (int b = 0; b < s->nbody; b++) {
    ke += 0.5 * s->mass[b] * (s->VX[b] * s->VX[b] + s->VY[b] * s->VY[b] + s->VZ[b] * s->VZ[b]);
    ke += 0.5 * (s->Lb1[b] * s->Lb1[b] / s->I1[b] + s->Lb2[b] * s->Lb2[b] / s->I2[b] +
                 s->Lb3[b] * s->Lb3[b] / s->I3[b]);
  }
  return ke;
}

int osp_system_permute(osp_system *s, const int *perm)
{
  double *tmp = osp_alloc((size_t)(s->nsph > s->nbody ? s->nsph : s->nbody), sizeof(double));
  int *itmp = osp_alloc((size_t)(s->nsph > s->nbody ? s->nsph : s->nbody), sizeof(int));
  int *sperm = osp_alloc((size_t)s->nsph, sizeof(int));
  if (!tmp || !itmp || !sperm) {
    osp_free(&tmp);
    osp_free(&itmp);
    osp_free(&sperm);
    return OSP_ERROR(OSP_ENOMEM, "out of memory in the Morton re-sort");
  }
  /* sphere permutation: spheres follow their bodies */
  int k = 0;
  for (int nb = 0; nb < s->nbody; nb++) {
    int ob = perm[nb];
    for (int j = 0; j < s->count[ob]; j++) sperm[k++] = s->first[ob] + j;
  }
#define PERM_S(f)                                                                              \
  for (int i = 0; i < s->nsph; i++) tmp[i] = s->f[sperm[i]];                                  \
  memcpy(s->f, tmp, (size_t)s->nsph * sizeof(double));
#define PERM_B(f)                                                                              \
  for (int b = 0; b < s->nbody; b++) tmp[b] = s->f[perm[b]];                                  \
  memcpy(s->f, tmp, (size_t)s->nbody * sizeof(double));
#define PERM_BI(f)                                                                             \
  for (int b = 0; b < s->nbody; b++) itmp[b] = s->f[perm[b]];                                 \
  memcpy(s->f, itmp, (size_t)s->nbody * sizeof(int));
  SPHERE_DOUBLES(PERM_S)
  BODY_DOUBLES(PERM_B)
  PERM_BI(count)
  PERM_BI(id)
  /* new ranges and owners */
  int start = 0;
  for (int b = 0; b < s->nbody; b++) {
    s->first[b] = start;
    for (int j = 0; j < s->count[b]; j++) s->body[start + j] = b;
    start += s->count[b];
  }
  osp_free(&tmp);
  osp_free(&itmp);
  osp_free(&sperm);
  return OSP_OK;
}

double osp_system_bytes_per_sphere(const osp_system *s)
{
  double per_sphere = 17.0 * sizeof(double) + sizeof(int);
  double per_body = 26.0 * sizeof(double) + 3.0 * sizeof(int);
  return per_sphere + per_body * s->nbody / (double)s->nsph;
}
