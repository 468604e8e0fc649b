/** \file bench_scaling.h  Cost per sphere-step and memory per sphere against the problem size.
 *
 * For each size N (default 1,000, 3,000, 10,000, 30,000 and 100,000 particles; with the million
 * case also 333,334 trimers = 1,000,002 spheres) a bench bed is built from one template; all
 * beds are built first, then each of `repeats` rounds runs `steps` steps of every bed (the same
 * steps at every size, so that each sample holds the same share of candidate scans and
 * rebuilds; sizes in alternating order), and the growth is the median over the rounds of the
 * ratio of the two sizes' costs, measured minutes apart at most.  The memory per sphere is taken from the allocations: the system arrays
 * (osp_system_bytes_per_sphere), the neighbour list and the cell grid.  The goal is a cost per
 * sphere-step that grows by no more than 30 % from the smallest to 100,000 particles.  On a
 * shared machine the CPU time per sphere-step and thread (ns_cpu) is the steadier figure; the
 * growth is printed for both. */
#ifndef OSPACK_PERF_BENCH_SCALING_H
#define OSPACK_PERF_BENCH_SCALING_H

#include "bench_bed.h"
#include "harness.h"

#include <stdio.h>

#define BENCH_SCALING_MAX 16

typedef struct bench_scaling_point {
  int particles, spheres, threads;
  long steps;             //!< steps per sample (every size)
  double ns_median;       //!< ns per sphere-step, median
  double ns_min;          //!< ns per sphere-step, minimum
  double ns_cpu;          //!< ns of CPU time per sphere-step and thread, median sample
  double busy;            //!< CPU time / (wall time x threads), median sample
  double bytes_system;    //!< bytes per sphere: system arrays
  double bytes_neigh;     //!< neighbour list
  double bytes_cells;     //!< cell grid
  double pairs_per_sphere;//!< listed pairs per sphere (each pair once)
  long rebuilds;          //!< neighbour rebuilds during the timed steps
  double bed_seconds;     //!< building the bed
} bench_scaling_point;

/** Time the sizes given (nsizes <= BENCH_SCALING_MAX) on the current thread count, each bed
 *  simulated with the execution settings ex (NULL: osp_exec_defaults); rows to tab, a table to
 *  out, the points to pts (may be NULL), and a CSV to csv_path when not NULL. */
int bench_scaling_run(const bench_template *t, const int *sizes, int nsizes, int repeats, long steps,
                      long relax, const osp_exec *ex, const char *csv_path, bench_table *tab,
                      bench_scaling_point *pts, FILE *out);

#endif
