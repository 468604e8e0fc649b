/** \file bench_peak.c  FMA, sqrt and division throughput and triad bandwidth (see bench_peak.h).
 *
 * The vector kernels use intrinsics rather than plain C so that the instruction measured is
 * exactly the one named (the build compiles ISO C17, where GCC does not contract a * b + c
 * into an FMA). */
#include "bench_peak.h"

#include "ospack/alloc.h"
#include "ospack/error.h"
#include "ospack/timer.h"

#include <math.h>
#include <pthread.h>
#include <string.h>
#ifdef _OPENMP
#include <omp.h>
#endif
#if defined(__AVX512F__) || (defined(__AVX2__) && defined(__FMA__))
#include <immintrin.h>
#elif defined(__SSE2__)
#include <emmintrin.h>
#endif

#if defined(__AVX512F__)
#define VBITS 512
typedef __m512d vd;
#define V_SET1(x) _mm512_set1_pd(x)
#define V_FMA(a, b, c) _mm512_fmadd_pd(a, b, c)
#define V_SQRT(a) _mm512_sqrt_pd(a)
#define V_DIV(a, b) _mm512_div_pd(a, b)
#define V_ADD(a, b) _mm512_add_pd(a, b)
#elif defined(__AVX2__) && defined(__FMA__)
#define VBITS 256
typedef __m256d vd;
#define V_SET1(x) _mm256_set1_pd(x)
#define V_FMA(a, b, c) _mm256_fmadd_pd(a, b, c)
#define V_SQRT(a) _mm256_sqrt_pd(a)
#define V_DIV(a, b) _mm256_div_pd(a, b)
#define V_ADD(a, b) _mm256_add_pd(a, b)
#elif defined(__SSE2__)
/* no FMA instruction (the portable x86-64 build): a multiply and an add, the same 2 flops per
 * lane (scalar fma() would be libm's software emulation, ~50x slower than the hardware) */
#define VBITS 128
typedef __m128d vd;
#define V_SET1(x) _mm_set1_pd(x)
#define V_FMA(a, b, c) _mm_add_pd(_mm_mul_pd(a, b), c)
#define V_SQRT(a) _mm_sqrt_pd(a)
#define V_DIV(a, b) _mm_div_pd(a, b)
#define V_ADD(a, b) _mm_add_pd(a, b)
#define V_FMA_NAME "mul+add"
#else
#define VBITS 64
typedef double vd;
#define V_SET1(x) (x)
#define V_FMA(a, b, c) fma(a, b, c)
#define V_SQRT(a) sqrt(a)
#define V_DIV(a, b) ((a) / (b))
#define V_ADD(a, b) ((a) + (b))
#endif
#ifndef V_FMA_NAME
#define V_FMA_NAME "FMA"
#endif
#define VLANES (VBITS / 64)
#define NCHAIN 16

static double vsum(vd v)
{
  double t[VLANES], s = 0.0;
  memcpy(t, &v, sizeof t);
  for (int k = 0; k < VLANES; k++) s += t[k];
  return s;
}

#define REP16(X) X(0) X(1) X(2) X(3) X(4) X(5) X(6) X(7) X(8) X(9) X(10) X(11) X(12) X(13) X(14) X(15)
#define DECL(k) vd a##k = V_SET1(1.0 + 1e-3 * (k));
#define SUM(k) s += vsum(a##k);

/* 16 independent FMA chains; returns a sum so nothing is optimised away. */
static double fma_loop(long n)
{
  REP16(DECL)
  const vd m = V_SET1(0.999999), c = V_SET1(1e-6);
  for (long i = 0; i < n; i++) {
#define STEP(k) a##k = V_FMA(a##k, m, c);
    REP16(STEP)
#undef STEP
  }
  double s = 0.0;
  REP16(SUM)
  return s;
}

static double sqrt_loop(long n)
{
  REP16(DECL)
  const vd c = V_SET1(0.5);
  for (long i = 0; i < n; i++) {
#define STEP(k) a##k = V_ADD(V_SQRT(a##k), c);
    REP16(STEP)
#undef STEP
  }
  double s = 0.0;
  REP16(SUM)
  return s;
}

