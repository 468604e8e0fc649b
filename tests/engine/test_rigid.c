/** \file test_rigid.c  Rigid-body invariants: a torque-free asymmetric top conserves energy and
 *  angular momentum and keeps its quaternion normalised; free fall follows the parabola. */
#include "testutil.h"

#include "ospack/alloc.h"
#include "ospack/error.h"
#include "ospack/rigid.h"
#include "ospack/shape.h"
#include "ospack/sim.h"
#include "ospack/system.h"

#include <stdlib.h>
#include <string.h>

/* An asymmetric body: three unequal spheres in a bent chain (I1 < I2 < I3 all distinct). */
static osp_shape asymmetric(void)
{
  osp_shape s;
  double c[3][3] = {{0, 0, 0}, {2.5e-3, 0, 0}, {0.5e-3, 2e-3, 0.7e-3}};
  double r[3] = {2e-3, 1.5e-3, 1e-3};
  assert_int_equal(osp_shape_from_spheres(&s, "asym", 3, (const double(*)[3])c, r), OSP_OK);
  assert_true(s.inertia[0] < s.inertia[1] && s.inertia[1] < s.inertia[2]);
  return s;
}

static void test_torque_free_top(void **state)
{
  (void)state;
  osp_shape sh = asymmetric();
  osp_params par;
  osp_params_defaults(&par);
  par.g = 0.0;
  osp_system *s;
  assert_int_equal(osp_system_create(&s, &sh, 1, 0.2, 0.2, &par), OSP_OK);
  s->X[0] = 0.01;
  s->Y[0] = 0.1;
  s->Z[0] = 0.05;
  s->VX[0] = 0.01; /* moves 0.0785 m in the run: no wrap */
  double q[4] = {0.8, 0.1, -0.5, 0.3}, nq = 0;
  for (int k = 0; k < 4; k++) nq += q[k] * q[k];
  s->q0[0] = q[0] / sqrt(nq); s->q1[0] = q[1] / sqrt(nq);
  s->q2[0] = q[2] / sqrt(nq); s->q3[0] = q[3] / sqrt(nq);
  /* spin mostly about the intermediate axis: the unstable, tumbling case */
  double w[3] = {3.0, 40.0, 5.0};
  s->Lb1[0] = s->I1[0] * w[0];
  s->Lb2[0] = s->I2[0] * w[1];
  s->Lb3[0] = s->I3[0] * w[2];
  /* dt: 1/2000 of a rotation period at the fastest rate */
  s->dt = 2 * 3.14159265358979323846 / 40.0 / 2000.0;
  osp_sim *sim;
  assert_int_equal(osp_sim_create(&sim, s, NULL), OSP_OK);
  double e0 = osp_system_kinetic_energy(s), L0[3];
  osp_rigid_angmom_space(s, 0, L0);
  double L0n = sqrt(L0[0] * L0[0] + L0[1] * L0[1] + L0[2] * L0[2]);
  double worst_e = 0, worst_q = 0, worst_L = 0;
  for (int chunk = 0; chunk < 100; chunk++) {
    assert_int_equal(osp_sim_run(sim, 1000), OSP_OK);
    double e = osp_system_kinetic_energy(s), L[3];
    osp_rigid_angmom_space(s, 0, L);
    double dq = fabs(s->q0[0] * s->q0[0] + s->q1[0] * s->q1[0] + s->q2[0] * s->q2[0] + s->q3[0] * s->q3[0] - 1);
    double dL = sqrt((L[0] - L0[0]) * (L[0] - L0[0]) + (L[1] - L0[1]) * (L[1] - L0[1]) + (L[2] - L0[2]) * (L[2] - L0[2]));
    worst_e = fmax(worst_e, fabs(e - e0) / e0);
    worst_q = fmax(worst_q, dq);
    worst_L = fmax(worst_L, dL / L0n);
  }
  assert_int_equal(s->step, 100000);
  /* splitting error: bounded, O(dt^2) oscillation, no drift */
  if (worst_e > 1e-5) fail_msg("energy error %.3g over 1e5 steps exceeds 1e-5", worst_e);
  if (worst_L > 1e-11) fail_msg("angular momentum drift %.3g exceeds 1e-11", worst_L);
  if (worst_q > 1e-12) fail_msg("quaternion norm error %.3g exceeds 1e-12", worst_q);
  /* the centre of mass moves uniformly */
  assert_rel(s->X[0], 0.01 + 0.01 * s->dt * 1e5, 1e-10, "uniform drift (1e5 rounded additions)");
  osp_sim_destroy(&sim);
}

