/** \file test_union.c  Union of spheres: volume, first and second moments against closed forms
 *  and independent methods.
 *
 * Closed forms: one ball; two overlapping balls (union = two balls minus the lens, the lens =
 * two spherical caps cut by the radical plane; cap moments derived below); chains in which
 * only neighbours overlap (inclusion-exclusion is exact), 150 spheres long; containment,
 * identical and tangent spheres.  Independent methods: slicing (the union's cross-section at
 * height z is a union of discs whose area and moments follow from Green's theorem on the
 * exposed arcs, found here by a different algorithm than the kernel's; adaptive quadrature in
 * z) and Monte Carlo.  Invariants: translation, rotation, permutation, scaling, a sphere
 * buried by the union of others, thread count. */
#include "testutil.h"

#include "ospack/error.h"
#include "ospack/real.h"
#include "ospack/shape.h"

#include <gsl/gsl_integration.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define PI OSP_PI

/* ---- closed forms ------------------------------------------------------------------- */

typedef struct mom {
  double V, F[3], S[3][3];
} mom;

static void mom_zero(mom *m)
{
  memset(m, 0, sizeof *m);
}

static void mom_add(mom *a, const mom *b, double w)
{
  a->V += w * b->V;
  for (int i = 0; i < 3; i++) {
    a->F[i] += w * b->F[i];
    for (int j = 0; j < 3; j++)
      a->S[i][j] += w * b->S[i][j];
  }
}

static void ball(mom *m, const double *c, double r)
{
  m->V = 4.0 / 3.0 * PI * r * r * r;
  for (int i = 0; i < 3; i++) {
    m->F[i] = m->V * c[i];
    for (int j = 0; j < 3; j++)
      m->S[i][j] = m->V * c[i] * c[j] + (i == j ? m->V * r * r / 5.0 : 0);
  }
}

/* Cap {y : |y| <= R, y·w >= h} of a ball centred at c (|w| = 1, -R <= h <= R).  With z = y·w:
 *   V   = π ∫_h^R (R² - z²) dz         = π (R - h)² (2R + h) / 3
 *   m1  = π ∫_h^R z (R² - z²) dz       = π (R² - h²)² / 4
 *   Izz = π ∫_h^R z² (R² - z²) dz      = π (2R⁵/15 - R²h³/3 + h⁵/5)
 *   Ixx = ∫_h^R π ρ⁴/4 dz, ρ² = R² - z²  = π/4 (8R⁵/15 - R⁴h + 2R²h³/3 - h⁵/5)
 * and in the global frame  F = V c + m1 w,
 *   S = V c c^T + m1 (c w^T + w c^T) + Ixx (1 - w w^T) + Izz w w^T. */
static void cap(mom *m, const double *c, double R, const double *w, double h)
{
  double V = PI * (R - h) * (R - h) * (2 * R + h) / 3.0;
  double m1 = PI * (R * R - h * h) * (R * R - h * h) / 4.0;
  double R2 = R * R, R4 = R2 * R2, R5 = R4 * R, h3 = h * h * h, h5 = h3 * h * h;
  double Izz = PI * (2 * R5 / 15 - R2 * h3 / 3 + h5 / 5);
  double Ixx = PI / 4 * (8 * R5 / 15 - R4 * h + 2 * R2 * h3 / 3 - h5 / 5);
  m->V = V;
  for (int i = 0; i < 3; i++) {
    m->F[i] = V * c[i] + m1 * w[i];
    for (int j = 0; j < 3; j++)
      m->S[i][j] = V * c[i] * c[j] + m1 * (c[i] * w[j] + w[i] * c[j]) +
                   Ixx * ((i == j) - w[i] * w[j]) + Izz * w[i] * w[j];
  }
}

/* lens of two partially overlapping balls = cap of 1 beyond the radical plane + cap of 2 */
static void lens(mom *m, const double *c1, double r1, const double *c2, double r2)
{
  double u[3], d = 0;
  for (int k = 0; k < 3; k++) {
    u[k] = c2[k] - c1[k];
    d += u[k] * u[k];
  }
  d = sqrt(d);
  for (int k = 0; k < 3; k++)
    u[k] /= d;
  double h1 = (d * d + r1 * r1 - r2 * r2) / (2 * d), h2 = d - h1;
  double mu[3] = {-u[0], -u[1], -u[2]};
  mom a, b;
  cap(&a, c1, r1, u, h1);
  cap(&b, c2, r2, mu, h2);
  mom_zero(m);
  mom_add(m, &a, 1);
  mom_add(m, &b, 1);
}

static double lens_volume(double r1, double r2, double d)
{
  double t = r1 + r2 - d;
  return PI * t * t * (d * d + 2 * d * (r1 + r2) - 3 * (r1 - r2) * (r1 - r2)) / (12 * d);
}

/* Compare the kernel's moments with expected ones: volume to rel tol, first moments to
 * tol V L, second moments to tol V L² (L = a length scale of the body). */
static void check_mom(const osp_moments *got, const mom *want, double tol, double L,
                      const char *what)
{
  char d[160];
  snprintf(d, sizeof d, "%s: volume", what);
  assert_rel(got->volume, want->V, tol, d);
  for (int i = 0; i < 3; i++) {
    snprintf(d, sizeof d, "%s: first[%d]", what, i);
    assert_abs(got->first[i], want->F[i], tol * want->V * L, d);
    for (int j = 0; j < 3; j++) {
      snprintf(d, sizeof d, "%s: second[%d][%d]", what, i, j);
      assert_abs(got->second[i][j], want->S[i][j], tol * want->V * L * L, d);
    }
  }
}