static double div_loop(long n)
{
  REP16(DECL)
  const vd b = V_SET1(1.5);
  for (long i = 0; i < n; i++) {
#define STEP(k) a##k = V_DIV(b, a##k);
    REP16(STEP)
#undef STEP
  }
  double s = 0.0;
  REP16(SUM)
  return s;
}

static volatile double sink; /* keeps the loops' results alive */

/* --- kernels under bench_time --- */
typedef struct loop_ctx {
  long n;
  int threads;
} loop_ctx;

static void run_fma(void *p)
{
  const loop_ctx *c = p;
#ifdef _OPENMP
  if (c->threads > 1) {
    double s = 0.0;
#pragma omp parallel num_threads(c->threads) reduction(+ : s)
    s += fma_loop(c->n);
    sink = s;
    return;
  }
#endif
  double s = 0.0; /* without OpenMP a team's loops run one after the other */
  for (int t = 0; t < c->threads; t++) s += fma_loop(c->n);
  sink = s;
}

static void run_sqrt(void *p) { sink = sqrt_loop(((const loop_ctx *)p)->n); }
static void run_div(void *p) { sink = div_loop(((const loop_ctx *)p)->n); }

/* two concurrent single-thread copies on POSIX threads */
typedef struct copy_arg {
  long n;
  pthread_barrier_t *bar;
  double t0, t1, result;
} copy_arg;

static void *copy_main(void *p)
{
  copy_arg *a = p;
  pthread_barrier_wait(a->bar);
  a->t0 = osp_wtime();
  a->result = fma_loop(a->n);
  a->t1 = osp_wtime();
  return NULL;
}

/* Seconds for both copies together (first start to last end); < 0 if threads failed. */
static double fma_two_copies(long n)
{
  pthread_barrier_t bar;
  if (pthread_barrier_init(&bar, NULL, 2)) return -1.0;
  copy_arg a[2] = {{n, &bar, 0, 0, 0}, {n, &bar, 0, 0, 0}};
  pthread_t th[2];
  int ok = 0;
  for (int k = 0; k < 2; k++)
    if (pthread_create(&th[k], NULL, copy_main, &a[k]) == 0) ok++;
    else break;
  if (ok < 2) { /* release a thread stuck in the barrier: run the second copy here */
    if (ok == 1) {
      copy_main(&a[1]);
      pthread_join(th[0], NULL);
    }
    pthread_barrier_destroy(&bar);
    return ok == 1 ? fmax(a[0].t1, a[1].t1) - fmin(a[0].t0, a[1].t0) : -1.0;
  }
  for (int k = 0; k < 2; k++) pthread_join(th[k], NULL);
  pthread_barrier_destroy(&bar);
  sink = a[0].result + a[1].result;
  return fmax(a[0].t1, a[1].t1) - fmin(a[0].t0, a[1].t0);
}

typedef struct triad_ctx {
  double *a, *b, *c;
  long n;
  int threads;
} triad_ctx;

static void run_triad(void *p)
{
  triad_ctx *t = p;
  double *restrict a = t->a;
  const double *restrict b = t->b, *restrict c = t->c;
  const double s = 3.0;
  const long n = t->n;
#pragma omp parallel for simd schedule(static) num_threads(t->threads)
  for (long i = 0; i < n; i++) a[i] = b[i] + s * c[i];
}

static void add_row(bench_table *t, const char *name, const char *item, double items, int thr,
                    const bench_stat *st, double gflops, double gbytes)
{
  if (!t) return;
  bench_row r;
  memset(&r, 0, sizeof r);
  snprintf(r.name, sizeof r.name, "%s", name);
  snprintf(r.item, sizeof r.item, "%s", item);
  r.items = items;
  r.threads = thr;
  r.median = st->median;
  r.min = st->min;
  r.cpu = st->cpu;
  r.gflops = gflops;
  r.gbytes = gbytes;
  bench_table_add(t, &r);
}

