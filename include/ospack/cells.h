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
 *  of each pair in pi[] (so the candidate scan can run flat over all pairs). */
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
  /* the pair loop's thread plan and candidate lists (contact.c), kept until the next build */
  int xnt;            //!< threads planned for (0: none yet)
  long xbuild;        //!< the build it was planned on
  int xcap_t;         //!< threads allocated for
  int *xsplit;        //!< [xnt + 1] first sphere of each thread's range
  double *xw;         //!< [xcap_t] each thread's relative speed, for the split (1 until measured)
  int xdirty;         //!< xw changed since the plan: re-plan at the next scan
  int xw_nt;          //!< the team size xw were measured for (kept through plans for other sizes)
  int *xstart;        //!< [xnt + 1] offsets into xk by thread
  int *xk;            //!< cross pairs: the earlier pairs whose second member a thread owns
  size_t xcap;        //!< allocated entries of xk
  int **ci, **cj;     //!< [xnt] a thread's candidates (first, second member): cross, then own
  size_t *ccap;       //!< [xnt] their capacities
  int *cx, *cn;       //!< [xnt] cross candidates, all candidates of each thread
  double cskin;       //!< skin of the candidates [m]
  long cbuild;        //!< the build they were scanned from
  int cuniform;       //!< every sphere had the same radius and mass at the scan
  long nscan;         //!< candidate scans so far (a simulation checks that the last was its own)
  long nrepart;       //!< new thread splits of the same candidates (osp_contact_repartition)
  double *pk;         //!< [8 cap_pk] x y z r vx vy vz invm per sphere, one cache line (AVX-512 loop)
  int cap_pk;         //!< spheres allocated in pk
  double *pk2;        //!< [8 cap_pk] a second set of rows for a team of threads: steps alternate between
                      //!< the two, so that no thread overwrites rows another may still read
} osp_neigh;

int osp_neigh_create(osp_neigh **nl, double skin);

void osp_neigh_destroy(osp_neigh **nl);

/** Bin the spheres and build the list in one pass: the spheres' data are copied in cell order,
 *  so that the candidates of each row of the 27-cell stencil are one contiguous range; every
 *  thread scans a contiguous range of spheres into its own buffer (branch-free compaction),
 *  then the buffers are concatenated and the pair index filled.  The list
 *  does not depend on the number of threads. */
int osp_neigh_build(osp_neigh *nl, osp_cells *c, const double *x, const double *y,
                    const double *z, const double *r, const int *body, int n);

/** The relative speed of thread t of a team of nt that the pair loop's split uses: the one
 *  measured for a team of this size (xw, kept through plans for other sizes, as when a
 *  benchmark alternates 1 and 2 threads), or 1. */
static inline double osp_neigh_speed(const osp_neigh *nl, int nt, int t)
{
  return nl->xw && nl->xw_nt == nt && nl->xw[t] > 0.0 ? nl->xw[t] : 1.0;
}

/** Free the pair loop's per-thread plan (xsplit, xstart, the candidate lists; contact.c
 *  allocates them) and mark it absent. */
void osp_neigh_free_plan(osp_neigh *nl);

/** Bytes held by the list and its build scratch. */
size_t osp_neigh_bytes(const osp_neigh *nl);

#endif
