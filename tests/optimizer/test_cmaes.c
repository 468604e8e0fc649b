/** \file test_cmaes.c  CMA-ES library: convergence, invariants, checkpoint, bounds, failures.
 *
 * minimise() below is the whole ask-and-tell loop a caller writes; the tests drive it on the
 * benchmark functions and check the tutorial's formulas, bit-exact save/restore, determinism,
 * bounds, failed evaluations and the rejection of corrupt checkpoints. */
#include "ospack/cmaes.h"
#include "testfns.h"
#include "testutil.h"

#include "ospack/error.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- the example: minimise f from x0 until a stop criterion fires ---- */

typedef double (*objective)(const double *x, int n, void *ctx);

/* ctx points to a testfn_fn */
static double plain(const double *x, int n, void *ctx)
{
  return (*(const testfn_fn *)ctx)(x, n);
}

/* Run to the stop; returns the state (caller frees) for inspection. */
static cmaes_t *minimise(cmaes_params *p, objective f, void *ctx)
{
  cmaes_t *es = NULL;
  assert_int_equal(cmaes_init(&es, p), OSP_OK);
  int n = p->n;
  double *fv = NULL;
  while (!cmaes_stop(es)) {
    const double *x;
    int count;
    assert_int_equal(cmaes_ask(es, &x, &count), OSP_OK);
    fv = realloc(fv, (size_t)count * sizeof *fv);
    for (int k = 0; k < count; k++) fv[k] = f(x + (size_t)k * n, n, ctx);
    assert_int_equal(cmaes_tell(es, fv, count), OSP_OK);
  }
  free(fv);
  return es;
}

/* ---- convergence ---- */

static void test_sphere_converges(void **unused)
{
  (void)unused;
  double x0[5] = {1, -2, 3, -4, 5};
  cmaes_params p;
  cmaes_params_default(&p, 5);
  p.xstart = x0;
  p.sigma0 = 2.5;
  p.ftarget = 1e-10;
  cmaes_t *es = minimise(&p, plain, &(testfn_fn){testfn_sphere});
  assert_string_equal(cmaes_stop(es), "ftarget");
  /* the tutorial needs ~ 110 generations of 8 here; 2000 evaluations is a generous bound */
  assert_true(cmaes_fevals(es) < 2000);
  double xb[5], fb = cmaes_best(es, xb);
  assert_true(fb <= 1e-10);
  assert_abs(testfn_sphere(xb, 5), fb, 0, "best f is the f of the best point");
  double m[5];
  cmaes_mean(es, m);
  assert_true(testfn_sphere(m, 5) < 1e-8);
  cmaes_free(&es);
  assert_null(es);
}

static void test_ellipsoid_learns_covariance(void **unused)
{
  (void)unused;
  double x0[5] = {1, 1, 1, 1, 1};
  cmaes_params p;
  cmaes_params_default(&p, 5);
  p.xstart = x0;
  p.sigma0 = 1;
  p.ftarget = 1e-10;
  cmaes_t *es = minimise(&p, plain, &(testfn_fn){testfn_ellipsoid});
  assert_string_equal(cmaes_stop(es), "ftarget");
  assert_true(cmaes_fevals(es) < 10000);
  /* C approaches the inverse Hessian: axis ratio sqrt(1e6) = 1000 */
  double ar = cmaes_axis_ratio(es);
  if (!(ar > 500 && ar < 2000)) fail_msg("axis ratio %g, want ~1000", ar);
  cmaes_free(&es);
}

static void test_converges_without_target(void **unused)
{
  (void)unused;
  double x0[4] = {0.5, 0.5, 0.5, 0.5};
  cmaes_params p;
  cmaes_params_default(&p, 4);
  p.xstart = x0;
  cmaes_t *es = minimise(&p, plain, &(testfn_fn){testfn_sphere});
  const char *why = cmaes_stop(es);
  /* the sphere ends by f no longer changing (or the steps becoming tiny) */
  if (strcmp(why, "tolfun") != 0 && strcmp(why, "tolx") != 0) fail_msg("stop reason %s", why);
  double best;
  cmaes_generation_f(es, &best, NULL, NULL);
  assert_true(best < 1e-11);
  cmaes_free(&es);
}

