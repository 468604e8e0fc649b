/** \file structure.c  g(r) and S(q) of a bed periodic in x, y and bounded in z.
 *
 * ---- g(r) ------------------------------------------------------------------------------
 * Centres: the points c of the bulk slab zlo <= z_c <= zhi.  Neighbours: all N points j != c,
 * at the minimum-image separation r_cj (x, y periodic with lx, ly; z open).  Counts:
 *     H(k) = sum_c #{ j : k dr <= r_cj < (k + 1) dr }.
 * Normalisation.  A bed is not homogeneous: the density n(z) is zero below the floor and above
 * the surface and oscillates within a few particle sizes of the floor.  A textbook 4 pi r^2 n dr
 * would make every shell that pokes out of the slab look depleted.  Instead H(k) is divided by
 * the count that an *uncorrelated* bed with the same lateral-mean density profile would give.
 * For a centre at height z_c the part of a sphere of radius r between the planes z and z + dz
 * has area 2 pi r dz (Archimedes' hat-box theorem), so the expected number of other points in
 * the shell [r, r + dr] is
 *     E_c(r) dr = (2 pi r dr / A) [ C(z_c + r) - C(z_c - r) - 1 ],     A = lx ly,
 * where C(z) = #{ j : z_j < z } is the cumulative count of all points (the -1 removes the centre
 * itself, which always lies in [z_c - r, z_c + r]).  Then
 *     g(k) = H(k) / sum_c int_{k dr}^{(k+1) dr} E_c(r) dr,
 * the pair density relative to the product of the one-body densities, averaged over the bulk
 * centres: the standard g^(2) of an inhomogeneous fluid.  Inside a uniform slab it reduces to
 * H / (N_c n 4 pi r^2 dr); near the floor and the surface it accounts exactly for the empty and
 * the layered parts of each shell, so any r <= min(lx, ly)/2 is allowed and an ideal gas with
 * any profile gives g = 1.  Because r <= L/2 a sphere about a centre never meets its own
 * periodic image, and the minimum image is the only image within rmax.
 * Evaluation.  C is tabulated at knots zeta_i = z0 + i h (h = dr / profile_sub, coarser
 * only when that would make more than 4096 r knots) exactly
 * (C_i = number of points below zeta_i) and interpolated linearly; the centres are spread onto
 * the same knots with linear (cloud-in-cell) weights w_i.  Then
 *     sum_c C(z_c +- m h) = sum_i w_i C_{i +- m}    exactly for the interpolated C,
 * a correlation of two short tables that costs (slab knots) x (r knots) operations,
 * independent of N.  D(m h) = sum_c [C(z_c + m h) - C(z_c - m h)] - N_c is linear between knots
 * and r D(r) is integrated over each bin exactly.  The self term is exact for r >= h.
 * Counting.  Linked cells (grid.h) of edge >= rmax/2 (range 2 cells; periodic offsets are
 * deduplicated when a direction has fewer than 5 cells), points sorted by cell so a z column
 * of cells is one contiguous run.  OpenMP over centres; each thread fills its own integer
 * histogram and the histograms are added afterwards: integer sums, so the result is the same
 * for any number of threads.  The inner loop computes the bin of a block of 64 candidates without
 * branches (~20 flops and a square root, 24 B loaded per candidate; pairs beyond rmax go to a
 * spill bin) and then increments the histogram.
 *
 * ---- S(q) from the density field -------------------------------------------------------------
 *     S(q) = < |rho_q|^2 > / N,   rho_q = sum_j exp(-i q.r_j),   q = 2 pi k / L, k != 0,
 * for the N points of a cube of edge L.  The points are deposited onto an ng^3 grid with
 * cloud-in-cell weights (window W(q) = prod_a sinc^2(q_a h / 2), h = L / ng) and transformed
 * with FFTW r2c (planned once, FFTW_MEASURE, on fftw_malloc'd buffers; executed for every
 * sample).  The grid transform is F(q) = sum_n W(q + 2 pi n / h) rho(q + 2 pi n / h) (aliases).
 * Assuming S = 1 beyond the Nyquist wavenumber (true for disordered packings, whose peaks
 * lie well below it), <|F|^2>/N = W^2(q) S(q) + C1(q) - W^2(q) with the CIC alias sum
 * C1(q) = prod_a [1 - (2/3) sin^2(q_a h / 2)] (Jing 2005, ApJ 620, 559), so
 *     S(q) = ( |F(q)|^2 / N - C1(q) + W^2(q) ) / W^2(q):
 * the window is deconvolved and the shot-noise aliasing removed; an ideal gas gives 1 at every
 * q up to Nyquist.  For a cube cut out of a larger bed the faces are not periodic; at the grid
 * wavevectors the transform of the uniform part vanishes, so the cut only adds a surface term
 * of relative size (correlation length / L).  Modes are averaged in spherical shells of width
 * dq = 2 pi / L around k dq, k = 1 .. ng/2 (the half-spectrum of r2c is weighted 2 except on the
 * planes k_z = 0 and ng/2, which hold both q and -q), and over samples.  The mode loop runs over
 * k_x planes in parallel, each plane summed into its own row and the rows added in order: the
 * result is the same for any number of threads.
 *
 * ---- S(q) from g(r) ------------------------------------------------------------------------
 *     S(q) = 1 + 4 pi n int_0^rmax r^2 (g(r) - 1) [sin(q r) / (q r)] M(r) dr,
 * midpoint rule over the bins of g, M(r) = sin(pi r / rmax) / (pi r / rmax) (Lorch 1969) to damp
 * the ripples from cutting the integral at rmax (it also broadens peaks by about 2 pi / rmax in q,
 * which lowers the first peak a little).  Below q ~ 2 pi / rmax the result is not reliable. */
#include "ospack/structure.h"

#include "ospack/alloc.h"
#include "ospack/error.h"
#include "ospack/grid.h"
#include "ospack/real.h"

