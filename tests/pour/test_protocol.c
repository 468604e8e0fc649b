/** \file test_protocol.c  The pour protocol's rules: the stiffness chosen from the Hertz impact
 *  law holds a dropped sphere's overlap to its target; rain insertion places no overlapping
 *  bodies and pours a bed of several layers; small spheres (a/3) pour at the default flags; a
 *  bed too thin to measure still hands its packing over. */
#include "testutil.h"

#include "ospack/error.h"
#include "ospack/hertz.h"
#include "ospack/insert.h"
#include "ospack/pour.h"
#include "ospack/real.h"
#include "ospack/rng.h"
#include "ospack/shape.h"
#include "ospack/sim.h"

#include <math.h>
#include <string.h>

static osp_shape one_sphere(double r)
{
  osp_shape s;
  double c[1][3] = {{0, 0, 0}}, rr[1] = {r};
  assert_int_equal(osp_shape_from_spheres(&s, "sphere", 1, (const double(*)[3])c, rr), OSP_OK);
  return s;
}

static void defaults(osp_params *par, osp_pour_config *c)
{
  osp_params_defaults(par);
  osp_pour_defaults(c);
}

static osp_shape preset(const char *name)
{
  osp_shape sh;
  osp_preset_args a;
  osp_preset_defaults(&a);
  assert_int_equal(osp_shape_preset(&sh, name, &a), OSP_OK);
  return sh;
}

/* The scaled damped collision: no damping peaks at (5/4)^{2/5} (energy: x^{5/2} (4/5)... = 1/2),
 * damping lowers the peak, monotonically. */
static void test_peak_overlap(void **state)
{
  (void)state;
  double x0, x5, x2;
  assert_int_equal(osp_hertz_peak_overlap(0.0, &x0), OSP_OK);
  assert_rel(x0, pow(1.25, 0.4), 1e-9, "undamped peak (5/4)^{2/5}");
  double a5, a2;
  assert_int_equal(osp_hertz_alpha(0.5, &a5), OSP_OK);
  assert_int_equal(osp_hertz_alpha(0.2, &a2), OSP_OK);
  assert_int_equal(osp_hertz_peak_overlap(a5, &x5), OSP_OK);
  assert_int_equal(osp_hertz_peak_overlap(a2, &x2), OSP_OK);
  assert_true(x2 < x5 && x5 < x0);
  assert_int_equal(osp_hertz_peak_overlap(-1.0, &x0), OSP_EINVAL);
}

/* A start hook that records the body's height (a single body: the drop). */
static int record_start(void *ctx, const osp_system *s)
{
  double *z = ctx;
  z[0] = s->Z[0];
  z[1] = s->r[0];
  return OSP_OK;
}

/* One sphere of radius r dropped from the insertion height onto the floor, the stiffness chosen
 * by the rule: the deepest overlap, looked at every step, stays below the target and matches the
 * damped Hertz impact at the actual speed. */
