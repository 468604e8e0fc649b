/** \file test_hertz.c  Hertz law, restitution calibration, head-on collisions against theory. */
#include "testutil.h"

#include "ospack/contact.h"
#include "ospack/error.h"
#include "ospack/hertz.h"
#include "ospack/shape.h"
#include "ospack/sim.h"
#include "ospack/rigid.h"
#include "ospack/system.h"

#include <gsl/gsl_sf_gamma.h>
#include <string.h>

/* Scaled elastic contact duration: 2 (5/4)^{2/5} sqrt(pi) Gamma(7/5) / Gamma(9/10). */
static double elastic_scaled_duration(void)
{
  return 2.0 * pow(1.25, 0.4) * sqrt(3.14159265358979323846) * gsl_sf_gamma(1.4) / gsl_sf_gamma(0.9);
}

static void test_force_formula(void **state)
{
  (void)state;
  double E = 1.3e9, nu = 0.35, Es = E / (2 * (1 - nu * nu));
  double ri = 2e-3, rj = 1e-3, Rs = ri * rj / (ri + rj), delta = 1e-5;
  double want = 4.0 / 3.0 * Es * sqrt(Rs) * pow(delta, 1.5);
  assert_rel(osp_hertz_force(delta, 0.0, Rs, 1e-4, Es, 0.3), want, 1e-14, "elastic Hertz force");
  /* damping adds alpha sqrt(m* kn) delta^{1/4} vn */
  double kn = 4.0 / 3.0 * Es * sqrt(Rs), ms = 1e-4, vn = 0.2;
  assert_rel(osp_hertz_force(delta, vn, Rs, ms, Es, 0.3), want + 0.3 * sqrt(ms * kn) * pow(delta, 0.25) * vn,
             1e-14, "damped Hertz force");
  /* never attractive: a fast separation gives zero, not a pull */
  assert_true(osp_hertz_force(delta, -100.0, Rs, ms, Es, 0.3) == 0.0);
}

static void test_restitution_ode(void **state)
{
  (void)state;
  double e, s;
  assert_int_equal(osp_hertz_restitution(0.0, 1, &e, &s), OSP_OK);
  assert_rel(e, 1.0, 1e-9, "elastic restitution");
  assert_rel(s, elastic_scaled_duration(), 1e-7, "elastic scaled contact duration");
  /* the contact-time constant 2.868 of hertz.h is s (3/4)^{2/5} */
  assert_rel(s * pow(0.75, 0.4), 2.868, 2e-4, "contact-time constant");
  for (double target = 0.1; target < 0.99; target += 0.2) {
    double a;
    assert_int_equal(osp_hertz_alpha(target, &a), OSP_OK);
    assert_int_equal(osp_hertz_restitution(a, 1, &e, NULL), OSP_OK);
    assert_rel(e, target, 1e-9, "calibrated restitution");
    /* without the clamp, DESIGN.md's closed form alpha = sqrt(5)|beta| is exact */
    double beta = log(target) / sqrt(log(target) * log(target) + 3.14159265358979323846 * 3.14159265358979323846);
    assert_int_equal(osp_hertz_restitution(sqrt(5.0) * fabs(beta), 0, &e, NULL), OSP_OK);
    assert_rel(e, target, 1e-6, "unclamped restitution of the closed-form damping");
    /* the clamp removes attraction, so the same damping restitutes more */
    assert_int_equal(osp_hertz_restitution(sqrt(5.0) * fabs(beta), 1, &e, NULL), OSP_OK);
    assert_true(e > target + 1e-3);
  }
  double a1, a2;
  osp_hertz_alpha(0.3, &a1);
  osp_hertz_alpha(0.7, &a2);
  assert_true(a1 > a2); /* more damping for less restitution */
  assert_int_equal(osp_hertz_alpha(0.0, &a1), OSP_ERANGE);
  assert_int_equal(osp_hertz_alpha(1.5, &a1), OSP_ERANGE);
}