#include <fftw3.h>
#include <limits.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#ifdef _OPENMP
#include <omp.h>
#endif

/* ============================================================================== g(r) */

#define GOFR_BLOCK 64 //!< candidates whose distances are computed in one vector loop

void osp_gofr_free(osp_gofr *g)
{
  if (!g) return;
  osp_free(&g->r);
  osp_free(&g->g);
  osp_free(&g->count);
  osp_free(&g->ideal);
  g->nbins = 0;
}

static double wrap01(double v, double len)
{
  double t = fmod(v, len);
  if (t < 0) t += len;
  if (t >= len) t = 0;
  return t;
}

static int gofr_check(size_t n, const double *x, const double *y, const double *z, double lx,
                      double ly, const osp_gofr_opts *o)
{
  if (!x || !y || !z || !o) return OSP_ERROR(OSP_EINVAL, "g(r): NULL argument");
  if (n < 2) return OSP_ERROR(OSP_EINVAL, "g(r): need at least 2 points, got %zu", n);
  if (n > (size_t)INT_MAX / 4) /* cells and points are counted in int (grid.h) */
    return OSP_ERROR(OSP_ERANGE, "g(r): %zu points, more than %d", n, INT_MAX / 4);
  if (!(isfinite(lx) && lx > 0 && isfinite(ly) && ly > 0))
    return OSP_ERROR(OSP_EINVAL, "g(r): periodic lengths %g x %g are not positive", lx, ly);
  if (!(isfinite(o->rmax) && o->rmax > 0))
    return OSP_ERROR(OSP_EINVAL, "g(r): rmax %g is not positive", o->rmax);
  double half = 0.5 * (lx < ly ? lx : ly);
  if (o->rmax > half * (1 + 1e-12))
    return OSP_ERROR(OSP_ERANGE, "g(r): rmax %g exceeds half the smaller periodic length (%g)",
                     o->rmax, half);
  if (o->nbins < 1 || o->nbins > 1000000)
    return OSP_ERROR(OSP_EINVAL, "g(r): %d bins (allowed 1 .. 1000000)", o->nbins);
  if (o->profile_sub < 0 || o->profile_sub > 64)
    return OSP_ERROR(OSP_EINVAL, "g(r): profile_sub %d (allowed 0 .. 64)", o->profile_sub);
  if (!(isfinite(o->zlo) && isfinite(o->zhi) && o->zlo < o->zhi))
    return OSP_ERROR(OSP_EINVAL, "g(r): slab [%g, %g] is empty", o->zlo, o->zhi);
  for (size_t i = 0; i < n; i++)
    if (!(isfinite(x[i]) && isfinite(y[i]) && isfinite(z[i])))
      return OSP_ERROR(OSP_EINVAL, "g(r): point %zu has a non-finite coordinate", i);
  return OSP_OK;
}

/* Sum over bins of the ideal-gas expectation (the profile correlation, see the file comment).
 * Knot spacing h = dr / profile_sub, but coarse enough that there are at most 4096 r knots and
 * 2^20 z knots (a run with 10^5 bins stays cheap).  Because the centres sit on the same knots
 * as C, D(r) is exactly linear between multiples of h, so each bin's integral of r D(r) is done
 * exactly (Simpson's rule on every knot interval it covers) whatever the ratio of dr and h. */
static int gofr_ideal(size_t n, const double *z, const unsigned char *is_centre, size_t nc,
                      const osp_gofr_opts *o, double area, double *ideal)
{
  const int sub = o->profile_sub > 0 ? o->profile_sub : 4;
  const int nb = o->nbins;
  const double dr = o->rmax / nb;
  double h = dr / sub;
  if (h < o->rmax / 4096) h = o->rmax / 4096;
  if (h < (o->zhi - o->zlo + 2 * o->rmax) / 1048576.0)
    h = (o->zhi - o->zlo + 2 * o->rmax) / 1048576.0;
  const long M = (long)ceil(o->rmax / h - 1e-9);
  const double z0 = o->zlo - (M + 2) * h;
  const long K = (long)ceil((o->zhi - z0) / h) + M + 4;
  double *cum = osp_alloc((size_t)K + 2, sizeof *cum);
  double *w = osp_alloc((size_t)K + 2, sizeof *w);
  double *D = osp_alloc((size_t)M + 2, sizeof *D);
  if (!cum || !w || !D) {
    osp_free(&cum);
    osp_free(&w);
    osp_free(&D);
    return OSP_ERROR(OSP_ENOMEM, "g(r): out of memory for a %ld-knot profile", K);
  }
  /* count at the first knot above each point, then a prefix sum: cum[i] = #{z_j < zeta_i} */
  for (size_t j = 0; j < n; j++) {
    double t = (z[j] - z0) / h;
    long i = t < 0 ? 0 : (long)floor(t) + 1;
    if (i <= K) cum[i] += 1;
  }
  for (long i = 1; i <= K; i++)
    cum[i] += cum[i - 1];
  long ilo = K, ihi = 0;
  for (size_t j = 0; j < n; j++) {
    if (!is_centre[j]) continue;
    double t = (z[j] - z0) / h;
    long i = (long)floor(t);
    double f = t - (double)i;
    w[i] += 1 - f;
    w[i + 1] += f;
    if (i < ilo) ilo = i;
    if (i + 1 > ihi) ihi = i + 1;
  }
  if (ilo - (M + 1) < 0 || ihi + M + 1 > K) { /* cannot happen with the margins above */
    osp_free(&cum);
    osp_free(&w);
    osp_free(&D);
    return OSP_ERROR(OSP_EFAILED, "g(r): internal profile range error");
  }
  D[0] = 0;
#pragma omp parallel for schedule(static)
  for (long m = 1; m <= M + 1; m++) {
    double up = 0, dn = 0;
    for (long i = ilo; i <= ihi; i++) {
      up += w[i] * cum[i + m];
      dn += w[i] * cum[i - m];
    }
    D[m] = up - dn - (double)nc;
  }
  const double pref = 2 * OSP_PI / area / (double)nc;
  for (int k = 0; k < nb; k++) {
    const double r1 = k * dr, r2 = (k + 1) * dr;
    double s = 0;
    for (long m = (long)floor(r1 / h); m <= M && m * h < r2; m++) {
      const double a = fmax(r1, m * h), b = fmin(r2, (m + 1) * h);
      if (!(b > a)) continue;
      const double c = 0.5 * (a + b), slope = (D[m + 1] - D[m]) / h;
      const double da = D[m] + slope * (a - m * h), db = D[m] + slope * (b - m * h),
                   dc = D[m] + slope * (c - m * h);
      s += (b - a) / 6 * (a * da + 4 * c * dc + b * db);
    }
    ideal[k] = pref * s;
  }
  osp_free(&cum);
  osp_free(&w);
  osp_free(&D);
  return OSP_OK;
}