/* ---- the tutorial's formulas ---- */

static void test_weights_and_defaults(void **unused)
{
  (void)unused;
  const int dims[] = {1, 2, 5, 10, 17, 97};
  for (size_t d = 0; d < sizeof dims / sizeof dims[0]; d++) {
    int n = dims[d];
    cmaes_params p;
    cmaes_params_default(&p, n);
    cmaes_t *es = NULL;
    assert_int_equal(cmaes_init(&es, &p), OSP_OK);
    int lambda = 4 + (int)floor(3 * log(n)), mu = lambda / 2;
    assert_int_equal(cmaes_lambda(es), lambda);
    assert_int_equal(cmaes_mu(es), mu);
    const double *w = cmaes_weights(es);
    double sw = 0, s1 = 0, s2 = 0;
    for (int i = 0; i < mu; i++) {
      double wp = log((lambda + 1) / 2.0) - log(i + 1.0); /* w'_i, tutorial (49) */
      s1 += wp;
      s2 += wp * wp;
      sw += w[i];
      assert_true(w[i] > 0);
      if (i) assert_true(w[i] < w[i - 1]);
    }
    assert_abs(sw, 1.0, 1e-15, "weights sum to one");
    assert_rel(cmaes_mueff(es), s1 * s1 / s2, 1e-14, "mu_eff = (sum w')^2 / sum w'^2");
    for (int i = 0; i < mu; i++) assert_rel(w[i], (log((lambda + 1) / 2.0) - log(i + 1.0)) / s1, 1e-14, "w_i");
    assert_rel(cmaes_sigma(es), p.sigma0, 0, "sigma0");
    cmaes_free(&es);
  }
}

/* ---- reproducibility and checkpoints ---- */

/* Rosenbrock that fails (NaN) in a slab, and under the bounds used below. */
static double rosen_with_holes(const double *x, int n, void *ctx)
{
  (void)ctx;
  if (x[0] > 0.3 && x[0] < 0.35) return NAN;
  return testfn_rosenbrock(x, n);
}

/* n = 7: odd, so a Box-Muller spare is pending at generation ends and must be saved too. */
enum { NCK = 7 };

static void checkpoint_params(cmaes_params *p, double *x0, double *lo, double *hi)
{
  cmaes_params_default(p, NCK);
  for (int i = 0; i < NCK; i++) {
    x0[i] = 0.1 * i - 0.2;
    lo[i] = i == 5 ? -INFINITY : -2.0;
    hi[i] = i == 4 ? INFINITY : 2.0;
  }
  p->xstart = x0;
  p->lower = lo;
  p->upper = hi;
  p->sigma0 = 0.8;
  p->seed = 12345;
  p->uh = 1;                  /* re-evaluations, random rounding, epsilon perturbations */
  p->uh_maxevals = 3;
  p->uh_alpha_sigma = 1.0;
}

/* One generation; records mean and sigma after it. */
static void one_generation(cmaes_t *es, double *mean, double *sigma)
{
  long g = cmaes_generation(es);
  int n = cmaes_dim(es);
  double fv[256];
  while (cmaes_generation(es) == g && !cmaes_stop(es)) {
    const double *x;
    int count;
    assert_int_equal(cmaes_ask(es, &x, &count), OSP_OK);
    assert_true(count <= 256);
    for (int k = 0; k < count; k++) fv[k] = rosen_with_holes(x + (size_t)k * n, n, NULL);
    assert_int_equal(cmaes_tell(es, fv, count), OSP_OK);
  }
  cmaes_mean(es, mean);
  *sigma = cmaes_sigma(es);
}

static cmaes_t *save_and_load(const cmaes_t *es)
{
  char *buf = NULL;
  size_t len = 0;
  FILE *w = open_memstream(&buf, &len);
  assert_non_null(w);
  assert_int_equal(cmaes_save(es, w), OSP_OK);
  fclose(w);
  FILE *r = fmemopen(buf, len, "r");
  assert_non_null(r);
  cmaes_t *back = NULL;
  int st = cmaes_load(r, &back);
  if (st != OSP_OK) fail_msg("load: %s", osp_error_message());
  fclose(r);
  free(buf);
  return back;
}

