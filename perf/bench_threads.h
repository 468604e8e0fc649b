/** \file bench_threads.h  Thread efficiency of the whole step on one bed.
 *
 * Three ways to use the machine's two vCPUs on an N-particle bench bed (default 10,000),
 * measured in turn within each repeat (so all three see the same load) and reported as
 * medians:
 *   1T       one simulation on one thread;
 *   2T       the same simulation on two OpenMP threads;
 *   2 x 1T   two independent simulations of the same bed, each on one thread, run at the same
 *            time on two POSIX threads (started together at a barrier).
 * Rates are sphere-steps per second (for 2 x 1T the total of both).  Thread efficiency is
 * 2T / (2 x 1T): how much of the throughput the hardware gives two independent jobs one
 * parallel simulation gets.  Both are set against the FMA ceilings of bench_peak.h (2 threads
 * and two copies over one thread): the vCPUs share one core, so 2 x 1T / 1T is the most a
 * second thread can add. */
#ifndef OSPACK_PERF_BENCH_THREADS_H
#define OSPACK_PERF_BENCH_THREADS_H

#include "bench_bed.h"
#include "bench_peak.h"
#include "harness.h"

#include <stdio.h>

typedef struct bench_threads_result {
  double rate1;      //!< sphere-steps/s, one simulation, 1 thread (median)
  double rate2;      //!< sphere-steps/s, one simulation, 2 threads (median)
  double rate2x1;    //!< sphere-steps/s, two 1-thread simulations together (median)
  double speedup2;   //!< median of the per-repeat ratios 2T / 1T
  double speedup2x1; //!< median of 2x1T / 1T
  double efficiency; //!< median of 2T / 2x1T
} bench_threads_result;

/** Run the comparison on a `particles`-body bed (simulated with the execution settings ex;
 *  NULL: osp_exec_defaults), `steps` steps per measurement (0: about 2e6 sphere-steps),
 *  `repeats` rounds; rows to tab, a summary to out. */
int bench_threads_run(const bench_template *t, int particles, long steps, int repeats, long relax,
                      const osp_exec *ex, const bench_peak *pk, bench_table *tab,
                      bench_threads_result *res, FILE *out);

#endif
