/** \file test_timestep.c  The time step resolves a collision's restitution.
 *
 * The pour's dt = t_c(v_design) / dt_frac, t_c the elastic Hertz contact time of two bodies
 * (m* = m/2, R* = r/2) at the design speed (pour.h).  The damping force sees the sphere
 * velocities predicted to the end of the step (rigid.h), so the realised restitution errs by
 * less than the half-step velocities made it (perf/README.md, "The time step"); what is left
 * depends on where in a step the contact begins.  A pour's collisions begin anywhere, so this
 * test holds the mean over touch phases of head-on sphere-sphere and sphere-floor collisions at
 * the design speed to 1 % at the default dt_frac for e = 0.5 and 0.9, and at t_c/50 for
 * e = 0.2 (low restitution needs a finer step: the damping is stronger), and checks that a
 * coarser fraction (15, 5 and 20) misses it. */
#include "testutil.h"

#include "ospack/error.h"
#include "ospack/hertz.h"
#include "ospack/shape.h"
#include "ospack/sim.h"
#include "ospack/system.h"

#define DT_FRAC_E02 50.0 //!< t_c / dt that e = 0.2 needs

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
  assert_int_equal(osp_sim_create(&sim, s, NULL), OSP_OK);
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

/* The mean of e_realised / e - 1 over the phases. */
static double mean_error(int floor, double e, double frac)
{
  double sum = 0.0;
  for (int k = 0; k < PHASES; k++) sum += restitution(floor, e, frac, (k + 0.5) / PHASES) / e - 1.0;
  return sum / PHASES;
}

static struct {
  double e, frac, coarser;
} cases[] = {{0.2, DT_FRAC_E02, 20.0}, {0.5, 0, 10.0}, {0.9, 0, 5.0}};

static void default_fractions(void)
{
  osp_params p;
  osp_params_defaults(&p);
  cases[1].frac = cases[2].frac = p.dt_frac;
}

static void test_recommended_fractions(void **state)
{
  (void)state;
  default_fractions();
  for (unsigned k = 0; k < sizeof cases / sizeof cases[0]; k++)
    for (int floor = 0; floor < 2; floor++) {
      double err = mean_error(floor, cases[k].e, cases[k].frac);
      if (!(fabs(err) <= 0.01))
        fail_msg("%s, e = %.1f, dt = t_c / %g: restitution off by %+.3f %% (> 1 %%)",
                 floor ? "sphere-floor" : "sphere-sphere", cases[k].e, cases[k].frac, 100.0 * err);
    }
}

/* The test can fail: at a coarser fraction the sphere pair misses 1 %. */
static void test_coarser_fails(void **state)
{
  (void)state;
  default_fractions();
  for (unsigned k = 0; k < sizeof cases / sizeof cases[0]; k++) {
    double err = mean_error(0, cases[k].e, cases[k].coarser);
    if (!(fabs(err) > 0.01))
      fail_msg("e = %.1f at dt = t_c / %g: error %+.3f %% is within 1 %%", cases[k].e,
               cases[k].coarser, 100.0 * err);
  }
}

int main(void)
{
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_recommended_fractions),
      cmocka_unit_test(test_coarser_fails),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