enum { NGEN = 30, NSAVE = 12 };

static void test_checkpoint_bit_exact(void **unused)
{
  (void)unused;
  double x0[NCK], lo[NCK], hi[NCK], mA[NGEN][NCK], sA[NGEN], mB[NGEN][NCK], sB[NGEN];
  cmaes_params p;
  checkpoint_params(&p, x0, lo, hi);

  cmaes_t *a = NULL;
  assert_int_equal(cmaes_init(&a, &p), OSP_OK);
  for (int g = 0; g < NGEN; g++) one_generation(a, mA[g], &sA[g]);
  assert_null(cmaes_stop(a));
  assert_true(cmaes_failures(a) > 0); /* the holes were hit: resampling is covered */

  cmaes_t *b = NULL;
  assert_int_equal(cmaes_init(&b, &p), OSP_OK);
  for (int g = 0; g < NSAVE; g++) one_generation(b, mB[g], &sB[g]);
  cmaes_t *c = save_and_load(b);
  cmaes_free(&b);
  for (int g = NSAVE; g < NGEN; g++) one_generation(c, mB[g], &sB[g]);

  assert_memory_equal(mA, mB, sizeof mA);
  assert_memory_equal(sA, sB, sizeof sA);
  assert_int_equal(cmaes_fevals(a), cmaes_fevals(c));
  assert_int_equal(cmaes_generation(a), cmaes_generation(c));
  cmaes_free(&a);
  cmaes_free(&c);
}

static void test_checkpoint_between_ask_and_tell(void **unused)
{
  (void)unused;
  double x0[NCK], lo[NCK], hi[NCK], m1[NCK], m2[NCK], s1, s2;
  cmaes_params p;
  checkpoint_params(&p, x0, lo, hi);
  cmaes_t *a = NULL;
  assert_int_equal(cmaes_init(&a, &p), OSP_OK);
  for (int g = 0; g < 5; g++) one_generation(a, m1, &s1);
  const double *x;
  int count;
  assert_int_equal(cmaes_ask(a, &x, &count), OSP_OK);
  cmaes_t *b = save_and_load(a); /* points handed out, values not yet told */
  const double *xb;
  int countb;
  assert_int_equal(cmaes_ask(b, &xb, &countb), OSP_OK);
  assert_int_equal(count, countb);
  assert_memory_equal(x, xb, (size_t)count * NCK * sizeof *x);
  for (int g = 0; g < 10; g++) {
    one_generation(a, m1, &s1);
    one_generation(b, m2, &s2);
    assert_memory_equal(m1, m2, sizeof m1);
    assert_memory_equal(&s1, &s2, sizeof s1);
  }
  cmaes_free(&a);
  cmaes_free(&b);
}

static void test_determinism(void **unused)
{
  (void)unused;
  double x0[NCK], lo[NCK], hi[NCK], m1[NCK], m2[NCK], s1, s2;
  cmaes_params p;
  checkpoint_params(&p, x0, lo, hi);
  cmaes_t *a = NULL, *b = NULL, *c = NULL;
  assert_int_equal(cmaes_init(&a, &p), OSP_OK);
  assert_int_equal(cmaes_init(&b, &p), OSP_OK);
  p.seed++;
  assert_int_equal(cmaes_init(&c, &p), OSP_OK);
  int differ = 0;
  for (int g = 0; g < 20; g++) {
    one_generation(a, m1, &s1);
    one_generation(b, m2, &s2);
    assert_memory_equal(m1, m2, sizeof m1);
    assert_memory_equal(&s1, &s2, sizeof s1);
    one_generation(c, m2, &s2);
    differ += memcmp(m1, m2, sizeof m1) != 0;
  }
  assert_int_equal(differ, 20); /* another seed, another history */
  cmaes_free(&a);
  cmaes_free(&b);
  cmaes_free(&c);
}

/* ---- bounds ---- */

typedef struct bounded_ctx {
  const double *lo, *hi; //!< the box every point must lie in
  const double *centre;  //!< minimum of the shifted sphere
  long outside;          //!< points outside the box
} bounded_ctx;

