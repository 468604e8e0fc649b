/** \file cmaes_uh.c  Uncertainty handling for CMA-ES: the rank-change noise measure.
 *
 * UH-CMA-ES (Hansen, Niederberger, Guzzella, Koumoutsakos, "A method for handling uncertainty
 * in evolutionary optimization with an application to feedback control of combustion", IEEE
 * TEC 13(1), 2009), with the constants of its maintained implementation (pycma NoiseHandler).
 *
 * Each generation a few candidates (lambda_reev = 2 + lambda/20 on average, the first ones of
 * the population, which are iid) are evaluated a second time, at x + epsilon sigma N(0, C).
 * The lambda first values f and the lambda values fre (f with the re-evaluated entries
 * replaced) are ranked together, 2 lambda values, ranks 0 .. 2 lambda - 1.  For a re-evaluated
 * candidate i with ranks r0 (first value) and r1 (second value):
 *
 *   Delta_i = r0 - r1 - sign(r0 - r1)          rank change, minus the unavoidable one
 *   Delta_lim(R) = prctile({|r - R| : r = 1 .. 2 lambda - 1}, 50 theta)
 *                                              a value re-ranked at random moves further
 *                                              than this with probability ~ 1 - theta/2
 *   lim_i = ( Delta_lim(r0 + 1 - [r0 > r1]) + Delta_lim(r1 + 1 - [r1 > r0]) ) / 2
 *   s = mean_i ( |Delta_i| - max(1, lim_i) )
 *
 * Without noise the two values of a candidate are adjacent in the joint ranking, Delta_i = 0
 * and s < 0.  When noise dominates the ranking, Delta_i is as large as a random pair's and
 * s > 0.  The caller (cmaes.c) smooths s_bar <- (1 - c_s) s_bar + c_s s, c_s = 0.3, and when
 * s_bar > 0 multiplies sigma by alpha_sigma = 1 + 2/(n + 10) and the evaluations per candidate
 * (aggregated by their median) by alpha_evals = 1 + 2/(n + 10) up to a cap; when s_bar <= 0
 * the evaluations decay by alpha_evals^(-1/4) towards one.  Increasing sigma keeps the
 * differences between candidates larger than the noise; more evaluations shrink the noise.
 *
 * The joint ranking breaks ties by position (first values before second values), so equal
 * values never count as a rank change. */
#include "ospack/cmaes.h"

#include <math.h>
#include <stdlib.h>

static int cmp_double(const void *a, const void *b)
{
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

double cmaes_prctile(const double *sorted, int n, double p)
{
  double fi = p * n / 100.0 - 0.5;
  if (fi <= 0) return sorted[0];
  if (fi >= n - 1) return sorted[n - 1];
  int i = (int)fi;
  return (i + 1 - fi) * sorted[i] + (fi - i) * sorted[i + 1];
}

/* v[a] before v[b]: by value, ties by index (stable). */
static int before(const double *v, int a, int b) { return v[a] < v[b] || (v[a] == v[b] && a < b); }

/* Stable merge sort of idx[0..m) by v, tmp[m] scratch. */
static void argsort(int *idx, int *tmp, int m, const double *v)
{
  for (int width = 1; width < m; width *= 2) {
    for (int lo = 0; lo < m; lo += 2 * width) {
      int mid = lo + width < m ? lo + width : m, hi = lo + 2 * width < m ? lo + 2 * width : m;
      int a = lo, b = mid, k = lo;
      while (a < mid && b < hi) tmp[k++] = before(v, idx[b], idx[a]) ? idx[b++] : idx[a++];
      while (a < mid) tmp[k++] = idx[a++];
      while (b < hi) tmp[k++] = idx[b++];
    }
    for (int k = 0; k < m; k++) idx[k] = tmp[k];
  }
}

/* Delta_lim(R): percentile 50 theta of |r - R|, r = 1 .. m-1. */
static double rank_limit(int m, int R, double theta, double *d)
{
  for (int r = 1; r < m; r++) d[r - 1] = fabs((double)(r - R));
  qsort(d, (size_t)(m - 1), sizeof *d, cmp_double);
  return cmaes_prctile(d, m - 1, 50.0 * theta);
}

double cmaes_uh_measure(int lambda, const double *f, const double *fre, const int *reev,
                        int nreev, double theta, double *work, int *iwork)
{
  if (nreev <= 0 || lambda < 1) return 0.0;
  int m = 2 * lambda;
  double *v = work, *d = work + m;
  int *idx = iwork, *tmp = iwork + m, *rank = iwork + 2 * m;
  for (int i = 0; i < lambda; i++) {
    v[i] = f[i];
    v[lambda + i] = fre[i];
  }
  for (int i = 0; i < m; i++) idx[i] = i;
  argsort(idx, tmp, m, v);
  for (int k = 0; k < m; k++) rank[idx[k]] = k;

  double s = 0.0;
  for (int q = 0; q < nreev; q++) {
    int i = reev[q];
    int r0 = rank[i], r1 = rank[lambda + i], dr = r0 - r1;
    int delta = dr - (dr > 0) + (dr < 0);
    double lim = 0.5 * (rank_limit(m, r0 + 1 - (r0 > r1), theta, d) +
                        rank_limit(m, r1 + 1 - (r1 > r0), theta, d));
    s += fabs((double)delta) - fmax(lim, 1.0);
  }
  return s / nreev;
}
