/** \file cmd_sweep.c  `ospack sweep`: phi against one shape parameter.
 *
 *     ospack sweep PARAM --from A --to B [--points K] [--replicas R] [--volume V]
 *                  [shape flags] [pour flags] --out DIR
 *
 * PARAM and the shape family it varies (the other shape flags stay fixed):
 *     delta      trimer, centre distance from the centre of mass / a (Delta a / a)
 *     theta      trimer, in-plane apex angle [deg] (the lower pair keeps its distance)
 *     ring       planar ring, number of spheres (integer)
 *     spheroid   prolate spheroid of aspect --aspect (1.5), number of spheres (integer)
 *     ellipsoid  ellipsoid 1.25 : 1 : 0.8 (semi-axes 1.25 a, a, 0.8 a unless --axes), spheres
 * Every candidate is rescaled to one fixed volume before it is poured (--volume, default the
 * volume of a sphere of radius a = --radius), so the box (--box-d volume-equivalent diameters)
 * and phi do not depend on the absolute size.  The K x R pours run in parallel, one per OpenMP
 * thread (a pour itself then runs on one thread); replica r of every point uses seed S + r, so
 * the points share their random insertions (common random numbers: smoother curves).
 *
 * Output: DIR/sweep.csv (rewritten atomically after each finished point, so a long sweep
 * leaves the points done so far), DIR/sweep.png when gnuplot is on PATH, and a table on stdout.
 * phi_err is the standard error over replicas (R >= 2) or, with one replica, only the
 * integration bound of phi.  A point whose shape cannot be built or one of whose pours fails
 * is kept with phi = nan and the reason; the sweep goes on, and the exit status is then 1. */
#include "cli.h"
#include "jsonout.h"
#include "commands.h"
#include "plot.h"
#include "pour_arg.h"
#include "replica.h"
#include "shape_arg.h"

#include "ospack/error.h"
#include "ospack/fileio.h"
#include "ospack/pour.h"
#include "ospack/real.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#ifdef _OPENMP
#include <omp.h>
#endif

static const char *CMD = "sweep";

typedef enum sweep_param { P_DELTA, P_THETA, P_RING, P_SPHEROID, P_ELLIPSOID, P_COUNT } sweep_param;

static const struct {
  const char *name;   /* PARAM on the command line */
  const char *column; /* the param cell of the CSV: name and unit of value */
  const char *label;  /* x axis of the plot */
  const char *preset; /* shape family */
  int integer;        /* value is a sphere count */
  double lo, hi;      /* allowed values */
  const char *fixed;  /* the shape flags that apply (besides --radius) */
} PARAMS[P_COUNT] = {
    {"delta", "delta_over_a", "trimer: centre distance from the centre of mass, Delta a / a",
     "trimer", 0, 0.0, 1.1547005383792515, "--theta"},
    {"theta", "theta_deg", "trimer: in-plane apex angle theta [deg]", "trimer", 0, 1.0, 179.0,
     "--delta"},
    {"ring", "ring_spheres", "planar ring: number of spheres", "ring", 1, 1, OSP_SHAPE_MAX,
     "--delta"},
    {"spheroid", "spheroid_spheres", "prolate spheroid: number of spheres", "spheroid", 1, 1,
     OSP_SHAPE_MAX, "--aspect"},
    {"ellipsoid", "ellipsoid_spheres", "ellipsoid 1.25:1:0.8: number of spheres", "ellipsoid", 1, 1,
     OSP_SHAPE_MAX, "--axes"},
};

/* One point of the sweep. */
typedef struct point {
  double value;     //!< parameter value
  osp_shape shape;  //!< the rescaled shape (when built)
  int built;        //!< 1 if the shape could be built
  int done;         //!< replicas finished
  int failed;       //!< replicas failed
  char reason[512]; //!< first failure
  double phi, phi_err, phi_com, phi_com_err, wall;
  int settled, particles;
} point;

/* A message as one CSV cell: no commas, quotes or line breaks. */
static void csv_cell(char *dst, size_t n, const char *src)
{
  size_t k = 0;
  for (; *src && k + 1 < n; src++) {
    char c = *src;
    if (c == ',')
      c = ';';
    else if (c == '"')
      c = '\'';
    else if (c == '\n' || c == '\r')
      c = ' ';
    dst[k++] = c;
  }
  dst[k] = '\0';
}