static void drop_one(double r, double *stiff, double *seen)
{
  osp_shape sh = one_sphere(r);
  osp_params par;
  osp_pour_config c;
  defaults(&par, &c);
  c.particles = 1;
  c.box = 20 * r;
  c.check_every = 1;
  c.t_max = 0.12;
  c.phi_points = 1000;
  c.max_overlap = 0.5;
  /* a drop of ~ 2 cm (a dilute layer: one sphere at phi 0.001), and a floor low enough that
   * the impact sets the stiffness */
  c.phi_column = 0.001;
  c.stiffness_min = 1e-5;
  double z[2] = {0, 0};
  c.on_start = record_start;
  c.on_start_ctx = z;
  osp_pour_result res;
  osp_sim *keep = NULL;
  int st = osp_pour_run(&sh, &par, &c, &res, &keep);
  /* one sphere cannot make a bed to measure: the packing is handed over all the same */
  assert_int_equal(st, OSP_EFAILED);
  assert_non_null(keep);
  assert_int_equal(res.phi_measured, 0);
  osp_sim_destroy(&keep);
  double v = sqrt(2.0 * par.g * (z[0] - z[1]));
  double m = par.rho * sh.volume, Es = par.E * res.stiffness / (2.0 * (1.0 - par.nu * par.nu));
  double alpha, xp;
  assert_int_equal(osp_hertz_alpha(par.e, &alpha), OSP_OK);
  assert_int_equal(osp_hertz_peak_overlap(alpha, &xp), OSP_OK);
  double expect = osp_hertz_impact_overlap(m, r, Es, xp, v) / r;
  assert_int_equal(res.stiffness_by, OSP_STIFF_IMPACT);
  assert_true(res.overlap_seen <= c.overlap_impact);
  assert_rel(res.overlap_impact, c.overlap_impact, 1e-9, "the rule meets its target exactly");
  assert_true(v <= res.v_design);
  /* the worst drop, from the top of the insertion layer, on the floor with the body's whole
   * mass, meets the target (the closed form, not the pour's own numbers) */
  double worst = osp_hertz_impact_overlap(m, r, Es, xp, res.v_design) / r;
  assert_rel(worst, c.overlap_impact, 1e-9, "worst drop overlap = target");
  assert_rel(res.v_design, sqrt(2.0 * par.g * (4.0 * r + sh.volume / (c.phi_column * c.box * c.box))),
             1e-12, "design speed: a fall from the top of the layer");
  /* sampled once a step at dt = t_c/50: within 1 % of the continuous peak (the integrator's
   * own error, of either sign) */
  if (!(res.overlap_seen <= expect * 1.01 && res.overlap_seen > 0.99 * expect))
    fail_msg("drop overlap %.5f r, damped Hertz impact law %.5f r", res.overlap_seen, expect);
  *stiff = res.stiffness;
  *seen = res.overlap_seen;
}

static void test_stiffness_rule_drop(void **state)
{
  (void)state;
  double s1, o1, s3, o3;
  drop_one(2e-3, &s1, &o1);
  drop_one(2e-3 / 3, &s3, &o3);
  /* one sphere alone: overlap / r ~ (m v^2 / (E sqrt r))^{2/5} / r does not depend on r at
   * a given density and speed, and the speeds differ only through the layer height */
  assert_true(s1 > 1e-5 && s3 > 1e-5);
  /* an explicit stiffness is honoured, whatever it gives */
  osp_shape sh = one_sphere(2e-3);
  osp_params par;
  osp_pour_config c;
  defaults(&par, &c);
  c.particles = 1;
  c.box = 0.04;
  c.stiffness = 0.003;
  c.t_max = 0.01;
  c.phi_points = 1000;
  osp_pour_result res;
  osp_pour_run(&sh, &par, &c, &res, NULL);
  assert_true(res.stiffness == 0.003 && res.stiffness_by == OSP_STIFF_GIVEN);
}

/* Rain insertion: a second layer inserted into the same height range as the first never
 * overlaps it or itself (brute force over all pairs, minimum image) and never the floor. */
static void test_layer_insertion_no_overlap(void **state)
{
  (void)state;
  osp_shape sh = preset("trimer");
  osp_params par;
  osp_params_defaults(&par);
  osp_system *s;
  int n = 240;
  assert_int_equal(osp_system_create(&s, &sh, n, 0.03, 0.03, &par), OSP_OK);
  osp_rng rng;
  osp_rng_seed(&rng, 5);
  double top;
  s->nbody = 120;
  s->nsph = 360;
  assert_int_equal(osp_insert_layer(s, 0, 120, 0.01, 0.08, &rng, &top), OSP_OK);
  s->nbody = n;
  s->nsph = 3 * n;
  /* the same range: every candidate must be tested against the first layer */
  assert_int_equal(osp_insert_layer(s, 120, n, 0.01, 0.08, &rng, &top), OSP_OK);
  for (int i = 0; i < s->nsph; i++) {
    assert_true(s->z[i] >= s->r[i]);
    for (int j = i + 1; j < s->nsph; j++) {
      if (s->body[i] == s->body[j]) continue;
      double dx = s->x[i] - s->x[j], dy = s->y[i] - s->y[j], dz = s->z[i] - s->z[j];
      dx -= s->lx * rint(dx / s->lx);
      dy -= s->ly * rint(dy / s->ly);
      double rc = s->r[i] + s->r[j];
      if (dx * dx + dy * dy + dz * dz < rc * rc) fail_msg("spheres %d and %d overlap", i, j);
    }
  }
  /* a layer over bodies that are not in the system is refused */
  assert_int_equal(osp_insert_layer(s, 200, n + 1, 0.01, 0.03, &rng, &top), OSP_EINVAL);
  osp_system_destroy(&s);
}

