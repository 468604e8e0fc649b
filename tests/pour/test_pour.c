/** \file test_pour.c  Small pours end to end: spheres settle to the phi this pour was measured
 *  to give; a blow-up is caught and named, never measured; the same seed gives the same
 *  packing (every position, velocity, orientation and angular momentum) on 1 to 5 threads. */
#include "testutil.h"

#include "ospack/error.h"
#include "ospack/pour.h"
#include "ospack/shape.h"
#include "ospack/sim.h"
#include "ospack/system.h"

#include <stdio.h>
#include <string.h>
#ifdef _OPENMP
#include <omp.h>
#endif

static osp_shape preset(const char *name)
{
  osp_shape sh;
  osp_preset_args a;
  osp_preset_defaults(&a);
  assert_int_equal(osp_shape_preset(&sh, name, &a), OSP_OK);
  return sh;
}

/* A small, soft, quick pour: 300 particles in a 4 d wide box. */
static void small_config(osp_pour_config *c)
{
  osp_pour_defaults(c);
  c->particles = 300;
  c->box_d = 4.0;
  c->stiffness = 1e-2;
  c->t_max = 0.5;
  c->phi_points = 200000;
}

static void test_spheres_settle(void **state)
{
  (void)state;
  osp_shape sh = preset("sphere");
  osp_params par;
  osp_params_defaults(&par);
  osp_pour_config c;
  small_config(&c);
  /* not 4 d: a box 4 sphere diameters wide is commensurate with square crystal layers, and
   * two of six seeds poured there crystallised above the floor (the lower third at 0.73) */
  c.box_d = 4.5;
  /* This pour (ospack pour --shape sphere --particles 300 --box-d 4.5 --t-max 0.5
   * --phi-points 200000 --replicas 24), measured over seeds 1-24: phi = 0.64059 on average,
   * standard deviation 0.00245 from pour to pour (0.6344-0.6448).  The mean of seeds 1-4 must
   * lie within 4 standard errors of it, the measured mean's own error included:
   * 4 sd sqrt(1/4 + 1/24) = 0.0053.  (A build that rounds differently pours other packings,
   * new samples of the same distribution.)  Frictionless spheres poured: the random close
   * packing region, far from both the loose random packing (0.55) and the crystal (0.74). */
  const double mean24 = 0.64059, sd = 0.00245, tol = 4 * sd * sqrt(1.0 / 4 + 1.0 / 24);
  double sum = 0.0;
  for (int k = 0; k < 4; k++) {
    c.seed = 1 + (uint64_t)k;
    osp_pour_result r;
    int st = osp_pour_run(&sh, &par, &c, &r, NULL);
    if (st) fail_msg("pour failed (seed %d): %s", k + 1, osp_error_message());
    /* the centre-of-mass estimate: over the same 24 seeds phi_com - phi had a standard
     * deviation of 0.0078 (the slab of a 4.5 d box holds few centres), at most 0.0165 */
    assert_abs(r.phi.phi_com, r.phi.phi, 0.03, "centre-of-mass estimate close to the union one");
    assert_true(r.ke_per_particle < 1e-6 * 1.0);
    assert_true(r.steps > 0 && r.spheres == 300);
    sum += r.phi.phi;
  }
  const double mean = sum / 4;
  if (!(fabs(mean - mean24) <= tol))
    fail_msg("phi = %.4f (mean of seeds 1-4) outside [%.4f, %.4f], the measured %.4f +- 4 standard "
             "errors", mean, mean24 - tol, mean24 + tol, mean24);
}

#ifdef _OPENMP
/* The first place where n doubles of a and b differ (-1: none). */
static int first_difference(const double *a, const double *b, int n)
{
  for (int i = 0; i < n; i++)
    if (memcmp(&a[i], &b[i], sizeof a[i])) return i;
  return -1;
}

/* Fail unless two pours of the same seed left the same state to the bit: every sphere's
 * position and velocity, every body's centre of mass, velocity, orientation quaternion and
 * angular momentum, in the same (Morton) order. */