static int write_csv(const char *path, sweep_param P, const point *pt, int K, int R, double volume)
{
  osp_afile af;
  if (osp_afile_open(&af, path)) {
    cli_error(CMD, "%s", osp_error_message());
    return 1;
  }
  FILE *fp = af.fp;
  fprintf(
      fp,
      "param,value,phi,phi_err,phi_com,phi_com_err,replicas,settled,particles,spheres,volume_m3,"
      "d_bounding_m,aspect_ratio,wall_s,reason\n");
  for (int k = 0; k < K; k++) {
    const point *p = &pt[k];
    int finished = !p->built || p->failed > 0 || p->done == R;
    if (!finished) continue;
    char reason[600];
    csv_cell(reason, sizeof reason, p->reason);
    int ok = p->built && p->failed == 0;
    fprintf(fp, "%s,%.10g,", PARAMS[P].column, p->value);
    if (ok)
      fprintf(fp, "%.6f,%.6f,%.6f,", p->phi, p->phi_err, p->phi_com);
    else
      fprintf(fp, "nan,nan,nan,");
    if (ok && R > 1)
      fprintf(fp, "%.6f,", p->phi_com_err);
    else
      fprintf(fp, "nan,");
    fprintf(fp, "%d,%d,%d,", R, ok ? p->settled : 0, ok ? p->particles : 0);
    if (p->built)
      fprintf(fp, "%d,%.6g,%.6g,%.5f,", p->shape.n, volume, p->shape.d_bounding,
              p->shape.aspect_ratio);
    else
      fprintf(fp, "0,%.6g,nan,nan,", volume);
    fprintf(fp, "%.2f,%s\n", p->wall, reason);
  }
  if (osp_afile_commit(&af)) {
    cli_error(CMD, "%s", osp_error_message());
    return 1;
  }
  return 0;
}

/* Build the shape of one point, rescaled to `volume`. */
static int build_point(sweep_param P, const shape_arg *sa, double volume, point *p)
{
  osp_preset_args a = sa->args;
  switch (P) {
  case P_DELTA:
    a.delta = p->value;
    break;
  case P_THETA:
    a.theta = p->value;
    break;
  default:
    a.n = (int)p->value;
    break;
  }
  if (P == P_ELLIPSOID && a.axes[0] == 0 && a.axes[1] == 0 && a.axes[2] == 0) {
    a.axes[0] = 1.25 * a.a;
    a.axes[1] = a.a;
    a.axes[2] = 0.8 * a.a;
  }
  if (osp_shape_preset(&p->shape, PARAMS[P].preset, &a) ||
      osp_shape_scale_to_volume(&p->shape, volume)) {
    snprintf(p->reason, sizeof p->reason, "shape: %s", osp_error_message());
    return 1;
  }
  return 0;
}

/* Everything the command line says. */
typedef struct sweep_args {
  shape_arg sa;
  pour_arg pa;
  double from, to, volume;
  long points, replicas, threads;
  const char *out;
  int quiet, no_plots;
  sweep_param P; //!< PARAM
  int K;         //!< points (from --points or the integers from A to B)
} sweep_args;

/* PARAM, the shape flags it allows, --from/--to against its range and the point count K:
 * the number of problems (each printed). */