static double shifted_sphere(const double *x, int n, void *vctx)
{
  bounded_ctx *c = vctx;
  double f = 0;
  for (int i = 0; i < n; i++) {
    if (x[i] < c->lo[i] || x[i] > c->hi[i]) c->outside++;
    f += (x[i] - c->centre[i]) * (x[i] - c->centre[i]);
  }
  return f;
}

static void test_bounds_respected(void **unused)
{
  (void)unused;
  /* coordinates: box with the minimum beyond the upper bound, box with the minimum beyond the
   * lower bound, lower bound only with the minimum inside, upper only with the minimum beyond
   * it, unbounded, and a box with the minimum inside. */
  double lo[6] = {-1, -1, 0, -INFINITY, -INFINITY, 0.2};
  double hi[6] = {1, 1, INFINITY, -0.5, INFINITY, 0.3};
  double centre[6] = {3, -2, 0.7, 1, 0.5, 0.25};
  double want[6] = {1, -1, 0.7, -0.5, 0.5, 0.25};
  double x0[6] = {0.9, 0, 0, -0.6, 0, 0.3}; /* one start on a bound, one inside a margin */
  bounded_ctx ctx = {lo, hi, centre, 0};
  cmaes_params p;
  cmaes_params_default(&p, 6);
  p.xstart = x0;
  p.lower = lo;
  p.upper = hi;
  p.sigma0 = 2; /* much wider than the boxes */
  cmaes_t *es = minimise(&p, shifted_sphere, &ctx);
  assert_int_equal(ctx.outside, 0);
  double m[6];
  cmaes_mean(es, m);
  for (int i = 0; i < 6; i++) {
    assert_true(m[i] >= lo[i] && m[i] <= hi[i]);
    assert_abs(m[i], want[i], 1e-5, "constrained minimum");
  }
  cmaes_free(&es);

  /* the start point is handed back unchanged by the transformation */
  cmaes_params_default(&p, 6);
  p.xstart = x0;
  p.lower = lo;
  p.upper = hi;
  assert_int_equal(cmaes_init(&es, &p), OSP_OK);
  cmaes_mean(es, m);
  for (int i = 0; i < 6; i++) assert_abs(m[i], x0[i], 1e-14, "T(m0) = xstart");
  cmaes_free(&es);
}

/* ---- failures ---- */

typedef struct flaky_ctx {
  long calls; //!< evaluations so far
  int every;  //!< every `every`-th call fails (0: never)
} flaky_ctx;

static double flaky_sphere(const double *x, int n, void *vctx)
{
  flaky_ctx *c = vctx;
  c->calls++;
  if (x[0] > 2.0) return NAN;                        /* a failing region */
  if (c->every && c->calls % c->every == 0) return INFINITY; /* and scattered failures */
  return testfn_sphere(x, n);
}

static void test_failed_candidates(void **unused)
{
  (void)unused;
  double x0[5] = {1.5, 1, 1, 1, 1};
  flaky_ctx ctx = {0, 4};
  cmaes_params p;
  cmaes_params_default(&p, 5);
  p.xstart = x0;
  p.sigma0 = 1;
  p.ftarget = 1e-10;
  cmaes_t *es = minimise(&p, flaky_sphere, &ctx);
  assert_string_equal(cmaes_stop(es), "ftarget");
  assert_true(cmaes_failures(es) >= ctx.calls / 4);
  assert_int_equal(cmaes_fevals(es), ctx.calls);
  cmaes_free(&es);
}

