/** \file test_wallfit.c  Two-region wall model: gradient, recovery of known parameters, the error
 *  estimates against Monte Carlo scatter, and every kind of bad CSV input. */
#include "testutil.h"

#include "ospack/error.h"
#include "ospack/wallfit.h"

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <stdio.h>
#include <string.h>

/* Known parameters: a core at 0.64, a looser wall layer 0.55 wide 1.2 sphere radii. */
#define PHI 0.64
#define PHIW 0.55
#define ELL 1.2
static const double X[] = {0.02, 0.04, 0.06, 0.08, 0.1, 0.13, 0.16, 0.2, 0.25, 0.3};
#define NX ((int)(sizeof X / sizeof X[0]))

static void test_gradient(void **state)
{
  (void)state;
  const double p[3] = {0.63, 0.51, 1.7};
  for (int i = 0; i < NX; i++) {
    double g[3];
    osp_wallfit_gradient(X[i], p[0], p[1], p[2], g);
    for (int k = 0; k < 3; k++) {
      double hp[3] = {p[0], p[1], p[2]}, hm[3] = {p[0], p[1], p[2]}, h = 1e-6;
      hp[k] += h;
      hm[k] -= h;
      double fd = (osp_wallfit_model(X[i], hp[0], hp[1], hp[2]) -
                   osp_wallfit_model(X[i], hm[0], hm[1], hm[2])) /
                  (2 * h);
      assert_abs(g[k], fd, 1e-9, "analytic gradient = central difference");
    }
  }
  /* limits: a/R -> 0 gives phi; the layer filling the container (l x = 1) gives phi_wall */
  assert_abs(osp_wallfit_model(0, p[0], p[1], p[2]), p[0], 1e-15, "model at a/R = 0 is phi");
  assert_abs(osp_wallfit_model(1 / p[2], p[0], p[1], p[2]), p[1], 1e-15,
             "model at l a/R = 1 is phi_wall");
}

static void test_exact_recovery(void **state)
{
  (void)state;
  double y[NX], e[NX];
  for (int i = 0; i < NX; i++) {
    y[i] = osp_wallfit_model(X[i], PHI, PHIW, ELL);
    e[i] = 0.001;
  }
  for (int weighted = 0; weighted < 2; weighted++) {
    osp_wallfit f;
    assert_int_equal(osp_wallfit_run(NX, X, y, weighted ? e : NULL, &f), OSP_OK);
    assert_abs(f.phi, PHI, 1e-9, "phi from exact data");
    assert_abs(f.phi_wall, PHIW, 1e-8, "phi_wall from exact data");
    assert_abs(f.l, ELL, 1e-7, "l from exact data");
    assert_true(f.chi2 < 1e-12);
    assert_int_equal(f.dof, NX - 3);
    assert_int_equal(f.points, NX);
    assert_int_equal(f.weighted, weighted);
    assert_int_equal(f.layer_exceeds, 0);
  }
}

/* Noisy data: one realisation is recovered within 4 sigma, and over many realisations the
 * reported standard errors match the actual scatter of the fitted values. */
static void monte_carlo(int weighted)
{
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(rng, weighted ? 12345 : 777);
  /* errors small enough that the curvature of the model (0.012 at a/R = 0.3) is resolved in every
   * realisation; with much larger ones some realisations show none and cannot be fitted */
  const double sigma = 0.0005;
  const int reps = 400;
  double sum[3] = {0}, sum2[3] = {0}, err_mean[3] = {0}, chi2_mean = 0;
  const double truth[3] = {PHI, PHIW, ELL};
  int within = 0;
  for (int r = 0; r < reps; r++) {
    double y[NX], e[NX];
    for (int i = 0; i < NX; i++) {
      y[i] = osp_wallfit_model(X[i], PHI, PHIW, ELL) + gsl_ran_gaussian(rng, sigma);
      e[i] = sigma;
    }
    osp_wallfit f;
    int st = osp_wallfit_run(NX, X, y, weighted ? e : NULL, &f);
    if (st) fail_msg("realisation %d: %s", r, osp_error_message());
    const double v[3] = {f.phi, f.phi_wall, f.l}, ve[3] = {f.phi_err, f.phi_wall_err, f.l_err};
    int ok = 1;
    for (int k = 0; k < 3; k++) {
      sum[k] += v[k];
      sum2[k] += v[k] * v[k];
      err_mean[k] += ve[k] / reps;
      ok &= fabs(v[k] - truth[k]) < 4 * ve[k];
    }
    within += ok;
    chi2_mean += f.chi2 / f.dof / reps;
  }
  for (int k = 0; k < 3; k++) {
    double mean = sum[k] / reps, sd = sqrt(sum2[k] / reps - mean * mean);
    /* unbiased within the Monte Carlo error of the mean (plus a little nonlinearity bias) */
    assert_abs(mean, truth[k], 5 * sd / sqrt(reps) + 0.02 * sd, "mean of fitted values = truth");
    /* the reported error equals the scatter to ~15% (400 samples: 3.5% statistical) */
    assert_rel(err_mean[k], sd, 0.15, "reported standard error = Monte Carlo scatter");
  }
  if (weighted) assert_rel(chi2_mean, 1.0, 0.12, "mean chi2/dof = 1 with the true errors");
  assert_true(within >= (int)(0.97 * reps));
  gsl_rng_free(rng);
}

