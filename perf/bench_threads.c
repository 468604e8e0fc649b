/** \file bench_threads.c  1 thread, 2 threads and two concurrent 1-thread runs of the whole step
 *  (see bench_threads.h). */
#include "bench_threads.h"

#include "ospack/error.h"
#include "ospack/timer.h"

#include <math.h>
#include <pthread.h>
#include <string.h>

typedef struct run_arg {
  osp_sim *sim;
  long steps;
  pthread_barrier_t *bar;
  double t0, t1;
  int status;
} run_arg;

static void *run_main(void *p)
{
  run_arg *a = p;
  bench_set_threads(1); /* this POSIX thread's OpenMP regions run on it alone */
  if (a->bar) pthread_barrier_wait(a->bar);
  a->t0 = osp_wtime();
  a->status = osp_sim_run(a->sim, a->steps);
  a->t1 = osp_wtime();
  return NULL;
}

/* One simulation on `thr` OpenMP threads; seconds. */
static int run_one(osp_sim *sim, long steps, int thr, double *sec, double *cpu)
{
  bench_set_threads(thr);
  double c0 = bench_cpu_time(), t0 = osp_wtime();
  int st = osp_sim_run(sim, steps);
  *sec = osp_wtime() - t0;
  *cpu = bench_cpu_time() - c0;
  return st;
}

/* Two simulations at once; seconds from the first start to the last end. */
static int run_two(osp_sim *a, osp_sim *b, long steps, double *sec, double *cpu)
{
  double c0 = bench_cpu_time();
  pthread_barrier_t bar;
  if (pthread_barrier_init(&bar, NULL, 2)) return OSP_ERROR(OSP_EFAILED, "cannot create a barrier");
  run_arg arg[2] = {{a, steps, &bar, 0, 0, 0}, {b, steps, &bar, 0, 0, 0}};
  pthread_t th;
  if (pthread_create(&th, NULL, run_main, &arg[0])) {
    pthread_barrier_destroy(&bar);
    return OSP_ERROR(OSP_EFAILED, "cannot start a thread");
  }
  int saved = bench_threads();
  run_main(&arg[1]); /* the second copy runs on the calling thread */
  pthread_join(th, NULL);
  bench_set_threads(saved);
  pthread_barrier_destroy(&bar);
  *sec = fmax(arg[0].t1, arg[1].t1) - fmin(arg[0].t0, arg[1].t0);
  *cpu = bench_cpu_time() - c0;
  return arg[0].status ? arg[0].status : arg[1].status;
}

static void row(bench_table *tab, const char *name, double items, int thr, const double *t,
                const double *cpu, int n)
{
  double v[BENCH_REPEATS_CAP], c[BENCH_REPEATS_CAP];
  memcpy(v, t, (size_t)n * sizeof *v);
  memcpy(c, cpu, (size_t)n * sizeof *c);
  bench_row r;
  memset(&r, 0, sizeof r);
  snprintf(r.name, sizeof r.name, "%s", name);
  snprintf(r.item, sizeof r.item, "sphere-step");
  r.items = items;
  r.threads = thr;
  r.min = bench_min(v, n);
  r.median = bench_median(v, n);
  r.cpu = bench_median(c, n);
  r.sphere_steps_per_second = items / r.median;
  bench_table_add(tab, &r);
}

int bench_threads_run(const bench_template *t, int particles, long steps, int repeats, long relax,
                      const osp_exec *ex, const bench_peak *pk, bench_table *tab,
                      bench_threads_result *res, FILE *out)
{
  memset(res, 0, sizeof *res);
  int saved = bench_threads();
  osp_sim *a = NULL, *b = NULL;
  bench_bed_info bi;
  bench_set_threads(2);
  int st = bench_bed_create(&a, t, particles, NULL, ex, relax, &bi);
  if (!st) st = bench_bed_create(&b, t, particles, NULL, ex, relax, &bi);
  if (st) {
    osp_sim_destroy(&a);
    bench_set_threads(saved);
    return st;
  }
  const double ns = a->sys->nsph;
  if (steps <= 0) steps = (long)fmax(5.0, 2e6 / ns);
  if (repeats < 1) repeats = 1;
  if (repeats > BENCH_REPEATS_CAP) repeats = BENCH_REPEATS_CAP;
  char what[160];
  snprintf(what, sizeof what, "bench threads: %d particles, %d spheres, %ld steps per measurement, %d rounds",
           a->sys->nbody, a->sys->nsph, steps, repeats);
  bench_print_config(out, what, 2);
  double t1[BENCH_REPEATS_CAP], t2[BENCH_REPEATS_CAP], t2x1[BENCH_REPEATS_CAP];
  double s2[BENCH_REPEATS_CAP], s2x1[BENCH_REPEATS_CAP], eff[BENCH_REPEATS_CAP];
  double c1[BENCH_REPEATS_CAP], c2[BENCH_REPEATS_CAP], c2x1[BENCH_REPEATS_CAP];
  double sec, cpu;
  /* warm-up: one short run of each kind */
  st = run_one(a, 2, 1, &sec, &cpu);
  if (!st) st = run_one(a, 2, 2, &sec, &cpu);
  if (!st) st = run_two(a, b, 2, &sec, &cpu);
  for (int k = 0; k < repeats && !st; k++) {
    st = run_one(a, steps, 1, &t1[k], &c1[k]);
    if (!st) st = run_one(a, steps, 2, &t2[k], &c2[k]);
    if (!st) st = run_two(a, b, steps, &t2x1[k], &c2x1[k]);
    /* rates: ns steps / t; two copies did twice the work */
    s2[k] = t1[k] / t2[k];
    s2x1[k] = 2.0 * t1[k] / t2x1[k];
    eff[k] = t2x1[k] / (2.0 * t2[k]);
  }
  bench_set_threads(saved);
  if (!st) st = osp_sim_check(a, 0.1);
  if (!st) st = osp_sim_check(b, 0.1);
  osp_sim_destroy(&a);
  osp_sim_destroy(&b);
  if (st) return st;
  double items = ns * steps;
  bench_table local = {0};
  row(&local, "whole step 1T", items, 1, t1, c1, repeats);
  row(&local, "whole step 2T", items, 2, t2, c2, repeats);
  row(&local, "whole step 2 x 1T (total)", 2 * items, 2, t2x1, c2x1, repeats);
  res->rate1 = local.rows[0].sphere_steps_per_second;
  res->rate2 = local.rows[1].sphere_steps_per_second;
  res->rate2x1 = local.rows[2].sphere_steps_per_second;
  res->speedup2 = bench_median(s2, repeats);
  res->speedup2x1 = bench_median(s2x1, repeats);
  res->efficiency = bench_median(eff, repeats);
  snprintf(local.rows[1].limit, sizeof local.rows[1].limit, "x%.2f over 1T (FMA: x%.2f)", res->speedup2,
           pk->fma2 / pk->fma1);
  snprintf(local.rows[2].limit, sizeof local.rows[2].limit, "x%.2f over 1T (FMA: x%.2f)",
           res->speedup2x1, pk->fma2x1 / pk->fma1);
  fprintf(out, "\n");
  bench_table_print(&local, out);
  fprintf(out, "\nthread efficiency 2T / (2 x 1T) = %.2f (median of %d rounds); FMA ceiling: two copies "
               "give x%.2f of one thread, 2 threads x%.2f\n",
          res->efficiency, repeats, pk->fma2x1 / pk->fma1, pk->fma2 / pk->fma1);
  for (int k = 0; k < local.n; k++) bench_table_add(tab, &local.rows[k]);
  bench_table_free(&local);
  return OSP_OK;
}