/* The linked cells of one g(r): the grid (z fastest, so a z column of cells is one run of the
 * sorted points), and the points sorted by cell, their x and y wrapped into the box. */
typedef struct gofr_grid {
  osp_grid g;
  int rz;                  /* cells within rmax along z */
  int offx[9], offy[9];    /* distinct periodic cell offsets within rmax along x and y */
  int nox, noy;
  int *start;            /* points of cell c: start[c] .. start[c + 1] - 1 (ncell + 1) */
  double *xs, *ys, *zs;  /* the points in cell order */
  unsigned char *cen;    /* 1: a centre (z in the slab), in cell order */
  int *cellof;           /* cell of each point, input order */
  int *order;            /* the points in cell order (indices into the input) */
  unsigned char *cen_in; /* 1: a centre, input order */
} gofr_grid;

/* Grid for n points of height z in an lx x ly periodic box: edge >= rmax/2 (at most 4096
 * cells per direction, z layers filling the points' z range), the edge grown if the grid
 * would dwarf the point count. */
static int grid_plan(size_t n, const double *z, double lx, double ly, double rmax, gofr_grid *gr)
{
  double zmin = z[0], zmax = z[0];
  for (size_t i = 1; i < n; i++) {
    if (z[i] < zmin) zmin = z[i];
    if (z[i] > zmax) zmax = z[i];
  }
  const int nmax = 4096;
  double cw = 0.5 * rmax;
  while ((double)osp_grid_ncells(lx, cw, nmax) * osp_grid_ncells(ly, cw, nmax) *
             osp_grid_ncells(zmax - zmin, cw, nmax) > 2.0 * (double)n + 64)
    cw *= 1.25;
  osp_grid *g = &gr->g;
  OSP_TRY(osp_grid_plan(g, "g(r) grid", lx, ly, 1, cw, nmax, OSP_GRID_ZFAST, INT_MAX));
  OSP_TRY(osp_grid_fit_z(g, "g(r) grid", zmin, zmax, cw, nmax, INT_MAX));
  const int rx = (int)ceil(rmax / g->cx - 1e-12), ry = (int)ceil(rmax / g->cy - 1e-12);
  gr->rz = (int)ceil(rmax / g->cz - 1e-12);
  if (rx > 4 || ry > 4) return OSP_ERROR(OSP_EFAILED, "g(r): internal cell range error");
  gr->nox = osp_grid_offsets(g->nx, rx, 1, gr->offx);
  gr->noy = osp_grid_offsets(g->ny, ry, 1, gr->offy);
  return OSP_OK;
}

static void grid_free(gofr_grid *gr)
{
  osp_free(&gr->start);
  osp_free(&gr->cellof);
  osp_free(&gr->order);
  osp_free(&gr->xs);
  osp_free(&gr->ys);
  osp_free(&gr->zs);
  osp_free(&gr->cen);
  osp_free(&gr->cen_in);
}

/* Bin the points (a counting sort by cell) and mark the centres, those with z in the slab
 * [zlo, zhi]; their number into *ncen. */
static int grid_fill(gofr_grid *gr, size_t n, const double *x, const double *y, const double *z,
                     double lx, double ly, const osp_gofr_opts *o, size_t *ncen)
{
  *ncen = 0;
  for (size_t i = 0; i < n; i++) {
    gr->cellof[i] = osp_grid_cell(&gr->g, wrap01(x[i], lx), wrap01(y[i], ly), z[i]);
    gr->cen_in[i] = z[i] >= o->zlo && z[i] <= o->zhi;
    *ncen += gr->cen_in[i];
  }
  if (*ncen == 0)
    return OSP_ERROR(OSP_EINVAL, "g(r): no point lies in the slab [%g, %g]", o->zlo, o->zhi);
  osp_grid_sort(&gr->g, gr->cellof, (int)n, gr->start, gr->order);
  for (size_t p = 0; p < n; p++) {
    const int i = gr->order[p];
    gr->xs[p] = wrap01(x[i], lx);
    gr->ys[p] = wrap01(y[i], ly);
    gr->zs[p] = z[i];
    gr->cen[p] = gr->cen_in[i];
  }
  return OSP_OK;
}

/* Pair counts of every centre with every point within rmax (minimum image in x and y) into
 * nb bins of width rmax / nb, one histogram of `stride` counts per thread (bin nb: the spill
 * bin of pairs beyond rmax).  The centre meets itself once at r = 0. */
