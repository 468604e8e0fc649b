/** \file cells.c  Linked cells and the full neighbour list.
 *
 * The grid has ncx = floor(lx / rcut) cells across x (so every cell edge is >= rcut) and
 * likewise in y; in z the grid spans the current [zmin, zmax] of the spheres in cells of edge
 * rcut, re-sized at every binning so a growing or collapsing bed never overflows it.  Binning
 * is a counting sort (cell_start/sorted, CSR), stable in sphere index, so the neighbour order
 * and therefore every force sum is deterministic and independent of the thread count.
 *
 * A pair (i, j), i < j, of different bodies is listed once when |xi - xj| < ri + rj + skin
 * under the minimum image in x and y.  That is enough while no sphere has moved more than skin/2 since
 * the build (the caller checks).  Correctness of the 27-cell stencil needs ncx, ncy >= 2
 * (box at least twice the cutoff); with 2 cells the +1 and -1 neighbours coincide and are
 * visited once. */
#include "ospack/real.h"
#include "ospack/cells.h"

#include "ospack/alloc.h"
#include "ospack/error.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

int osp_cells_plan(osp_cells **out, double lx, double ly, int periodic, double rcut)
{
  *out = NULL;
  if (!(rcut > 0) || !(lx > 0) || !(ly > 0))
    return OSP_ERROR(OSP_EINVAL, "cell grid needs a positive box and cutoff");
  int ncx = (int)floor(lx / rcut), ncy = (int)floor(ly / rcut);
  if (periodic && (ncx < 2 || ncy < 2))
    return OSP_ERROR(OSP_ERANGE,
                     "box %.4g x %.4g m is smaller than twice the contact range %.4g m",
                     lx, ly, rcut);
  if (ncx < 1) ncx = 1;
  if (ncy < 1) ncy = 1;
  if ((double)ncx * ncy > 1e8) return OSP_ERROR(OSP_ERANGE, "cell grid too large");
  osp_cells *c = calloc(1, sizeof *c);
  if (!c) return OSP_ERROR(OSP_ENOMEM, "out of memory for the cell grid");
  c->lx = lx;
  c->ly = ly;
  c->periodic = periodic;
  c->rcut = rcut;
  c->ncx = ncx;
  c->ncy = ncy;
  c->cx = lx / ncx;
  c->cy = ly / ncy;
  c->cz = rcut;
  *out = c;
  return OSP_OK;
}

void osp_cells_destroy(osp_cells **cells)
{
  osp_cells *c = *cells;
  if (!c) return;
  osp_free(&c->cell_start);
  osp_free(&c->cell_of);
  osp_free(&c->sorted);
  free(c);
  *cells = NULL;
}

static inline int wrap_index(int i, int n)
{
  i %= n;
  return i < 0 ? i + n : i;
}

void osp_cells_coords(const osp_cells *c, double x, double y, double z, int *ix, int *iy, int *iz)
{
  int i = (int)floor(x / c->cx), j = (int)floor(y / c->cy), k = (int)floor((z - c->zlo) / c->cz);
  if (c->periodic) {
    i = wrap_index(i, c->ncx);
    j = wrap_index(j, c->ncy);
  } else {
    i = i < 0 ? 0 : (i >= c->ncx ? c->ncx - 1 : i);
    j = j < 0 ? 0 : (j >= c->ncy ? c->ncy - 1 : j);
  }
  k = k < 0 ? 0 : (k >= c->ncz ? c->ncz - 1 : k);
  *ix = i;
  *iy = j;
  *iz = k;
}

