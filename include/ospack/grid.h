/** \file grid.h  Uniform cell grid over a box periodic in x and y (or clamped to it), open in z:
 *  the cells per direction, the cell of a point, the distinct neighbour offsets along an axis,
 *  and binning (a stable counting sort, or one point at a time into linked lists).  The
 *  neighbour list and the phi measurement (cells.c, phi.c), the insertion (insert.c) and g(r)
 *  (structure.c) use it. */
#ifndef OSPACK_GRID_H
#define OSPACK_GRID_H

#include <math.h>

/** The order of the cells in memory: which direction's cells are consecutive. */
typedef enum osp_grid_order {
  OSP_GRID_XFAST = 0, //!< cell (iz ny + iy) nx + ix: an x row of cells is one run
  OSP_GRID_ZFAST = 1, //!< cell (ix ny + iy) nz + iz: a z column of cells is one run
} osp_grid_order;

typedef struct osp_grid {
  double lx, ly;        //!< box lengths [m] (x and y periods when `periodic`)
  int periodic;         //!< 1: cell coordinates wrap in x and y; 0: clamped to [0, lx) x [0, ly)
  osp_grid_order order; //!< memory order of the cells
  int nx, ny, nz;       //!< cells per direction
  double cx, cy, cz;    //!< cell edges [m]
  double z0;            //!< bottom of the grid [m]
  int ncell;            //!< nx ny nz
} osp_grid;

/** Cells along a length for a smallest edge: floor(len / edge), at least 1, at most nmax. */
int osp_grid_ncells(double len, double edge, int nmax);

/** Plan the x and y cells of a grid over [0, lx) x [0, ly): nx = osp_grid_ncells(lx, edge,
 *  nmax) cells of edge lx / nx (likewise y), one z layer of edge `edge` from z = 0 until
 *  osp_grid_cover_z or osp_grid_fit_z.  OSP_EINVAL for a box or edge that is not positive and
 *  finite, OSP_ERANGE (naming `what`) when nx ny exceeds max_cells. */
int osp_grid_plan(osp_grid *g, const char *what, double lx, double ly, int periodic,
                  double edge, int nmax, osp_grid_order order, double max_cells);

/** The z layers that cover [zlo, zhi] with cells of edge `edge` from zlo:
 *  nz = floor((zhi - zlo) / edge) + 1, so that a point at zhi lies in the top layer.
 *  OSP_ERANGE (naming `what`) when the grid would exceed max_cells. */
int osp_grid_cover_z(osp_grid *g, const char *what, double zlo, double zhi, double edge,
                     double max_cells);

/** The z layers that fill [zlo, zhi] exactly, as x and y fill the box:
 *  nz = osp_grid_ncells(zhi - zlo, edge, nmax) of edge (zhi - zlo) / nz (`edge` when zhi =
 *  zlo); a point at zhi is clamped into the top layer.  OSP_ERANGE as osp_grid_cover_z. */
int osp_grid_fit_z(osp_grid *g, const char *what, double zlo, double zhi, double edge, int nmax,
                   double max_cells);

/** i modulo n in [0, n). */
static inline int osp_grid_wrap(int i, int n)
{
  i %= n;
  return i < 0 ? i + n : i;
}

/** The cell coordinate i + d along an axis of n cells: wrapped when periodic, -1 when it
 *  falls outside an open axis. */
static inline int osp_grid_step(int i, int d, int n, int periodic)
{
  const int k = i + d;
  if (periodic) return osp_grid_wrap(k, n);
  return k >= 0 && k < n ? k : -1;
}

/** Cell coordinates of a point: floor(x / cx) wrapped in x when periodic, clamped when not
 *  (likewise y); floor((z - z0) / cz) clamped to the layers. */
static inline void osp_grid_coords(const osp_grid *g, double x, double y, double z, int *ix,
                                   int *iy, int *iz)
{
  int i = (int)floor(x / g->cx), j = (int)floor(y / g->cy), k = (int)floor((z - g->z0) / g->cz);
  if (g->periodic) {
    i = osp_grid_wrap(i, g->nx);
    j = osp_grid_wrap(j, g->ny);
  } else {
    i = i < 0 ? 0 : (i >= g->nx ? g->nx - 1 : i);
    j = j < 0 ? 0 : (j >= g->ny ? g->ny - 1 : j);
  }
  k = k < 0 ? 0 : (k >= g->nz ? g->nz - 1 : k);
  *ix = i;
  *iy = j;
  *iz = k;
}

/** Index of the cell (ix, iy, iz) in the grid's order. */
static inline int osp_grid_index(const osp_grid *g, int ix, int iy, int iz)
{
  return g->order == OSP_GRID_ZFAST ? (ix * g->ny + iy) * g->nz + iz
                                    : (iz * g->ny + iy) * g->nx + ix;
}

/** Index of the cell that holds a point (osp_grid_coords, then osp_grid_index). */
static inline int osp_grid_cell(const osp_grid *g, double x, double y, double z)
{
  int ix, iy, iz;
  osp_grid_coords(g, x, y, z, &ix, &iy, &iz);
  return osp_grid_index(g, ix, iy, iz);
}

/** The distinct neighbour-cell offsets within +-range along an axis of n cells, into off[]
 *  (room for 2 range + 1); returns their number.  An open axis, or a periodic one of at least
 *  2 range + 1 cells: -range .. range (the caller drops the cells outside an open axis, see
 *  osp_grid_step).  A periodic axis of fewer cells, which the range wraps around: every cell
 *  once, as the offsets 0 .. n - 1. */
int osp_grid_offsets(int n, int range, int periodic, int *off);

/** Bin n points by a counting sort: cell[i] the cell of point i, start[c] .. start[c + 1] - 1
 *  the positions in order[] of the points of cell c (start has ncell + 1 entries), stable: the
 *  points of a cell in increasing index. */
void osp_grid_bin(const osp_grid *g, const double *x, const double *y, const double *z, int n,
                  int *cell, int *start, int *order);

/** The counting sort of osp_grid_bin for cells the caller has computed (cell[i] in
 *  [0, ncell)). */
void osp_grid_sort(const osp_grid *g, const int *cell, int n, int *start, int *order);

/** Linked cells, filled one point at a time (the points already placed, while more are
 *  added): head[c] is the last point added to cell c (-1: none), next[i] the point added to
 *  i's cell before i (-1: none).  Empty every cell of head[ncell]. */
void osp_grid_link_clear(const osp_grid *g, int *head);

/** Add point i at (x, y, z) to its cell's list. */
static inline void osp_grid_link(const osp_grid *g, int *head, int *next, int i, double x,
                                 double y, double z)
{
  const int c = osp_grid_cell(g, x, y, z);
  next[i] = head[c];
  head[c] = i;
}

#endif