static void pair_counts(const gofr_grid *gr, double lx, double ly, double rmax, int nb,
                        uint64_t *hist, size_t stride)
{
  const osp_grid *g = &gr->g;
  const int ncx = g->nx, ncy = g->ny, ncz = g->nz, rz = gr->rz;
  const int nox = gr->nox, noy = gr->noy;
  const int *offx = gr->offx, *offy = gr->offy;
  const int ncell = g->ncell;
  const int *start = gr->start;
  const double *xs = gr->xs, *ys = gr->ys, *zs = gr->zs;
  const unsigned char *cen = gr->cen;
  const double dr = rmax / nb;
  const double rmax2 = rmax * rmax, idr = 1.0 / dr, ilx = 1.0 / lx, ily = 1.0 / ly,
               dnb = (double)nb;
#pragma omp parallel
  {
    int tid = 0;
#ifdef _OPENMP
    tid = omp_get_thread_num();
#endif
    uint64_t *hh = hist + (size_t)tid * stride;
#pragma omp for schedule(dynamic, 64)
    for (int c = 0; c < ncell; c++) {
      const int cz = c % ncz, cy = c / ncz % ncy, cx = c / (ncz * ncy); /* z fastest */
      const int z0 = cz - rz < 0 ? 0 : cz - rz, z1 = cz + rz >= ncz ? ncz - 1 : cz + rz;
      for (int i = start[c]; i < start[c + 1]; i++) {
        if (!cen[i]) continue;
        const double xi = xs[i], yi = ys[i], zi = zs[i];
        for (int a = 0; a < nox; a++) {
          const int nx = osp_grid_wrap(cx + offx[a], ncx);
          for (int b = 0; b < noy; b++) {
            const int ny = osp_grid_wrap(cy + offy[b], ncy);
            const size_t jb = (size_t)start[osp_grid_index(g, nx, ny, z0)],
                         je = (size_t)start[osp_grid_index(g, nx, ny, z1) + 1];
            /* bin indices of a block in a branch-free (vectorised) loop, pairs beyond rmax going
             * to the spill bin nb; then the histogram increments */
            for (size_t j0 = jb; j0 < je; j0 += GOFR_BLOCK) {
              const int m = je - j0 < GOFR_BLOCK ? (int)(je - j0) : GOFR_BLOCK;
              int kb[GOFR_BLOCK];
#pragma omp simd
              for (int t = 0; t < m; t++) {
                double dx = xs[j0 + t] - xi, dy = ys[j0 + t] - yi, dz = zs[j0 + t] - zi;
                dx -= lx * rint(dx * ilx);
                dy -= ly * rint(dy * ily);
                const double r2 = dx * dx + dy * dy + dz * dz;
                const double kd = sqrt(r2) * idr; /* clamped before the conversion to int */
                kb[t] = r2 < rmax2 ? (int)(kd < dnb ? kd : dnb) : nb;
              }
              for (int t = 0; t < m; t++)
                hh[kb[t]]++;
            }
          }
        }
      }
    }
  }
}

/* g(r) = count / ideal on the histogram of pair counts (the self pairs at r = 0 removed) and
 * the run's description, into out. */
static int gofr_finish(size_t n, const double *z, double lx, double ly, const osp_gofr_opts *o,
                       const gofr_grid *gr, size_t ncen, const uint64_t *hist, int nthreads,
                       size_t stride, osp_gofr *out)
{
  const int nb = o->nbins;
  const double rmax = o->rmax, dr = rmax / nb;
  for (int k = 0; k < nb; k++) {
    uint64_t s = 0;
    for (int t = 0; t < nthreads; t++)
      s += hist[(size_t)t * stride + k];
    if (k == 0) s -= ncen; /* every centre met itself at r = 0 */
    out->count[k] = (double)s / (double)ncen;
  }
  /* normalisation by the profile of an uncorrelated bed */
  OSP_TRY(gofr_ideal(n, z, gr->cen_in, ncen, o, lx * ly, out->ideal));
  for (int k = 0; k < nb; k++) {
    out->r[k] = (k + 0.5) * dr;
    out->g[k] = out->ideal[k] > 0 ? out->count[k] / out->ideal[k] : 0.0;
  }
  out->nbins = nb;
  out->rmax = rmax;
  out->dr = dr;
  out->ncentres = ncen;
  out->npoints = n;
  out->lx = lx;
  out->ly = ly;
  out->zlo = o->zlo;
  out->zhi = o->zhi;
  out->n_bulk = (double)ncen / (lx * ly * (o->zhi - o->zlo));
  return OSP_OK;
}

int osp_gofr_compute(size_t n, const double *x, const double *y, const double *z, double lx,
                     double ly, const osp_gofr_opts *o, osp_gofr *out)
{
  if (!out) return OSP_ERROR(OSP_EINVAL, "g(r): NULL output");
  memset(out, 0, sizeof *out);
  OSP_TRY(gofr_check(n, x, y, z, lx, ly, o));
  const int nb = o->nbins;
  gofr_grid gr;
  memset(&gr, 0, sizeof gr);
  OSP_TRY(grid_plan(n, z, lx, ly, o->rmax, &gr));

  gr.start = osp_alloc((size_t)gr.g.ncell + 1, sizeof *gr.start);
  gr.cellof = osp_alloc(n, sizeof *gr.cellof);
  gr.order = osp_alloc(n, sizeof *gr.order);
  gr.xs = osp_alloc(n, sizeof *gr.xs);
  gr.ys = osp_alloc(n, sizeof *gr.ys);
  gr.zs = osp_alloc(n, sizeof *gr.zs);
  gr.cen = osp_alloc(n, 1);
  gr.cen_in = osp_alloc(n, 1);
  int nthreads = 1;
#ifdef _OPENMP
  nthreads = omp_get_max_threads();
#endif
  const size_t stride = osp_padded_count((size_t)nb + 1, sizeof(uint64_t)); /* + spill bin */
  uint64_t *hist = osp_alloc((size_t)nthreads * stride, sizeof *hist);
  out->r = osp_alloc((size_t)nb, sizeof(double));
  out->g = osp_alloc((size_t)nb, sizeof(double));
  out->count = osp_alloc((size_t)nb, sizeof(double));
  out->ideal = osp_alloc((size_t)nb, sizeof(double));
  int st = OSP_OK;
  size_t ncen = 0;
  if (!gr.start || !gr.cellof || !gr.order || !gr.xs || !gr.ys || !gr.zs || !gr.cen ||
      !gr.cen_in || !hist || !out->r || !out->g || !out->count || !out->ideal)
    st = OSP_ERROR(OSP_ENOMEM, "g(r): out of memory for %zu points", n);
  if (!st) st = grid_fill(&gr, n, x, y, z, lx, ly, o, &ncen);
  if (!st) {
    pair_counts(&gr, lx, ly, o->rmax, nb, hist, stride);
    st = gofr_finish(n, z, lx, ly, o, &gr, ncen, hist, nthreads, stride, out);
  }
  grid_free(&gr);
  osp_free(&hist);
  if (st) osp_gofr_free(out);
  return st;
}