int osp_cells_bin(osp_cells *c, const double *x, const double *y, const double *z, int n)
{
  double zmin = INFINITY, zmax = -INFINITY;
  for (int i = 0; i < n; i++) {
    zmin = fmin(zmin, z[i]);
    zmax = fmax(zmax, z[i]);
  }
  if (n == 0) zmin = zmax = 0.0;
  if (!isfinite(zmin) || !isfinite(zmax))
    return OSP_ERROR(OSP_EUNSTABLE, "sphere positions are not finite");
  double nz = floor((zmax - zmin) / c->cz) + 1.0;
  if (nz * c->ncx * c->ncy > 2e8)
    return OSP_ERROR(OSP_EUNSTABLE, "spheres spread over %.3g m in z: the grid would need %.3g cells",
                     zmax - zmin, nz * c->ncx * c->ncy);
  c->zlo = zmin;
  c->ncz = (int)nz;
  c->ncell = c->ncx * c->ncy * c->ncz;
  if (c->ncell + 1 > c->cap_cell) {
    osp_free(&c->cell_start);
    c->cap_cell = c->ncell + 1 + c->ncell / 4;
    c->cell_start = osp_alloc((size_t)c->cap_cell, sizeof(int));
    if (!c->cell_start) return OSP_ERROR(OSP_ENOMEM, "out of memory for %d cells", c->ncell);
  }
  if (n > c->cap_sph) {
    osp_free(&c->cell_of);
    osp_free(&c->sorted);
    c->cap_sph = n;
    c->cell_of = osp_alloc((size_t)n, sizeof(int));
    c->sorted = osp_alloc((size_t)n, sizeof(int));
    if (!c->cell_of || !c->sorted) return OSP_ERROR(OSP_ENOMEM, "out of memory binning %d spheres", n);
  }
  int *start = c->cell_start;
  memset(start, 0, (size_t)(c->ncell + 1) * sizeof(int));
  for (int i = 0; i < n; i++) {
    int ix, iy, iz;
    osp_cells_coords(c, x[i], y[i], z[i], &ix, &iy, &iz);
    int cell = (iz * c->ncy + iy) * c->ncx + ix;
    c->cell_of[i] = cell;
    start[cell + 1]++;
  }
  for (int k = 0; k < c->ncell; k++) start[k + 1] += start[k];
  /* stable fill: use cell_start shifted by one as the running cursor, then restore */
  for (int i = 0; i < n; i++) c->sorted[start[c->cell_of[i]]++] = i;
  for (int k = c->ncell; k > 0; k--) start[k] = start[k - 1];
  start[0] = 0;
  return OSP_OK;
}

int osp_neigh_create(osp_neigh **out, double skin)
{
  osp_neigh *nl = calloc(1, sizeof *nl);
  if (!nl) return OSP_ERROR(OSP_ENOMEM, "out of memory for the neighbour list");
  nl->skin = skin;
  *out = nl;
  return OSP_OK;
}

void osp_neigh_destroy(osp_neigh **nlp)
{
  osp_neigh *nl = *nlp;
  if (!nl) return;
  osp_free(&nl->start);
  osp_free(&nl->list);
  osp_free(&nl->pi);
  osp_free(&nl->tstart);
  osp_free(&nl->tlist);
  osp_free(&nl->pf);
  free(nl);
  *nlp = NULL;
}

/* Offsets of the distinct neighbour cells along one axis of n cells. */
static int axis_offsets(int n, int periodic, int off[3])
{
  if (!periodic || n >= 3) {
    off[0] = -1;
    off[1] = 0;
    off[2] = 1;
    return 3;
  }
  off[0] = 0;
  if (n == 2) {
    off[1] = 1;
    return 2;
  }
  return 1;
}