/* A bed of several rain layers: every body inserted, the bed measured, and no body fell
 * further than a layer: the design speed is that of one layer, not of the whole column. */
static void test_rain_layers(void **state)
{
  (void)state;
  osp_shape sh = preset("sphere");
  osp_params par;
  osp_pour_config c;
  defaults(&par, &c);
  c.particles = 360;
  c.box_d = 4.5;
  c.layer_d = 8.0; /* 0.25 x 4.5^2 x 8 / (pi/6) = 77 per layer: 5 layers */
  c.t_max = 0.4;
  c.phi_points = 100000;
  osp_pour_result r;
  int st = osp_pour_run(&sh, &par, &c, &r, NULL);
  if (st) fail_msg("rain pour failed: %s", osp_error_message());
  assert_int_equal(r.layers, 5);
  assert_int_equal(r.particles, 360);
  assert_true(r.phi.phi > 0.6 && r.phi.phi < 0.68);
  /* the whole column would have fallen 5 layers: sqrt(5) x faster */
  osp_pour_config cc = c;
  cc.insert = OSP_INSERT_COLUMN;
  cc.t_max = 0.01;
  osp_pour_result rc;
  osp_pour_run(&sh, &par, &cc, &rc, NULL);
  assert_true(rc.v_design > 2.0 * r.v_design);
}

/* The touching trimer (a, a/3, a/3) pours at the default stiffness rule: the rule stiffens E
 * for the small spheres, and the overlap check never trips. */
static void test_small_spheres_pour(void **state)
{
  (void)state;
  osp_shape sh = preset("touching-trimer");
  osp_params par;
  osp_pour_config c;
  defaults(&par, &c);
  c.bed_d = 8.0; /* a slab of ~3 d, whatever the shape's size */
  c.box_d = 4.0;
  c.t_max = 0.25;
  c.phi_points = 100000;
  osp_pour_result r;
  int st = osp_pour_run(&sh, &par, &c, &r, NULL);
  if (st) fail_msg("touching-trimer pour failed: %s", osp_error_message());
  assert_true(r.stiffness > c.stiffness_min);
  assert_int_equal(r.stiffness_by, OSP_STIFF_IMPACT);
  assert_true(r.overlap_seen < c.overlap_impact);
  assert_true(r.phi.phi > 0.55 && r.phi.phi < 0.72);
}

/* The quench ends a small pour at rest before t_max: every body's net force below the target,
 * no body moving; without the quench the same pour runs to t_max. */
static void test_quench_to_rest(void **state)
{
  (void)state;
  osp_shape sh = preset("sphere");
  osp_params par;
  osp_pour_config c;
  defaults(&par, &c);
  c.particles = 120;
  c.box_d = 4.5;
  c.t_max = 1.5;
  c.phi_points = 20000;
  osp_pour_result r;
  osp_sim *keep = NULL;
  int st = osp_pour_run(&sh, &par, &c, &r, &keep);
  if (st && st != OSP_EFAILED) fail_msg("pour failed: %s", osp_error_message()); /* thin: fine */
  assert_non_null(keep);
  assert_int_equal(r.stop, OSP_STOP_EQUILIBRIUM);
  assert_true(r.sim_time < c.t_max && r.t_quench > 0 && r.quench_steps > 0);
  const osp_system *s = keep->sys;
  const double m = s->mass[0], w = m * par.g;
  double vmax = 0.0;
  for (int b = 0; b < s->nbody; b++) {
    double f = sqrt(s->FX[b] * s->FX[b] + s->FY[b] * s->FY[b] + s->FZ[b] * s->FZ[b]);
    assert_true(f < c.quench_force * w);
    vmax = fmax(vmax, sqrt(s->VX[b] * s->VX[b] + s->VY[b] * s->VY[b] + s->VZ[b] * s->VZ[b]));
  }
  /* at rest: no body faster than after a fall of ke_threshold (the default 1e-5) of its size */
  assert_true(vmax < sqrt(2.0 * par.g * c.ke_threshold * sh.d_bounding));
  osp_sim_destroy(&keep);
  c.quench = 0;
  c.t_max = 0.6;
  st = osp_pour_run(&sh, &par, &c, &r, NULL);
  assert_true(r.stop != OSP_STOP_EQUILIBRIUM);
}