static int check_param(sweep_args *a, const char *const *pos, int npos, const cli_opt *opts,
                       int nopts, int nshape)
{
  int bad = 0;
  a->P = P_COUNT;
  if (npos == 0) {
    cli_error(CMD, "no PARAM given (one of delta, theta, ring, spheroid, ellipsoid)");
    bad++;
  } else if (npos > 1) {
    cli_error(CMD, "one PARAM expected, got '%s' and '%s'", pos[0], pos[1]);
    bad++;
  } else {
    for (int k = 0; k < P_COUNT; k++)
      if (strcmp(pos[0], PARAMS[k].name) == 0) a->P = (sweep_param)k;
    if (a->P == P_COUNT) {
      cli_error(CMD, "unknown PARAM '%s' (one of delta, theta, ring, spheroid, ellipsoid)", pos[0]);
      bad++;
    }
  }
  const sweep_param P = a->P;
  for (int k = 0; k < nshape; k++) {
    if (!opts[k].seen) continue;
    const char *f = opts[k].name;
    if (P != P_COUNT && strcmp(f, "radius") != 0 && !strstr(PARAMS[P].fixed, f)) {
      cli_error(CMD, "--%s does not apply to a sweep over %s (it takes %s)", f, PARAMS[P].name,
                PARAMS[P].fixed[0] ? PARAMS[P].fixed : "no other shape flag");
      bad++;
    }
  }
  int seen_from = 0, seen_to = 0; /* a value cli_parse refused has been reported already */
  for (int k = 0; k < nopts; k++) {
    if (strcmp(opts[k].name, "from") == 0) seen_from = opts[k].seen;
    if (strcmp(opts[k].name, "to") == 0) seen_to = opts[k].seen;
  }
  if (!seen_from) {
    cli_error(CMD, "--from A is required");
    bad++;
  }
  if (!seen_to) {
    cli_error(CMD, "--to B is required");
    bad++;
  }
  if (!a->out) {
    cli_error(CMD, "--out DIR is required");
    bad++;
  }
  const double from = a->from, to = a->to;
  int K = (int)a->points;
  if (P != P_COUNT && !isnan(from) && !isnan(to)) {
    const double lo = PARAMS[P].lo, hi = PARAMS[P].hi;
    for (int e = 0; e < 2; e++) {
      double v = e ? to : from;
      const char *flag = e ? "--to" : "--from";
      if (!(v >= lo && v <= hi)) {
        cli_error(CMD, "%s %g is outside the range of %s, [%g, %g]", flag, v, PARAMS[P].name, lo,
                  hi);
        bad++;
      } else if (PARAMS[P].integer && v != floor(v)) {
        cli_error(CMD, "%s %g: %s counts spheres and needs an integer", flag, v, PARAMS[P].name);
        bad++;
      }
    }
    if (PARAMS[P].integer) {
      int span = (int)fabs(to - from) + 1;
      if (K == 0) K = span;
      if (K > span) {
        cli_error(CMD, "--points %d asks for more values than the %d integers from %g to %g", K,
                  span, from, to);
        bad++;
      }
    } else if (K == 0) {
      K = 5;
    }
    if (K == 1 && from != to) {
      cli_error(CMD, "--points 1 needs --from = --to (got %g and %g)", from, to);
      bad++;
    }
  }
  a->K = K;
  return bad;
}

/* Parse and check the command line into *a (the pours with the execution settings ex): 0, -1
 * after --help, else the number of problems. */