static void test_free_fall(void **state)
{
  (void)state;
  osp_shape sh = asymmetric();
  osp_params par;
  osp_params_defaults(&par);
  osp_system *s;
  assert_int_equal(osp_system_create(&s, &sh, 1, 0.1, 0.1, &par), OSP_OK);
  s->X[0] = s->Y[0] = 0.05;
  double z0 = 0.1, v0 = 0.3;
  s->Z[0] = z0;
  s->VZ[0] = v0;
  s->Lb3[0] = s->I3[0] * 10.0; /* spinning while it falls must not matter */
  s->dt = 1e-5;
  osp_sim *sim;
  assert_int_equal(osp_sim_create(&sim, s, NULL), OSP_OK);
  long n = 12000; /* t = 0.12 s: z = 0.1 + 0.036 - 0.0706 > radius, no contact */
  assert_int_equal(osp_sim_run(sim, n), OSP_OK);
  double t = n * s->dt;
  assert_rel(s->Z[0], z0 + v0 * t - 0.5 * 9.81 * t * t, 1e-12, "free-fall height");
  assert_rel(s->VZ[0], v0 - 9.81 * t, 1e-11, "free-fall speed");
  osp_sim_destroy(&sim);
}

static double lcg(unsigned long long *st)
{
  *st = *st * 6364136223846793005ULL + 1442695040888963407ULL;
  return (double)(*st >> 11) * (1.0 / 9007199254740992.0);
}

/* The bodies of the sphere-update test: the asymmetric body for 3 spheres, else a bent chain
 * of nsp spheres. */
static osp_shape update_test_shape(int nsp)
{
  osp_shape sh = asymmetric();
  if (nsp != 3) {
    double c[5][3], r[5];
    for (int k = 0; k < nsp; k++) {
      c[k][0] = 1.1e-3 * k;
      c[k][1] = 0.4e-3 * (k % 2);
      c[k][2] = 0.2e-3 * k * k;
      r[k] = 1e-3 * (1.0 + 0.1 * k);
    }
    assert_int_equal(osp_shape_from_spheres(&sh, "chain", nsp, (const double(*)[3])c, r), OSP_OK);
  }
  return sh;
}

/* Random body positions, velocities, orientations and spins in a box of side L. */
static void random_bodies(osp_system *s, double L, unsigned long long *st)
{
  for (int b = 0; b < s->nbody; b++) {
    /* every fourth body at an edge of the box, so that spheres cross it */
    s->X[b] = b % 4 ? L * lcg(st) : L * (1e-4 * lcg(st));
    s->Y[b] = b % 4 ? L * lcg(st) : L * (1 - 1e-4 * lcg(st));
    s->Z[b] = 0.01 + 0.01 * lcg(st);
    s->VX[b] = lcg(st) - 0.5;
    s->VY[b] = lcg(st) - 0.5;
    s->VZ[b] = lcg(st) - 0.5;
    double q[4], nq = 0;
    for (int k = 0; k < 4; k++) {
      q[k] = lcg(st) - 0.5;
      nq += q[k] * q[k];
    }
    s->q0[b] = q[0] / sqrt(nq);
    s->q1[b] = q[1] / sqrt(nq);
    s->q2[b] = q[2] / sqrt(nq);
    s->q3[b] = q[3] / sqrt(nq);
    s->Lb1[b] = s->I1[b] * 50 * (lcg(st) - 0.5);
    s->Lb2[b] = s->I2[b] * 50 * (lcg(st) - 0.5);
    s->Lb3[b] = s->I3[b] * 50 * (lcg(st) - 0.5);
  }
}

/* Sphere reference positions a little away from their bodies, some across the box. */
static void random_references(osp_system *s, double L, unsigned long long *st)
{
  for (int i = 0; i < s->nsph; i++) {
    s->x0[i] = s->X[s->body[i]] + 1e-4 * (lcg(st) - 0.5) + (i % 5 == 0 ? L : 0.0);
    s->y0[i] = s->Y[s->body[i]] - 1e-4 * lcg(st) - (i % 7 == 0 ? L : 0.0);
    s->z0[i] = s->Z[s->body[i]] + 1e-4 * lcg(st);
  }
}

/* Last body forces and torques, for the velocity prediction. */
static void random_body_forces(osp_system *s, unsigned long long *st)
{
  for (int b = 0; b < s->nbody; b++) {
    s->FX[b] = 1e-3 * (lcg(st) - 0.5);
    s->FY[b] = 1e-3 * (lcg(st) - 0.5);
    s->FZ[b] = 1e-3 * (lcg(st) - 0.5);
    s->TX[b] = 1e-6 * (lcg(st) - 0.5);
    s->TY[b] = 1e-6 * (lcg(st) - 0.5);
    s->TZ[b] = 1e-6 * (lcg(st) - 0.5);
  }
}

