/** \file bench_scaling.c  Cost per sphere-step and bytes per sphere against N (see
 *  bench_scaling.h). */
#include "bench_scaling.h"

#include "ospack/config.h"
#include "ospack/error.h"
#include "ospack/fileio.h"
#include "ospack/timer.h"

#include <math.h>
#include <string.h>

static int write_csv(const char *path, const bench_scaling_point *p, int n)
{
  osp_afile af;
  OSP_TRY(osp_afile_open(&af, path));
  fprintf(af.fp, "particles,spheres,threads,steps_per_sample,ns_per_sphere_step_median,"
                 "ns_per_sphere_step_min,sphere_steps_per_second,bytes_per_sphere_system,"
                 "bytes_per_sphere_neigh,bytes_per_sphere_cells,bytes_per_sphere_total,"
                 "pairs_per_sphere,rebuilds,bed_seconds,busy,ns_per_sphere_step_cpu\n");
  for (int k = 0; k < n; k++)
    fprintf(af.fp, "%d,%d,%d,%ld,%.4f,%.4f,%.6g,%.2f,%.2f,%.2f,%.2f,%.3f,%ld,%.3f,%.3f,%.4f\n", p[k].particles,
            p[k].spheres, p[k].threads, p[k].steps, p[k].ns_median, p[k].ns_min,
            1e9 / p[k].ns_median, p[k].bytes_system, p[k].bytes_neigh, p[k].bytes_cells,
            p[k].bytes_system + p[k].bytes_neigh + p[k].bytes_cells, p[k].pairs_per_sphere,
            p[k].rebuilds, p[k].bed_seconds, p[k].busy, p[k].ns_cpu);
  if (ferror(af.fp)) {
    osp_afile_abort(&af);
    return OSP_ERROR(OSP_EIO, "cannot write '%s'", path);
  }
  return osp_afile_commit(&af);
}