static int parse(int argc, char **argv, const osp_exec *ex, sweep_args *a)
{
  *a = (sweep_args){.from = NAN, .to = NAN, .replicas = 1};
  shape_arg_defaults(&a->sa);
  pour_arg_defaults(&a->pa, ex);
  cli_opt opts[SHAPE_ARG_NOPTS + POUR_ARG_NOPTS + 16];
  /* the shape flags less --shape and --n: PARAM chooses the shape and its sphere count */
  cli_opt shp[SHAPE_ARG_NOPTS];
  shape_arg_options(&a->sa, shp);
  int nopts = 0;
  for (int k = 0; k < SHAPE_ARG_NOPTS; k++)
    if (strcmp(shp[k].name, "shape") != 0 && strcmp(shp[k].name, "n") != 0) opts[nopts++] = shp[k];
  const int nshape = nopts;
  pour_arg_options(&a->pa, opts + nopts);
  nopts += POUR_ARG_NOPTS;
  const cli_opt more[] = {
      {"from", 0, CLI_REAL, &a->from, -1e9, 1e9, "A", "first value of PARAM (required)", 0},
      {"to", 0, CLI_REAL, &a->to, -1e9, 1e9, "B", "last value of PARAM (required)", 0},
      {"points", 'k', CLI_INT, &a->points, 1, 10000, "K",
       "values from A to B, equally spaced [5; integer PARAM: every integer]", 0},
      {"replicas", 'K', CLI_INT, &a->replicas, 1, 10000, "R", "pours per point, seeds S..S+R-1 [1]",
       0},
      {"volume", 0, CLI_REAL, &a->volume, 1e-18, 1.0, "V",
       "particle volume every shape is scaled to [m^3] [4/3 pi a^3, a = --radius]", 0},
      {"threads", 't', CLI_INT, &a->threads, 0, 1024, "T",
       "OpenMP threads, one pour each (0 = OMP_NUM_THREADS) [0]", 0},
      {"out", 'o', CLI_STRING, &a->out, 1, 0, "DIR",
       "write DIR/sweep.csv (and DIR/sweep.png) (required)", 0},
      {"no-plots", 0, CLI_FLAG, &a->no_plots, 0, 0, NULL, "do not run gnuplot even if it is on PATH",
       0},
      {"quiet", 'q', CLI_FLAG, &a->quiet, 0, 0, NULL, "no line per finished pour on stderr", 0},
  };
  for (unsigned k = 0; k < sizeof more / sizeof more[0]; k++)
    opts[nopts++] = more[k];
  const char *usage =
      "PARAM --from A --to B [--points K] [--replicas R] --out DIR [options]\n\n"
      "phi against one shape parameter.  PARAM: delta (trimer Delta a / a), theta (trimer apex "
      "angle,\n"
      "deg), ring (spheres in a planar ring), spheroid (spheres approximating a prolate spheroid "
      "of\n"
      "--aspect), ellipsoid (spheres approximating an ellipsoid 1.25:1:0.8, or --axes).  Every "
      "shape is\n"
      "scaled to the volume of a sphere of radius --radius (or --volume) before it is poured.";
  const char *pos[2];
  int npos = 0;
  int bad = cli_parse(CMD, argc, argv, 1, opts, nopts, pos, 2, &npos, usage);
  if (bad < 0) return -1;
  bad += check_param(a, pos, npos, opts, nopts, nshape);
  bad += pour_arg_finish(CMD, &a->pa);
  return bad;
}

/* The K points and their shapes (a point whose shape cannot be built keeps the reason), after
 * the default volume and --axes are settled; NULL (message printed) on failure. */
static point *make_points(sweep_args *a)
{
  const int K = a->K;
  shape_arg *sa = &a->sa;
  if (!(a->volume > 0)) a->volume = 4.0 / 3.0 * OSP_PI * sa->args.a * sa->args.a * sa->args.a;
  if (sa->axes) { /* parse --axes through the shared helper (a one-sphere probe always builds) */
    shape_arg probe = *sa;
    probe.shape = "ellipsoid";
    probe.args.n = 1;
    osp_shape scratch;
    if (shape_arg_build(CMD, &probe, &scratch)) return NULL;
    memcpy(sa->args.axes, probe.args.axes, sizeof sa->args.axes);
  }
  point *pt = calloc((size_t)K, sizeof *pt);
  if (!pt) {
    cli_error(CMD, "out of memory");
    return NULL;
  }
  for (int k = 0; k < K; k++) {
    double v = K > 1 ? a->from + (a->to - a->from) * k / (K - 1) : a->from;
    if (PARAMS[a->P].integer) v = round(v);
    if (k > 0 && PARAMS[a->P].integer && v == pt[k - 1].value) {
      cli_error(CMD, "--points %d gives the value %g twice; use fewer points", K, v);
      free(pt);
      return NULL;
    }
    pt[k].value = v;
    pt[k].built = !build_point(a->P, sa, a->volume, &pt[k]);
  }
  return pt;
}

/* The pours of a run: job j pours replica rep of point job_point[j]. */
typedef struct sweep_jobs {
  int n;              //!< jobs: built points x replicas
  int *point;         //!< [n] the point of each job (a point's jobs are contiguous)
  osp_pour_result *res; //!< [n]
  int *status;        //!< [n] OSP status of each pour
  double *vals;       //!< [2 n] scratch: one point's phi, then phi_com values
} sweep_jobs;

static void jobs_free(sweep_jobs *jb)
{
  free(jb->point);
  free(jb->res);
  free(jb->status);
  free(jb->vals);
}