/* The prediction moves every sphere velocity, and h = 0 leaves the body velocities. */
static void check_velocity_prediction(osp_system *s, double h)
{
  osp_exec ex; /* ex.rigid_simd: the AVX-512 (1) or scalar (0) path */
  osp_exec_defaults(&ex);
  const int nb = s->nbody, n = s->nsph;
  ex.rigid_simd = 0;
  osp_system_update_spheres_range(s, &ex, 0, nb, NULL, 0.0);
  double *v0 = osp_alloc((size_t)n, sizeof(double));
  memcpy(v0, s->vx, (size_t)n * sizeof(double));
  osp_system_update_spheres_range(s, &ex, 0, nb, NULL, h);
  for (int i = 0; i < n; i++) assert_true(s->vx[i] != v0[i]);
  osp_free(&v0);
}

/* The sphere update on both paths over each of the nr body ranges: the same positions,
 * velocities, rows and largest displacement, bit for bit, and nothing written outside the
 * range. */
static void check_update_paths(osp_system *s, const int ranges[][2], int nr, double h)
{
  osp_exec ex; /* ex.rigid_simd: the AVX-512 (1) or scalar (0) path */
  osp_exec_defaults(&ex);
  const int n = s->nsph;
  double *rows[2] = {osp_alloc(8 * (size_t)n, sizeof(double)), osp_alloc(8 * (size_t)n, sizeof(double))};
  double *out[2][6];
  for (int p = 0; p < 2; p++)
    for (int k = 0; k < 6; k++) out[p][k] = osp_alloc((size_t)n, sizeof(double));
  for (int g = 0; g < nr; g++) {
    const int b0 = ranges[g][0], b1 = ranges[g][1];
    double m[2];
    for (int p = 0; p < 2; p++) {
      ex.rigid_simd = p;
      for (int i = 0; i < n; i++) s->x[i] = s->y[i] = s->z[i] = s->vx[i] = s->vy[i] = s->vz[i] = -1.0;
      for (size_t k = 0; k < 8 * (size_t)n; k++) rows[p][k] = -1.0;
      m[p] = osp_system_update_spheres_range(s, &ex, b0, b1, rows[p], h);
      double *src[6] = {s->x, s->y, s->z, s->vx, s->vy, s->vz};
      for (int k = 0; k < 6; k++) memcpy(out[p][k], src[k], (size_t)n * sizeof(double));
    }
    assert_true(m[0] > 0.0 && m[0] < 1e-4); /* minimum image: (L/2)^2 = 1e-4 at most */
    assert_memory_equal(&m[0], &m[1], sizeof m[0]);
    for (int k = 0; k < 6; k++) assert_memory_equal(out[0][k], out[1][k], (size_t)n * sizeof(double));
    assert_memory_equal(rows[0], rows[1], 8 * (size_t)n * sizeof(double));
    /* outside the range nothing was written */
    const int i0 = s->first[b0], i1 = s->first[b1 - 1] + s->count[b1 - 1];
    for (int i = 0; i < n; i++) {
      const int inside = i >= i0 && i < i1;
      assert_true(inside ? rows[1][8 * (size_t)i + 3] == s->r[i] : rows[1][8 * (size_t)i + 3] == -1.0);
      assert_true(inside ? out[1][0][i] != -1.0 : out[1][0][i] == -1.0);
    }
  }
  for (int p = 0; p < 2; p++) {
    osp_free(&rows[p]);
    for (int k = 0; k < 6; k++) osp_free(&out[p][k]);
  }
}

static void random_sphere_forces(osp_system *s, unsigned long long *st)
{
  for (int i = 0; i < s->nsph; i++) {
    s->fx[i] = lcg(st) - 0.5;
    s->fy[i] = lcg(st) - 0.5;
    s->fz[i] = lcg(st) - 0.5;
  }
}