static void test_resampling_protocol(void **unused)
{
  (void)unused;
  double x0[3] = {1, 1, 1}, f[16], keep[3][3];
  cmaes_params p;
  cmaes_params_default(&p, 3);
  p.xstart = x0;
  p.maxresample = 2;
  cmaes_t *es = NULL;
  assert_int_equal(cmaes_init(&es, &p), OSP_OK);
  const double *x;
  int count, lam = cmaes_lambda(es);
  assert_int_equal(cmaes_ask(es, &x, &count), OSP_OK);
  assert_int_equal(count, lam);
  for (int k = 0; k < count; k++) f[k] = testfn_sphere(x + 3 * k, 3);
  f[1] = f[4] = NAN; /* two failures ... */
  memcpy(keep[0], x + 3, sizeof keep[0]);
  assert_int_equal(cmaes_tell(es, f, count), OSP_OK);
  assert_int_equal(cmaes_generation(es), 0); /* ... keep the generation open */
  assert_int_equal(cmaes_ask(es, &x, &count), OSP_OK);
  assert_int_equal(count, 2); /* only the two replacements are handed out */
  assert_memory_not_equal(keep[0], x, sizeof keep[0]); /* a fresh sample */
  f[0] = 1.0;
  f[1] = INFINITY; /* one replacement fails again */
  assert_int_equal(cmaes_tell(es, f, count), OSP_OK);
  assert_int_equal(cmaes_ask(es, &x, &count), OSP_OK);
  assert_int_equal(count, 1);
  f[0] = NAN; /* fails in the last allowed round: takes the worst rank */
  assert_int_equal(cmaes_tell(es, f, count), OSP_OK);
  assert_int_equal(cmaes_generation(es), 1);
  assert_int_equal(cmaes_fevals(es), lam + 3);
  assert_int_equal(cmaes_failures(es), 4);
  double worst;
  cmaes_generation_f(es, NULL, NULL, &worst);
  assert_true(isfinite(worst)); /* statistics over the successful candidates */
  cmaes_free(&es);
}

static double always_nan(const double *x, int n, void *ctx)
{
  (void)x;
  (void)n;
  (void)ctx;
  return NAN;
}

static double constant(const double *x, int n, void *ctx)
{
  (void)x;
  (void)n;
  (void)ctx;
  return 1.0;
}

static void test_all_failed_and_flat(void **unused)
{
  (void)unused;
  cmaes_params p;
  cmaes_params_default(&p, 3);
  cmaes_t *es = minimise(&p, always_nan, NULL);
  assert_string_equal(cmaes_stop(es), "nofeasible");
  assert_int_equal(cmaes_generation(es), p.maxfailgens);
  assert_int_equal(cmaes_fevals(es), (long)p.maxfailgens * (p.maxresample + 1) * cmaes_lambda(es));
  assert_rel(cmaes_sigma(es), p.sigma0, 0, "no update without a successful candidate");
  double b, med;
  cmaes_generation_f(es, &b, &med, NULL);
  assert_true(isnan(b) && isnan(med));
  const double *x;
  int count;
  assert_int_not_equal(cmaes_ask(es, &x, &count), OSP_OK); /* stopped */
  cmaes_free(&es);

  es = minimise(&p, constant, NULL);
  assert_string_equal(cmaes_stop(es), "flatfitness");
  assert_true(cmaes_sigma(es) > p.sigma0); /* flat fitness widens the search */
  cmaes_free(&es);

  p.maxiter = 7;
  es = minimise(&p, plain, &(testfn_fn){testfn_rastrigin});
  assert_string_equal(cmaes_stop(es), "maxiter");
  assert_int_equal(cmaes_generation(es), 7);
  cmaes_free(&es);
}

/* ---- uncertainty handling ---- */

static void test_uh_measure(void **unused)
{
  (void)unused;
  enum { L = 10 };
  double f[L], same[L], rev[L], work[4 * L];
  int iwork[6 * L], reev[3] = {0, 1, 2};
  for (int i = 0; i < L; i++) f[i] = same[i] = i;
  for (int i = 0; i < L; i++) rev[i] = f[i];
  rev[0] = 100;  /* the best becomes the worst ... */
  rev[1] = -100; /* ... the second the best ... */
  rev[2] = 50;   /* ... the third far worse */
  double s0 = cmaes_uh_measure(L, f, same, reev, 3, 0.5, work, iwork);
  double s1 = cmaes_uh_measure(L, f, rev, reev, 3, 0.5, work, iwork);
  assert_true(s0 <= -1.0); /* no rank change: at least the minimum limit below zero */
  assert_true(s1 > 0);
  /* prctile on a hand-checkable set: 0 1 2 3 */
  double d[4] = {0, 1, 2, 3};
  assert_abs(cmaes_prctile(d, 4, 50), 1.5, 1e-15, "median of 0..3");
  assert_abs(cmaes_prctile(d, 4, 0), 0, 0, "lower end");
  assert_abs(cmaes_prctile(d, 4, 100), 3, 0, "upper end");
}

