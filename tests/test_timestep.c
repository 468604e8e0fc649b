/** \file test_timestep.c  The time step resolves a collision's restitution.
 *
 * The pour's dt = t_c(v_design) / dt_frac, t_c the elastic Hertz contact time of two bodies
 * (m* = m/2, R* = r/2) at the design speed (pour.h).  Velocity Verlet takes the damping force
 * from the half-step velocity, so the realised restitution falls short of the requested e by
 * an error first order in dt / t_c and growing with the damping (perf/README.md, "The time
 * step"): at the design speed a sphere pair needs t_c/dt >= 144 for e = 0.2, 37 for e = 0.5
 * and 9.2 for e = 0.9 to stay within 1 % wherever in a step the touch falls.  This test holds
 * head-on sphere-sphere and sphere-floor collisions at the design speed, at several touch
 * phases, to 1 % at the fractions recommended for each e (DT_FRAC_E02/E05/E09), and checks that
 * the next coarser fraction measured (100, 30 and 5) misses it: compiled with
 * -DDT_FRAC_E05=30 the first test fails. */
#include "testutil.h"

#include "ospack/error.h"
#include "ospack/hertz.h"
#include "ospack/shape.h"
#include "ospack/sim.h"
#include "ospack/system.h"

#ifndef DT_FRAC_E02
#define DT_FRAC_E02 150.0 //!< recommended t_c / dt for e = 0.2
#endif
#ifndef DT_FRAC_E05
#define DT_FRAC_E05 40.0 //!< for e = 0.5 (the default restitution)
#endif
#ifndef DT_FRAC_E09
#define DT_FRAC_E09 10.0 //!< for e = 0.9
#endif

#define V_DESIGN 2.0 //!< design speed [m/s]; only v / v_design matters (hertz.h's scaled ODE)
#define PHASES 6     //!< touch phases within a step

/* A head-on collision at the design speed: two equal spheres closing at V_DESIGN (floor = 0), or
 * one falling onto the floor at V_DESIGN (floor = 1), with dt = t_c(m/2, a/2, V_DESIGN) / frac
 * and the first touch at `phase` of a step.  Returns the realised restitution. */
static double restitution(int floor, double e, double frac, double phase)
{
  const double a = 2e-3;
  osp_shape sh;
  double c[1][3] = {{0, 0, 0}}, r[1] = {a};
  assert_int_equal(osp_shape_from_spheres(&sh, "sphere", 1, (const double(*)[3])c, r), OSP_OK);
  osp_params par;
  osp_params_defaults(&par);
  par.E *= 0.01; /* the pour's stiffness; the restitution depends on dt / t_c alone */
  par.g = 0.0;
  par.e = e;
  osp_system *s;
  assert_int_equal(osp_system_create(&s, &sh, floor ? 1 : 2, 0.05, 0.05, &par), OSP_OK);
  const double m = s->mass[0];
  s->dt = osp_hertz_contact_time(0.5 * m, 0.5 * a, s->hertz.E_star, V_DESIGN) / frac;
  const double gap = (1.0 + phase) * V_DESIGN * s->dt; /* touch during the second step */
  if (floor) {
    s->X[0] = s->Y[0] = 0.025;
    s->Z[0] = a + gap;
    s->VZ[0] = -V_DESIGN;
  } else {
    s->X[0] = 0.02;
    s->X[1] = 0.02 + 2 * a + gap;
    s->Y[0] = s->Y[1] = 0.025;
    s->Z[0] = s->Z[1] = 0.02;
    s->VX[0] = 0.5 * V_DESIGN;
    s->VX[1] = -0.5 * V_DESIGN;
  }
  osp_sim *sim;
  assert_int_equal(osp_sim_create(&sim, s), OSP_OK);
  int in = 0, out = 0;
  for (long k = 0; k < 100000 && !out; k++) {
    assert_int_equal(osp_sim_run(sim, 1), OSP_OK);
    int touching = s->fx[0] != 0.0 || s->fz[0] != 0.0;
    if (touching)
      in = 1;
    else if (in)
      out = 1;
  }
  assert_true(out);
  double got;
  if (floor) {
    got = s->VZ[0] / V_DESIGN;
  } else {
    int b0 = s->id[0] == 0 ? 0 : 1; /* the Morton sort may swap the two bodies */
    got = (s->VX[1 - b0] - s->VX[b0]) / V_DESIGN;
  }
  osp_sim_destroy(&sim);
  return got;
}

/* The largest |e_realised / e - 1| over the phases. */
static double worst_error(int floor, double e, double frac)
{
  double worst = 0.0;
  for (int k = 0; k < PHASES; k++) {
    double err = restitution(floor, e, frac, (k + 0.5) / PHASES) / e - 1.0;
    if (fabs(err) > fabs(worst)) worst = err;
  }
  return worst;
}

static const struct {
  double e, frac, coarser;
} cases[] = {{0.2, DT_FRAC_E02, 100.0}, {0.5, DT_FRAC_E05, 30.0}, {0.9, DT_FRAC_E09, 5.0}};

static void test_recommended_fractions(void **state)
{
  (void)state;
  for (unsigned k = 0; k < sizeof cases / sizeof cases[0]; k++)
    for (int floor = 0; floor < 2; floor++) {
      double err = worst_error(floor, cases[k].e, cases[k].frac);
      if (!(fabs(err) <= 0.01))
        fail_msg("%s, e = %.1f, dt = t_c / %g: restitution off by %+.3f %% (> 1 %%)",
                 floor ? "sphere-floor" : "sphere-sphere", cases[k].e, cases[k].frac, 100.0 * err);
    }
}

/* The test can fail: one fraction coarser, the sphere pair misses 1 % (the realised e is
 * too low: the half-step velocity over-damps), and the error is first order in dt. */
static void test_coarser_fails(void **state)
{
  (void)state;
  for (unsigned k = 0; k < sizeof cases / sizeof cases[0]; k++) {
    double err = worst_error(0, cases[k].e, cases[k].coarser);
    if (!(fabs(err) > 0.01))
      fail_msg("e = %.1f at dt = t_c / %g: error %+.3f %% is within 1 %%: the recommended t_c / %g "
               "is not "
               "the coarsest that passes",
               cases[k].e, cases[k].coarser, 100.0 * err, cases[k].frac);
  }
  /* first order: halving dt halves the error of the phase mean (e = 0.5) */
  double m1 = 0.0, m2 = 0.0;
  for (int k = 0; k < PHASES; k++) {
    m1 += restitution(0, 0.5, 20.0, (k + 0.5) / PHASES) / 0.5 - 1.0;
    m2 += restitution(0, 0.5, 40.0, (k + 0.5) / PHASES) / 0.5 - 1.0;
  }
  assert_true(m1 < 0.0 && m2 < 0.0);
  assert_rel(m1 / m2, 2.0, 0.1, "error ratio at t_c/20 and t_c/40");
}

int main(void)
{
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_recommended_fractions),
      cmocka_unit_test(test_coarser_fails),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