/* Visit the candidate neighbours of sphere i; `fill` NULL counts. */
static int scan_sphere(const osp_cells *c, int i, const double *x, const double *y,
                       const double *z, const double *r, const int *body, double skin,
                       int *fill)
{
  const int *cs = c->cell_start, *sorted = c->sorted;
  int cell = c->cell_of[i];
  int ix = cell % c->ncx, iy = (cell / c->ncx) % c->ncy, iz = cell / (c->ncx * c->ncy);
  int ox[3], oy[3], nox = axis_offsets(c->ncx, c->periodic, ox),
                    noy = axis_offsets(c->ncy, c->periodic, oy);
  const double lx = c->periodic ? c->lx : 0.0, ly = c->periodic ? c->ly : 0.0;
  const double ilx = c->periodic ? 1.0 / c->lx : 0.0, ily = c->periodic ? 1.0 / c->ly : 0.0;
  const double xi = x[i], yi = y[i], zi = z[i], ri = r[i];
  const int bi = body[i];
  int cnt = 0;
  for (int dz = -1; dz <= 1; dz++) {
    int kz = iz + dz;
    if (kz < 0 || kz >= c->ncz) continue;
    for (int b = 0; b < noy; b++) {
      int ky = iy + oy[b];
      if (c->periodic) ky = wrap_index(ky, c->ncy);
      else if (ky < 0 || ky >= c->ncy) continue;
      for (int a = 0; a < nox; a++) {
        int kx = ix + ox[a];
        if (c->periodic) kx = wrap_index(kx, c->ncx);
        else if (kx < 0 || kx >= c->ncx) continue;
        int cc = (kz * c->ncy + ky) * c->ncx + kx;
        for (int p = cs[cc]; p < cs[cc + 1]; p++) {
          int j = sorted[p];
          if (j <= i || body[j] == bi) continue;
          double dx = xi - x[j], dy = yi - y[j], dzz = zi - z[j];
          dx -= lx * rint(dx * ilx);
          dy -= ly * rint(dy * ily);
          double rc = ri + r[j] + skin;
          if (dx * dx + dy * dy + dzz * dzz < rc * rc) {
            if (fill) fill[cnt] = j;
            cnt++;
          }
        }
      }
    }
  }
  return cnt;
}

int osp_neigh_build(osp_neigh *nl, osp_cells *c, const double *x, const double *y,
                    const double *z, const double *r, const int *body, int n)
{
  OSP_TRY(osp_cells_bin(c, x, y, z, n));
  if (n + 1 > nl->cap_n) {
    osp_free(&nl->start);
    osp_free(&nl->tstart);
    nl->cap_n = n + 1;
    nl->start = osp_alloc((size_t)nl->cap_n, sizeof(int));
    nl->tstart = osp_alloc((size_t)nl->cap_n, sizeof(int));
    if (!nl->start || !nl->tstart) return OSP_ERROR(OSP_ENOMEM, "out of memory for the neighbour list");
  }
  int *start = nl->start;
  const double skin = nl->skin;
#pragma omp parallel for schedule(static) if (n > OSP_PAR_MIN)
  for (int i = 0; i < n; i++) start[i + 1] = scan_sphere(c, i, x, y, z, r, body, skin, NULL);
  start[0] = 0;
  for (int i = 0; i < n; i++) {
    if (start[i + 1] > 0x7fffffff - start[i])
      return OSP_ERROR(OSP_ERANGE, "neighbour list overflows 2^31 entries");
    start[i + 1] += start[i];
  }
  size_t total = (size_t)start[n];
  if (total > nl->cap) {
    osp_free(&nl->list);
    osp_free(&nl->pi);
    osp_free(&nl->tlist);
      osp_free(&nl->pf);
    nl->cap = total + total / 8 + 64;
    nl->list = osp_alloc(nl->cap, sizeof(int));
    nl->pi = osp_alloc(nl->cap, sizeof(int));
    nl->tlist = osp_alloc(nl->cap, sizeof(int));
    nl->pf = osp_alloc(3 * nl->cap, sizeof(double));
    if (!nl->list || !nl->pi || !nl->tlist || !nl->pf) {
      nl->cap = 0;
      return OSP_ERROR(OSP_ENOMEM, "out of memory for %zu neighbour pairs", total);
    }
  }
  int *list = nl->list, *pi = nl->pi;
#pragma omp parallel for schedule(static) if (n > OSP_PAR_MIN)
  for (int i = 0; i < n; i++) {
    scan_sphere(c, i, x, y, z, r, body, skin, list + start[i]);
    for (int k = start[i]; k < start[i + 1]; k++) pi[k] = i;
  }
  /* transposed index: counting sort of the pairs by second member (stable) */
  int *ts = nl->tstart;
  for (int i = 0; i <= n; i++) ts[i] = 0;
  for (size_t k = 0; k < total; k++) ts[list[k] + 1]++;
  for (int i = 0; i < n; i++) ts[i + 1] += ts[i];
  for (size_t k = 0; k < total; k++) nl->tlist[ts[list[k]]++] = (int)k;
  for (int i = n; i > 0; i--) ts[i] = ts[i - 1];
  ts[0] = 0;
  nl->npairs = total;
  nl->n = n;
  nl->builds++;
  return OSP_OK;
}