static double pure_noise(const double *x, int n, void *ctx)
{
  (void)x;
  (void)n;
  return cmaes_rng_normal(ctx);
}

static void test_uh_detects_noise(void **unused)
{
  (void)unused;
  double x0[4] = {1, 1, 1, 1};
  cmaes_params p;
  cmaes_params_default(&p, 4);
  p.xstart = x0;
  p.uh = 1;
  p.maxiter = 40;
  cmaes_rng noise;
  cmaes_rng_seed(&noise, 99);
  cmaes_t *es = minimise(&p, pure_noise, &noise);
  assert_true(cmaes_noise_measure(es) > 0);
  cmaes_free(&es);

  p.uh_maxevals = 8;
  es = minimise(&p, pure_noise, &noise);
  assert_true(cmaes_evals_per_candidate(es) > 1); /* more evaluations asked for */
  cmaes_free(&es);

  p.uh_maxevals = 1;
  p.ftarget = 1e-10;
  p.maxiter = 0;
  es = minimise(&p, plain, &(testfn_fn){testfn_sphere}); /* no noise: s stays negative */
  assert_string_equal(cmaes_stop(es), "ftarget");
  assert_true(cmaes_noise_measure(es) < 0);
  cmaes_free(&es);
}

/* ---- bad input ---- */

static uint64_t fnv1a(const char *s, size_t len)
{
  uint64_t h = 0xcbf29ce484222325ULL;
  for (size_t i = 0; i < len; i++) {
    h ^= (unsigned char)s[i];
    h *= 0x100000001b3ULL;
  }
  return h;
}

static int load_from(const char *buf, size_t len)
{
  FILE *r = len ? fmemopen((void *)buf, len, "r") : fopen("/dev/null", "r");
  assert_non_null(r);
  cmaes_t *es = (cmaes_t *)1;
  int st = cmaes_load(r, &es);
  fclose(r);
  if (st == OSP_OK) cmaes_free(&es);
  else assert_null(es);
  return st;
}

/* Replace the checksum so that a hand edit passes it and meets the validation behind. */
static void reseal(char *buf, size_t len)
{
  char *end = buf + len - 21;
  char hex[20];
  snprintf(hex, sizeof hex, "%016llx", (unsigned long long)fnv1a(buf, (size_t)(end - buf)));
  memcpy(end + 4, hex, 16);
}

static void test_corrupt_checkpoint(void **unused)
{
  (void)unused;
  double x0[NCK], lo[NCK], hi[NCK], m[NCK], s;
  cmaes_params p;
  checkpoint_params(&p, x0, lo, hi);
  p.n = 3;
  cmaes_t *es = NULL;
  assert_int_equal(cmaes_init(&es, &p), OSP_OK);
  for (int g = 0; g < 3; g++) one_generation(es, m, &s);
  char *buf = NULL;
  size_t len = 0;
  FILE *w = open_memstream(&buf, &len);
  assert_int_equal(cmaes_save(es, w), OSP_OK);
  fclose(w);
  cmaes_free(&es);
  assert_int_equal(load_from(buf, len), OSP_OK);

  for (size_t cut = 0; cut < len; cut++) /* every truncation */
    assert_int_equal(load_from(buf, cut), OSP_EFORMAT);
  for (size_t pos = 0; pos < len; pos += 7) { /* flipped bytes */
    buf[pos] ^= 0x04;
    assert_int_equal(load_from(buf, len), OSP_EFORMAT);
    buf[pos] ^= 0x04;
  }
  assert_int_equal(load_from("garbage\n", 8), OSP_EFORMAT);

  /* edits with a valid checksum are caught by the validation */
  const char *edits[][2] = {{"\nn 1 3\n", "\nn 1 4\n"},           /* sizes no longer match */
                            {"\nlambda 1 7\n", "\nlambda 1 1\n"}, /* impossible population */
                            {"\nphase 1 0\n", "\nphase 1 5\n"},   /* unknown phase */
                            {"\nsigma 1 0x", "\nsigma 1 -0x"}};   /* negative step size */
  for (size_t e = 0; e < sizeof edits / sizeof edits[0]; e++) {
    char *at = strstr(buf, edits[e][0]);
    if (!at) fail_msg("record '%s' not found", edits[e][0]);
    size_t off = (size_t)(at - buf), ol = strlen(edits[e][0]), nl = strlen(edits[e][1]);
    char *ed = malloc(len + 8);
    memcpy(ed, buf, off);
    memcpy(ed + off, edits[e][1], nl);
    memcpy(ed + off + nl, buf + off + ol, len - off - ol);
    size_t elen = len - ol + nl;
    reseal(ed, elen);
    assert_int_equal(load_from(ed, elen), OSP_EFORMAT);
    free(ed);
  }
  free(buf);
}

