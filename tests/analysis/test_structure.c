/** \file test_structure.c  g(r) and S(q) against closed forms: ideal gases (g = 1, S = 1),
 *  lattices (neighbour shells with their coordination numbers, Bragg peaks at the reciprocal
 *  lattice, the Debye-Waller diffuse background 1 - exp(-q^2 sigma^2)), a Gaussian g(r) whose
 *  transform is analytic, and the two S(q) estimates on one random hard-sphere bed. */
#include "testutil.h"

#include "ospack/alloc.h"
#include "ospack/error.h"
#include "ospack/structure.h"

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#define PI 3.14159265358979323846

typedef struct pts {
  size_t n;
  double *x, *y, *z;
} pts;

static pts pts_alloc(size_t n)
{
  pts p = {n, osp_alloc(n, sizeof(double)), osp_alloc(n, sizeof(double)),
           osp_alloc(n, sizeof(double))};
  assert_non_null(p.x);
  assert_non_null(p.y);
  assert_non_null(p.z);
  return p;
}

static void pts_free(pts *p)
{
  osp_free(&p->x);
  osp_free(&p->y);
  osp_free(&p->z);
}

/* ---------------------------------------------------------------- g(r) */

/* Ideal gas in a slab 0 <= z <= H with density proportional to 1 + slope z / H: g = 1 at every
 * r, even where the shells of the slab centres reach past the floor or the surface. */
static void ideal_gas_gofr(double slope)
{
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(rng, 4242);
  const size_t n = 20000;
  const double L = 24, H = 20;
  pts p = pts_alloc(n);
  for (size_t i = 0; i < n; i++) {
    p.x[i] = gsl_rng_uniform(rng) * L;
    p.y[i] = gsl_rng_uniform(rng) * L;
    double u = gsl_rng_uniform(rng); /* inverse CDF of (1 + s t), t in [0, 1] */
    double t = slope == 0 ? u : (-1 + sqrt(1 + slope * (2 + slope) * u)) / slope;
    p.z[i] = t * H;
  }
  osp_gofr_opts o = {.rmax = 8, .nbins = 40, .zlo = 4, .zhi = 16};
  osp_gofr g;
  assert_int_equal(osp_gofr_compute(n, p.x, p.y, p.z, L, L, &o, &g), OSP_OK);
  assert_int_equal(g.nbins, 40);
  assert_abs(g.dr, 0.2, 1e-15, "bin width");
  double sum = 0, wsum = 0;
  for (int k = 0; k < g.nbins; k++) {
    double pairs = g.ideal[k] * (double)g.ncentres;
    double sigma = sqrt(2 / pairs); /* pairs of two centres are counted twice */
    if (fabs(g.g[k] - 1) > 5 * sigma)
      fail_msg("slope %g: g(%g) = %g, want 1 +- %g", slope, g.r[k], g.g[k], 5 * sigma);
    sum += g.g[k] * pairs;
    wsum += pairs;
  }
  assert_abs(sum / wsum, 1, 0.005, "pair-weighted mean of g over all r");
  /* far shells (r = 7.9 about centres at z = 4 .. 16) reach past the floor or the surface for
   * two thirds of the centres: their ideal count is ~8% below the bulk 4 pi r^2 n dr (a textbook
   * normalisation would report g ~ 0.92 there), and g is still 1 */
  double bulk = 4 * PI * g.r[39] * g.r[39] * g.dr * g.n_bulk;
  if (slope == 0) assert_true(g.ideal[39] < 0.95 * bulk && g.ideal[39] > 0.88 * bulk);
  osp_gofr_free(&g);
  pts_free(&p);
  gsl_rng_free(rng);
}

static void test_gofr_ideal_uniform(void **state)
{
  (void)state;
  ideal_gas_gofr(0);
}

static void test_gofr_ideal_graded(void **state)
{
  (void)state;
  ideal_gas_gofr(1.5);
}