static void test_noisy_weighted(void **state)
{
  (void)state;
  monte_carlo(1);
}

static void test_noisy_unweighted(void **state)
{
  (void)state;
  monte_carlo(0);
}

static void test_weights_matter(void **state)
{
  (void)state;
  /* one point far off but with a huge error bar must not pull the weighted fit */
  double y[NX], e[NX];
  for (int i = 0; i < NX; i++) {
    y[i] = osp_wallfit_model(X[i], PHI, PHIW, ELL);
    e[i] = 1e-4;
  }
  y[NX - 1] += 0.05;
  e[NX - 1] = 10;
  osp_wallfit fw, fu;
  assert_int_equal(osp_wallfit_run(NX, X, y, e, &fw), OSP_OK);
  assert_int_equal(osp_wallfit_run(NX, X, y, NULL, &fu), OSP_OK);
  assert_abs(fw.phi, PHI, 1e-6, "weighted fit ignores the down-weighted outlier");
  assert_true(fabs(fu.phi - PHI) > 1e-4);
}

static void test_degenerate(void **state)
{
  (void)state;
  double y[NX];
  for (int i = 0; i < NX; i++)
    y[i] = 0.6; /* phi_wall = phi: l has no effect */
  osp_wallfit f;
  assert_int_not_equal(osp_wallfit_run(NX, X, y, NULL, &f), OSP_OK);
  assert_non_null(strstr(osp_error_message(), "fit:"));
  const double x2[4] = {0.1, 0.1, 0.2, 0.2}, y2[4] = {0.6, 0.61, 0.58, 0.59};
  assert_int_equal(osp_wallfit_run(4, x2, y2, NULL, &f), OSP_EINVAL);
  assert_non_null(strstr(osp_error_message(), "distinct"));
  assert_int_equal(osp_wallfit_run(3, x2, y2, NULL, &f), OSP_EINVAL);
  /* straight-line data: l -> 0 and phi_wall -> -inf, reported as such */
  double yl[NX];
  for (int i = 0; i < NX; i++)
    yl[i] = 0.64 - 0.2 * X[i];
  assert_int_equal(osp_wallfit_run(NX, X, yl, NULL, &f), OSP_EFAILED);
  assert_non_null(strstr(osp_error_message(), "no curvature"));
  const double xb[4] = {0.1, 0.2, 0.3, 1.0};
  assert_int_equal(osp_wallfit_run(4, xb, y2, NULL, &f), OSP_ERANGE);
}

static int parse(const char *text, osp_wallfit_data *d)
{
  return osp_wallfit_parse_csv(text, strlen(text), "t.csv", d);
}

static void test_csv_good(void **state)
{
  (void)state;
  osp_wallfit_data d;
  const char *t =
      "# measured in cylinders\r\nphi_err, phi ,a_over_R\r\n0.001,0.62,0.05\r\n\r\n0.002,0.61,0.1\n"
      "0.002,0.60,0.15\n# note\n0.003,0.59,0.2\n";
  assert_int_equal(parse(t, &d), OSP_OK);
  assert_int_equal(d.n, 4);
  assert_non_null(d.err);
  assert_abs(d.x[0], 0.05, 0, "a_over_R taken from its column");
  assert_abs(d.phi[1], 0.61, 0, "phi taken from its column");
  assert_abs(d.err[3], 0.003, 0, "phi_err taken from its column");
  osp_wallfit_data_free(&d);
  assert_null(d.x);
  /* a spreadsheet export: byte-order mark, quoted header, no final newline */
  assert_int_equal(
      parse("\xEF\xBB\xBF\"a_over_R\",\"phi\"\n0.1,0.6\n0.2,0.58\n0.3,0.55\n0.4,0.5", &d), OSP_OK);
  assert_int_equal(d.n, 4);
  assert_null(d.err);
  osp_wallfit_data_free(&d);
}

