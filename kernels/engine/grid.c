/** \file grid.c  Uniform cell grid: geometry, neighbour offsets, binning (see grid.h).
 *
 * Geometry.  Along x and y the box [0, lx) x [0, ly) is cut into n = floor(l / edge) cells
 * (at least 1, at most a cap) of width l / n, so that every cell is at least `edge` wide
 * whenever the box is, and a periodic box is tiled exactly.  Along z, which is open, the
 * layers either have the edge itself and cover [zlo, zhi] from zlo (floor((zhi - zlo) / edge)
 * + 1 layers: the top point is in the top layer, the layers follow a bed as it grows or
 * settles) or fill [zlo, zhi] exactly as x and y do.  A point's cell is floor(coordinate /
 * width), wrapped on a periodic axis and clamped on an open one, so a point outside the grid
 * belongs to the nearest cell; with the grid's cells no narrower than a search radius r, the
 * points within r of a point lie in the 3 x 3 x 3 cells around its own (more cells when the
 * edge is a fraction of r).
 *
 * Offsets.  Along a periodic axis of fewer than 2 range + 1 cells the offsets -range .. range
 * name some cells twice (with 2 cells, -1 and +1 are the same neighbour); the distinct ones are
 * every cell of the axis, 0 .. n - 1 from the point's own, so that each pair is met once.
 *
 * Binning.  A counting sort: count the points of each cell, prefix-sum the counts into
 * start[], then place the points in increasing index, so the order is stable and the result
 * the same however the points were produced.  No cell has a fixed capacity.  Linked cells
 * (head/next) hold points added one at a time, as when each placed particle must be found by
 * the next trial. */
#include "ospack/grid.h"

#include "ospack/error.h"

#include <limits.h>
#include <string.h>

/* Cells a grid may have: start[] of ncell + 1 entries is indexed by int. */
#define GRID_MAX_CELLS ((double)INT_MAX - 1.0)

int osp_grid_ncells(double len, double edge, int nmax)
{
  const double f = floor(len / edge);
  if (!(f >= 1.0)) return 1;
  return f >= (double)nmax ? nmax : (int)f;
}

/* Set nz layers of edge cz from zlo, unless the grid would have more than max_cells. */
static int set_layers(osp_grid *g, const char *what, double zlo, double nz, double cz,
                      double max_cells)
{
  const double m = nz * g->nx * g->ny;
  if (m > max_cells || m > GRID_MAX_CELLS)
    return OSP_ERROR(OSP_ERANGE, "%s of %d x %d x %.4g cells is more than %.4g", what, g->nx, g->ny,
                     nz, max_cells < GRID_MAX_CELLS ? max_cells : GRID_MAX_CELLS);
  g->z0 = zlo;
  g->nz = (int)nz;
  g->cz = cz;
  g->ncell = g->nx * g->ny * g->nz;
  return OSP_OK;
}

int osp_grid_plan(osp_grid *g, const char *what, double lx, double ly, int periodic,
                  double edge, int nmax, osp_grid_order order, double max_cells)
{
  if (!(isfinite(lx) && lx > 0 && isfinite(ly) && ly > 0 && isfinite(edge) && edge > 0))
    return OSP_ERROR(OSP_EINVAL, "%s: box %g x %g m and cell edge %g m must be positive", what,
                     lx, ly, edge);
  if (nmax < 1) return OSP_ERROR(OSP_EINVAL, "%s: at most %d cells per direction", what, nmax);
  memset(g, 0, sizeof *g);
  g->lx = lx;
  g->ly = ly;
  g->periodic = periodic;
  g->order = order;
  g->nx = osp_grid_ncells(lx, edge, nmax);
  g->ny = osp_grid_ncells(ly, edge, nmax);
  g->cx = lx / g->nx;
  g->cy = ly / g->ny;
  return set_layers(g, what, 0.0, 1.0, edge, max_cells);
}

int osp_grid_cover_z(osp_grid *g, const char *what, double zlo, double zhi, double edge,
                     double max_cells)
{
  if (!(isfinite(zlo) && isfinite(zhi) && zhi >= zlo && isfinite(edge) && edge > 0))
    return OSP_ERROR(OSP_EINVAL, "%s: z range [%g, %g] m or layer edge %g m", what, zlo, zhi, edge);
  return set_layers(g, what, zlo, floor((zhi - zlo) / edge) + 1.0, edge, max_cells);
}

int osp_grid_fit_z(osp_grid *g, const char *what, double zlo, double zhi, double edge, int nmax,
                   double max_cells)
{
  if (!(isfinite(zlo) && isfinite(zhi) && zhi >= zlo && isfinite(edge) && edge > 0 && nmax >= 1))
    return OSP_ERROR(OSP_EINVAL, "%s: z range [%g, %g] m or layer edge %g m", what, zlo, zhi, edge);
  const double span = zhi - zlo;
  const int nz = osp_grid_ncells(span, edge, nmax);
  return set_layers(g, what, zlo, nz, span > 0 ? span / nz : edge, max_cells);
}

int osp_grid_offsets(int n, int range, int periodic, int *off)
{
  int m = 0;
  if (periodic && 2 * range + 1 > n)
    for (int d = 0; d < n; d++) off[m++] = d;
  else
    for (int d = -range; d <= range; d++) off[m++] = d;
  return m;
}

/* From the counts of each cell in start[c + 1]: the offsets, and the points placed in
 * increasing index (start shifted by one is the running cursor of each cell, then restored). */
static void place(int ncell, const int *cell, int n, int *start, int *order)
{
  for (int c = 0; c < ncell; c++) start[c + 1] += start[c];
  for (int i = 0; i < n; i++) order[start[cell[i]]++] = i;
  for (int c = ncell; c > 0; c--) start[c] = start[c - 1];
  start[0] = 0;
}

void osp_grid_sort(const osp_grid *g, const int *cell, int n, int *start, int *order)
{
  memset(start, 0, (size_t)(g->ncell + 1) * sizeof *start);
  for (int i = 0; i < n; i++) start[cell[i] + 1]++;
  place(g->ncell, cell, n, start, order);
}

void osp_grid_bin(const osp_grid *g, const double *x, const double *y, const double *z, int n,
                  int *cell, int *start, int *order)
{
  const osp_grid gl = *g; /* a local copy: the stores into cell[] cannot alias it */
  for (int i = 0; i < n; i++) cell[i] = osp_grid_cell(&gl, x[i], y[i], z[i]);
  osp_grid_sort(&gl, cell, n, start, order);
}

void osp_grid_link_clear(const osp_grid *g, int *head)
{
  for (int c = 0; c < g->ncell; c++) head[c] = -1;
}