static void test_bad_params_and_protocol(void **unused)
{
  (void)unused;
  cmaes_params p;
  cmaes_t *es = (cmaes_t *)1;
  double lo[2] = {0, 1}, hi[2] = {1, 1}, x0[2] = {2, 0};
  cmaes_params_default(&p, 0);
  assert_int_equal(cmaes_init(&es, &p), OSP_EINVAL);
  assert_null(es);
  cmaes_params_default(&p, 2);
  p.sigma0 = -1;
  p.lambda = 1;
  assert_int_equal(cmaes_init(&es, &p), OSP_EINVAL);
  assert_non_null(strstr(osp_error_message(), "sigma0"));
  assert_non_null(strstr(osp_error_message(), "lambda")); /* every problem is listed */
  cmaes_params_default(&p, 2);
  p.lower = lo;
  p.upper = hi; /* empty interval in coordinate 1 */
  assert_int_equal(cmaes_init(&es, &p), OSP_EINVAL);
  hi[1] = 2;
  p.xstart = x0; /* outside the box */
  assert_int_equal(cmaes_init(&es, &p), OSP_EINVAL);
  x0[0] = 0.5;
  x0[1] = 1.5;
  assert_int_equal(cmaes_init(&es, &p), OSP_OK);

  double f[64] = {0};
  const double *x, *x2;
  int count, count2;
  assert_int_equal(cmaes_tell(es, f, 6), OSP_EINVAL); /* nothing asked */
  assert_int_equal(cmaes_ask(es, &x, &count), OSP_OK);
  assert_int_equal(cmaes_ask(es, &x2, &count2), OSP_OK); /* same points again */
  assert_int_equal(count, count2);
  assert_ptr_equal(x, x2);
  assert_int_equal(cmaes_tell(es, f, count + 1), OSP_EINVAL);
  for (int k = 0; k < count; k++) f[k] = testfn_sphere(x + 2 * k, 2);
  assert_int_equal(cmaes_tell(es, f, count), OSP_OK);
  assert_int_equal(cmaes_generation(es), 1);
  cmaes_free(&es);
  cmaes_free(&es); /* twice is harmless */
  cmaes_free(NULL);
}

int main(void)
{
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_sphere_converges),
      cmocka_unit_test(test_ellipsoid_learns_covariance),
      cmocka_unit_test(test_converges_without_target),
      cmocka_unit_test(test_weights_and_defaults),
      cmocka_unit_test(test_checkpoint_bit_exact),
      cmocka_unit_test(test_checkpoint_between_ask_and_tell),
      cmocka_unit_test(test_determinism),
      cmocka_unit_test(test_bounds_respected),
      cmocka_unit_test(test_failed_candidates),
      cmocka_unit_test(test_resampling_protocol),
      cmocka_unit_test(test_all_failed_and_flat),
      cmocka_unit_test(test_uh_measure),
      cmocka_unit_test(test_uh_detects_noise),
      cmocka_unit_test(test_corrupt_checkpoint),
      cmocka_unit_test(test_bad_params_and_protocol),
  };
  return osp_run_tests(tests);
}