/* fcc lattice of cube edge b in a slab: shells at b sqrt(m/2) with 12, 6, 24, 12, 24, 8 neighbours.
 */
static void test_gofr_fcc(void **state)
{
  (void)state;
  const int nc = 8;
  const double b = 2, L = nc * b;
  pts p = pts_alloc((size_t)4 * nc * nc * nc);
  const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  size_t n = 0;
  for (int i = 0; i < nc; i++)
    for (int j = 0; j < nc; j++)
      for (int k = 0; k < nc; k++)
        for (int s = 0; s < 4; s++) {
          p.x[n] = (i + basis[s][0]) * b + 0.123; /* arbitrary offset: x, y wrap */
          p.y[n] = (j + basis[s][1]) * b - 0.456;
          p.z[n] = (k + basis[s][2]) * b + 0.25;
          n++;
        }
  /* layers at z = 0.25 + m; the slab [5.6, 10.6] holds the layers 6.25 .. 10.25, whose shells to
   * rmax = 3.57 stay inside the crystal (0.25 .. 15.25) */
  osp_gofr_opts o = {.rmax = 3.57, .nbins = 70, .zlo = 5.6, .zhi = 10.6};
  osp_gofr g;
  assert_int_equal(osp_gofr_compute(n, p.x, p.y, p.z, L, L, &o, &g), OSP_OK);
  assert_int_equal(g.ncentres, (size_t)5 * 2 * nc * nc);
  const double shell[6] = {1, 2, 3, 4, 5, 6}; /* (r / (b / sqrt 2))^2 */
  const double coord[6] = {12, 6, 24, 12, 24, 8};
  double total = 0;
  for (int k = 0; k < g.nbins; k++)
    total += g.count[k];
  assert_abs(total, 86, 1e-12, "all neighbours within rmax: 12+6+24+12+24+8");
  int shell_bin[6];
  for (int s = 0; s < 6; s++) {
    double r = b / sqrt(2) * sqrt(shell[s]);
    shell_bin[s] = (int)(r / g.dr);
    assert_abs(g.count[shell_bin[s]], coord[s], 1e-12, "coordination number of the shell");
    assert_true(g.g[shell_bin[s]] > 1.5); /* a spike */
  }
  for (int k = 0; k < g.nbins; k++) {
    int on = 0;
    for (int s = 0; s < 6; s++)
      on |= k == shell_bin[s];
    if (!on) assert_abs(g.g[k], 0, 0, "g = 0 between the neighbour shells");
  }
  /* the same count with one thread: identical arrays (integer histograms) */
#ifdef _OPENMP
  int nt = omp_get_max_threads();
  omp_set_num_threads(1);
  osp_gofr g1;
  assert_int_equal(osp_gofr_compute(n, p.x, p.y, p.z, L, L, &o, &g1), OSP_OK);
  omp_set_num_threads(nt);
  assert_memory_equal(g1.g, g.g, sizeof(double) * (size_t)g.nbins);
  assert_memory_equal(g1.ideal, g.ideal, sizeof(double) * (size_t)g.nbins);
  osp_gofr_free(&g1);
#else
  osp_skip_part("built without OpenMP: g(r) on one thread against several not checked");
#endif
  osp_gofr_free(&g);
  pts_free(&p);
}