/* Point k has all its replicas: its statistics over the pours that succeeded. */
static void finish_point(point *p, int k, const sweep_jobs *jb)
{
  double *phi = jb->vals, *com = jb->vals + (jb->n > 0 ? jb->n : 1);
  int settled = 0, m = 0;
  for (int q = 0; q < jb->n; q++) {
    if (jb->point[q] != k || jb->status[q]) continue;
    phi[m] = jb->res[q].phi.phi;
    com[m] = jb->res[q].phi.phi_com;
    settled += jb->res[q].settled;
    p->particles = jb->res[q].particles;
    if (m == 0) p->phi_err = jb->res[q].phi.phi_err;
    m++;
  }
  if (m > 0) {
    replica_mean_err(phi, m, &p->phi, &p->phi_err);
    replica_mean_err(com, m, &p->phi_com, &p->phi_com_err);
  }
  p->settled = settled;
}

/* One finished pour: its line on stderr, the point's bookkeeping, and the CSV when the point
 * is complete (inside the critical section of the pour loop). */
static int record_pour(const sweep_args *a, point *pt, const sweep_jobs *jb, int j, int rep,
                       long long seed, const char *msg, const char *csv)
{
  const int k = jb->point[j], R = (int)a->replicas;
  const osp_pour_result *res = &jb->res[j];
  const sweep_param P = a->P;
  point *p = &pt[k];
  p->done++;
  p->wall += res->wall_seconds;
  if (jb->status[j]) {
    if (!p->failed) snprintf(p->reason, sizeof p->reason, "pour (seed %lld): %s", seed, msg);
    p->failed++;
  }
  if (!a->quiet) {
    if (jb->status[j])
      fprintf(stderr, "  %s = %-8g replica %d/%d (seed %lld): FAILED: %s\n", PARAMS[P].name,
              p->value, rep + 1, R, seed, msg);
    else
      fprintf(stderr,
              "  %s = %-8g replica %d/%d (seed %lld): phi = %.4f  phi_com = %.4f  %s  %.1f s\n",
              PARAMS[P].name, p->value, rep + 1, R, seed, res->phi.phi, res->phi.phi_com,
              res->settled ? "settled" : "t_max", res->wall_seconds);
  }
  if (p->done < R) return 0;
  finish_point(p, k, jb); /* the point is complete: its statistics, and the CSV so far */
  return write_csv(csv, P, pt, a->K, R, a->volume);
}

/* Pour every replica of every built point, K x R jobs over the OpenMP threads, and keep
 * DIR/sweep.csv up to date; 1 if the CSV could not be written (or memory ran out), else 0. */
static int run_pours(const sweep_args *a, point *pt, const char *csv)
{
  const int K = a->K, R = (int)a->replicas;
  const sweep_param P = a->P;
  int nbuilt = 0;
  for (int k = 0; k < K; k++)
    nbuilt += pt[k].built;
#ifdef _OPENMP
  if (a->threads > 0) omp_set_num_threads((int)a->threads);
  const int nthr = omp_get_max_threads();
#else
  const int nthr = 1;
#endif
  const int njobs = nbuilt * R;
  sweep_jobs jb = {njobs, malloc((size_t)(njobs ? njobs : 1) * sizeof *jb.point),
                   calloc((size_t)(njobs ? njobs : 1), sizeof *jb.res),
                   calloc((size_t)(njobs ? njobs : 1), sizeof *jb.status),
                   malloc(2 * (size_t)(njobs ? njobs : 1) * sizeof *jb.vals)};
  if (!jb.point || !jb.res || !jb.status || !jb.vals) {
    cli_error(CMD, "out of memory");
    jobs_free(&jb);
    return -1;
  }
  for (int k = 0, j = 0; k < K; k++)
    for (int r = 0; r < R && pt[k].built; r++)
      jb.point[j++] = k;
  fprintf(stderr,
          "ospack sweep: %s from %g to %g, %d point%s x %d replica%s, %d particles each, volume "
          "%.4g m^3, "
          "%d thread%s\n",
          PARAMS[P].column, a->from, a->to, K, K > 1 ? "s" : "", R, R > 1 ? "s" : "",
          a->pa.cfg.particles, a->volume, nthr, nthr > 1 ? "s" : "");
  for (int k = 0; k < K; k++)
    if (!pt[k].built)
      fprintf(stderr, "ospack sweep: point %s = %g skipped: %s\n", PARAMS[P].name, pt[k].value,
              pt[k].reason);
  int csv_bad = 0;
  const int outer = njobs < nthr ? (njobs > 0 ? njobs : 1) : nthr;
  (void)outer; /* unused without OpenMP */
#pragma omp parallel for num_threads(outer) schedule(dynamic)
  for (int j = 0; j < njobs; j++) {
    const int k = jb.point[j];
    int rep = 0; /* replica index: the point's jobs are contiguous */
    for (int q = j - 1; q >= 0 && jb.point[q] == k; q--)
      rep++;
    osp_pour_config c = a->pa.cfg;
    c.seed = (uint64_t)a->pa.seed + (uint64_t)rep;
    c.progress = NULL;
    jb.status[j] = osp_pour_run(&pt[k].shape, &a->pa.par, &c, &jb.res[j], NULL);
    char msg[512] = "";
    if (jb.status[j]) snprintf(msg, sizeof msg, "%s", osp_error_message());
#pragma omp critical(sweep_bookkeeping)
    csv_bad |= record_pour(a, pt, &jb, j, rep, (long long)c.seed, msg, csv);
  }
  if (njobs == 0) csv_bad |= write_csv(csv, P, pt, K, R, a->volume);
  jobs_free(&jb);
  return csv_bad;
}

