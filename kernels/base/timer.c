/** \file timer.c  Monotonic wall clock (see timer.h). */
#include "ospack/timer.h"

#include <time.h>

double osp_wtime(void)
{
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}