static void test_gofr_bad(void **state)
{
  (void)state;
  double x[3] = {0, 1, 2}, y[3] = {0, 0, 0}, z[3] = {1, 1, 1};
  osp_gofr g;
  osp_gofr_opts o = {.rmax = 6, .nbins = 10, .zlo = 0, .zhi = 2};
  assert_int_equal(osp_gofr_compute(3, x, y, z, 10, 10, &o, &g), OSP_ERANGE); /* rmax > L/2 */
  assert_non_null(strstr(osp_error_message(), "half"));
  o.rmax = 4;
  assert_int_equal(osp_gofr_compute(1, x, y, z, 10, 10, &o, &g), OSP_EINVAL);
  o.nbins = 0;
  assert_int_equal(osp_gofr_compute(3, x, y, z, 10, 10, &o, &g), OSP_EINVAL);
  o.nbins = 10;
  o.zlo = 3;
  assert_int_equal(osp_gofr_compute(3, x, y, z, 10, 10, &o, &g), OSP_EINVAL); /* empty slab */
  o.zhi = 5;
  assert_int_equal(osp_gofr_compute(3, x, y, z, 10, 10, &o, &g), OSP_EINVAL); /* no centre */
  assert_non_null(strstr(osp_error_message(), "no point"));
  o.zlo = 0;
  z[1] = NAN;
  assert_int_equal(osp_gofr_compute(3, x, y, z, 10, 10, &o, &g), OSP_EINVAL);
  assert_null(g.g);
}

static void test_surface(void **state)
{
  (void)state;
  /* 2 x 2 columns of width 5: tops 3, 4, 10, 6 -> median of 4 values = (4 + 6) / 2 */
  const double x[6] = {1, 1, 6, 6, 1, 6}, y[6] = {1, 1, 1, 1, 6, 6}, t[6] = {2, 3, 4, 1, 10, 6};
  double zs;
  assert_int_equal(osp_gofr_surface(6, x, y, t, 0, 0, 10, 10, 5, &zs), OSP_OK);
  assert_abs(zs, 5, 0, "median of the column maxima");
  /* an empty column is ignored: 3 columns with maxima 3, 4, 10 */
  assert_int_equal(osp_gofr_surface(5, x, y, t, 0, 0, 10, 10, 5, &zs), OSP_OK);
  assert_abs(zs, 4, 0, "median over the occupied columns");
  /* periodic wrap: x = 11 is column 0 */
  const double xw[1] = {11}, yw[1] = {-4}, tw[1] = {7};
  assert_int_equal(osp_gofr_surface(1, xw, yw, tw, 0, 0, 10, 10, 5, &zs), OSP_OK);
  assert_abs(zs, 7, 0, "single column");
  assert_int_not_equal(osp_gofr_surface(1, xw, yw, tw, 0, 0, 10, 10, 0, &zs), OSP_OK);
}

/* ---------------------------------------------------------------- S(q) */

static void test_sq_ideal(void **state)
{
  (void)state;
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(rng, 99);
  const size_t n = 20000;
  const double L = 20;
  const int ng = 32, samples = 4;
  osp_sq_plan *plan = NULL;
  assert_int_equal(osp_sq_plan_create(&plan, ng, L, OSP_SQ_MEASURE), OSP_OK);
  assert_int_equal(osp_sq_plan_grid(plan), ng);
  pts p = pts_alloc(n);
  const double origin[3] = {0, 0, 0}, period[3] = {L, L, L};
  for (int s = 0; s < samples; s++) { /* plan once, execute many */
    for (size_t i = 0; i < n; i++) {
      p.x[i] = gsl_rng_uniform(rng) * L;
      p.y[i] = gsl_rng_uniform(rng) * L;
      p.z[i] = gsl_rng_uniform(rng) * L;
    }
    size_t used;
    assert_int_equal(osp_sq_add(plan, n, p.x, p.y, p.z, origin, period, &used), OSP_OK);
    assert_int_equal(used, n);
  }
  osp_sq sq;
  assert_int_equal(osp_sq_result(plan, &sq), OSP_OK);
  assert_int_equal(sq.nshell, ng / 2);
  assert_int_equal(sq.nsamples, samples);
  assert_abs(sq.q_nyquist, PI * ng / L, 1e-12, "Nyquist wavenumber");
  double mean = 0;
  long modes = 0;
  for (int k = 0; k < sq.nshell; k++) {
    assert_abs(sq.q[k], 2 * PI / L * (k + 1), 2 * PI / L * 0.5, "shell centre");
    double sigma = 1 / sqrt((double)sq.modes[k] * samples);
    if (fabs(sq.s[k] - 1) > 5 * sigma)
      fail_msg("S(%g) = %g, want 1 +- %g", sq.q[k], sq.s[k], 5 * sigma);
    assert_rel(sq.err[k], sigma, 0.5, "reported error ~ 1/sqrt(modes)");
    mean += sq.s[k] * sq.modes[k];
    modes += sq.modes[k];
  }
  assert_abs(mean / modes, 1, 4.0 / sqrt((double)modes * samples), "mode-weighted mean S");
  /* the alias correction matters near Nyquist: the raw CIC estimate there is ~2 */
  assert_abs(sq.s[sq.nshell - 1], 1, 0.1,
             "S = 1 at the Nyquist shell (window and aliases removed)");
  osp_sq_free(&sq);
  osp_sq_plan_destroy(&plan);
  assert_null(plan);
  pts_free(&p);
  gsl_rng_free(rng);
}