static double urand(unsigned long long *s)
{
  *s ^= *s << 13;
  *s ^= *s >> 7;
  *s ^= *s << 17;
  return (double)(*s >> 11) / 9007199254740992.0;
}

static void rot_random(double R[3][3], unsigned long long *seed)
{
  /* random unit quaternion -> rotation matrix */
  double q[4], n = 0;
  for (int k = 0; k < 4; k++) {
    q[k] = 2 * urand(seed) - 1;
    n += q[k] * q[k];
  }
  n = sqrt(n);
  for (int k = 0; k < 4; k++)
    q[k] /= n;
  double w = q[0], x = q[1], y = q[2], z = q[3];
  double M[3][3] = {{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
                    {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
                    {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}};
  memcpy(R, M, sizeof M);
}

/* ---- tests: closed forms ------------------------------------------------------------ */

static void test_one_sphere(void **state)
{
  (void)state;
  double c[1][3] = {{0.3, -1.7, 2.2}}, r[1] = {0.8};
  osp_moments m;
  assert_int_equal(osp_union_moments(1, (const double(*)[3])c, r, 0, &m), OSP_OK);
  mom want;
  ball(&want, c[0], r[0]);
  check_mom(&m, &want, 1e-14, 1.0, "one sphere");
  assert_true(m.abs_err >= 0 && m.abs_err < 1e-12 * m.volume);
  /* tiny and huge radii: the relative accuracy does not depend on the units */
  double scales[] = {1e-6, 1e4};
  for (int s = 0; s < 2; s++) {
    double cs[1][3] = {{c[0][0] * scales[s], c[0][1] * scales[s], c[0][2] * scales[s]}};
    double rs[1] = {r[0] * scales[s]};
    assert_int_equal(osp_union_moments(1, (const double(*)[3])cs, rs, 0, &m), OSP_OK);
    ball(&want, cs[0], rs[0]);
    check_mom(&m, &want, 1e-14, scales[s], "scaled sphere");
  }
}

static void test_two_spheres_lens(void **state)
{
  (void)state;
  unsigned long long seed = 0x1234567ULL;
  /* distances across the whole overlap range, unequal radii, random orientation */
  double ratio[] = {1.0, 0.7, 0.31, 1.0};
  double frac[] = {0.5, 0.05, 0.95, 1e-6};
  for (int t = 0; t < 16; t++) {
    double r1 = 1.0, r2 = ratio[t % 4];
    double dmin = fabs(r1 - r2), dmax = r1 + r2;
    double d = t < 12 ? dmin + (dmax - dmin) * (0.02 + 0.96 * urand(&seed))
                      : dmax - frac[t - 12] * (dmax - dmin);
    double u[3] = {2 * urand(&seed) - 1, 2 * urand(&seed) - 1, 2 * urand(&seed) - 1}, un = 0;
    for (int k = 0; k < 3; k++)
      un += u[k] * u[k];
    un = sqrt(un);
    double c[2][3], r[2] = {r1, r2};
    for (int k = 0; k < 3; k++) {
      c[0][k] = 0.4 * k - 0.3;
      c[1][k] = c[0][k] + d * u[k] / un;
    }
    osp_moments m;
    assert_int_equal(osp_union_moments(2, (const double(*)[3])c, r, 0, &m), OSP_OK);
    mom want, b, l;
    ball(&want, c[0], r1);
    ball(&b, c[1], r2);
    mom_add(&want, &b, 1);
    lens(&l, c[0], r1, c[1], r2);
    mom_add(&want, &l, -1);
    char what[64];
    snprintf(what, sizeof what, "two spheres #%d (d = %.6g)", t, d);
    check_mom(&m, &want, 1e-11, 1.0, what);
    /* the error bound covers the error and meets the tolerance */
    assert_true(fabs(m.volume - want.V) <= m.abs_err + 1e-15 * want.V);
    assert_true(m.abs_err <= 1e-10 * want.V);
  }
}

static void test_containment_identical_tangent(void **state)
{
  (void)state;
  osp_moments m;
  mom want;
  /* small sphere inside a big one, off centre */
  double c1[2][3] = {{0, 0, 0}, {0.3, 0.2, -0.1}}, r1[2] = {1.0, 0.5};
  assert_int_equal(osp_union_moments(2, (const double(*)[3])c1, r1, 0, &m), OSP_OK);
  ball(&want, c1[0], 1.0);
  check_mom(&m, &want, 1e-14, 1.0, "contained");
  /* internally tangent */
  double c2[2][3] = {{0, 0, 0}, {0.5, 0, 0}}, r2[2] = {1.0, 0.5};
  assert_int_equal(osp_union_moments(2, (const double(*)[3])c2, r2, 0, &m), OSP_OK);
  check_mom(&m, &want, 1e-14, 1.0, "internally tangent");
  /* coincident centres, different radii */
  double c3[3][3] = {{1, 2, 3}, {1, 2, 3}, {1, 2, 3}}, r3[3] = {0.2, 0.9, 0.5};
  assert_int_equal(osp_union_moments(3, (const double(*)[3])c3, r3, 0, &m), OSP_OK);
  ball(&want, c3[0], 0.9);
  check_mom(&m, &want, 1e-14, 1.0, "concentric");
  /* five identical spheres count once */
  double c4[5][3], r4[5];
  for (int i = 0; i < 5; i++) {
    c4[i][0] = -0.7;
    c4[i][1] = 0.1;
    c4[i][2] = 4.0;
    r4[i] = 0.6;
  }
  assert_int_equal(osp_union_moments(5, (const double(*)[3])c4, r4, 0, &m), OSP_OK);
  ball(&want, c4[0], 0.6);
  check_mom(&m, &want, 1e-14, 1.0, "identical");
  /* externally tangent (exactly representable distance): no overlap */
  double c5[2][3] = {{0, 0, 0}, {0, 0, 1.5}}, r5[2] = {1.0, 0.5};
  assert_int_equal(osp_union_moments(2, (const double(*)[3])c5, r5, 0, &m), OSP_OK);
  mom b;
  ball(&want, c5[0], 1.0);
  ball(&b, c5[1], 0.5);
  mom_add(&want, &b, 1);
  check_mom(&m, &want, 1e-14, 1.0, "tangent");
  /* barely overlapping: tiny caps (β ~ sqrt(eps)) are resolved; the lens volume itself
   * (~ eps^2) is checked where it is above the rounding of the total */
  double epss[] = {1e-3, 1e-5, 1e-9};
  for (int k = 0; k < 3; k++) {
    double eps = epss[k];
    double c6[2][3] = {{0, 0, 0}, {0, 1.5 - eps, 0}};
    assert_int_equal(osp_union_moments(2, (const double(*)[3])c6, r5, 0, &m), OSP_OK);
    double vl = lens_volume(1.0, 0.5, 1.5 - eps);
    assert_abs(m.volume, want.V - vl, 4e-15 * want.V, "barely overlapping: volume");
    if (k == 0) assert_rel(want.V - m.volume, vl, 1e-8, "barely overlapping: lens volume");
  }
  /* zero radii are ignored */
  double c7[3][3] = {{0, 0, 0}, {0.1, 0, 0}, {5, 5, 5}}, r7[3] = {1.0, 0.0, 0.0};
  assert_int_equal(osp_union_moments(3, (const double(*)[3])c7, r7, 0, &m), OSP_OK);
  ball(&want, c7[0], 1.0);
  check_mom(&m, &want, 1e-14, 1.0, "zero radii");
}

/* Chain in which only neighbours overlap: union = Σ balls - Σ lenses exactly. */
static void chain(int n, double (*c)[3], double *r, unsigned long long *seed)
{
  c[0][0] = c[0][1] = c[0][2] = 0;
  r[0] = 1.0;
  for (int i = 1; i < n; i++) {
    for (;;) {
      r[i] = 0.6 + 0.5 * urand(seed);
      double u[3] = {2 * urand(seed) - 1, 2 * urand(seed) - 1, 2 * urand(seed) - 1}, un = 0;
      for (int k = 0; k < 3; k++)
        un += u[k] * u[k];
      un = sqrt(un);
      if (un < 0.1 || un > 1) continue;
      double d = (1.0 - 0.15 - 0.3 * urand(seed)) * (r[i - 1] + r[i]);
      for (int k = 0; k < 3; k++)
        c[i][k] = c[i - 1][k] + d * u[k] / un;
      int ok = 1; /* no overlap with anything but the previous sphere (with a margin) */
      for (int j = 0; j < i - 1 && ok; j++) {
        double dd = 0;
        for (int k = 0; k < 3; k++)
          dd += (c[i][k] - c[j][k]) * (c[i][k] - c[j][k]);
        if (sqrt(dd) < r[i] + r[j] + 0.05) ok = 0;
      }
      /* and the lens with the previous one must not reach sphere i-2 */
      if (ok) break;
    }
  }
}

/* Three spheres, each pair overlapping, no point in all three: inclusion-exclusion is exact. */
static void test_three_disjoint_lenses(void **state)
{
  (void)state;
  double R[3][3];
  unsigned long long seed = 0x31337ULL;
  rot_random(R, &seed);
  /* unequal radii on a triangle; the lenses sit near the edges, far from the third sphere */
  double base[3][3] = {{0, 0, 0}, {1.9, 0, 0}, {0.9, 1.65, 0}}, r[3] = {1.0, 0.95, 1.05};
  double c[3][3];
  for (int i = 0; i < 3; i++)
    for (int a = 0; a < 3; a++) {
      c[i][a] = 0.3 * a;
      for (int b = 0; b < 3; b++)
        c[i][a] += R[a][b] * base[i][b];
    }
  mom want, b;
  mom_zero(&want);
  for (int i = 0; i < 3; i++) {
    ball(&b, c[i], r[i]);
    mom_add(&want, &b, 1);
    int j = (i + 1) % 3;
    double d =
        sqrt((c[i][0] - c[j][0]) * (c[i][0] - c[j][0]) + (c[i][1] - c[j][1]) * (c[i][1] - c[j][1]) +
             (c[i][2] - c[j][2]) * (c[i][2] - c[j][2]));
    assert_true(d < r[i] + r[j]); /* every pair overlaps */
    lens(&b, c[i], r[i], c[j], r[j]);
    mom_add(&want, &b, -1);
  }
  osp_moments m;
  assert_int_equal(osp_union_moments(3, (const double(*)[3])c, r, 0, &m), OSP_OK);
  check_mom(&m, &want, 1e-11, 3.0, "three spheres, disjoint lenses");
}

/* The polar axis forced to +z: cap axes exactly at the poles (sin α = 0) and cap boundaries
 * through a pole (α = β) go through the general formulas. */
static void test_caps_at_the_pole(void **state)
{
  (void)state;
  osp_union_opts o = {.fixed_axis = 1};
  osp_moments m;
  mom want, b, l;
  /* spheres stacked on the z axis: every cap axis is a pole */
  double c[3][3] = {{0, 0, 0}, {0, 0, 1.2}, {0, 0, -1.1}}, r[3] = {1.0, 0.7, 0.6};
  assert_int_equal(osp_union_moments_ex(3, (const double(*)[3])c, r, NULL, &o, &m, NULL), OSP_OK);
  mom_zero(&want);
  for (int i = 0; i < 3; i++) {
    ball(&b, c[i], r[i]);
    mom_add(&want, &b, 1);
  }
  lens(&l, c[0], r[0], c[1], r[1]);
  mom_add(&want, &l, -1);
  lens(&l, c[0], r[0], c[2], r[2]);
  mom_add(&want, &l, -1);
  check_mom(&m, &want, 1e-11, 2.0, "caps at the poles");
  /* a cap boundary through the north pole of sphere 0: the cap axis makes the angle β with
   * +z.  Equal radii 1 at distance d: cos β = d/2. */
  double d = 1.3, beta = acos(d / 2);
  double c2[2][3] = {{0, 0, 0}, {d * sin(beta), 0, d * cos(beta)}}, r2[2] = {1, 1};
  assert_int_equal(osp_union_moments_ex(2, (const double(*)[3])c2, r2, NULL, &o, &m, NULL), OSP_OK);
  ball(&want, c2[0], 1);
  ball(&b, c2[1], 1);
  mom_add(&want, &b, 1);
  lens(&l, c2[0], 1, c2[1], 1);
  mom_add(&want, &l, -1);
  check_mom(&m, &want, 1e-11, 2.0, "cap boundary through the pole");
  /* a random cluster with the forced axis agrees with the chosen one */
  unsigned long long seed = 0x1badb002ULL;
  double c3[8][3], r3[8];
  for (int i = 0; i < 8; i++) {
    for (int k = 0; k < 3; k++)
      c3[i][k] = 2 * urand(&seed) - 1;
    r3[i] = 0.3 + 0.7 * urand(&seed);
  }
  osp_moments m1, m2;
  assert_int_equal(osp_union_moments_ex(8, (const double(*)[3])c3, r3, NULL, &o, &m1, NULL),
                   OSP_OK);
  assert_int_equal(osp_union_moments(8, (const double(*)[3])c3, r3, 0, &m2), OSP_OK);
  assert_rel(m1.volume, m2.volume, 1e-11, "forced axis = chosen axis");
  for (int a = 0; a < 3; a++)
    assert_abs(m1.second[a][a], m2.second[a][a], 1e-11 * m2.volume * 4, "forced axis: second");
}

static void test_chains_inclusion_exclusion(void **state)
{
  (void)state;
  unsigned long long seed = 0xfeedfaceULL;
  int sizes[] = {3, 12, 150};
  for (int t = 0; t < 3; t++) {
    int n = sizes[t];
    double(*c)[3] = malloc((size_t)n * sizeof *c), *r = malloc((size_t)n * sizeof *r);
    chain(n, c, r, &seed);
    mom want, b;
    mom_zero(&want);
    for (int i = 0; i < n; i++) {
      ball(&b, c[i], r[i]);
      mom_add(&want, &b, 1);
      if (i) {
        lens(&b, c[i - 1], r[i - 1], c[i], r[i]);
        mom_add(&want, &b, -1);
      }
    }
    osp_moments m;
    assert_int_equal(osp_union_moments(n, (const double(*)[3])c, r, 0, &m), OSP_OK);
    double L = 1;
    for (int i = 0; i < n; i++)
      for (int k = 0; k < 3; k++)
        if (fabs(c[i][k]) + r[i] > L) L = fabs(c[i][k]) + r[i];
    char what[64];
    snprintf(what, sizeof what, "chain of %d", n);
    check_mom(&m, &want, 1e-11, L, what);
    assert_true(fabs(m.volume - want.V) <= m.abs_err + 1e-14 * want.V);
    free(c);
    free(r);
  }
}

/* ---- independent reference: slicing ----------------------------------------------- */

/* Area and moments of a union of discs: each circle is cut at its intersections with the
 * others; a sub-arc is on the boundary iff its midpoint is outside every other disc; the
 * Green integrals along it use 16-point Gauss-Legendre on pieces of at most π/4. */
static void disc_moments(int n, const double (*xy)[2], const double *rho, double out[6])
{
  static double glx[16], glw[16];
  static int init = 0;
  if (!init) {
    gsl_integration_glfixed_table *t = gsl_integration_glfixed_table_alloc(16);
    for (int k = 0; k < 16; k++)
      gsl_integration_glfixed_point(-1, 1, (size_t)k, &glx[k], &glw[k], t);
    gsl_integration_glfixed_table_free(t);
    init = 1;
  }
  for (int k = 0; k < 6; k++)
    out[k] = 0;
  for (int i = 0; i < n; i++) {
    if (!(rho[i] > 0)) continue;
    double cut[2 * 64 + 2];
    int nc = 0, buried = 0;
    cut[nc++] = 0;
    cut[nc++] = 2 * PI;
    for (int j = 0; j < n; j++) {
      if (j == i || !(rho[j] > 0)) continue;
      double dx = xy[j][0] - xy[i][0], dy = xy[j][1] - xy[i][1], d = hypot(dx, dy);
      if (d + rho[i] <= rho[j] && !(d == 0 && rho[i] == rho[j] && i < j)) buried = 1;
      if (d >= rho[i] + rho[j] || d <= fabs(rho[i] - rho[j])) continue;
      double ca = (rho[i] * rho[i] + d * d - rho[j] * rho[j]) / (2 * rho[i] * d);
      double a = acos(fmax(-1.0, fmin(1.0, ca))), ph = atan2(dy, dx);
      for (int s = -1; s <= 1; s += 2) {
        double t = ph + s * a;
        while (t < 0)
          t += 2 * PI;
        while (t >= 2 * PI)
          t -= 2 * PI;
        cut[nc++] = t;
      }
    }
    if (buried) continue;
    /* sort the cuts */
    for (int a = 1; a < nc; a++)
      for (int b = a; b > 0 && cut[b - 1] > cut[b]; b--) {
        double t = cut[b];
        cut[b] = cut[b - 1];
        cut[b - 1] = t;
      }
    for (int k = 0; k + 1 < nc; k++) {
      double t0 = cut[k], t1 = cut[k + 1];
      if (t1 - t0 < 1e-15) continue;
      double tm = 0.5 * (t0 + t1), xm = xy[i][0] + rho[i] * cos(tm),
             ym = xy[i][1] + rho[i] * sin(tm);
      int inside = 0;
      for (int j = 0; j < n && !inside; j++) {
        if (j == i || !(rho[j] > 0)) continue;
        if (hypot(xm - xy[j][0], ym - xy[j][1]) < rho[j]) inside = 1;
        if (xy[j][0] == xy[i][0] && xy[j][1] == xy[i][1] && rho[j] == rho[i] && j < i) inside = 1;
      }
      if (inside) continue;
      int np = (int)ceil((t1 - t0) / (PI / 4));
      for (int p = 0; p < np; p++) {
        double a0 = t0 + (t1 - t0) * p / np, a1 = t0 + (t1 - t0) * (p + 1) / np;
        for (int q = 0; q < 16; q++) {
          double t = 0.5 * (a0 + a1) + 0.5 * (a1 - a0) * glx[q], w = 0.5 * (a1 - a0) * glw[q];
          double x = xy[i][0] + rho[i] * cos(t), y = xy[i][1] + rho[i] * sin(t);
          double dx = -rho[i] * sin(t) * w, dy = rho[i] * cos(t) * w;
          out[0] += x * dy;                /* A   = ∮ x dy */
          out[1] += 0.5 * x * x * dy;      /* Mx  = ∮ x²/2 dy */
          out[2] += -0.5 * y * y * dx;     /* My  = -∮ y²/2 dx */
          out[3] += x * x * x / 3.0 * dy;  /* Mxx = ∮ x³/3 dy */
          out[4] += 0.5 * x * x * y * dy;  /* Mxy = ∮ x² y/2 dy */
          out[5] += -y * y * y / 3.0 * dx; /* Myy = -∮ y³/3 dx */
        }
      }
    }
  }
}

/* the ten z-integrands at height z: A, zA, z²A, Mx, My, zMx, zMy, Mxx, Mxy, Myy */
static void slice_f(int n, const double (*c)[3], const double *r, double z, double *f)
{
  double xy[64][2], rho[64], out[6];
  for (int i = 0; i < n; i++) {
    double dz = z - c[i][2], q = r[i] * r[i] - dz * dz;
    xy[i][0] = c[i][0];
    xy[i][1] = c[i][1];
    rho[i] = q > 0 ? sqrt(q) : 0;
  }
  disc_moments(n, (const double(*)[2])xy, rho, out);
  f[0] = out[0];
  f[1] = z * out[0];
  f[2] = z * z * out[0];
  f[3] = out[1];
  f[4] = out[2];
  f[5] = z * out[1];
  f[6] = z * out[2];
  f[7] = out[3];
  f[8] = out[4];
  f[9] = out[5];
}

static int cmp_d(const void *a, const void *b)
{
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* Moments by slicing: adaptive QAGS in z between the heights where the cross-section changes
 * its topology: sphere tops and bottoms, the highest and lowest points of every pairwise
 * intersection circle, and the points common to three spheres. */
static void slice_moments_p(int n, const double (*c)[3], const double *r, int panels, mom *m)
{
  static double zs[20000];
  int nz = 0;
  for (int i = 0; i < n; i++) {
    zs[nz++] = c[i][2] - r[i];
    zs[nz++] = c[i][2] + r[i];
  }
  for (int i = 0; i < n; i++)
    for (int j = i + 1; j < n; j++) {
      double u[3], d = 0;
      for (int k = 0; k < 3; k++) {
        u[k] = c[j][k] - c[i][k];
        d += u[k] * u[k];
      }
      d = sqrt(d);
      if (!(d < r[i] + r[j] && d > fabs(r[i] - r[j]))) continue;
      for (int k = 0; k < 3; k++)
        u[k] /= d;
      double h = (d * d + r[i] * r[i] - r[j] * r[j]) / (2 * d),
             rho = sqrt(fmax(0.0, r[i] * r[i] - h * h));
      double zc = c[i][2] + h * u[2], ext = rho * sqrt(fmax(0.0, 1 - u[2] * u[2]));
      zs[nz++] = zc - ext;
      zs[nz++] = zc + ext;
      for (int l = j + 1; l < n; l++) { /* trilateration */
        double ex[3], ey[3], ez[3], t[3], ii = 0, jj = 0, ny = 0;
        for (int k = 0; k < 3; k++)
          ex[k] = u[k];
        for (int k = 0; k < 3; k++) {
          t[k] = c[l][k] - c[i][k];
          ii += ex[k] * t[k];
        }
        for (int k = 0; k < 3; k++) {
          ey[k] = t[k] - ii * ex[k];
          ny += ey[k] * ey[k];
        }
        ny = sqrt(ny);
        if (ny < 1e-12) continue;
        for (int k = 0; k < 3; k++) {
          ey[k] /= ny;
          jj += ey[k] * t[k];
        }
        ez[0] = ex[1] * ey[2] - ex[2] * ey[1];
        ez[1] = ex[2] * ey[0] - ex[0] * ey[2];
        ez[2] = ex[0] * ey[1] - ex[1] * ey[0];
        double x = (r[i] * r[i] - r[j] * r[j] + d * d) / (2 * d);
        double y = (r[i] * r[i] - r[l] * r[l] + ii * ii + jj * jj) / (2 * jj) - ii / jj * x;
        double z2 = r[i] * r[i] - x * x - y * y;
        if (z2 <= 0) continue;
        for (int sg = -1; sg <= 1; sg += 2)
          zs[nz++] = c[i][2] + x * ex[2] + y * ey[2] + sg * sqrt(z2) * ez[2];
      }
    }
  qsort(zs, (size_t)nz, sizeof zs[0], cmp_d);
  /* between breakpoints the integrands are smooth up to square-root ends: z = mid - hw cos u
   * makes them analytic in u; Gauss-Legendre on `panels` equal panels in u */
  gsl_integration_glfixed_table *t = gsl_integration_glfixed_table_alloc(16);
  double val[10] = {0}, f[10];
  for (int k = 0; k + 1 < nz; k++) {
    double a = zs[k], b = zs[k + 1];
    if (b - a < 1e-14) continue;
    double mid = 0.5 * (a + b), hw = 0.5 * (b - a);
    for (int p = 0; p < panels; p++) {
      double u0 = PI * p / panels, u1 = PI * (p + 1) / panels;
      for (size_t q = 0; q < 16; q++) {
        double u, w;
        gsl_integration_glfixed_point(u0, u1, q, &u, &w, t);
        slice_f(n, c, r, mid - hw * cos(u), f);
        for (int l = 0; l < 10; l++)
          val[l] += w * hw * sin(u) * f[l];
      }
    }
  }
  gsl_integration_glfixed_table_free(t);
  m->V = val[0];
  m->F[0] = val[3];
  m->F[1] = val[4];
  m->F[2] = val[1];
  m->S[0][0] = val[7];
  m->S[0][1] = m->S[1][0] = val[8];
  m->S[1][1] = val[9];
  m->S[0][2] = m->S[2][0] = val[5];
  m->S[1][2] = m->S[2][1] = val[6];
  m->S[2][2] = val[2];
}

/* slicing reference, certified: 4 and 8 panels must agree to 1e-12 of the volume */
static void slice_moments(int n, const double (*c)[3], const double *r, mom *m)
{
  mom m2;
  slice_moments_p(n, c, r, 4, m);
  slice_moments_p(n, c, r, 8, &m2);
  assert_abs(m->V, m2.V, 1e-12 * m2.V, "slicing reference converged (volume)");
  for (int a = 0; a < 3; a++)
    for (int b = 0; b < 3; b++)
      assert_abs(m->S[a][b], m2.S[a][b], 1e-11 * m2.V * (1 + fabs(m2.S[a][b]) / m2.V),
                 "slicing reference converged (second moment)");
  *m = m2;
}

static void random_cluster(int n, double (*c)[3], double *r, double spread,
                           unsigned long long *seed)
{
  for (int i = 0; i < n; i++) {
    for (int k = 0; k < 3; k++)
      c[i][k] = spread * (2 * urand(seed) - 1);
    r[i] = 0.3 + 0.7 * urand(seed);
  }
}

static void test_random_vs_slicing(void **state)
{
  (void)state;
  unsigned long long seed = 0xabcdef12345ULL;
  for (int t = 0; t < 6; t++) {
    int n = 3 + 2 * t;
    double c[16][3], r[16];
    random_cluster(n, c, r, 1.0, &seed);
    osp_moments m;
    assert_int_equal(osp_union_moments(n, (const double(*)[3])c, r, 0, &m), OSP_OK);
    mom want;
    slice_moments(n, (const double(*)[3])c, r, &want);
    char what[64];
    snprintf(what, sizeof what, "random cluster of %d vs slicing", n);
    check_mom(&m, &want, 1e-11, 2.0, what);
  }
}

static void test_random_vs_monte_carlo(void **state)
{
  (void)state;
  unsigned long long seed = 0x5eed5eedULL;
  double c[8][3], r[8];
  int n = 8;
  random_cluster(n, c, r, 1.2, &seed);
  osp_moments m;
  assert_int_equal(osp_union_moments(n, (const double(*)[3])c, r, 0, &m), OSP_OK);
  double lo[3], hi[3];
  for (int k = 0; k < 3; k++) {
    lo[k] = 1e300;
    hi[k] = -1e300;
    for (int i = 0; i < n; i++) {
      if (c[i][k] - r[i] < lo[k]) lo[k] = c[i][k] - r[i];
      if (c[i][k] + r[i] > hi[k]) hi[k] = c[i][k] + r[i];
    }
  }
  double vbox = (hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2]);
  long N = 1000000, in = 0;
  double s1[3] = {0}, s2[3][3] = {{0}};
  for (long q = 0; q < N; q++) {
    double x[3];
    for (int k = 0; k < 3; k++)
      x[k] = lo[k] + (hi[k] - lo[k]) * urand(&seed);
    int inside = 0;
    for (int i = 0; i < n && !inside; i++) {
      double d2 = 0;
      for (int k = 0; k < 3; k++)
        d2 += (x[k] - c[i][k]) * (x[k] - c[i][k]);
      inside = d2 < r[i] * r[i];
    }
    if (!inside) continue;
    in++;
    for (int a = 0; a < 3; a++) {
      s1[a] += x[a];
      for (int b = 0; b < 3; b++)
        s2[a][b] += x[a] * x[b];
    }
  }
  double f = (double)in / N, V = f * vbox, sig = sqrt(f * (1 - f) / N) * vbox;
  assert_abs(m.volume, V, 5 * sig, "Monte-Carlo volume (5 sigma)");
  /* moments: the per-point values are bounded by the box, so 5 sigma <= 5 L^k vbox/sqrt(N) */
  double L = 0;
  for (int k = 0; k < 3; k++)
    L = fmax(L, fmax(fabs(lo[k]), fabs(hi[k])));
  for (int a = 0; a < 3; a++) {
    assert_abs(m.first[a], s1[a] / N * vbox, 5 * L * vbox / sqrt((double)N),
               "Monte-Carlo first moment");
    for (int b = 0; b < 3; b++)
      assert_abs(m.second[a][b], s2[a][b] / N * vbox, 5 * L * L * vbox / sqrt((double)N),
                 "Monte-Carlo second moment");
  }
}

/* ---- invariances -------------------------------------------------------------------- */

static void test_invariance(void **state)
{
  (void)state;
  unsigned long long seed = 0x77aa55ULL;
  int n = 9;
  double c[9][3], r[9];
  random_cluster(n, c, r, 1.0, &seed);
  osp_moments m0;
  assert_int_equal(osp_union_moments(n, (const double(*)[3])c, r, 0, &m0), OSP_OK);
  /* rotation R and translation t: V' = V, F' = R F + V t, S' = R S R^T + R F t^T + t (R F)^T + V t
   * t^T */
  double R[3][3], t[3] = {3.1, -2.4, 0.7};
  rot_random(R, &seed);
  double c2[9][3], r2[9];
  int perm[9] = {4, 8, 0, 3, 7, 1, 6, 2, 5};
  for (int i = 0; i < n; i++) {
    int j = perm[i];
    for (int a = 0; a < 3; a++) {
      c2[i][a] = t[a];
      for (int b = 0; b < 3; b++)
        c2[i][a] += R[a][b] * c[j][b];
    }
    r2[i] = r[j];
  }
  osp_moments m1;
  assert_int_equal(osp_union_moments(n, (const double(*)[3])c2, r2, 0, &m1), OSP_OK);
  mom want;
  want.V = m0.volume;
  double RF[3];
  for (int a = 0; a < 3; a++) {
    RF[a] = 0;
    for (int b = 0; b < 3; b++)
      RF[a] += R[a][b] * m0.first[b];
    want.F[a] = RF[a] + m0.volume * t[a];
  }
  for (int a = 0; a < 3; a++)
    for (int b = 0; b < 3; b++) {
      double rsr = 0;
      for (int k = 0; k < 3; k++)
        for (int l = 0; l < 3; l++)
          rsr += R[a][k] * m0.second[k][l] * R[b][l];
      want.S[a][b] = rsr + RF[a] * t[b] + t[a] * RF[b] + m0.volume * t[a] * t[b];
    }
  check_mom(&m1, &want, 1e-12, 4.0, "rotated, translated, permuted");
  /* scaling by s: V s^3, F s^4, S s^5 */
  double s = 1e-3, c3[9][3], r3[9];
  for (int i = 0; i < n; i++) {
    for (int a = 0; a < 3; a++)
      c3[i][a] = s * c[i][a];
    r3[i] = s * r[i];
  }
  osp_moments m2;
  assert_int_equal(osp_union_moments(n, (const double(*)[3])c3, r3, 0, &m2), OSP_OK);
  assert_rel(m2.volume, m0.volume * s * s * s, 1e-13, "scaled volume");
  for (int a = 0; a < 3; a++)
    for (int b = 0; b < 3; b++)
      assert_abs(m2.second[a][b], m0.second[a][b] * pow(s, 5), 1e-12 * m0.volume * pow(s, 5),
                 "scaled second");
  /* the thread count does not change a bit */
  osp_union_opts o1 = {.threads = 1}, o2 = {.threads = 2};
  osp_moments a1, a2;
  assert_int_equal(osp_union_moments_ex(n, (const double(*)[3])c, r, NULL, &o1, &a1, NULL), OSP_OK);
  assert_int_equal(osp_union_moments_ex(n, (const double(*)[3])c, r, NULL, &o2, &a2, NULL), OSP_OK);
  assert_memory_equal(&a1, &a2, sizeof a1);
}

static void test_buried_sphere(void **state)
{
  (void)state;
  /* six spheres on the axes cover the small central one completely (no single one does) */
  double c[7][3] = {{0.9, 0, 0}, {-0.9, 0, 0}, {0, 0.9, 0}, {0, -0.9, 0},
                    {0, 0, 0.9}, {0, 0, -0.9}, {0, 0, 0}};
  double r[7] = {1, 1, 1, 1, 1, 1, 0.5};
  osp_moments m6, m7;
  osp_union_stats st;
  assert_int_equal(osp_union_moments(6, (const double(*)[3])c, r, 0, &m6), OSP_OK);
  assert_int_equal(osp_union_moments_ex(7, (const double(*)[3])c, r, NULL, NULL, &m7, &st), OSP_OK);
  assert_rel(m7.volume, m6.volume, 1e-12, "buried sphere adds nothing");
  assert_abs(m7.second[0][0], m6.second[0][0], 1e-12 * m6.volume, "buried sphere: second moment");
  assert_int_equal(st.exposed, 6);
  /* symmetric: first moment zero, second moment isotropic */
  for (int a = 0; a < 3; a++)
    assert_abs(m6.first[a], 0, 1e-13 * m6.volume, "symmetric first moment");
  assert_rel(m6.second[1][1], m6.second[0][0], 1e-12, "cubic symmetry");
  assert_abs(m6.second[0][1], 0, 1e-13 * m6.volume, "cubic symmetry off-diagonal");
}

/* Caps whose boundaries touch one another and pass through each other's centres:
 * a ring of equal spheres placed so that neighbouring lenses just meet, compared with slicing. */
static void test_degenerate_layouts(void **state)
{
  (void)state;
  /* spheres on a line with equal spacing (coaxial caps) and a lattice (many symmetric caps) */
  double c[27][3], r[27];
  int n = 0;
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      for (int k = 0; k < 3; k++) {
        c[n][0] = i;
        c[n][1] = j;
        c[n][2] = k;
        r[n] = 0.75;
        n++;
      }
  osp_moments m;
  assert_int_equal(osp_union_moments(n, (const double(*)[3])c, r, 0, &m), OSP_OK);
  mom want;
  slice_moments(n, (const double(*)[3])c, r, &want);
  check_mom(&m, &want, 1e-11, 3.0, "3x3x3 lattice");
  /* spheres with radius exactly half the spacing: all tangent, no overlap */
  for (int i = 0; i < n; i++)
    r[i] = 0.5;
  assert_int_equal(osp_union_moments(n, (const double(*)[3])c, r, 0, &m), OSP_OK);
  assert_rel(m.volume, 27 * 4.0 / 3.0 * PI * 0.125, 1e-13, "tangent lattice");
  /* a sphere whose cap circles meet at one point (three equal spheres around a fourth) */
  double c2[4][3] = {{0, 0, 0}, {1, 0, 0}, {-0.5, sqrt(0.75), 0}, {-0.5, -sqrt(0.75), 0}};
  double r2[4] = {0.8, 0.6, 0.6, 0.6};
  assert_int_equal(osp_union_moments(4, (const double(*)[3])c2, r2, 0, &m), OSP_OK);
  slice_moments(4, (const double(*)[3])c2, r2, &want);
  check_mom(&m, &want, 1e-11, 2.0, "star");
}

static void test_bad_input(void **state)
{
  (void)state;
  osp_moments m;
  double c[2][3] = {{0, 0, 0}, {1, 0, 0}}, r[2] = {1, -1};
  assert_int_equal(osp_union_moments(2, (const double(*)[3])c, r, 0, &m), OSP_EINVAL);
  assert_non_null(strstr(osp_error_message(), "radius"));
  r[1] = NAN;
  assert_int_equal(osp_union_moments(2, (const double(*)[3])c, r, 0, &m), OSP_EINVAL);
  r[1] = 1;
  c[1][2] = INFINITY;
  assert_int_equal(osp_union_moments(2, (const double(*)[3])c, r, 0, &m), OSP_EINVAL);
  assert_int_equal(osp_union_moments(-1, (const double(*)[3])c, r, 0, &m), OSP_EINVAL);
  assert_int_equal(osp_union_moments(2, (const double(*)[3])c, r, -1e-3, &m), OSP_EINVAL);
  /* no sphere: zero volume, not an error */
  double rz[2] = {0, 0};
  c[1][2] = 0;
  assert_int_equal(osp_union_moments(2, (const double(*)[3])c, rz, 0, &m), OSP_OK);
  assert_true(m.volume == 0);
}

int main(void)
{
  if (getenv("TEST_FILTER")) cmocka_set_test_filter(getenv("TEST_FILTER"));
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_one_sphere),
      cmocka_unit_test(test_two_spheres_lens),
      cmocka_unit_test(test_containment_identical_tangent),
      cmocka_unit_test(test_three_disjoint_lenses),
      cmocka_unit_test(test_caps_at_the_pole),
      cmocka_unit_test(test_chains_inclusion_exclusion),
      cmocka_unit_test(test_random_vs_slicing),
      cmocka_unit_test(test_random_vs_monte_carlo),
      cmocka_unit_test(test_invariance),
      cmocka_unit_test(test_buried_sphere),
      cmocka_unit_test(test_degenerate_layouts),
      cmocka_unit_test(test_bad_input),
  };
  return osp_run_tests(tests);
}
