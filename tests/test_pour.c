/** \file test_pour.c  Small pours end to end: spheres settle to a sensible phi; a blow-up is
 *  caught and named, never measured; the same seed gives the same packing on 1 and 2 threads. */
#include "testutil.h"

#include "ospack/error.h"
#include "ospack/pour.h"
#include "ospack/real.h"
#include "ospack/shape.h"
#include "ospack/sim.h"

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
   * two of six seeds poured there crystallised above the floor (the lower third at 0.73);
   * in 4.5 d six of six seeds gave 0.640-0.647 */
  c.box_d = 4.5;
  osp_pour_result r;
  int st = osp_pour_run(&sh, &par, &c, &r, NULL);
  if (st) fail_msg("pour failed: %s", osp_error_message());
  /* frictionless spheres poured: random close packing region, far from both the loose
   * random packing (0.55) and the crystal (0.74); the wall-free slab of a 4 d box */
  if (!(r.phi.phi > 0.60 && r.phi.phi < 0.67)) fail_msg("phi = %.4f outside [0.60, 0.67]", r.phi.phi);
  assert_abs(r.phi.phi_com, r.phi.phi, 0.03, "centre-of-mass estimate close to the union one");
  assert_true(r.ke_per_particle < 1e-6 * 1.0);
  assert_true(r.steps > 0 && r.spheres == 300);
}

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
  int saved = osp_par_min, threads0 = omp_get_max_threads();
  osp_par_min = 0; /* run every threaded path, however small the system */
  omp_set_num_threads(1);
  int st = osp_pour_run(&sh, &par, &c, &r1, &k1);
  if (st && st != OSP_EFAILED) fail_msg("pour failed: %s", osp_error_message());
  /* 3 and 5 threads on this machine's cores: threads fall behind each other at random, which
   * the team's one barrier a step (two sets of rows) must survive; then again with the
   * balance looked at every 7 steps and any difference dealing the candidates out anew */
  const int teams[3] = {2, 3, 5};
  const long every0 = osp_sim_repart_every;
  const double tol0 = osp_sim_repart_tol;
  long reparts = 0;
  for (int pass = 0; pass < 2; pass++)
    for (int k = 0; k < 3; k++) {
      if (pass) {
        osp_sim_repart_every = 7;
        osp_sim_repart_tol = 0.0;
      }
      omp_set_num_threads(teams[k]);
      st = osp_pour_run(&sh, &par, &c, &r2, &k2);
      osp_sim_repart_every = every0;
      osp_sim_repart_tol = tol0;
      if (st && st != OSP_EFAILED) fail_msg("pour failed on %d threads: %s", teams[k], osp_error_message());
      assert_true(k1 && k2);
      for (int i = 0; i < k1->sys->nsph; i++)
        if (k1->sys->z[i] != k2->sys->z[i] || k1->sys->x[i] != k2->sys->x[i])
          fail_msg("%d threads%s: sphere %d differs from the 1-thread pour", teams[k],
                   pass ? ", new splits every 7 steps" : "", i);
      assert_true(r1.steps == r2.steps);
      if (pass) reparts += k2->reparts;
      osp_sim_destroy(&k2);
    }
  if (reparts == 0) fail_msg("no run stopped to deal the candidates out again");
  omp_set_num_threads(threads0);
  osp_par_min = saved;
  osp_sim_destroy(&k1);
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