static void expect_bad(const char *text, int code, const char *fragment)
{
  osp_wallfit_data d;
  int st = parse(text, &d);
  if (st != code)
    fail_msg("expected status %d, got %d (%s) for:\n%s", code, st, osp_error_message(), text);
  if (!strstr(osp_error_message(), fragment))
    fail_msg("message '%s' lacks '%s'", osp_error_message(), fragment);
  assert_null(d.x);
}

static void test_csv_bad(void **state)
{
  (void)state;
  const char *rows = "0.1,0.6\n0.2,0.58\n0.3,0.55\n0.4,0.5\n";
  char buf[512];
  expect_bad("", OSP_EFORMAT, "no header");
  snprintf(buf, sizeof buf, "x,phi\n%s", rows);
  expect_bad(buf, OSP_EFORMAT, "unknown column 'x'");
  snprintf(buf, sizeof buf, "a_over_R,a_over_R\n%s", rows);
  expect_bad(buf, OSP_EFORMAT, "appears twice");
  snprintf(buf, sizeof buf, "a_over_R\n0.1\n0.2\n0.3\n0.4\n");
  expect_bad(buf, OSP_EFORMAT, "must name a_over_R and phi");
  expect_bad("a_over_R,phi\n0.1,0.6\n0.2,abc\n0.3,0.55\n0.4,0.5\n", OSP_EFORMAT,
             "t.csv:3: phi 'abc'");
  expect_bad("a_over_R,phi\n0.1,0.6\n0.2,nan\n0.3,0.55\n0.4,0.5\n", OSP_EFORMAT,
             "not a finite number");
  expect_bad("a_over_R,phi\n0.1,0.6\n0.2,\n0.3,0.55\n0.4,0.5\n", OSP_EFORMAT, "t.csv:3");
  expect_bad("a_over_R,phi\n0.1,0.6,0.3\n0.2,0.5\n0.3,0.55\n0.4,0.5\n", OSP_EFORMAT,
             "3 cells, the header has 2");
  expect_bad("a_over_R,phi\n0.1,0.6\n0\n0.3,0.55\n0.4,0.5\n", OSP_EFORMAT, "1 cells");
  expect_bad("a_over_R,phi\n0,0.6\n0.2,0.58\n0.3,0.55\n0.4,0.5\n", OSP_ERANGE,
             "a_over_R = 0 is not in (0, 1)");
  expect_bad("a_over_R,phi\n0.1,0.6\n1.0,0.58\n0.3,0.55\n0.4,0.5\n", OSP_ERANGE, "a_over_R = 1");
  expect_bad("a_over_R,phi\n0.1,0.6\n-0.2,0.58\n0.3,0.55\n0.4,0.5\n", OSP_ERANGE, "t.csv:3");
  expect_bad("a_over_R,phi\n0.1,1.6\n0.2,0.58\n0.3,0.55\n0.4,0.5\n", OSP_ERANGE, "phi = 1.6");
  expect_bad("a_over_R,phi,phi_err\n0.1,0.6,0.01\n0.2,0.58,0\n0.3,0.55,0.01\n0.4,0.5,0.01\n",
             OSP_ERANGE, "phi_err = 0 is not positive");
  expect_bad("a_over_R,phi,phi_err\n0.1,0.6,0.01\n0.2,0.58,-1\n0.3,0.55,0.01\n0.4,0.5,0.01\n",
             OSP_ERANGE, "phi_err");
  expect_bad("a_over_R,phi\n0.1,0.6\n0.2,0.58\n0.3,0.55\n", OSP_EINVAL, "needs at least 4");
  expect_bad("a_over_R,phi\n", OSP_EINVAL, "0 data point");
  osp_wallfit_data d;
  assert_int_equal(osp_wallfit_read_csv("/nonexistent/dir/pts.csv", &d), OSP_EIO);
  assert_non_null(strstr(osp_error_message(), "/nonexistent/dir/pts.csv"));
}

int main(void)
{
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_gradient),       cmocka_unit_test(test_exact_recovery),
      cmocka_unit_test(test_noisy_weighted), cmocka_unit_test(test_noisy_unweighted),
      cmocka_unit_test(test_weights_matter), cmocka_unit_test(test_degenerate),
      cmocka_unit_test(test_csv_good),       cmocka_unit_test(test_csv_bad),
  };
  return osp_run_tests(tests);
}