/* Simple cubic lattice, spacing b, Gaussian displacements sigma: S = 1 - exp(-q^2 sigma^2) away
 * from the Bragg peaks, S ~ N exp(-q^2 sigma^2) on them. */
static void lattice(pts *p, int m, double b, double sigma, gsl_rng *rng)
{
  size_t n = 0;
  for (int i = 0; i < m; i++)
    for (int j = 0; j < m; j++)
      for (int k = 0; k < m; k++) {
        p->x[n] = (i + 0.31) * b + (sigma > 0 ? gsl_ran_gaussian(rng, sigma) : 0);
        p->y[n] = (j + 0.62) * b + (sigma > 0 ? gsl_ran_gaussian(rng, sigma) : 0);
        p->z[n] = (k + 0.17) * b + (sigma > 0 ? gsl_ran_gaussian(rng, sigma) : 0);
        n++;
      }
}

static void test_sq_debye_waller(void **state)
{
  (void)state;
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(rng, 7);
  const int m = 16, ng = 32, samples = 8;
  const double b = 1, L = m * b, sigma = 0.15;
  pts p = pts_alloc((size_t)m * m * m);
  osp_sq_plan *plan = NULL;
  assert_int_equal(osp_sq_plan_create(&plan, ng, L, OSP_SQ_ESTIMATE), OSP_OK);
  const double origin[3] = {0, 0, 0}, period[3] = {L, L, L};
  for (int s = 0; s < samples; s++) {
    lattice(&p, m, b, sigma, rng);
    assert_int_equal(osp_sq_add(plan, p.n, p.x, p.y, p.z, origin, period, NULL), OSP_OK);
  }
  osp_sq sq;
  assert_int_equal(osp_sq_result(plan, &sq), OSP_OK);
  /* the first Bragg shell is k = m = 16 = Nyquist; below half of it the diffuse part is clean */
  for (int k = 0; k < 8; k++) {
    double want = 1 - exp(-sq.q[k] * sq.q[k] * sigma * sigma);
    double tol = 5 * want / sqrt((double)sq.modes[k] * samples) + 0.01 * want + 1e-4;
    if (fabs(sq.s[k] - want) > tol)
      fail_msg("S(%g) = %g, want %g +- %g", sq.q[k], sq.s[k], want, tol);
  }
  osp_sq_free(&sq);
  osp_sq_plan_destroy(&plan);
  pts_free(&p);
  gsl_rng_free(rng);
}

