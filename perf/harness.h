/** \file harness.h  Timing helpers shared by the microbenchmarks: repeats, median, minimum, the
 *  run configuration line, and the result table that `ospack bench` prints and writes as JSON.
 *
 * Every benchmark runs its kernel alone: `warmup` untimed calls, then `repeats` samples of
 * `inner` back-to-back calls each; a sample is the wall time of its calls divided by `inner`.
 * The table reports the median and the minimum sample.  Timing uses osp_wtime()
 * (clock_gettime, CLOCK_MONOTONIC). */
#ifndef OSPACK_PERF_HARNESS_H
#define OSPACK_PERF_HARNESS_H

#include "ospack/fileio.h"
#include "ospack/rng.h"

#include <jansson.h>
#include <stdio.h>

/** Median of n values (n >= 1); reorders v. */
double bench_median(double *v, int n);

/** Minimum of n values. */
double bench_min(const double *v, int n);

#define BENCH_REPEATS_CAP 101 //!< upper bound on --repeats

/** Median and minimum of repeated samples. */
typedef struct bench_stat {
  double median;  //!< seconds per call, median sample
  double min;     //!< seconds per call, fastest sample
  double cpu;     //!< process CPU seconds per call, median sample (all threads)
  int repeats;    //!< samples taken
} bench_stat;

/** Process CPU time [s] (CLOCK_PROCESS_CPUTIME_ID; 0 where unavailable).  On a shared machine
 *  cpu / (wall x threads) well below 1 means the run was waiting for a CPU. */
double bench_cpu_time(void);

/** One call of the kernel under test. */
typedef void (*bench_fn)(void *ctx);

/** Time fn(ctx): warmup calls, then repeats (<= BENCH_REPEATS_CAP) samples of inner calls. */
void bench_time(bench_fn fn, void *ctx, int warmup, int repeats, int inner, bench_stat *out);

/** OpenMP threads a parallel region would use now (1 without OpenMP). */
/** Counting region for `perf stat --control` (perf/counters): when OSPACK_PERF_CTL_FD names
 *  the control descriptor and OSPACK_PERF_REGION equals `name`, write "enable" (on = 1) or
 *  "disable" (on = 0) to it and wait for the acknowledgement on OSPACK_PERF_ACK_FD if given.
 *  Nothing otherwise. */
void bench_perf_region(const char *name, int on);

int bench_threads(void);

/** Set the OpenMP thread count for later parallel regions (t >= 1; no-op without OpenMP). */
void bench_set_threads(int t);

/** Print the run configuration: what, threads (and OMP_WAIT_POLICY), compiler and flags
 *  (OSP_COMPILER, OSP_BUILD_FLAGS), and the load average where the system reports one, on one
 *  line each. */
void bench_print_config(FILE *fp, const char *what, int threads);

/** One row of the result table (and one entry of the JSON list). */
typedef struct bench_row {
  char name[40];     //!< "pair forces (fast)"
  char item[16];     //!< what one item is: "pair", "sphere", "body", "point", "sphere-step"
  double items;      //!< items per call
  int threads;       //!< OpenMP threads
  double median;     //!< seconds per call, median
  double min;        //!< seconds per call, minimum
  double cpu;        //!< process CPU seconds per call, median (0: not measured)
  double sphere_steps_per_second; //!< whole step only (> 0), from the median
  double gflops;     //!< achieved GFLOP/s, fastest sample (0: not counted)
  double gbytes;     //!< achieved GB/s, fastest sample (0: not counted)
  char limit[72];    //!< how close to its limit, free text ("" when not assessed)
} bench_row;

/** A growing list of rows. */
typedef struct bench_table {
  bench_row *rows;   //!< [n]
  int n, cap;
} bench_table;

/** Append a copy of r; returns OSP_OK or OSP_ENOMEM. */
int bench_table_add(bench_table *t, const bench_row *r);

void bench_table_free(bench_table *t);

/** Print the rows as one table: name, threads, items, median and min [ms], ns per item (median,
 *  min, and from the CPU time per thread: what the item costs a thread that has a core, the
 *  figure to trust on a shared machine), busy = CPU time / (wall time x threads), limit. */
void bench_table_print(const bench_table *t, FILE *fp);

/** Append one JSON object per row to `list`: name, item, items, threads, median_s, min_s,
 *  ns_per_item (median), ns_per_item_min, unit ("ns/<item>"), plus sphere_steps_per_second,
 *  gflops, gbytes_per_s and limit when set. */
void bench_table_json(const bench_table *t, json_t *list);

/** Write a JSON value into an open atomic file and commit it (or abort it on failure). */
int bench_json_commit(const json_t *value, osp_afile *af);

/** Seeded uniform deviate in (0, 1) for the synthetic workloads: osp_splitmix64 of the
 *  running state *s, its top 53 bits centred in their interval (so log(u) is finite).  No
 *  library state: the same seed gives the same workload. */
static inline double bench_uniform01(uint64_t *s)
{
  return ((double)(osp_splitmix64(s) >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

#endif
