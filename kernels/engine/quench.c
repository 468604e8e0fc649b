/** \file quench.c  FIRE relaxation of the rigid bodies (see quench.h).
 *
 * The angular part works in each body's principal frame: w_b = Lb / I, the torque there
 * A^T T.  Sums run in body order, so the quench is the same on every thread count. */
#include "ospack/quench.h"

#include "ospack/rigid.h"

#include <math.h>

void osp_fire_init(osp_fire *f, double dt_md, double dt_max_frac)
{
  f->dt_md = dt_md;
  f->dt_max = dt_max_frac * dt_md;
  f->dt_min = 0.25 * dt_md;
  f->a_start = 0.1;
  f->a = f->a_start;
  f->f_inc = 1.1;
  f->f_dec = 0.5;
  f->f_a = 0.99;
  f->n_min = 5;
  f->n_pos = 0;
  f->looks = 0;
  f->stops = 0;
}

/* Torque of body b in its principal frame. */
static void body_torque(const osp_system *s, int b, double t[3])
{
  double A[9];
  osp_quat_to_matrix(s->q0[b], s->q1[b], s->q2[b], s->q3[b], A);
  t[0] = A[0] * s->TX[b] + A[3] * s->TY[b] + A[6] * s->TZ[b];
  t[1] = A[1] * s->TX[b] + A[4] * s->TY[b] + A[7] * s->TZ[b];
  t[2] = A[2] * s->TX[b] + A[5] * s->TY[b] + A[8] * s->TZ[b];
}

double osp_fire_look(osp_fire *f, osp_system *s)
{
  double p = 0.0, vv = 0.0, ff = 0.0, ww = 0.0, tt = 0.0;
  for (int b = 0; b < s->nbody; b++) {
    double t[3], w[3] = {s->Lb1[b] * s->iI1[b], s->Lb2[b] * s->iI2[b], s->Lb3[b] * s->iI3[b]};
    body_torque(s, b, t);
    p += s->FX[b] * s->VX[b] + s->FY[b] * s->VY[b] + s->FZ[b] * s->VZ[b];
    p += t[0] * w[0] + t[1] * w[1] + t[2] * w[2];
    vv += s->VX[b] * s->VX[b] + s->VY[b] * s->VY[b] + s->VZ[b] * s->VZ[b];
    ff += s->FX[b] * s->FX[b] + s->FY[b] * s->FY[b] + s->FZ[b] * s->FZ[b];
    ww += w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
    tt += t[0] * t[0] + t[1] * t[1] + t[2] * t[2];
  }
  f->looks++;
  double dt = s->dt;
  if (p > 0.0) {
    double cv = ff > 0 ? f->a * sqrt(vv / ff) : 0.0, cw = tt > 0 ? f->a * sqrt(ww / tt) : 0.0;
    double keep = 1.0 - f->a;
    for (int b = 0; b < s->nbody; b++) {
      double t[3];
      body_torque(s, b, t);
      s->VX[b] = keep * s->VX[b] + cv * s->FX[b];
      s->VY[b] = keep * s->VY[b] + cv * s->FY[b];
      s->VZ[b] = keep * s->VZ[b] + cv * s->FZ[b];
      s->Lb1[b] = keep * s->Lb1[b] + cw * t[0] * s->I1[b];
      s->Lb2[b] = keep * s->Lb2[b] + cw * t[1] * s->I2[b];
      s->Lb3[b] = keep * s->Lb3[b] + cw * t[2] * s->I3[b];
    }
    if (++f->n_pos > f->n_min) {
      dt = fmin(dt * f->f_inc, f->dt_max);
      f->a *= f->f_a;
    }
  } else {
    f->stops++;
    for (int b = 0; b < s->nbody; b++) {
      s->VX[b] = s->VY[b] = s->VZ[b] = 0.0;
      s->Lb1[b] = s->Lb2[b] = s->Lb3[b] = 0.0;
    }
    dt = fmax(dt * f->f_dec, f->dt_min);
    f->a = f->a_start;
    f->n_pos = 0;
  }
  return dt;
}

void osp_system_max_load(const osp_system *s, double *force, double *torque)
{
  double fm = 0.0, tm = 0.0; /* squares: a NaN is passed over, as fmax would */
#pragma omp simd reduction(max : fm, tm)
  for (int b = 0; b < s->nbody; b++) {
    const double f = s->FX[b] * s->FX[b] + s->FY[b] * s->FY[b] + s->FZ[b] * s->FZ[b];
    const double t = s->TX[b] * s->TX[b] + s->TY[b] * s->TY[b] + s->TZ[b] * s->TZ[b];
    fm = f > fm ? f : fm;
    tm = t > tm ? t : tm;
  }
  *force = sqrt(fm);
  *torque = sqrt(tm);
}

double osp_system_max_kinetic_energy(const osp_system *s)
{
  double km = 0.0;
#pragma omp simd reduction(max : km)
  for (int b = 0; b < s->nbody; b++) {
    double k = 0.5 * s->mass[b] * (s->VX[b] * s->VX[b] + s->VY[b] * s->VY[b] + s->VZ[b] * s->VZ[b]) +
               0.5 * (s->Lb1[b] * s->Lb1[b] * s->iI1[b] + s->Lb2[b] * s->Lb2[b] * s->iI2[b] +
                      s->Lb3[b] * s->Lb3[b] * s->iI3[b]);
    km = k > km ? k : km;
  }
  return km;
}