static void test_sq_bragg(void **state)
{
  (void)state;
  const int m = 8, ng = 32;
  const double b = 2, L = m * b;
  pts p = pts_alloc((size_t)m * m * m);
  lattice(&p, m, b, 0, NULL);
  osp_sq_plan *plan = NULL;
  assert_int_equal(osp_sq_plan_create(&plan, ng, L, OSP_SQ_ESTIMATE), OSP_OK);
  const double origin[3] = {0, 0, 0}, period[3] = {L, L, L};
  assert_int_equal(osp_sq_add(plan, p.n, p.x, p.y, p.z, origin, period, NULL), OSP_OK);
  osp_sq sq;
  assert_int_equal(osp_sq_result(plan, &sq), OSP_OK);
  /* reciprocal lattice 2 pi / b (h, k, l): shells k = m |hkl| = 8, 11.3, 13.9, 16 -> 8, 11, 14, 16
   */
  int bragg[17] = {0};
  for (int h = 0; h <= 2; h++)
    for (int k = 0; k <= 2; k++)
      for (int l = 0; l <= 2; l++) {
        double kk = m * sqrt((double)(h * h + k * k + l * l));
        int sh = (int)floor(kk + 0.5);
        if (sh >= 1 && sh <= 16) bragg[sh] = 1;
      }
  assert_true(bragg[8] && bragg[11] && bragg[14] && bragg[16]);
  /* A Bragg shell averages a few modes with S ~ N = 512 over hundreds of modes with S = 0.  Off
   * the peaks a perfect lattice has S = 0 exactly; the alias correction, which assumes S = 1
   * beyond Nyquist, biases that by -(C1 - W^2)/W^2: < 0.03 up to 0.6 of Nyquist. */
  for (int sh = 1; sh <= 14; sh++) {
    double s = sq.s[sh - 1];
    if (bragg[sh]) {
      if (!(s > 0.5)) fail_msg("Bragg shell %d: S = %g, want a peak", sh, s);
    } else if (sh <= 10 && !(fabs(s) < 0.03)) {
      fail_msg("shell %d (no reciprocal lattice vector): S = %g, want ~0", sh, s);
    }
  }
  osp_sq_free(&sq);
  osp_sq_plan_destroy(&plan);
  pts_free(&p);
}

static void test_sq_bad(void **state)
{
  (void)state;
  osp_sq_plan *plan = NULL;
  assert_int_equal(osp_sq_plan_create(&plan, 33, 10, OSP_SQ_ESTIMATE), OSP_EINVAL);
  assert_int_equal(osp_sq_plan_create(&plan, 2, 10, OSP_SQ_ESTIMATE), OSP_EINVAL);
  assert_int_equal(osp_sq_plan_create(&plan, 16, -1, OSP_SQ_ESTIMATE), OSP_EINVAL);
  assert_null(plan);
  assert_int_equal(osp_sq_plan_create(&plan, 16, 10, OSP_SQ_ESTIMATE), OSP_OK);
  osp_sq sq;
  assert_int_equal(osp_sq_result(plan, &sq), OSP_EINVAL); /* nothing added yet */
  double x[2] = {1, 11}, y[2] = {1, 1}, z[2] = {1, 1};
  const double origin[3] = {0, 0, 0}, none[3] = {0, 0, 0};
  size_t used;
  assert_int_equal(osp_sq_add(plan, 2, x, y, z, origin, none, &used),
                   OSP_EINVAL); /* 1 point inside */
  assert_int_equal(used, 1);
  osp_sq_plan_destroy(&plan);
  osp_sq_plan_destroy(&plan); /* NULL is fine */
}

