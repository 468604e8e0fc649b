/** \file alloc.c  Aligned zeroed allocation (see alloc.h). */
#include "ospack/alloc.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

size_t osp_padded_count(size_t n, size_t size)
{
  size_t per = OSP_ALIGN / size ? OSP_ALIGN / size : 1;
  return (n + per - 1) / per * per;
}

void *osp_alloc(size_t n, size_t size)
{
  if (size == 0) size = 1;
  size_t count = osp_padded_count(n ? n : 1, size);
  if (count > SIZE_MAX / size) return NULL;
  size_t bytes = count * size;
  void *p = NULL;
  if (posix_memalign(&p, OSP_ALIGN, bytes) != 0) return NULL;
  memset(p, 0, bytes);
  return p;
}

void osp_free(void *pptr)
{
  void **pp = (void **)pptr;
  if (!pp) return;
  free(*pp);
  *pp = NULL;
}