int bench_peak_measure(bench_peak *p, int repeats, int quick, bench_table *t)
{
  memset(p, 0, sizeof *p);
  p->vector_bits = VBITS;
  const long n = quick ? (1L << 21) : (1L << 23);
  const double flops = 2.0 * NCHAIN * VLANES * (double)n, ops = (double)NCHAIN * VLANES * n;
  char name[40];
  bench_stat st;
  loop_ctx c1 = {n, 1}, c2 = {n, 2};

  bench_time(run_fma, &c1, 1, repeats, 1, &st);
  p->fma1 = 1e-9 * flops / st.min;
  snprintf(name, sizeof name, "peak: " V_FMA_NAME " %d-bit", VBITS);
  add_row(t, name, "flop", flops, 1, &st, p->fma1, 0);

  bench_time(run_fma, &c2, 1, repeats, 1, &st);
  p->fma2 = 1e-9 * 2 * flops / st.min;
  add_row(t, name, "flop", 2 * flops, 2, &st, p->fma2, 0);

  double tc[BENCH_REPEATS_CAP];
  int reps = repeats < 1 ? 1 : (repeats > BENCH_REPEATS_CAP ? BENCH_REPEATS_CAP : repeats), got = 0;
  for (int r = 0; r < reps; r++) {
    double s = fma_two_copies(n);
    if (s > 0) tc[got++] = s;
  }
  if (got) {
    st.repeats = got;
    st.min = bench_min(tc, got);
    st.median = bench_median(tc, got);
    p->fma2x1 = 1e-9 * 2 * flops / st.min;
    snprintf(name, sizeof name, "peak: " V_FMA_NAME " %d-bit, 2 copies", VBITS);
    add_row(t, name, "flop", 2 * flops, 1, &st, p->fma2x1, 0);
  }

  loop_ctx cs = {n / 4, 1};
  bench_time(run_sqrt, &cs, 1, repeats, 1, &st);
  p->sqrt1 = 1e-9 * ops / 4 / st.min;
  snprintf(name, sizeof name, "peak: sqrt %d-bit", VBITS);
  add_row(t, name, "sqrt", ops / 4, 1, &st, 0, 0);
  bench_time(run_div, &cs, 1, repeats, 1, &st);
  p->div1 = 1e-9 * ops / 4 / st.min;
  snprintf(name, sizeof name, "peak: division %d-bit", VBITS);
  add_row(t, name, "div", ops / 4, 1, &st, 0, 0);

  triad_ctx tr = {NULL, NULL, NULL, 1L << 23, 1};
  tr.a = osp_alloc((size_t)tr.n, sizeof(double));
  tr.b = osp_alloc((size_t)tr.n, sizeof(double));
  tr.c = osp_alloc((size_t)tr.n, sizeof(double));
  if (!tr.a || !tr.b || !tr.c) {
    osp_free(&tr.a);
    osp_free(&tr.b);
    osp_free(&tr.c);
    return OSP_ERROR(OSP_ENOMEM, "out of memory for the triad arrays");
  }
  for (long i = 0; i < tr.n; i++) {
    tr.b[i] = 1.0;
    tr.c[i] = 2.0;
  }
  double bytes = 24.0 * tr.n;
  for (int thr = 1; thr <= 2; thr++) {
    tr.threads = thr;
    bench_time(run_triad, &tr, 2, repeats, 1, &st);
    double gb = 1e-9 * bytes / st.min;
    if (thr == 1) p->triad1 = gb;
    else p->triad2 = gb;
    add_row(t, "peak: triad", "byte", bytes, thr, &st, 0, gb);
  }
  osp_free(&tr.a);
  osp_free(&tr.b);
  osp_free(&tr.c);
  return OSP_OK;
}

void bench_peak_print(const bench_peak *p, FILE *fp)
{
  fprintf(fp, "ceilings of this machine (fastest samples; %d-bit double vectors):\n", p->vector_bits);
  fprintf(fp, "  %-9s %8.1f GFLOP/s 1 thread, %8.1f 2 threads (x%.2f), %8.1f two 1-thread copies (x%.2f)\n",
          V_FMA_NAME, p->fma1, p->fma2, p->fma2 / p->fma1, p->fma2x1, p->fma2x1 / p->fma1);
  fprintf(fp, "  sqrt      %8.2f G/s 1 thread      division %8.2f G/s 1 thread\n", p->sqrt1, p->div1);
  fprintf(fp, "  triad     %8.1f GB/s 1 thread, %8.1f GB/s 2 threads\n", p->triad1, p->triad2);
}