/* g(r) = 1 + A exp(-r^2 / 2 s^2)  ->  S(q) = 1 + n A (2 pi s^2)^(3/2) exp(-q^2 s^2 / 2). */
static void test_sq_from_gofr_gaussian(void **state)
{
  (void)state;
  const int nb = 4000;
  const double rmax = 10, A = 0.5, s = 0.7, n = 0.1;
  osp_gofr g = {.nbins = nb, .rmax = rmax, .dr = rmax / nb};
  g.r = osp_alloc(nb, sizeof(double));
  g.g = osp_alloc(nb, sizeof(double));
  for (int k = 0; k < nb; k++) {
    g.r[k] = (k + 0.5) * g.dr;
    g.g[k] = 1 + A * exp(-g.r[k] * g.r[k] / (2 * s * s));
  }
  double q[6] = {0, 0.5, 1, 2, 4, 7}, sq[6];
  assert_int_equal(osp_sq_from_gofr(&g, n, 0, 6, q, sq), OSP_OK);
  for (int j = 0; j < 6; j++) {
    double want = 1 + n * A * pow(2 * PI * s * s, 1.5) * exp(-q[j] * q[j] * s * s / 2);
    assert_abs(sq[j], want, 1e-6, "transform of a Gaussian g(r)");
  }
  /* the Lorch window barely touches a g(r) that has decayed long before rmax */
  assert_int_equal(osp_sq_from_gofr(&g, n, 1, 6, q, sq), OSP_OK);
  for (int j = 0; j < 6; j++) {
    double want = 1 + n * A * pow(2 * PI * s * s, 1.5) * exp(-q[j] * q[j] * s * s / 2);
    assert_abs(sq[j], want, 0.01, "windowed transform of a Gaussian g(r)");
  }
  assert_int_equal(osp_sq_from_gofr(&g, -1, 0, 6, q, sq), OSP_EINVAL);
  osp_gofr_free(&g);
}

/* Random sequential addition of hard spheres (radius 1) above a floor, periodic in x and y: a
 * disordered bed with real structure, seen by both S(q) estimates. */
static size_t rsa_bed(pts *p, double L, double H, size_t want, gsl_rng *rng)
{
  const double d = 2;
  const int nc = (int)(L / d), nz = (int)(H / d);
  const double cw = L / nc, cz = H / nz;
  int *head = malloc(sizeof(int) * (size_t)nc * nc * nz), *next = malloc(sizeof(int) * want);
  for (int c = 0; c < nc * nc * nz; c++)
    head[c] = -1;
  size_t n = 0;
  for (long tries = 0; n < want && tries < 200 * (long)want; tries++) {
    double x = gsl_rng_uniform(rng) * L, y = gsl_rng_uniform(rng) * L,
           z = 1 + gsl_rng_uniform(rng) * (H - 2);
    int ix = (int)(x / cw), iy = (int)(y / cw), iz = (int)(z / cz), ok = 1;
    for (int a = -1; a <= 1 && ok; a++)
      for (int b = -1; b <= 1 && ok; b++)
        for (int c = -1; c <= 1 && ok; c++) {
          int jz = iz + c;
          if (jz < 0 || jz >= nz) continue;
          int cell = (((ix + a + nc) % nc) * nc + (iy + b + nc) % nc) * nz + jz;
          for (int j = head[cell]; j >= 0 && ok; j = next[j]) {
            double dx = p->x[j] - x, dy = p->y[j] - y, dz = p->z[j] - z;
            dx -= L * rint(dx / L);
            dy -= L * rint(dy / L);
            ok = dx * dx + dy * dy + dz * dz >= d * d;
          }
        }
    if (!ok) continue;
    p->x[n] = x;
    p->y[n] = y;
    p->z[n] = z;
    int cell = (ix * nc + iy) * nz + iz;
    next[n] = head[cell];
    head[cell] = (int)n;
    n++;
  }
  free(head);
  free(next);
  return n;
}

