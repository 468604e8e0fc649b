/** \file bench_steps.h  One microbenchmark per step of the DEM loop, each run alone on a settled
 *  bench bed (bench_bed.h), plus the whole step.
 *
 * Steps timed (median and minimum of `repeats` samples after a warm-up; each sample repeats the
 * call until it lasts about 20 ms): cell binning, Morton re-sort (binning + sort + permutation,
 * as in the step loop), neighbour-list build (binning included), the Hertz pair loop in both
 * flavours (fast and reference, alternated sample by sample so their ratio is measured side by
 * side), the rigid-body integration (half kick, drift + free rotation, and the fused
 * kick + drift and reduce + kick the step loop uses), sphere positions from bodies, floor
 * contacts, body force/torque reduction, phi integration (per Sobol point) and the whole step
 * (sphere-steps per second).  Each row states how close it is to its ceiling (bench_peak.h): memory-bound
 * loops against the triad bandwidth (from the bytes each one moves, counted from the kernel
 * source), the pair and floor loops against the sqrt/division throughput and the FMA peak.
 *
 * Work counted from the fast pair loop (kernels/contact.c, per candidate pair; the candidates
 * are ~1.9 per sphere in the settled bed, against ~4 listed pairs):
 *   pass B: 40 add/sub/mul, 4 sqrt, 3 divisions (2 and 1 with one radius and mass), 2 rint;
 *           2 indices and 16 doubles (the packed rows of i and j, or 16 gathers)
 *   pass S: 6 add/sub, 3 read-modify-writes of the second member's force, the first member's
 *           kept in registers
 * so per candidate 46 flops, 4 sqrt, 3 divisions and ~232 bytes (most of
 * them cache hits in Morton order).  Floor loop (osp_contact_walls, periodic box): 3 sqrt +
 * 1 division per sphere, 48 bytes.  Update these constants with the kernel. */
#ifndef OSPACK_PERF_BENCH_STEPS_H
#define OSPACK_PERF_BENCH_STEPS_H

#include "bench_bed.h"
#include "bench_peak.h"
#include "harness.h"

#include <stdio.h>

/* work of the fast pair loop per candidate (kernels/contact.c, passes B and S) */
#define BENCH_PAIR_FLOPS 46  //!< add/sub/mul: 40 in the force, 6 in the scatter
#define BENCH_PAIR_SQRT 4    //!< sqrt
#define BENCH_PAIR_DIV 3     //!< divisions
#define BENCH_PAIR_BYTES 232 //!< 2 indices, 16 gathered doubles, 6 read-modify-writes of forces

typedef struct bench_steps_config {
  int particles;    //!< bodies in the bed (10000)
  int threads;      //!< OpenMP threads (0: the current default)
  int repeats;      //!< samples per kernel (5)
  long steps;       //!< whole-step steps per sample (0: about 3e6 sphere-steps)
  long relax;       //!< steps at the real stiffness before timing (200: the candidate skin narrows after 160)
  long phi_points;  //!< Sobol points per phi sample (200000)
  osp_exec exec;    //!< execution settings of the bed's simulation (osp_exec_defaults)
} bench_steps_config;

void bench_steps_defaults(bench_steps_config *c);

/** Build the bed from `t`, time every step, add one row per step to `tab` and print the table,
 *  the bed, the speed-up of the fast pair loop over the reference one, and the step timer
 *  table to `out`.  `pk` gives the ceilings (measured beforehand). */
int bench_steps_run(const bench_steps_config *c, const bench_template *t, const bench_peak *pk,
                    bench_table *tab, FILE *out);

/** Seconds per call: time one call, then repeat it for about `target` seconds per sample.
 *  Returns the inner count chosen for bench_time. */
int bench_inner_for(bench_fn fn, void *ctx, double target);

#endif
