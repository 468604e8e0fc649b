/** \file cells.h  Linked-cell grid (edge >= largest contact distance + skin) and the half
 *  neighbour list it builds; periodic in x and y, open in z. */
#ifndef OSPACK_CELLS_H
#define OSPACK_CELLS_H

#include "ospack/grid.h"

#include <stddef.h>

typedef struct osp_cells {
  osp_grid grid;      //!< the box, cells of edge >= rcut in x fastest order (grid.h); nz
                      //!< follows the bed at each binning
  double rcut;        //!< smallest allowed cell edge [m]
  int cap_cell;       //!< allocated cells
  int *cell_start;    //!< [ncell + 1] first index into `sorted` of each cell
  int cap_sph;        //!< allocated spheres
  int *cell_of;       //!< [n] cell of each sphere
  int *sorted;        //!< [n] sphere indices in cell order (stable)
} osp_cells;

/** Plan a grid for a box and a cutoff (plan once, bin every rebuild). */
int osp_cells_plan(osp_cells **cells, double lx, double ly, int periodic, double rcut);

void osp_cells_destroy(osp_cells **cells);

/** Bin n points; the z range is taken from the points. */
int osp_cells_bin(osp_cells *c, const double *x, const double *y, const double *z, int n);

/** Half neighbour list: every pair (i, j), i < j, of spheres of different bodies with
 *  |xi - xj| < ri + rj + skin (minimum image), once.  Stored by first member (CSR: the pairs
 *  of sphere i are [start[i], start[i+1]), second members in list[]), with the first member
 *  of each pair in pi[] (so the candidate scan can run flat over all pairs).  The pair loop's
 *  candidates and thread plan drawn from it are an osp_pairplan (contact.h). */
typedef struct osp_neigh {
  int n;              //!< spheres listed
  int *start;         //!< [n + 1] pair offsets by first member
  int *list;          //!< [npairs] second member of each pair
  int *pi;            //!< [npairs] first member of each pair
  size_t npairs;      //!< pairs listed
  size_t cap;         //!< allocated pairs
  int cap_n;          //!< allocated entries of start
  double skin;        //!< skin [m]
  long builds;        //!< number of builds so far
  /* scratch of the build */
  int cap_g;          //!< allocated cell-ordered entries
  double *gx, *gy, *gz, *gr; //!< [n] sphere data in cell order (the candidates of a row are contiguous)
  int *gb, *gid;      //!< [n] body and sphere index in cell order
  int nbuf;           //!< per-thread pair buffers allocated
  int **buf;          //!< [nbuf] a thread's pairs before they are copied into list
  size_t *bufcap;     //!< [nbuf] their capacities (entries)
} osp_neigh;

int osp_neigh_create(osp_neigh **nl, double skin);

void osp_neigh_destroy(osp_neigh **nl);

/** Bin the spheres and build the list in one pass: the spheres' data are copied in cell order,
 *  so that the candidates of each row of the 27-cell stencil are one contiguous range; every
 *  thread scans a contiguous range of spheres into its own buffer (branch-free compaction),
 *  then the buffers are concatenated and the pair index filled.  The OpenMP team builds it
 *  when n > par_min (osp_exec.par_min of the simulation), one thread otherwise.  The list
 *  does not depend on the number of threads. */
int osp_neigh_build(osp_neigh *nl, osp_cells *c, const double *x, const double *y,
                    const double *z, const double *r, const int *body, int n, int par_min);

/** Bytes held by the list and its build scratch. */
size_t osp_neigh_bytes(const osp_neigh *nl);

#endif