static void assert_same_state(const osp_system *a, const osp_system *b, const char *what)
{
  assert_int_equal(a->nsph, b->nsph);
  assert_int_equal(a->nbody, b->nbody);
  assert_memory_equal(a->id, b->id, (size_t)a->nbody * sizeof a->id[0]);
  const struct {
    const char *name;
    const double *pa, *pb;
    int n;
  } f[] = {
      {"sphere x", a->x, b->x, a->nsph},     {"sphere y", a->y, b->y, a->nsph},
      {"sphere z", a->z, b->z, a->nsph},     {"sphere vx", a->vx, b->vx, a->nsph},
      {"sphere vy", a->vy, b->vy, a->nsph},  {"sphere vz", a->vz, b->vz, a->nsph},
      {"body X", a->X, b->X, a->nbody},      {"body Y", a->Y, b->Y, a->nbody},
      {"body Z", a->Z, b->Z, a->nbody},      {"body VX", a->VX, b->VX, a->nbody},
      {"body VY", a->VY, b->VY, a->nbody},   {"body VZ", a->VZ, b->VZ, a->nbody},
      {"body q0", a->q0, b->q0, a->nbody},   {"body q1", a->q1, b->q1, a->nbody},
      {"body q2", a->q2, b->q2, a->nbody},   {"body q3", a->q3, b->q3, a->nbody},
      {"body Lb1", a->Lb1, b->Lb1, a->nbody}, {"body Lb2", a->Lb2, b->Lb2, a->nbody},
      {"body Lb3", a->Lb3, b->Lb3, a->nbody},
  };
  for (unsigned k = 0; k < sizeof f / sizeof f[0]; k++) {
    const int i = first_difference(f[k].pa, f[k].pb, f[k].n);
    if (i >= 0)
      fail_msg("%s: %s[%d] differs from the 1-thread pour (%.17g, %.17g)", what, f[k].name, i,
               f[k].pa[i], f[k].pb[i]);
  }
  assert_true(a->step == b->step);
}
#endif

static void test_blow_up_is_reported(void **state)
{
  (void)state;
  osp_shape sh = preset("trimer");
  osp_params par;
  osp_params_defaults(&par);
  par.dt_frac = 1.0; /* a time step of a whole contact time: deep overlaps, then chaos */
  osp_pour_config c;
  small_config(&c);
  c.particles = 150;
  c.check_every = 50;
  osp_pour_result r;
  memset(&r, 0, sizeof r);
  r.phi.phi = -1;
  int st = osp_pour_run(&sh, &par, &c, &r, NULL);
  assert_int_equal(st, OSP_EUNSTABLE);
  const char *msg = osp_error_message();
  assert_non_null(strstr(msg, "step"));
  assert_non_null(strstr(msg, "body"));
  assert_true(r.phi.phi <= 0.0); /* no phi was measured */
}

static void test_deterministic_across_threads(void **state)
{
  (void)state;
#ifdef _OPENMP
  osp_shape sh = preset("trimer");
  osp_params par;
  osp_params_defaults(&par);
  osp_pour_config c;
  small_config(&c);
  c.particles = 120;
  c.t_max = 0.15;
  c.phi_points = 20000;
  osp_pour_result r1, r2;
  osp_sim *k1, *k2;
  const int threads0 = omp_get_max_threads();
  c.exec.par_min = 0; /* run every threaded path, however small the system */
  /* 3 and 5 threads on this machine's cores: threads fall behind each other at random, which
   * the team's one barrier a step (two sets of rows) must survive.  Pass 0: the default pour
   * (the adaptive step, runs of 5 steps).  Pass 1: the fixed step, whose runs of check_every
   * steps are long enough for the balance to be looked at every 7 steps, any difference
   * dealing the candidates out anew. */
  const int teams[3] = {2, 3, 5};
  long reparts = 0;
  for (int pass = 0; pass < 2; pass++) {
    osp_pour_config cp = c;
    if (pass) {
      cp.dt_adapt = 0;
      cp.exec.repart_every = 7;
      cp.exec.repart_tol = 0.0;
    }
    omp_set_num_threads(1);
    int st = osp_pour_run(&sh, &par, &cp, &r1, &k1);
    if (st && st != OSP_EFAILED) fail_msg("pour failed: %s", osp_error_message());
    for (int k = 0; k < 3; k++) {
      omp_set_num_threads(teams[k]);
      st = osp_pour_run(&sh, &par, &cp, &r2, &k2);
      if (st && st != OSP_EFAILED) fail_msg("pour failed on %d threads: %s", teams[k], osp_error_message());
      assert_true(k1 && k2);
      char what[64];
      snprintf(what, sizeof what, "%d threads%s", teams[k], pass ? ", fixed step, new splits every 7 steps" : "");
      assert_same_state(k1->sys, k2->sys, what);
      assert_true(r1.steps == r2.steps);
      if (pass) reparts += k2->reparts;
      osp_sim_destroy(&k2);
    }
    osp_sim_destroy(&k1);
  }
  if (reparts == 0) fail_msg("no run stopped to deal the candidates out again");
  omp_set_num_threads(threads0);
#else
  osp_skip("built without OpenMP: one thread only");
#endif
}

int main(void)
{
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_spheres_settle),
      cmocka_unit_test(test_blow_up_is_reported),
      cmocka_unit_test(test_deterministic_across_threads),
  };
  return osp_run_tests(tests);
}
