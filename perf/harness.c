/** \file harness.c  Median and minimum of repeated timings, the configuration line, and the
 *  result table (see harness.h). */
#include "harness.h"

#include "ospack/config.h"
#include "ospack/error.h"
#include "ospack/fileio.h"
#include "ospack/timer.h"

#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>
#ifdef _OPENMP
#include <omp.h>
#endif

static int cmp_double(const void *a, const void *b)
{
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

double bench_median(double *v, int n)
{
  qsort(v, (size_t)n, sizeof *v, cmp_double);
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double bench_min(const double *v, int n)
{
  double m = v[0];
  for (int i = 1; i < n; i++)
    if (v[i] < m) m = v[i];
  return m;
}

double bench_cpu_time(void)
{
  struct timespec ts;
  if (clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts) != 0) return 0.0;
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void bench_time(bench_fn fn, void *ctx, int warmup, int repeats, int inner, bench_stat *out)
{
  double t[BENCH_REPEATS_CAP], c[BENCH_REPEATS_CAP];
  if (repeats < 1) repeats = 1;
  if (repeats > BENCH_REPEATS_CAP) repeats = BENCH_REPEATS_CAP;
  if (inner < 1) inner = 1;
  for (int w = 0; w < warmup; w++) fn(ctx);
  for (int r = 0; r < repeats; r++) {
    double c0 = bench_cpu_time(), t0 = osp_wtime();
    for (int k = 0; k < inner; k++) fn(ctx);
    t[r] = (osp_wtime() - t0) / inner;
    c[r] = (bench_cpu_time() - c0) / inner;
  }
  out->repeats = repeats;
  out->min = bench_min(t, repeats);
  out->median = bench_median(t, repeats);
  out->cpu = bench_median(c, repeats);
}

void bench_perf_region(const char *name, int on)
{
  const char *fd = getenv("OSPACK_PERF_CTL_FD"), *want = getenv("OSPACK_PERF_REGION");
  if (!fd || !want || strcmp(want, name) != 0) return;
  const char *cmd = on ? "enable\n" : "disable\n";
  if (write(atoi(fd), cmd, strlen(cmd)) < 0) return;
  const char *ack = getenv("OSPACK_PERF_ACK_FD");
  char buf[16];
  if (ack && read(atoi(ack), buf, sizeof buf) < 0) return;
}

int bench_threads(void)
{
#ifdef _OPENMP
  return omp_get_max_threads();
#else
  return 1;
#endif
}

void bench_set_threads(int t)
{
#ifdef _OPENMP
  if (t >= 1) omp_set_num_threads(t);
#else
  (void)t;
#endif
}

void bench_print_config(FILE *fp, const char *what, int threads)
{
  const char *wait = getenv("OMP_WAIT_POLICY");
  fprintf(fp, "ospack %s %s\n", OSP_VERSION, what);
  fprintf(fp, "  threads  %d (OMP_WAIT_POLICY %s)\n  compiler %s\n  flags    %s\n", threads,
          wait && wait[0] ? wait : "unset", OSP_COMPILER, OSP_BUILD_FLAGS);
  /* the machine may be shared: say how busy it was (Linux; silently absent elsewhere) */
  FILE *la = fopen("/proc/loadavg", "r");
  double l1;
  if (la && fscanf(la, "%lf", &l1) == 1) fprintf(fp, "  load     %.2f (1-minute average before the run)\n", l1);
  if (la) fclose(la);
}

int bench_table_add(bench_table *t, const bench_row *r)
{
  if (t->n == t->cap) {
    int cap = t->cap ? 2 * t->cap : 16;
    bench_row *p = realloc(t->rows, (size_t)cap * sizeof *p);
    if (!p) return OSP_ERROR(OSP_ENOMEM, "out of memory for the result table");
    t->rows = p;
    t->cap = cap;
  }
  t->rows[t->n++] = *r;
  return OSP_OK;
}

void bench_table_free(bench_table *t)
{
  free(t->rows);
  memset(t, 0, sizeof *t);
}

void bench_table_print(const bench_table *t, FILE *fp)
{
  fprintf(fp, "%-28s %3s %11s %-11s %11s %11s %11s %11s %11s %5s  %s\n", "step", "thr", "items",
          "item", "median[ms]", "min[ms]", "ns/item", "ns/item min", "ns/item cpu", "busy", "limit");
  for (int i = 0; i < t->n; i++) {
    const bench_row *r = &t->rows[i];
    double per = r->items > 0 ? 1e9 / r->items : 0.0;
    char busy[16] = "-", cpu[16] = "-";
    if (r->cpu > 0 && r->median > 0) {
      snprintf(busy, sizeof busy, "%.2f", r->cpu / (r->median * r->threads));
      snprintf(cpu, sizeof cpu, "%.3f", per * r->cpu / r->threads);
    }
    fprintf(fp, "%-28s %3d %11.0f %-11s %11.4f %11.4f %11.3f %11.3f %11s %5s  %s\n", r->name,
            r->threads, r->items, r->item, 1e3 * r->median, 1e3 * r->min, per * r->median,
            per * r->min, cpu, busy, r->limit);
  }
}

void bench_table_json(const bench_table *t, json_t *list)
{
  for (int i = 0; i < t->n; i++) {
    const bench_row *r = &t->rows[i];
    double per = r->items > 0 ? 1e9 / r->items : 0.0;
    char unit[32];
    snprintf(unit, sizeof unit, "ns/%s", r->item);
    json_t *o = json_object();
    json_object_set_new(o, "name", json_string(r->name));
    json_object_set_new(o, "item", json_string(r->item));
    json_object_set_new(o, "items", json_real(r->items));
    json_object_set_new(o, "threads", json_integer(r->threads));
    json_object_set_new(o, "median_s", json_real(r->median));
    json_object_set_new(o, "min_s", json_real(r->min));
    if (r->cpu > 0) {
      json_object_set_new(o, "cpu_s", json_real(r->cpu));
      json_object_set_new(o, "ns_per_item_cpu", json_real(per * r->cpu / r->threads));
    }
    json_object_set_new(o, "ns_per_item", json_real(per * r->median));
    json_object_set_new(o, "ns_per_item_min", json_real(per * r->min));
    json_object_set_new(o, "unit", json_string(unit));
    if (r->sphere_steps_per_second > 0)
      json_object_set_new(o, "sphere_steps_per_second", json_real(r->sphere_steps_per_second));
    if (r->gflops > 0) json_object_set_new(o, "gflops", json_real(r->gflops));
    if (r->gbytes > 0) json_object_set_new(o, "gbytes_per_s", json_real(r->gbytes));
    if (r->limit[0]) json_object_set_new(o, "limit", json_string(r->limit));
    json_array_append_new(list, o);
  }
}

int bench_json_commit(const json_t *value, osp_afile *af)
{
  if (json_dumpf(value, af->fp, JSON_INDENT(2) | JSON_REAL_PRECISION(10)) != 0 ||
      fputc('\n', af->fp) == EOF) {
    osp_afile_abort(af);
    return OSP_ERROR(OSP_EIO, "cannot write '%s'", af->path);
  }
  return osp_afile_commit(af);
}