static osp_shape one_sphere(double a)
{
  osp_shape s;
  double c[1][3] = {{0, 0, 0}}, r[1] = {a};
  assert_int_equal(osp_shape_from_spheres(&s, "sphere", 1, (const double(*)[3])c, r), OSP_OK);
  return s;
}

/* Two equal spheres approach head-on with speed v each, first touching `phase` of a step
 * after a step begins (0 <= phase < 1); return e and contact time. */
static void collide_at(double e_req, double v, double dt_frac, double phase, double *e_out,
                       double *tc_out, double *tc_theory)
{
  osp_shape sh = one_sphere(2e-3);
  osp_params par;
  osp_params_defaults(&par);
  par.g = 0.0;
  par.e = e_req;
  osp_system *s;
  assert_int_equal(osp_system_create(&s, &sh, 2, 0.05, 0.05, &par), OSP_OK);
  double m0 = par.rho * sh.volume, Es = par.E / (2.0 * (1.0 - par.nu * par.nu));
  double dt0 = osp_hertz_contact_time(0.5 * m0, 1e-3, Es, 2 * v) / dt_frac;
  s->X[0] = 0.020;
  s->X[1] = 0.020 + 4e-3 + 2 * v * dt0 * (10.0 - phase); /* contact within step 10 */
  s->Y[0] = s->Y[1] = 0.025;
  s->Z[0] = s->Z[1] = 0.02;
  s->VX[0] = v; s->VX[1] = -v;
  double m = s->mass[0];
  *tc_theory = osp_hertz_contact_time(0.5 * m, 1e-3, s->hertz.E_star, 2 * v);
  s->dt = *tc_theory / dt_frac;
  osp_sim *sim;
  assert_int_equal(osp_sim_create(&sim, s, NULL), OSP_OK);
  long in = -1, out = -1;
  for (long k = 0; k < 100000 && out < 0; k++) {
    osp_sim_run(sim, 1);
    int touching = s->FX[0] != 0.0;
    if (touching && in < 0) in = k;
    if (!touching && in >= 0) out = k;
  }
  assert_true(in >= 0 && out > in);
  *e_out = (s->VX[1] - s->VX[0]) / (2 * v);
  *tc_out = (out - in) * s->dt;
  osp_sim_destroy(&sim);
}

static void collide(double e_req, double v, double dt_frac, double *e_out, double *tc_out, double *tc_theory)
{
  collide_at(e_req, v, dt_frac, 0.5, e_out, tc_out, tc_theory);
}

static void test_head_on_collision(void **state)
{
  (void)state;
  double e, tc, tth;
  collide(1.0, 0.5, 200, &e, &tc, &tth);
  assert_rel(e, 1.0, 1e-4, "elastic collision restitution");
  assert_rel(tc, tth, 0.01, "elastic contact time vs 2.868 (m*^2/(R* E*^2 v))^{1/5}");
  for (int k = 0; k < 2; k++) {
    double v = k ? 2.0 : 0.2; /* restitution must not depend on impact speed */
    collide(0.5, v, 200, &e, &tc, &tth);
    assert_rel(e, 0.5, 3e-3, "damped collision restitution");
  }
  /* at the default dt = t_c/20 the restitution is still within 1% (the damping sees the
   * velocities predicted to the end of the step; with the half-step ones it was 2 % low) */
  osp_params dp;
  osp_params_defaults(&dp);
  assert_true(dp.dt_frac == 20.0);
  /* averaged over where in a step the contact begins (a pour's collisions begin anywhere): a
   * single collision errs by up to ~2 % at t_c/20, their mean by < 1 % */
  for (int r = 0; r < 3; r++) {
    const double er = (double[]){0.5, 0.7, 0.9}[r];
    double sum = 0.0;
    for (int k = 0; k < 8; k++) {
      collide_at(er, 1.0, dp.dt_frac, (k + 0.5) / 8.0, &e, &tc, &tth);
      sum += e;
    }
    assert_rel(sum / 8.0, er, 0.01, "restitution at the default dt = t_c/20, mean over 8 phases");
  }
}