/* The table on stdout, the plot, and the failed points; the exit status. */
static int report(const sweep_args *a, const point *pt, const char *csv, const char *png,
                  int csv_bad)
{
  const int K = a->K, R = (int)a->replicas;
  const sweep_param P = a->P;
  int nfail = 0;
  printf("ospack sweep: %s, %d point%s x %d replica%s, %d particles, volume %.4g m^3 (d_volume "
         "%.4g mm)\n",
         PARAMS[P].column, K, K > 1 ? "s" : "", R, R > 1 ? "s" : "", a->pa.cfg.particles,
         a->volume, 1e3 * cbrt(6.0 * a->volume / OSP_PI));
  printf("  %10s %8s %8s %8s %8s %7s %7s %8s\n", PARAMS[P].name, "phi", "phi_err", "phi_com",
         "spheres", "aspect", "settled", "wall_s");
  for (int k = 0; k < K; k++) {
    const point *p = &pt[k];
    if (!p->built || p->failed) {
      nfail++;
      printf("  %10g %8s %8s %8s %8d %7s %7s %8.1f  failed: %s\n", p->value, "nan", "nan", "nan",
             p->built ? p->shape.n : 0, "-", "-", p->wall, p->reason);
    } else {
      printf("  %10g %8.4f %8.4f %8.4f %8d %7.3f %4d/%-2d %8.1f\n", p->value, p->phi, p->phi_err,
             p->phi_com, p->shape.n, p->shape.aspect_ratio, p->settled, R, p->wall);
    }
  }
  if (R == 1)
    printf("  (one replica: phi_err is only the integration bound; use --replicas 3 or more)\n");
  printf("  wrote %s", csv);
  fflush(stdout);
  if (!csv_bad && !a->no_plots && K - nfail > 0) {
    int pl = plot_sweep(CMD, csv, png, PARAMS[P].label);
    printf(pl == 1 ? ", %s\n" : "\n", png);
  } else {
    printf("\n");
  }
  fflush(stdout);
  if (nfail)
    cli_error(CMD, "%d of %d point%s failed (phi = nan in %s; see the reason column)", nfail, K,
              K > 1 ? "s" : "", csv);
  return (csv_bad || nfail) ? 1 : 0;
}

int cmd_sweep(int argc, char **argv, const cli_context *cx)
{
  sweep_args a;
  int bad = parse(argc, argv, &cx->exec, &a);
  if (bad < 0) return 0;
  if (bad) return 1;
  if (cx->check_only) return 0; /* the CLI fuzz target: arguments checked, nothing run */
  point *pt = make_points(&a);
  if (!pt) return 1;
  if (output_mkdir(CMD, a.out)) {
    free(pt);
    return 1;
  }
  char csv[4096], png[4096];
  snprintf(csv, sizeof csv, "%s/sweep.csv", a.out);
  snprintf(png, sizeof png, "%s/sweep.png", a.out);
  int csv_bad = run_pours(&a, pt, csv);
  if (csv_bad < 0) {
    free(pt);
    return 1;
  }
  int rc = report(&a, pt, csv, png, csv_bad);
  free(pt);
  return rc;
}
