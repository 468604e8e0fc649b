/** \file morton.c  Morton re-sort of bodies.
 *
 * Key layout: the cell coordinates (ix, iy, iz) of a body's centre of mass, 21 bits each,
 * interleaved as ... z2 y2 x2 z1 y1 x1 z0 y0 x0 (bit 0 = x0).  Sorting by the key walks the
 * grid along a Z-order curve, so spheres that are close in space sit close in memory and the
 * neighbour gathers of the force loop hit cache lines that were just loaded.  The sort is a
 * qsort of (key, index) pairs: O(N log N), a few ms for 10^5 bodies, and it runs only every
 * `sort_every` neighbour builds (measured in perf/). */
#include "ospack/morton.h"

#include "ospack/alloc.h"
#include "ospack/error.h"

#include <stdlib.h>

static inline uint64_t spread3(uint32_t v)
{
  uint64_t x = v & 0x1fffff;
  x = (x | x << 32) & 0x1f00000000ffffULL;
  x = (x | x << 16) & 0x1f0000ff0000ffULL;
  x = (x | x << 8) & 0x100f00f00f00f00fULL;
  x = (x | x << 4) & 0x10c30c30c30c30c3ULL;
  x = (x | x << 2) & 0x1249249249249249ULL;
  return x;
}

uint64_t osp_morton_key(uint32_t ix, uint32_t iy, uint32_t iz)
{
  return spread3(ix) | spread3(iy) << 1 | spread3(iz) << 2;
}

typedef struct keyed {
  uint64_t key;
  int idx;
} keyed;

static int cmp_keyed(const void *a, const void *b)
{
  const keyed *p = a, *q = b;
  if (p->key != q->key) return p->key < q->key ? -1 : 1;
  return (p->idx > q->idx) - (p->idx < q->idx);
}

int osp_morton_sort(osp_system *s, const osp_cells *c)
{
  keyed *k = malloc((size_t)s->nbody * sizeof *k);
  int *perm = malloc((size_t)s->nbody * sizeof *perm);
  if (!k || !perm) {
    free(k);
    free(perm);
    return OSP_ERROR(OSP_ENOMEM, "out of memory in the Morton sort");
  }
  for (int b = 0; b < s->nbody; b++) {
    int ix, iy, iz;
    osp_grid_coords(&c->grid, s->X[b], s->Y[b], s->Z[b], &ix, &iy, &iz);
    k[b].key = osp_morton_key((uint32_t)ix, (uint32_t)iy, (uint32_t)iz);
    k[b].idx = b;
  }
  qsort(k, (size_t)s->nbody, sizeof *k, cmp_keyed);
  for (int b = 0; b < s->nbody; b++) perm[b] = k[b].idx;
  int st = osp_system_permute(s, perm);
  free(k);
  free(perm);
  return st;
}