static void test_sq_two_ways_agree(void **state)
{
  (void)state;
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(rng, 2024);
  const double L = 36, H = 60, phi = 0.30;
  const size_t want = (size_t)(phi * L * L * H / (4.0 / 3.0 * PI));
  pts p = pts_alloc(want);
  p.n = rsa_bed(&p, L, H, want, rng);
  assert_int_equal(p.n, want);
  /* bulk slab away from the floor and the lid */
  osp_gofr_opts o = {.rmax = 14, .nbins = 280, .zlo = 8, .zhi = H - 8};
  osp_gofr g;
  assert_int_equal(osp_gofr_compute(p.n, p.x, p.y, p.z, L, L, &o, &g), OSP_OK);
  /* hard core: nothing closer than one diameter; contact peak; g -> 1 at large r */
  for (int k = 0; k < g.nbins && g.r[k] < 1.95; k++)
    assert_abs(g.count[k], 0, 0, "no overlap");
  int kc = (int)(2.0 / g.dr) + 1;
  assert_true(g.g[kc] > 1.3);
  double tail = 0;
  for (int k = g.nbins - 40; k < g.nbins; k++)
    tail += g.g[k] / 40;
  assert_abs(tail, 1, 0.01, "g -> 1 far away");

  osp_sq_layout lay;
  assert_int_equal(osp_sq_bed_layout(L, L, o.zlo, o.zhi, &lay), OSP_OK);
  assert_abs(lay.edge, L, 1e-12, "cube edge = min(lx, ly, slab)");
  assert_true(lay.count[0] == 1 && lay.count[1] == 1 && lay.count[2] == 1);
  osp_sq_plan *plan = NULL;
  assert_int_equal(osp_sq_plan_create(&plan, 64, lay.edge, OSP_SQ_ESTIMATE), OSP_OK);
  int ncubes = 0;
  assert_int_equal(osp_sq_add_bed(plan, &lay, p.n, p.x, p.y, p.z, &ncubes), OSP_OK);
  assert_int_equal(ncubes, 1);
  osp_sq sq;
  assert_int_equal(osp_sq_result(plan, &sq), OSP_OK);
  osp_sq_agreement ag;
  double *sg = osp_alloc((size_t)sq.nshell, sizeof(double));
  const double qlo = 2 * 2 * PI / o.rmax;
  assert_int_equal(osp_sq_compare(&sq, &g, g.n_bulk, 1, qlo, sq.q_nyquist, sg, &ag), OSP_OK);
  /* the first peak of hard spheres at phi = 0.3 sits near q d = 6.3 (q a = 3.2) */
  if (getenv("OSP_TEST_VERBOSE")) {
    for (int k = 0; k < sq.nshell; k++)
      fprintf(stderr, "%g %g %g %g\n", sq.q[k], sq.s[k], sq.err[k], sg[k]);
    fprintf(stderr, "peak fft %g %g g %g %g rms %g max %g n %d\n", ag.q_peak_fft, ag.s_peak_fft,
            ag.q_peak_g, ag.s_peak_g, ag.rms, ag.max_abs, ag.nshells);
  }
  assert_abs(ag.q_peak_fft, 3.2, 0.4, "first peak position from the FFT");
  assert_abs(ag.q_peak_g, ag.q_peak_fft, 0.15, "first peak positions agree");
  assert_abs(ag.s_peak_g, ag.s_peak_fft, 0.08, "first peak heights agree");
  assert_true(ag.rms < 0.045); /* the FFT shells themselves carry errors of 0.01 - 0.03 */
  assert_true(ag.nshells > 20);
  osp_free(&sg);
  osp_sq_free(&sq);
  osp_sq_plan_destroy(&plan);
  osp_gofr_free(&g);
  pts_free(&p);
  gsl_rng_free(rng);
}

int main(void)
{
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_gofr_ideal_uniform),
      cmocka_unit_test(test_gofr_ideal_graded),
      cmocka_unit_test(test_gofr_fcc),
      cmocka_unit_test(test_gofr_bad),
      cmocka_unit_test(test_surface),
      cmocka_unit_test(test_sq_ideal),
      cmocka_unit_test(test_sq_debye_waller),
      cmocka_unit_test(test_sq_bragg),
      cmocka_unit_test(test_sq_bad),
      cmocka_unit_test(test_sq_from_gofr_gaussian),
      cmocka_unit_test(test_sq_two_ways_agree),
  };
  return osp_run_tests(tests);
}