static int cmp_double(const void *a, const void *b)
{
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

int osp_gofr_surface(size_t n, const double *x, const double *y, const double *top, double xlo,
                     double ylo, double lx, double ly, double width, double *zsurf)
{
  if (!x || !y || !top || !zsurf || n == 0) return OSP_ERROR(OSP_EINVAL, "surface: no spheres");
  if (!(lx > 0 && ly > 0 && width > 0 && isfinite(lx) && isfinite(ly) && isfinite(width)))
    return OSP_ERROR(OSP_EINVAL, "surface: box %g x %g or column width %g not positive", lx, ly,
                     width);
  long nx = lround(lx / width), ny = lround(ly / width);
  if (nx < 1) nx = 1;
  if (ny < 1) ny = 1;
  if (nx * ny > 100000000L)
    return OSP_ERROR(OSP_ERANGE, "surface: %ld x %ld columns is too many", nx, ny);
  double *col = osp_alloc((size_t)(nx * ny), sizeof *col);
  if (!col) return OSP_ERROR(OSP_ENOMEM, "surface: out of memory");
  for (long c = 0; c < nx * ny; c++)
    col[c] = -INFINITY;
  for (size_t i = 0; i < n; i++) {
    long ix = (long)(wrap01(x[i] - xlo, lx) / lx * nx),
         iy = (long)(wrap01(y[i] - ylo, ly) / ly * ny);
    if (ix >= nx) ix = nx - 1;
    if (iy >= ny) iy = ny - 1;
    if (top[i] > col[ix * ny + iy]) col[ix * ny + iy] = top[i];
  }
  long m = 0;
  for (long c = 0; c < nx * ny; c++)
    if (col[c] > -INFINITY) col[m++] = col[c];
  qsort(col, (size_t)m, sizeof *col, cmp_double);
  *zsurf = m % 2 ? col[m / 2] : 0.5 * (col[m / 2 - 1] + col[m / 2]);
  osp_free(&col);
  return OSP_OK;
}

/* ============================================================================== S(q) */

struct osp_sq_plan {
  int ng;             //!< grid points per edge
  int nzc;            //!< ng/2 + 1 complex points along z
  int nshell;         //!< ng/2
  double lbox;        //!< cube edge [length]
  double h;           //!< grid spacing [length]
  double dq;          //!< shell width 2 pi / lbox [1/length]
  double *grid;       //!< ng^3 reals (fftw_malloc)
  fftw_complex *rhoq; //!< ng * ng * nzc complex (fftw_malloc)
  fftw_plan plan;     //!< r2c, planned once
  double *w2;         //!< per-axis sinc^4(pi k / ng) by grid index [ng]
  double *c1;         //!< per-axis 1 - (2/3) sin^2(pi k / ng) by grid index [ng]
  int *shell_of_k2;   //!< shell 1..nshell of |k|^2, 0 if none [3 (ng/2)^2 + 1]
  double *rows;       //!< per k_x plane: 3 nshell partial sums (weights, S, S^2)
  double *acc;        //!< 3 nshell accumulated sums over all samples
  double *qmean;      //!< mean |q| per shell [nshell]
  long *modes;        //!< independent modes per shell [nshell]
  int nsamples;       //!< samples added
  double npoints;     //!< points summed over samples
};

static int signed_k(int i, int ng)
{
  return i <= ng / 2 ? i : i - ng;
}

void osp_sq_plan_destroy(osp_sq_plan **pp)
{
  if (!pp || !*pp) return;
  osp_sq_plan *p = *pp;
  if (p->plan) fftw_destroy_plan(p->plan);
  if (p->grid) fftw_free(p->grid);
  if (p->rhoq) fftw_free(p->rhoq);
  osp_free(&p->w2);
  osp_free(&p->c1);
  osp_free(&p->shell_of_k2);
  osp_free(&p->rows);
  osp_free(&p->acc);
  osp_free(&p->qmean);
  osp_free(&p->modes);
  free(p);
  *pp = NULL;
}

int osp_sq_plan_create(osp_sq_plan **pp, int ng, double lbox, int rigor)
{
  if (!pp) return OSP_ERROR(OSP_EINVAL, "S(q): NULL plan pointer");
  *pp = NULL;
  if (ng < 4 || ng > 512 || ng % 2)
    return OSP_ERROR(OSP_EINVAL, "S(q): grid %d is not an even number in 4 .. 512", ng);
  if (!(isfinite(lbox) && lbox > 0))
    return OSP_ERROR(OSP_EINVAL, "S(q): box edge %g is not positive", lbox);
  if (rigor != OSP_SQ_MEASURE && rigor != OSP_SQ_ESTIMATE)
    return OSP_ERROR(OSP_EINVAL, "S(q): unknown planning rigor %d", rigor);
  osp_sq_plan *p = calloc(1, sizeof *p);
  if (!p) return OSP_ERROR(OSP_ENOMEM, "S(q): out of memory");
  p->ng = ng;
  p->nzc = ng / 2 + 1;
  p->nshell = ng / 2;
  p->lbox = lbox;
  p->h = lbox / ng;
  p->dq = 2 * OSP_PI / lbox;
  const size_t nreal = (size_t)ng * ng * ng, ncplx = (size_t)ng * ng * p->nzc;
  const int kmax2 = 3 * (ng / 2) * (ng / 2);
  p->grid = fftw_malloc(nreal * sizeof(double));
  p->rhoq = fftw_malloc(ncplx * sizeof(fftw_complex));
  p->w2 = osp_alloc((size_t)ng, sizeof(double));
  p->c1 = osp_alloc((size_t)ng, sizeof(double));
  p->shell_of_k2 = osp_alloc((size_t)kmax2 + 1, sizeof(int));
  p->rows = osp_alloc((size_t)ng * 3 * p->nshell, sizeof(double));
  p->acc = osp_alloc((size_t)3 * p->nshell, sizeof(double));
  p->qmean = osp_alloc((size_t)p->nshell, sizeof(double));
  p->modes = osp_alloc((size_t)p->nshell, sizeof(long));
  if (!p->grid || !p->rhoq || !p->w2 || !p->c1 || !p->shell_of_k2 || !p->rows || !p->acc ||
      !p->qmean || !p->modes) {
    osp_sq_plan_destroy(&p);
    return OSP_ERROR(OSP_ENOMEM, "S(q): out of memory for a %d^3 grid", ng);
  }
  p->plan = fftw_plan_dft_r2c_3d(ng, ng, ng, p->grid, p->rhoq,
                                 rigor == OSP_SQ_MEASURE ? FFTW_MEASURE : FFTW_ESTIMATE);
  if (!p->plan) {
    osp_sq_plan_destroy(&p);
    return OSP_ERROR(OSP_EFAILED, "S(q): FFTW could not plan a %d^3 r2c transform", ng);
  }
  for (int i = 0; i < ng; i++) {
    double xk = OSP_PI * signed_k(i, ng) / ng;
    double sinc = xk == 0 ? 1.0 : sin(xk) / xk;
    p->w2[i] = sinc * sinc * sinc * sinc;
    p->c1[i] = 1 - 2.0 / 3.0 * sin(xk) * sin(xk);
  }
  for (int k2 = 0; k2 <= kmax2; k2++) {
    int s = (int)floor(sqrt((double)k2) + 0.5);
    p->shell_of_k2[k2] = (k2 > 0 && s >= 1 && s <= p->nshell) ? s : 0;
  }
  /* shell geometry: mean |q| and number of independent modes (pairs q, -q) */
  double *wsum = calloc((size_t)p->nshell, sizeof *wsum);
  if (!wsum) {
    osp_sq_plan_destroy(&p);
    return OSP_ERROR(OSP_ENOMEM, "S(q): out of memory");
  }
  for (int ix = 0; ix < ng; ix++)
    for (int iy = 0; iy < ng; iy++)
      for (int iz = 0; iz < p->nzc; iz++) {
        int kx = signed_k(ix, ng), ky = signed_k(iy, ng), kz = iz;
        int sh = p->shell_of_k2[kx * kx + ky * ky + kz * kz];
        if (!sh) continue;
        double m = (iz == 0 || iz == ng / 2) ? 1 : 2;
        wsum[sh - 1] += m;
        p->qmean[sh - 1] += m * sqrt((double)(kx * kx + ky * ky + kz * kz)) * p->dq;
      }
  for (int s = 0; s < p->nshell; s++) {
    p->qmean[s] /= wsum[s];
    p->modes[s] = lround(0.5 * wsum[s]);
  }
  free(wsum);
  *pp = p;
  return OSP_OK;
}

void osp_sq_plan_fft(osp_sq_plan *p)
{
  if (p) fftw_execute(p->plan);
}

int osp_sq_plan_grid(const osp_sq_plan *p)
{
  return p ? p->ng : 0;
}

double osp_sq_plan_box(const osp_sq_plan *p)
{
  return p ? p->lbox : 0.0;
}

/* Coordinate relative to the cube, in grid units; -1 when outside. */
static double cube_coord(double v, double origin, double period, double lbox, double ih)
{
  double u = v - origin;
  if (period > 0) {
    u = fmod(u, period);
    if (u < 0) u += period;
  }
  if (!(u >= 0 && u < lbox)) return -1;
  return u * ih;
}

int osp_sq_add(osp_sq_plan *p, size_t n, const double *x, const double *y, const double *z,
               const double origin[3], const double period[3], size_t *used)
{
  if (used) *used = 0;
  if (!p || !x || !y || !z || !origin || !period)
    return OSP_ERROR(OSP_EINVAL, "S(q): NULL argument");
  for (int k = 0; k < 3; k++)
    if (!isfinite(origin[k]) || !isfinite(period[k]) || period[k] < 0)
      return OSP_ERROR(OSP_EINVAL, "S(q): bad origin or period along %c", "xyz"[k]);
  const int ng = p->ng, nzc = p->nzc, ns = p->nshell;
  const double ih = 1.0 / p->h;
  double *restrict grid = p->grid;
  memset(grid, 0, (size_t)ng * ng * ng * sizeof *grid);

  /* ---- cloud-in-cell deposit (serial: a few ns per point, negligible beside the FFT) */
  size_t nin = 0;
  for (size_t i = 0; i < n; i++) {
    double t[3] = {cube_coord(x[i], origin[0], period[0], p->lbox, ih),
                   cube_coord(y[i], origin[1], period[1], p->lbox, ih),
                   cube_coord(z[i], origin[2], period[2], p->lbox, ih)};
    if (t[0] < 0 || t[1] < 0 || t[2] < 0) continue;
    int i0[3], i1[3];
    double f[3];
    for (int k = 0; k < 3; k++) {
      int c = (int)t[k];
      f[k] = t[k] - c;
      if (c >= ng) {
        c = ng - 1;
        f[k] = 1;
      }
      i0[k] = c;
      i1[k] = c + 1 == ng ? 0 : c + 1;
    }
    for (int a = 0; a < 2; a++) {
      const size_t ia = (size_t)(a ? i1[0] : i0[0]);
      const double wa = a ? f[0] : 1 - f[0];
      for (int b = 0; b < 2; b++) {
        const size_t ib = (size_t)(b ? i1[1] : i0[1]);
        const double wb = wa * (b ? f[1] : 1 - f[1]);
        const size_t row = (ia * ng + ib) * ng;
        grid[row + i0[2]] += wb * (1 - f[2]);
        grid[row + i1[2]] += wb * f[2];
      }
    }
    nin++;
  }
  if (used) *used = nin;
  if (nin < 2) return OSP_ERROR(OSP_EINVAL, "S(q): only %zu point(s) inside the cube", nin);

  fftw_execute(p->plan);

  /* ---- shells: S = (|F|^2 / N - C1 + W^2) / W^2, per k_x plane, planes added in order */
  const double invn = 1.0 / (double)nin;
  fftw_complex *restrict rq = p->rhoq;
#pragma omp parallel for schedule(static)
  for (int ix = 0; ix < ng; ix++) {
    double *row = p->rows + (size_t)ix * 3 * ns;
    memset(row, 0, 3 * (size_t)ns * sizeof *row);
    const int kx = signed_k(ix, ng);
    for (int iy = 0; iy < ng; iy++) {
      const int ky = signed_k(iy, ng);
      const double w2xy = p->w2[ix] * p->w2[iy], c1xy = p->c1[ix] * p->c1[iy];
      for (int iz = 0; iz < nzc; iz++) {
        const int sh = p->shell_of_k2[kx * kx + ky * ky + iz * iz];
        if (!sh) continue;
        const size_t idx = ((size_t)ix * ng + iy) * nzc + iz;
        const double re = rq[idx][0], im = rq[idx][1];
        const double w2 = w2xy * p->w2[iz], c1 = c1xy * p->c1[iz];
        const double s = ((re * re + im * im) * invn - c1 + w2) / w2;
        const double m = (iz == 0 || iz == ng / 2) ? 1 : 2;
        row[sh - 1] += m;
        row[ns + sh - 1] += m * s;
        row[2 * ns + sh - 1] += m * s * s;
      }
    }
  }
  for (int ix = 0; ix < ng; ix++) {
    const double *row = p->rows + (size_t)ix * 3 * ns;
    for (int k = 0; k < 3 * ns; k++)
      p->acc[k] += row[k];
  }
  p->nsamples++;
  p->npoints += (double)nin;
  return OSP_OK;
}

void osp_sq_free(osp_sq *s)
{
  if (!s) return;
  osp_free(&s->q);
  osp_free(&s->s);
  osp_free(&s->err);
  osp_free(&s->modes);
  s->nshell = 0;
}

int osp_sq_result(const osp_sq_plan *p, osp_sq *out)
{
  if (!out) return OSP_ERROR(OSP_EINVAL, "S(q): NULL output");
  memset(out, 0, sizeof *out);
  if (!p) return OSP_ERROR(OSP_EINVAL, "S(q): NULL plan");
  if (p->nsamples == 0) return OSP_ERROR(OSP_EINVAL, "S(q): no sample has been added");
  const int ns = p->nshell;
  out->q = osp_alloc((size_t)ns, sizeof(double));
  out->s = osp_alloc((size_t)ns, sizeof(double));
  out->err = osp_alloc((size_t)ns, sizeof(double));
  out->modes = osp_alloc((size_t)ns, sizeof(long));
  if (!out->q || !out->s || !out->err || !out->modes) {
    osp_sq_free(out);
    return OSP_ERROR(OSP_ENOMEM, "S(q): out of memory");
  }
  for (int k = 0; k < ns; k++) {
    double w = p->acc[k], mean = p->acc[ns + k] / w, var = p->acc[2 * ns + k] / w - mean * mean;
    double indep = 0.5 * w > 1 ? 0.5 * w : 1;
    out->q[k] = p->qmean[k];
    out->s[k] = mean;
    out->err[k] = sqrt((var > 0 ? var : 0) / indep);
    out->modes[k] = p->modes[k];
  }
  out->nshell = ns;
  out->nsamples = p->nsamples;
  out->mean_points = p->npoints / p->nsamples;
  out->lbox = p->lbox;
  out->q_nyquist = OSP_PI * p->ng / p->lbox;
  return OSP_OK;
}

int osp_sq_bed_layout(double lx, double ly, double zlo, double zhi, osp_sq_layout *out)
{
  if (!out) return OSP_ERROR(OSP_EINVAL, "S(q): NULL layout");
  memset(out, 0, sizeof *out);
  if (!(lx > 0 && ly > 0 && isfinite(lx) && isfinite(ly) && isfinite(zlo) && isfinite(zhi) &&
        zhi > zlo))
    return OSP_ERROR(OSP_EINVAL, "S(q): bed %g x %g with slab [%g, %g] is empty", lx, ly, zlo, zhi);
  const double ext[3] = {lx, ly, zhi - zlo};
  double e = ext[0];
  for (int k = 1; k < 3; k++)
    if (ext[k] < e) e = ext[k];
  out->edge = e;
  for (int k = 0; k < 3; k++) {
    int c = (int)floor(ext[k] / e * (1 + 1e-12));
    if (c < 1) c = 1;
    if (c > 64) c = 64;
    out->count[k] = c;
    out->step[k] = ext[k] / c;
  }
  out->zlo = zlo;
  out->lx = lx;
  out->ly = ly;
  return OSP_OK;
}

int osp_sq_add_bed(osp_sq_plan *p, const osp_sq_layout *lay, size_t n, const double *x,
                   const double *y, const double *z, int *ncubes)
{
  if (ncubes) *ncubes = 0;
  if (!p || !lay) return OSP_ERROR(OSP_EINVAL, "S(q): NULL argument");
  if (fabs(lay->edge - p->lbox) > 1e-12 * lay->edge)
    return OSP_ERROR(OSP_EINVAL, "S(q): layout edge %g differs from the plan's box %g", lay->edge,
                     p->lbox);
  const double period[3] = {lay->lx, lay->ly, 0};
  for (int i = 0; i < lay->count[0]; i++)
    for (int j = 0; j < lay->count[1]; j++)
      for (int k = 0; k < lay->count[2]; k++) {
        const double origin[3] = {i * lay->step[0], j * lay->step[1], lay->zlo + k * lay->step[2]};
        OSP_TRY(osp_sq_add(p, n, x, y, z, origin, period, NULL));
        if (ncubes) (*ncubes)++;
      }
  return OSP_OK;
}

int osp_sq_from_gofr(const osp_gofr *g, double n, int window, int nq, const double *q, double *s)
{
  if (!g || !g->g || !q || !s || nq < 0) return OSP_ERROR(OSP_EINVAL, "S(q) from g: NULL argument");
  if (!(isfinite(n) && n > 0))
    return OSP_ERROR(OSP_EINVAL, "S(q) from g: density %g is not positive", n);
  for (int j = 0; j < nq; j++) {
    double sum = 0;
    for (int k = 0; k < g->nbins; k++) {
      const double r = g->r[k];
      double m = 1;
      if (window) {
        double u = OSP_PI * r / g->rmax;
        m = sin(u) / u;
      }
      const double qr = q[j] * r;
      const double sinc = qr == 0 ? 1.0 : sin(qr) / qr;
      sum += r * r * (g->g[k] - 1) * sinc * m;
    }
    s[j] = 1 + 4 * OSP_PI * n * sum * g->dr;
  }
  return OSP_OK;
}

/* Vertex of the parabola through three points with x0 < x1 < x2 (the middle point if the
 * parabola opens upwards or its vertex falls outside [x0, x2]); *ymax receives its height. */
static double parabola_vertex(double x0, double y0, double x1, double y1, double x2, double y2,
                              double *ymax)
{
  /* Newton form: y = y0 + d0 (x - x0) + a (x - x0)(x - x1) */
  const double d0 = (y1 - y0) / (x1 - x0), d1 = (y2 - y1) / (x2 - x1);
  const double a = (d1 - d0) / (x2 - x0);
  *ymax = y1;
  if (!(a < 0)) return x1;
  const double xv = 0.5 * (x0 + x1) - d0 / (2 * a);
  if (xv < x0 || xv > x2) return x1;
  *ymax = y0 + d0 * (xv - x0) + a * (xv - x0) * (xv - x1);
  return xv;
}

int osp_sq_compare(const osp_sq *sq, const osp_gofr *g, double n, int window, double q_lo,
                   double q_hi, double *s_g, osp_sq_agreement *out)
{
  if (!sq || !g || !out || sq->nshell < 1)
    return OSP_ERROR(OSP_EINVAL, "S(q) compare: NULL argument");
  memset(out, 0, sizeof *out);
  if (!(q_lo < q_hi))
    return OSP_ERROR(OSP_EINVAL, "S(q) compare: empty q range [%g, %g]", q_lo, q_hi);
  const int ns = sq->nshell;
  double *sg = osp_alloc((size_t)ns, sizeof *sg);
  if (!sg) return OSP_ERROR(OSP_ENOMEM, "S(q) compare: out of memory");
  int st = osp_sq_from_gofr(g, n, window, ns, sq->q, sg);
  if (st) {
    osp_free(&sg);
    return st;
  }
  double ss = 0, mx = 0;
  int cnt = 0, kpk = -1;
  for (int k = 0; k < ns; k++) {
    if (sq->q[k] < q_lo || sq->q[k] > q_hi) continue;
    double d = sq->s[k] - sg[k];
    ss += d * d;
    if (fabs(d) > mx) mx = fabs(d);
    cnt++;
    if (kpk < 0 || sq->s[k] > sq->s[kpk]) kpk = k;
  }
  if (s_g) memcpy(s_g, sg, (size_t)ns * sizeof *sg);
  osp_free(&sg);
  if (cnt == 0)
    return OSP_ERROR(OSP_EINVAL, "S(q) compare: no FFT shell in q range [%g, %g]", q_lo, q_hi);
  out->q_lo = q_lo;
  out->q_hi = q_hi;
  out->nshells = cnt;
  out->rms = sqrt(ss / cnt);
  out->max_abs = mx;
  out->q_peak_fft = sq->q[kpk];
  out->s_peak_fft = sq->s[kpk];
  if (kpk > 0 && kpk < ns - 1 && sq->s[kpk] >= sq->s[kpk - 1] && sq->s[kpk] >= sq->s[kpk + 1])
    out->q_peak_fft = parabola_vertex(sq->q[kpk - 1], sq->s[kpk - 1], sq->q[kpk], sq->s[kpk],
                                      sq->q[kpk + 1], sq->s[kpk + 1], &out->s_peak_fft);

  /* S_from_g on a fine grid (1/20 of the shell width) */
  const double dq = 2 * OSP_PI / sq->lbox / 20;
  int nf = (int)ceil((q_hi - q_lo) / dq) + 1;
  if (nf < 3) nf = 3;
  if (nf > 100000) nf = 100000;
  double *qf = osp_alloc((size_t)nf, sizeof *qf), *sf = osp_alloc((size_t)nf, sizeof *sf);
  if (!qf || !sf) {
    osp_free(&qf);
    osp_free(&sf);
    return OSP_ERROR(OSP_ENOMEM, "S(q) compare: out of memory");
  }
  for (int j = 0; j < nf; j++)
    qf[j] = q_lo + (q_hi - q_lo) * j / (nf - 1);
  st = osp_sq_from_gofr(g, n, window, nf, qf, sf);
  if (!st) {
    int jp = 0;
    for (int j = 1; j < nf; j++)
      if (sf[j] > sf[jp]) jp = j;
    out->q_peak_g = qf[jp];
    out->s_peak_g = sf[jp];
    if (jp > 0 && jp < nf - 1)
      out->q_peak_g = parabola_vertex(qf[jp - 1], sf[jp - 1], qf[jp], sf[jp], qf[jp + 1],
                                      sf[jp + 1], &out->s_peak_g);
  }
  osp_free(&qf);
  osp_free(&sf);
  return st;
}