/* One sphere dropped on the floor, dt fixed or adapted (dt_adapt): the rebound speed, from the
 * body's energy in flight after the bounce, against the requested restitution; the adapted
 * step grows while the sphere is slow and never exceeds its cap. */
static double drop_restitution(int adapt, double box_r, osp_pour_result *res)
{
  const double r = 2e-3;
  osp_shape sh = one_sphere(r);
  osp_params par;
  osp_pour_config c;
  defaults(&par, &c);
  c.particles = 1;
  c.box = box_r * r;
  c.phi_column = 0.001;
  c.phi_points = 1000;
  c.dt_adapt = adapt;
  double z[2] = {0, 0};
  c.on_start = record_start;
  c.on_start_ctx = z;
  /* past the bounce (a fall of ~2 cm takes ~65 ms), before the apex of the rebound */
  c.t_max = 0.08;
  c.check_every = 5;
  osp_sim *keep = NULL;
  int st = osp_pour_run(&sh, &par, &c, res, &keep);
  assert_int_equal(st, OSP_EFAILED); /* one sphere: no bed to measure */
  assert_non_null(keep);
  const osp_system *s = keep->sys;
  double v_in = sqrt(2.0 * par.g * (z[0] - z[1]));
  assert_true(s->Z[0] > r && s->VZ[0] > 0); /* in flight, rising */
  double v_out = sqrt(s->VZ[0] * s->VZ[0] + 2.0 * par.g * (s->Z[0] - r));
  osp_sim_destroy(&keep);
  return v_out / v_in / par.e;
}

static void test_dt_adapt_drop(void **state)
{
  (void)state;
  osp_pour_result fixed, adapted;
  /* four drop heights (the layer's height goes with the box), so four phases of the step at
   * the touch: their mean is the restitution a pour's contacts see */
  double e_fixed = 0.0, e_adapt = 0.0;
  for (int k = 0; k < 4; k++) {
    double ef = drop_restitution(0, 20.0 + 0.37 * k, &fixed);
    double ea = drop_restitution(1, 20.0 + 0.37 * k, &adapted);
    print_message("drop %d: restitution / requested, fixed dt %.5f, adapted %.5f\n", k, ef, ea);
    e_fixed += ef / 4;
    e_adapt += ea / 4;
    /* the fixed step is the design step; the adapted one starts at its cap (at rest),
     * t_c / 10, and is finest at the impact */
    assert_true(fixed.dt_min == fixed.dt && fixed.dt_max == fixed.dt);
    assert_rel(adapted.dt_max, adapted.t_contact / 10.0, 1e-12, "adapted dt capped at t_c / 10");
    assert_true(adapted.dt_min < adapted.dt && adapted.dt_min > 0.5 * adapted.dt);
    assert_true(adapted.steps < fixed.steps);
  }
  /* the adapted step resolves every impact at least as finely as the design step does */
  if (!(fabs(e_adapt - 1.0) < 0.01 && fabs(e_adapt - 1.0) <= fabs(e_fixed - 1.0) + 1e-3))
    fail_msg("phase-mean restitution / requested: fixed dt %.4f, adapted %.4f", e_fixed, e_adapt);
}

/* In a narrow cylinder (2.4 bounding diameters across) a column of trimers inserts for every
 * seed: each sphere is tested against the wall, so none pokes out of it and none overlaps
 * another. */