/* The body sums and kick on both paths over each of the nr body ranges: the same, bit for bit. */
static void check_reduce_kick_paths(osp_system *s, const int ranges[][2], int nr)
{
  osp_exec ex; /* ex.rigid_simd: the AVX-512 (1) or scalar (0) path */
  osp_exec_defaults(&ex);
  const int nb = s->nbody;
  for (int g = 0; g < nr; g++) {
    double *bo[2][9];
    for (int p = 0; p < 2; p++) {
      double *dst[9] = {s->FX, s->FY, s->FZ, s->TX, s->TY, s->TZ, s->VX, s->Lb1, s->Lb3};
      double keep[9][160]; /* nb bodies */
      for (int k = 0; k < 9; k++) memcpy(keep[k], dst[k], (size_t)nb * sizeof(double));
      ex.rigid_simd = p;
      osp_rigid_reduce_kick_range(s, &ex, 1e-3, ranges[g][0], ranges[g][1]);
      for (int k = 0; k < 9; k++) {
        bo[p][k] = malloc((size_t)nb * sizeof(double));
        memcpy(bo[p][k], dst[k], (size_t)nb * sizeof(double));
        memcpy(dst[k], keep[k], (size_t)nb * sizeof(double)); /* undo for the other path */
      }
    }
    for (int k = 0; k < 9; k++) {
      assert_memory_equal(bo[0][k], bo[1][k], (size_t)nb * sizeof(double));
      free(bo[0][k]);
      free(bo[1][k]);
    }
  }
}

/* The body sums against a direct sum (gravity included). */
static void check_body_sums(osp_system *s)
{
  osp_exec ex; /* ex.rigid_simd: the AVX-512 (1) or scalar (0) path */
  osp_exec_defaults(&ex);
  osp_rigid_reduce(s, &ex);
  for (int b = 0; b < s->nbody; b++) {
    double fz = 0, tx = 0;
    for (int i = s->first[b]; i < s->first[b] + s->count[b]; i++) {
      fz += s->fz[i];
      tx += (s->y[i] - s->Y[b]) * s->fz[i] - (s->z[i] - s->Z[b]) * s->fy[i];
    }
    assert_rel(s->FZ[b], fz - s->mass[b] * s->par.g, 1e-12, "body force");
    assert_rel(s->TX[b], tx, 1e-12, "body torque");
  }
}

/* Both paths report a non-finite body position (body 11) as NaN, and only in a range that
 * holds it. */
static void check_nan_position(osp_system *s)
{
  osp_exec ex; /* ex.rigid_simd: the AVX-512 (1) or scalar (0) path */
  osp_exec_defaults(&ex);
  s->Z[11] = NAN;
  for (int p = 0; p < 2; p++) {
    ex.rigid_simd = p;
    assert_true(isnan(osp_system_update_spheres_range(s, &ex, 8, 16, NULL, 0.0)));
    assert_false(isnan(osp_system_update_spheres_range(s, &ex, 12, 16, NULL, 0.0)));
  }
}

/* The sphere update's two paths (8 lanes of AVX-512 where built, the scalar loop) give the
 * same positions, velocities, rows and largest displacement, bit for bit, on body ranges that
 * do not fill the last block of 8, for 1-, 3- and 5-sphere bodies at the periodic edges, and
 * both report a non-finite position as NaN. */
static void test_sphere_update_paths(void **state)
{
  (void)state;
#ifndef __AVX512F__
  osp_skip_part("built without AVX-512: the 8-lane path is the scalar loop, compared with itself");
#endif
  const int nsp[3] = {1, 3, 5};
  for (int t = 0; t < 3; t++) {
    osp_shape sh = update_test_shape(nsp[t]);
    osp_params par;
    osp_params_defaults(&par);
    const int nb = 157; /* blocks of 8 spheres across many bodies, prefetches clamped at the end */
    const double L = 0.02;
    osp_system *s;
    assert_int_equal(osp_system_create(&s, &sh, nb, L, L, &par), OSP_OK);
    unsigned long long st = 12345 + (unsigned long long)t;
    random_bodies(s, L, &st);
    random_references(s, L, &st);
    random_body_forces(s, &st);
    const double h = 3.7e-5; /* h = dt/2 of a step, for the velocity prediction */
    check_velocity_prediction(s, h);
    const int ranges[5][2] = {{0, nb}, {3, 20}, {5, 6}, {30, nb}, {61, 130}};
    check_update_paths(s, ranges, 5, h);
    random_sphere_forces(s, &st);
    check_reduce_kick_paths(s, ranges, 4); /* ranges not a multiple of 8 */
    check_body_sums(s);
    check_nan_position(s);
    osp_system_destroy(&s);
  }
}

/* The fused body pass (kick, drift, rotate, then the spheres, chunk by chunk of bodies) gives
 * what the two passes give one after the other, bit for bit, over ranges that cross chunk
 * boundaries (1,300 bodies: chunks of 512). */
