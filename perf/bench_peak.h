/** \file bench_peak.h  This machine's ceilings: FMA throughput, sqrt and division throughput,
 *  and STREAM-like triad bandwidth, each measured rather than taken from a data sheet.
 *
 * FMA: 16 independent accumulator chains acc = acc * m + a in the widest double vector the build
 * uses (512-bit with AVX-512, 256-bit with AVX2 + FMA, 128-bit SSE2 multiply + add in the
 * portable x86-64 build, which has no FMA instruction, else scalar fma()), so the loop is
 * bound by FMA throughput, not latency; 2 flops per lane per FMA.  Measured on 1 thread, on 2
 * OpenMP threads, and as two concurrent single-thread copies (two POSIX threads started
 * together): the last shows how much of one core two vCPUs really get.
 * sqrt and division: 16 independent chains of vsqrtpd (acc = sqrt(acc) + c) and vdivpd
 * (acc = b / acc), 1 thread; results per second (doubles), which bound a kernel whose work
 * per item contains k such operations at rate / k items per second.
 * Triad: a[i] = b[i] + s c[i] over three arrays of 2^23 doubles (64 MB each, far beyond the
 * caches), 24 bytes per element counted (STREAM convention: no write-allocate), 1 and 2
 * OpenMP threads.  Every ceiling is taken from the fastest sample (the least disturbed on a
 * shared machine); the table rows keep the median too. */
#ifndef OSPACK_PERF_BENCH_PEAK_H
#define OSPACK_PERF_BENCH_PEAK_H

#include "harness.h"

typedef struct bench_peak {
  int vector_bits;   //!< width of the FMA/sqrt/div kernels (512, 256, 128 or 64)
  double fma1;       //!< GFLOP/s, 1 thread
  double fma2;       //!< GFLOP/s, 2 OpenMP threads
  double fma2x1;     //!< GFLOP/s, two concurrent single-thread copies together
  double sqrt1;      //!< 1e9 double sqrt results per second, 1 thread
  double div1;       //!< 1e9 double divisions per second, 1 thread
  double triad1;     //!< GB/s, 1 thread
  double triad2;     //!< GB/s, 2 OpenMP threads
} bench_peak;

/** Measure every ceiling (`repeats` samples each; `quick` shortens the loops about 4x) and add
 *  one row per measurement to t (t may be NULL).  Returns OSP_OK or OSP_ENOMEM. */
int bench_peak_measure(bench_peak *p, int repeats, int quick, bench_table *t);

/** Print the ceilings as a short table. */
void bench_peak_print(const bench_peak *p, FILE *fp);

#endif