static void test_cylinder_insertion(void **state)
{
  (void)state;
  osp_shape sh = preset("trimer");
  osp_params par;
  osp_params_defaults(&par);
  par.cyl_R = 0.007;
  const int n = 60;
  for (uint64_t seed = 1; seed <= 8; seed++) {
    osp_system *s;
    assert_int_equal(osp_system_create(&s, &sh, n, 2 * par.cyl_R, 2 * par.cyl_R, &par), OSP_OK);
    double H = osp_insert_height(s, n, sh.volume, 0.25), top;
    osp_rng rng;
    osp_rng_seed(&rng, seed);
    int st = osp_insert_layer(s, 0, n, 0.01, H, &rng, &top);
    if (st) fail_msg("seed %d: %s", (int)seed, osp_error_message());
    for (int i = 0; i < s->nsph; i++) {
      double ex = s->x[i] - par.cyl_R, ey = s->y[i] - par.cyl_R;
      assert_true(sqrt(ex * ex + ey * ey) + s->r[i] <= par.cyl_R * (1 + 1e-12));
      for (int j = i + 1; j < s->nsph; j++) {
        if (s->body[i] == s->body[j]) continue;
        double dx = s->x[i] - s->x[j], dy = s->y[i] - s->y[j], dz = s->z[i] - s->z[j];
        double rc = s->r[i] + s->r[j];
        if (dx * dx + dy * dy + dz * dz < rc * rc) fail_msg("spheres %d and %d overlap", i, j);
      }
    }
    osp_system_destroy(&s);
  }
}

/* A column asked for beyond random insertion's jamming (spheres jam near 0.38) is stretched
 * until it inserts, and the pour says by how much; the packing fraction it reached is below
 * the jamming limit. */
static void test_column_stretch(void **state)
{
  (void)state;
  osp_shape sh = preset("sphere");
  osp_params par;
  osp_pour_config c;
  defaults(&par, &c);
  c.particles = 300;
  c.box_d = 5.0;
  c.phi_column = 0.45;
  c.t_max = 1e-3;
  c.phi_points = 1000;
  double z[2];
  c.on_start = record_start;
  c.on_start_ctx = z;
  osp_pour_result r;
  osp_sim *keep = NULL;
  int st = osp_pour_run(&sh, &par, &c, &r, &keep);
  assert_true(st == OSP_OK || st == OSP_EFAILED); /* no bed after 1 ms: fine */
  assert_non_null(keep);
  assert_true(r.column_stretch > 1.0);
  double got = c.phi_column / r.column_stretch;
  if (!(got < 0.385)) fail_msg("column at phi %.3f, beyond random insertion's jamming", got);
  osp_sim_destroy(&keep);
  /* the default column needs no stretch */
  c.phi_column = 0.25;
  st = osp_pour_run(&sh, &par, &c, &r, NULL);
  assert_true(r.column_stretch == 1.0);
}

/* bed_d: the particle count follows the shape's bounding diameter and volume. */
static void test_bed_height(void **state)
{
  (void)state;
  osp_shape tri = preset("trimer");
  osp_params par;
  osp_pour_config c;
  defaults(&par, &c);
  c.bed_d = 10.0;
  c.box_d = 6.0;
  int n = osp_pour_particles(&tri, &par, &c);
  double want = c.phi_bed_guess * pow(6.0 * tri.d_volume, 2) * 10.0 * tri.d_bounding / tri.volume;
  assert_true(fabs(n - want) <= 1.0);
  c.bed_d = 0.0;
  assert_int_equal(osp_pour_particles(&tri, &par, &c), c.particles);
}

int main(void)
{
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_peak_overlap),
      cmocka_unit_test(test_stiffness_rule_drop),
      cmocka_unit_test(test_layer_insertion_no_overlap),
      cmocka_unit_test(test_rain_layers),
      cmocka_unit_test(test_small_spheres_pour),
      cmocka_unit_test(test_bed_height),
      cmocka_unit_test(test_quench_to_rest),
      cmocka_unit_test(test_dt_adapt_drop),
      cmocka_unit_test(test_cylinder_insertion),
      cmocka_unit_test(test_column_stretch),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