int bench_scaling_run(const bench_template *t, const int *sizes, int nsizes, int repeats, long steps,
                      long relax, const osp_exec *ex, const char *csv_path, bench_table *tab,
                      bench_scaling_point *pts, FILE *out)
{
  if (nsizes < 1 || nsizes > BENCH_SCALING_MAX) return OSP_ERROR(OSP_ERANGE, "1 to %d sizes", BENCH_SCALING_MAX);
  if (repeats < 1) repeats = 1;
  if (repeats > BENCH_REPEATS_CAP) repeats = BENCH_REPEATS_CAP;
  if (steps < 1) steps = 1;
  bench_scaling_point p[BENCH_SCALING_MAX];
  memset(p, 0, sizeof p);
  int thr = bench_threads();
  char what[128];
  snprintf(what, sizeof what, "bench scaling: whole step against N, %d rounds of %ld steps at every size", repeats,
           steps);
  bench_print_config(out, what, thr);
  fprintf(out, "  template %d %s particles (seed %llu)\n", t->nbody, t->shape.name,
          (unsigned long long)t->seed);
  fprintf(out, "  method   every bed built first; each round times every size once, in alternating order, so\n"
               "           the machine's load falls on all sizes alike; growth = median of the rounds' ratios\n\n");
  fprintf(out, "%10s %10s %7s %12s %12s %12s %12s %8s %8s %8s %8s %9s %8s %5s %8s\n", "particles", "spheres",
          "steps", "ns/sph-step", "ns min", "ns cpu", "sph-steps/s", "B/sph", "system", "neigh", "cells",
          "pairs/sph", "bed [s]", "busy", "rebuilds");
  osp_sim *sim[BENCH_SCALING_MAX] = {NULL};
  long b0[BENCH_SCALING_MAX];
  double tw[BENCH_SCALING_MAX][BENCH_REPEATS_CAP], tc[BENCH_SCALING_MAX][BENCH_REPEATS_CAP]; /* 26 kB */
  int st = OSP_OK;
  for (int k = 0; k < nsizes && !st; k++) {
    bench_bed_info bi;
    st = bench_bed_create(&sim[k], t, sizes[k], NULL, ex, relax, &bi);
    if (!st) {
      p[k].bed_seconds = bi.seconds;
      b0[k] = sim[k]->nl->builds;
    }
  }
  for (int r = 0; r < repeats && !st; r++)
    for (int kk = 0; kk < nsizes && !st; kk++) {
      const int k = r % 2 ? nsizes - 1 - kk : kk;
      const double c0 = bench_cpu_time(), t0 = osp_wtime();
      st = osp_sim_run(sim[k], steps);
      tw[k][r] = osp_wtime() - t0;
      tc[k][r] = bench_cpu_time() - c0;
    }
  for (int k = 0; k < nsizes && !st; k++) {
    const double ns = sim[k]->sys->nsph, items = ns * (double)steps;
    double w[BENCH_REPEATS_CAP], c[BENCH_REPEATS_CAP];
    memcpy(w, tw[k], (size_t)repeats * sizeof w[0]);
    memcpy(c, tc[k], (size_t)repeats * sizeof c[0]);
    const double med = bench_median(w, repeats), mn = bench_min(w, repeats), cpu = bench_median(c, repeats);
    p[k].particles = sim[k]->sys->nbody;
    p[k].spheres = sim[k]->sys->nsph;
    p[k].threads = thr;
    p[k].steps = steps;
    p[k].ns_median = 1e9 * med / items;
    p[k].ns_min = 1e9 * mn / items;
    p[k].busy = cpu / (med * thr);
    p[k].ns_cpu = 1e9 * cpu / thr / items;
    bench_bytes_per_sphere(sim[k], &p[k].bytes_system, &p[k].bytes_neigh, &p[k].bytes_cells);
    p[k].pairs_per_sphere = (double)sim[k]->nl->npairs / ns;
    p[k].rebuilds = sim[k]->nl->builds - b0[k];
    fprintf(out, "%10d %10d %7ld %12.2f %12.2f %12.2f %12.4g %8.1f %8.1f %8.1f %8.1f %9.2f %8.2f %5.2f %8ld\n",
            p[k].particles, p[k].spheres, p[k].steps, p[k].ns_median, p[k].ns_min, p[k].ns_cpu,
            1e9 / p[k].ns_median, p[k].bytes_system + p[k].bytes_neigh + p[k].bytes_cells,
            p[k].bytes_system, p[k].bytes_neigh, p[k].bytes_cells, p[k].pairs_per_sphere,
            p[k].bed_seconds, p[k].busy, p[k].rebuilds);
    bench_row row;
    memset(&row, 0, sizeof row);
    snprintf(row.name, sizeof row.name, "whole step N=%d", p[k].particles);
    snprintf(row.item, sizeof row.item, "sphere-step");
    row.items = items;
    row.threads = thr;
    row.median = med;
    row.min = mn;
    row.cpu = cpu;
    row.sphere_steps_per_second = items / med;
    snprintf(row.limit, sizeof row.limit, "%.1f B/sphere", p[k].bytes_system + p[k].bytes_neigh + p[k].bytes_cells);
    if (tab) bench_table_add(tab, &row);
  }
  fflush(out);
  for (int k = 0; k < nsizes; k++) osp_sim_destroy(&sim[k]);
  if (st) return st;
  /* growth up to 100,000 particles */
  int lo = 0, hi = -1;
  for (int k = 0; k < nsizes; k++) {
    if (p[k].particles < p[lo].particles) lo = k;
    if (p[k].particles <= 100000 && (hi < 0 || p[k].particles > p[hi].particles)) hi = k;
  }
  if (hi >= 0 && hi != lo) {
    double q[BENCH_REPEATS_CAP];
    const double per = (double)p[lo].spheres / p[hi].spheres; /* same steps at both sizes */
    for (int r = 0; r < repeats; r++) q[r] = tw[hi][r] / tw[lo][r] * per;
    const double qmed = bench_median(q, repeats), qmin = bench_min(q, repeats);
    double qmax = q[0];
    for (int r = 1; r < repeats; r++) qmax = q[r] > qmax ? q[r] : qmax;
    fprintf(out, "\ncost per sphere-step grows x%.2f from %d to %d particles (median of %d rounds' ratios, "
                 "range %.2f-%.2f; medians' ratio x%.2f wall, x%.2f CPU time; goal: <= x1.30)\n",
            qmed, p[lo].particles, p[hi].particles, repeats, qmin, qmax, p[hi].ns_median / p[lo].ns_median,
            p[hi].ns_cpu / p[lo].ns_cpu);
  }
  if (pts) memcpy(pts, p, (size_t)nsizes * sizeof *p);
  if (csv_path) OSP_TRY(write_csv(csv_path, p, nsizes));
  return OSP_OK;
}