static void test_fused_body_pass(void **state)
{
  (void)state;
  osp_shape sh = asymmetric();
  osp_params par;
  osp_params_defaults(&par);
  osp_exec ex;
  osp_exec_defaults(&ex);
  const int nb = 1300;
  const double L = 0.2;
  osp_system *s[2];
  double *rows[2];
  for (int p = 0; p < 2; p++) {
    assert_int_equal(osp_system_create(&s[p], &sh, nb, L, L, &par), OSP_OK);
    unsigned long long st = 777;
    osp_system *y = s[p];
    for (int b = 0; b < nb; b++) {
      y->X[b] = L * lcg(&st);
      y->Y[b] = L * lcg(&st);
      y->Z[b] = 0.01 + 0.01 * lcg(&st);
      y->VX[b] = lcg(&st) - 0.5;
      y->VY[b] = lcg(&st) - 0.5;
      y->VZ[b] = lcg(&st) - 0.5;
      y->FX[b] = 1e-3 * (lcg(&st) - 0.5);
      y->FY[b] = 1e-3 * (lcg(&st) - 0.5);
      y->FZ[b] = 1e-3 * (lcg(&st) - 0.5);
      y->TX[b] = 1e-6 * (lcg(&st) - 0.5);
      y->TY[b] = 1e-6 * (lcg(&st) - 0.5);
      y->TZ[b] = 1e-6 * (lcg(&st) - 0.5);
      double q[4], nq = 0;
      for (int k = 0; k < 4; k++) {
        q[k] = lcg(&st) - 0.5;
        nq += q[k] * q[k];
      }
      y->q0[b] = q[0] / sqrt(nq);
      y->q1[b] = q[1] / sqrt(nq);
      y->q2[b] = q[2] / sqrt(nq);
      y->q3[b] = q[3] / sqrt(nq);
      /* most bodies slow (the polynomial rotation), every 97th fast (libm's) */
      const double w = b % 97 ? 50.0 : 5e4;
      y->Lb1[b] = y->I1[b] * w * (lcg(&st) - 0.5);
      y->Lb2[b] = y->I2[b] * w * (lcg(&st) - 0.5);
      y->Lb3[b] = y->I3[b] * w * (lcg(&st) - 0.5);
    }
    for (int i = 0; i < y->nsph; i++) {
      y->x0[i] = y->X[y->body[i]];
      y->y0[i] = y->Y[y->body[i]];
      y->z0[i] = y->Z[y->body[i]];
    }
    rows[p] = osp_alloc(8 * (size_t)y->nsph, sizeof(double));
  }
  const int ranges[3][2] = {{0, nb}, {100, 1100}, {511, 513}};
  const double h = 3.7e-5, dt = 7.4e-5;
  for (int g = 0; g < 3; g++) {
    const int b0 = ranges[g][0], b1 = ranges[g][1];
    osp_rigid_kick_drift_range(s[0], h, dt, b0, b1);
    const double m0 = osp_system_update_spheres_range(s[0], &ex, b0, b1, rows[0], h);
    const double m1 = osp_rigid_kick_drift_update_range(s[1], &ex, h, dt, b0, b1, rows[1], h);
    assert_memory_equal(&m0, &m1, sizeof m0);
    const double *a[] = {s[0]->X, s[0]->Y, s[0]->Z, s[0]->VX, s[0]->q0, s[0]->q3, s[0]->Lb1, s[0]->Lb3};
    const double *c[] = {s[1]->X, s[1]->Y, s[1]->Z, s[1]->VX, s[1]->q0, s[1]->q3, s[1]->Lb1, s[1]->Lb3};
    for (int k = 0; k < 8; k++) assert_memory_equal(a[k], c[k], (size_t)nb * sizeof(double));
    const double *u[] = {s[0]->x, s[0]->y, s[0]->z, s[0]->vx, s[0]->vy, s[0]->vz};
    const double *v[] = {s[1]->x, s[1]->y, s[1]->z, s[1]->vx, s[1]->vy, s[1]->vz};
    for (int k = 0; k < 6; k++) assert_memory_equal(u[k], v[k], (size_t)s[0]->nsph * sizeof(double));
    const int i0 = s[0]->first[b0], i1 = s[0]->first[b1 - 1] + s[0]->count[b1 - 1];
    assert_memory_equal(rows[0] + 8 * (size_t)i0, rows[1] + 8 * (size_t)i0, 8 * (size_t)(i1 - i0) * sizeof(double));
  }
  for (int p = 0; p < 2; p++) {
    osp_free(&rows[p]);
    osp_system_destroy(&s[p]);
  }
}

int main(void)
{
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_torque_free_top),
      cmocka_unit_test(test_free_fall),
      cmocka_unit_test(test_sphere_update_paths),
      cmocka_unit_test(test_fused_body_pass),
  };
  return osp_run_tests(tests);
}