static void test_floor_bounce(void **state)
{
  (void)state;
  osp_shape sh = one_sphere(2e-3);
  osp_params par;
  osp_params_defaults(&par);
  par.g = 0.0;
  par.e = 0.5;
  osp_system *s;
  assert_int_equal(osp_system_create(&s, &sh, 1, 0.02, 0.02, &par), OSP_OK);
  s->X[0] = s->Y[0] = 0.01;
  s->Z[0] = 2.1e-3;
  s->VZ[0] = -1.0;
  double tc = osp_hertz_contact_time(s->mass[0], 2e-3, s->hertz.E_star, 1.0);
  s->dt = tc / 200;
  osp_sim *sim;
  assert_int_equal(osp_sim_create(&sim, s, NULL), OSP_OK);
  osp_sim_run(sim, 2000);
  assert_rel(s->VZ[0], 0.5, 3e-3, "sphere-floor restitution");
  osp_sim_destroy(&sim);
}

/* The floor force of every sphere of tilted chains at heights around their bounding radius
 * (the floor loop skips bodies whose centre is above it): each sphere gets the Hertz force of
 * its own overlap with the floor, and the spheres clear of it get nothing. */
static void test_floor_every_sphere(void **state)
{
  (void)state;
  double c[4][3] = {{0, 0, 0}, {1.5e-3, 0, 0}, {3e-3, 0, 0}, {4.5e-3, 0, 0}};
  double r[4] = {1e-3, 1e-3, 1.2e-3, 0.8e-3};
  osp_shape sh;
  assert_int_equal(osp_shape_from_spheres(&sh, "chain", 4, (const double(*)[3])c, r), OSP_OK);
  osp_params par;
  osp_params_defaults(&par);
  const int nb = 24;
  osp_system *s;
  assert_int_equal(osp_system_create(&s, &sh, nb, 0.05, 0.05, &par), OSP_OK);
  for (int b = 0; b < nb; b++) {
    const double a = 0.13 * b; /* rotation about y: one end dips towards the floor */
    s->q0[b] = cos(0.5 * a);
    s->q2[b] = sin(0.5 * a);
    s->X[b] = 0.002 * b;
    s->Y[b] = 0.01;
    s->Z[b] = s->bound_r * (0.3 + 0.04 * b); /* from well inside the bounding radius to above it */
    s->VZ[b] = -0.01 * b;
  }
  osp_exec ex;
  osp_exec_defaults(&ex);
  osp_system_update_spheres(s, &ex);
  for (int i = 0; i < s->nsph; i++) s->fx[i] = s->fy[i] = s->fz[i] = 0.0;
  osp_contact_walls(s, &ex);
  int touching = 0;
  for (int i = 0; i < s->nsph; i++) {
    const double delta = s->r[i] - s->z[i];
    const double want = delta > 0.0 ? osp_hertz_force(delta, -s->vz[i], s->r[i], 1.0 / s->invm[i],
                                                      s->hertz.E_star, s->hertz.alpha)
                                    : 0.0;
    touching += delta > 0.0;
    if (s->fz[i] != want) fail_msg("sphere %d (body %d): floor force %g, want %g", i, s->body[i], s->fz[i], want);
  }
  if (!(touching > 5 && touching < s->nsph / 2)) fail_msg("%d of %d spheres touch the floor", touching, s->nsph);
  osp_system_destroy(&s);
}

int main(void)
{
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_force_formula),
      cmocka_unit_test(test_restitution_ode),
      cmocka_unit_test(test_head_on_collision),
      cmocka_unit_test(test_floor_bounce),
      cmocka_unit_test(test_floor_every_sphere),
  };
  return osp_run_tests(tests);
}
