/** \file cmd_bench_cmaes.c  `ospack bench cmaes`: verify the CMA-ES library on test functions.
 *
 * 1. Evaluations to reach f < 1e-8 (median over --runs seeds, default population) on sphere,
 *    ellipsoid (condition 1e6) and Rosenbrock at n = 10 and 20, from x0 ~ U[-5, 5]^n with
 *    sigma0 = 2.5, beside the figures of Hansen's reference C implementation (REF_SOURCE:
 *    c-cmaes at commit b1c6beb6, the same protocol, 11 seeds); Rastrigin with IPOP restarts
 *    (population doubled at each restart, Auger & Hansen 2005), for which the reference has
 *    no figure.
 * 2. A noisy sphere, f = |x|^2 + N(0, 1e-3^2) at n = 10: the true f of the final mean after a
 *    fixed evaluation budget, plain CMA-ES against UH-CMA-ES.
 * 3. The cost of one generation (ask + tell, objective excluded) at the optimizer's sizes
 *    n = 17 and 97 (N = 5 and 25 spheres: 1 + 4 (N - 1) parameters).
 *
 * `--json FILE` writes the table of part 1 (a list of objects with function, n, lambda,
 * evaluations_median, successes, runs, ...), atomically. */
#include "cli.h"
#include "ospack/cmaes.h"
#include "commands.h"
#include "harness.h"
#include "testfns.h"

#include "ospack/config.h"
#include "ospack/error.h"
#include "ospack/fileio.h"
#include "ospack/timer.h"

#include <jansson.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define CMD "bench cmaes"
#define FTARGET 1e-8
/* where the reference figures of the table come from: who ran what, and how */
#define REF_WHO "Hansen's c-cmaes (github.com/CMA-ES/c-cmaes, commit b1c6beb6)"
#define REF_HOW "11 seeds, x0 ~ U[-5,5]^n, sigma0 = 2.5, default lambda, median evaluations to f < 1e-8"
#define REF_SOURCE REF_WHO ", " REF_HOW
#define MAXRUNS 101

typedef struct conv_case {
  const char *function; //!< testfns name
  int n;                //!< dimension
  int ipop;             //!< 1: IPOP restarts, doubling lambda
  long reference;       //!< evaluations of Hansen's reference implementation (0: none)
  long budget;          //!< evaluation budget per run (all restarts)
} conv_case;

typedef struct conv_result {
  long evals_median;    //!< over the successful runs (-1 when none)
  int successes, runs;
  int lambda;           //!< (initial) population size
  int lambda_final;     //!< median population size of the last restart (IPOP)
  double seconds;       //!< wall time of all runs
} conv_result;

static int cmp_long(const void *a, const void *b)
{
  long x = *(const long *)a, y = *(const long *)b;
  return (x > y) - (x < y);
}

static int cmp_int(const void *a, const void *b)
{
  int x = *(const int *)a, y = *(const int *)b;
  return (x > y) - (x < y);
}

static void random_start(cmaes_rng *g, double *x, int n)
{
  for (int i = 0; i < n; i++) x[i] = -5.0 + 10.0 * cmaes_rng_uniform(g);
}

/* Run one CMA-ES to its stop on fn; returns the status, sets *evals and *reached. */
static int run_to_stop(testfn_fn fn, const cmaes_params *p, long *evals, int *reached, double *fbuf)
{
  cmaes_t *es = NULL;
  int st = cmaes_init(&es, p);
  if (st) return st;
  int n = p->n;
  while (!cmaes_stop(es)) {
    const double *x;
    int count;
    if ((st = cmaes_ask(es, &x, &count)) != OSP_OK) break;
    for (int k = 0; k < count; k++) fbuf[k] = fn(x + (size_t)k * n, n);
    if ((st = cmaes_tell(es, fbuf, count)) != OSP_OK) break;
  }
  *evals = cmaes_fevals(es);
  *reached = cmaes_stop(es) && strcmp(cmaes_stop(es), "ftarget") == 0;
  cmaes_free(&es);
  return st;
}

static int run_case(const conv_case *c, int runs, uint64_t seed0, conv_result *res)
{
  testfn_fn fn = testfn_by_name(c->function);
  int n = c->n;
  long evals[MAXRUNS];
  int lamfin[MAXRUNS];
  double *x0 = malloc((size_t)n * sizeof *x0);
  double *fbuf = malloc((size_t)(4 << 14) * sizeof *fbuf);
  if (!x0 || !fbuf) {
    free(x0);
    free(fbuf);
    return OSP_ERROR(OSP_ENOMEM, "out of memory");
  }
  memset(res, 0, sizeof *res);
  res->runs = runs;
  double t0 = osp_wtime();
  int st = OSP_OK;
  for (int r = 0; r < runs && st == OSP_OK; r++) {
    uint64_t seed = seed0 + 1000003ULL * (uint64_t)r;
    cmaes_rng g;
    cmaes_rng_seed(&g, seed ^ 0x5eedULL);
    cmaes_params p;
    cmaes_params_default(&p, n);
    p.sigma0 = 2.5;
    p.ftarget = FTARGET;
    res->lambda = p.lambda = 4 + (int)floor(3 * log((double)n));
    long total = 0;
    int reached = 0;
    for (int restart = 0; restart < 10 && !reached && total < c->budget; restart++) {
      random_start(&g, x0, n);
      p.xstart = x0;
      p.seed = seed + (uint64_t)restart;
      p.maxfevals = c->budget - total;
      long ev = 0;
      st = run_to_stop(fn, &p, &ev, &reached, fbuf);
      total += ev;
      lamfin[r] = p.lambda;
      if (!c->ipop || st) break;
      if (!reached) p.lambda *= 2;
    }
    if (reached) evals[res->successes++] = total;
  }
  res->seconds = osp_wtime() - t0;
  if (res->successes) {
    qsort(evals, (size_t)res->successes, sizeof *evals, cmp_long);
    int s = res->successes;
    res->evals_median = s % 2 ? evals[s / 2] : (evals[s / 2 - 1] + evals[s / 2]) / 2;
  } else {
    res->evals_median = -1;
  }
  qsort(lamfin, (size_t)runs, sizeof *lamfin, cmp_int);
  res->lambda_final = lamfin[runs / 2];
  free(x0);
  free(fbuf);
  return st;
}

/* Variants of the noisy-sphere comparison. */
typedef struct noisy_variant {
  const char *label;   //!< printed name
  int uh;              //!< uncertainty handling on
  double alpha_sigma;  //!< 0: default 1 + 2/(n+10); 1: no sigma treatment
  int maxevals;        //!< cap on evaluations per candidate
  int mean;            //!< aggregate repeats by their mean
} noisy_variant;

/* Noisy sphere: true f of the final mean after `budget` evaluations.  The stagnation test is
 * off so that every variant spends the whole budget. */
static int run_noisy(const noisy_variant *v, int n, double noise, long budget, uint64_t seed,
                     double *ftrue)
{
  cmaes_rng g, nz;
  cmaes_rng_seed(&g, seed ^ 0x5eedULL);
  cmaes_rng_seed(&nz, seed ^ 0x9015eULL);
  double *x0 = malloc((size_t)n * sizeof *x0), *xm = malloc((size_t)n * sizeof *xm);
  if (!x0 || !xm) {
    free(x0);
    free(xm);
    return OSP_ERROR(OSP_ENOMEM, "out of memory");
  }
  random_start(&g, x0, n);
  cmaes_params p;
  cmaes_params_default(&p, n);
  p.xstart = x0;
  p.sigma0 = 2.5;
  p.seed = seed;
  p.maxfevals = budget;
  p.stagnation = 0;
  p.uh = v->uh;
  p.uh_alpha_sigma = v->alpha_sigma;
  p.uh_maxevals = v->maxevals;
  p.uh_mean = v->mean;
  cmaes_t *es = NULL;
  double *fbuf = NULL;
  int st = cmaes_init(&es, &p);
  /* at most 2 lambda points (candidates and re-evaluations), each evaluated maxevals times */
  if (st == OSP_OK && !(fbuf = malloc((size_t)2 * cmaes_lambda(es) * v->maxevals * sizeof *fbuf)))
    st = OSP_ERROR(OSP_ENOMEM, "out of memory");
  while (st == OSP_OK && !cmaes_stop(es)) {
    const double *x;
    int count;
    if ((st = cmaes_ask(es, &x, &count)) != OSP_OK) break;
    for (int k = 0; k < count; k++)
      fbuf[k] = testfn_sphere(x + (size_t)k * n, n) + noise * cmaes_rng_normal(&nz);
    st = cmaes_tell(es, fbuf, count);
  }
  if (es) {
    cmaes_mean(es, xm);
    *ftrue = testfn_sphere(xm, n);
  }
  cmaes_free(&es);
  free(fbuf);
  free(x0);
  free(xm);
  return st;
}

/* Microseconds per generation (ask + tell only), median and minimum over `reps` fresh runs
 * of `gens` generations on the sphere. */
static int time_update(int n, int lambda, int gens, int reps, double *med, double *mn)
{
  double t[64], *x0 = calloc((size_t)n, sizeof *x0), *fbuf = malloc((size_t)lambda * 4 * sizeof *fbuf);
  if (!x0 || !fbuf) {
    free(x0);
    free(fbuf);
    return OSP_ERROR(OSP_ENOMEM, "out of memory");
  }
  for (int i = 0; i < n; i++) x0[i] = 1.0;
  int st = OSP_OK;
  for (int r = 0; r < reps && st == OSP_OK; r++) {
    cmaes_params p;
    cmaes_params_default(&p, n);
    p.lambda = lambda;
    p.xstart = x0;
    p.sigma0 = 0.5;
    p.seed = 7 + (uint64_t)r;
    cmaes_t *es = NULL;
    if ((st = cmaes_init(&es, &p)) != OSP_OK) break;
    double spent = 0;
    int g;
    for (g = 0; g < gens && !cmaes_stop(es); g++) {
      const double *x;
      int count;
      double t0 = osp_wtime();
      st = cmaes_ask(es, &x, &count);
      spent += osp_wtime() - t0;
      if (st) break;
      for (int k = 0; k < count; k++) fbuf[k] = testfn_sphere(x + (size_t)k * n, n);
      t0 = osp_wtime();
      st = cmaes_tell(es, fbuf, count);
      spent += osp_wtime() - t0;
      if (st) break;
    }
    t[r] = 1e6 * spent / (g ? g : 1);
    cmaes_free(&es);
  }
  if (st == OSP_OK) {
    *mn = bench_min(t, reps);
    *med = bench_median(t, reps);
  }
  free(x0);
  free(fbuf);
  return st;
}

static json_t *conv_json(const conv_case *c, const conv_result *r)
{
  json_t *o = json_object();
  json_object_set_new(o, "function", json_string(c->function));
  json_object_set_new(o, "n", json_integer(c->n));
  json_object_set_new(o, "lambda", json_integer(r->lambda));
  json_object_set_new(o, "evaluations_median", r->evals_median >= 0 ? json_integer(r->evals_median) : json_null());
  json_object_set_new(o, "successes", json_integer(r->successes));
  json_object_set_new(o, "runs", json_integer(r->runs));
  json_object_set_new(o, "restarts", json_string(c->ipop ? "ipop" : "none"));
  json_object_set_new(o, "lambda_final_median", json_integer(r->lambda_final));
  json_object_set_new(o, "ftarget", json_real(FTARGET));
  json_object_set_new(o, "reference_evaluations", c->reference ? json_integer(c->reference) : json_null());
  json_object_set_new(o, "reference_source", c->reference ? json_string(REF_SOURCE) : json_null());
  return o;
}

/* Everything the command line says. */
typedef struct cmaes_args {
  const char *json; //!< --json FILE
  long runs;        //!< seeds per case
  long seed;        //!< base seed
  int quick;        //!< n = 10 only, short noisy budget
} cmaes_args;

/* Parse the command line into *a: 0, -1 after --help, else the number of problems (each
 * printed). */
static int parse(int argc, char **argv, cmaes_args *a)
{
  *a = (cmaes_args){.runs = 11, .seed = 1};
  cli_opt opts[] = {
      {"json", 0, CLI_STRING, &a->json, 0, -1, "FILE", "write the convergence table as JSON", 0},
      {"runs", 0, CLI_INT, &a->runs, 1, MAXRUNS, "N", "seeds per case (default 11)", 0},
      {"quick", 0, CLI_FLAG, &a->quick, 0, -1, NULL, "n = 10 only, 3 runs, short noisy budget", 0},
      {"seed", 0, CLI_INT, &a->seed, 0, 2147483647, "S", "base seed (default 1)", 0},
  };
  int nopts = (int)(sizeof opts / sizeof opts[0]);
  int bad = cli_parse(CMD, argc, argv, 1, opts, nopts, NULL, 0, NULL, "[options]");
  if (bad == 0 && a->quick && !opts[1].seen) a->runs = 3;
  return bad;
}

/* Part 1: evaluations to f < FTARGET beside the reference, one row per case on stdout and one
 * object each appended to `list`; an OSP_* status. */
static int convergence_table(const cmaes_args *a, json_t *list)
{
  /* Reference: REF_SOURCE (0: the reference has no figure for the case). */
  const conv_case cases[] = {
      {"sphere", 10, 0, 1460, 100000},     {"ellipsoid", 10, 0, 6370, 100000},
      {"rosenbrock", 10, 0, 6680, 100000}, {"sphere", 20, 0, 2760, 200000},
      {"ellipsoid", 20, 0, 20200, 200000}, {"rosenbrock", 20, 0, 21600, 200000},
      {"rastrigin", 10, 1, 0, 2000000},    {"rastrigin", 20, 1, 0, 4000000},
  };
  int ncases = (int)(sizeof cases / sizeof cases[0]);
  printf("\nevaluations to f < %.0e from x0 ~ U[-5,5]^n, sigma0 = 2.5, default lambda; median over the\n"
         "successful runs of %ld seeds.  Rastrigin: IPOP (lambda doubled at each restart,\n"
         "lambda_final = median population of the last restart).\n"
         "reference: " REF_WHO ",\n"
         "  " REF_HOW ";\n"
         "  ratio = evaluations / reference (expected <= 1.10); the reference has no Rastrigin figure.\n\n",
         FTARGET, a->runs);
  printf("%-11s %3s %7s %12s %10s %10s %7s %8s\n", "function", "n", "lambda", "evals_median",
         "successes", "reference", "ratio", "seconds");
  int st = OSP_OK;
  for (int i = 0; i < ncases && st == OSP_OK; i++) {
    const conv_case *c = &cases[i];
    if (a->quick && c->n != 10) continue;
    conv_result r;
    st = run_case(c, (int)a->runs, (uint64_t)a->seed, &r);
    if (st) break;
    char ref[32], ratio[16], lam[24], succ[24];
    if (c->reference) {
      snprintf(ref, sizeof ref, "%ld", c->reference);
      if (r.evals_median > 0) snprintf(ratio, sizeof ratio, "%.3f", (double)r.evals_median / c->reference);
      else snprintf(ratio, sizeof ratio, "-");
    } else { /* nothing to compare with: not ospack's own figures in the reference column */
      snprintf(ref, sizeof ref, "none");
      snprintf(ratio, sizeof ratio, "-");
    }
    if (c->ipop) snprintf(lam, sizeof lam, "%d->%d", r.lambda, r.lambda_final);
    else snprintf(lam, sizeof lam, "%d", r.lambda);
    snprintf(succ, sizeof succ, "%d/%d", r.successes, r.runs);
    printf("%-11s %3d %7s %12ld %10s %10s %7s %8.2f\n", c->function, c->n, lam, r.evals_median, succ,
           ref, ratio, r.seconds);
    fflush(stdout);
    json_array_append_new(list, conv_json(c, &r));
  }
  return st;
}

/* Part 2: the noisy sphere, plain CMA-ES against the UH variants; an OSP_* status. */
static int noisy_table(const cmaes_args *a)
{
  const noisy_variant variants[] = {
      {"plain CMA-ES", 0, 0, 1, 0},
      {"UH, more evaluations (<= 100, mean), sigma kept", 1, 1.0, 100, 1},
      {"UH, sigma *= 1 + 2/(n+10) and more evaluations", 1, 0, 100, 1},
      {"UH, sigma *= 1 + 2/(n+10) only (1 evaluation)", 1, 0, 1, 0},
  };
  const long runs = a->runs;
  int nv = (int)(sizeof variants / sizeof variants[0]), n = 10;
  long budget = a->quick ? 3000 : 20000;
  double noise = 1e-3, fv[4][MAXRUNS], plain_med = 0;
  printf("\nnoisy sphere: f = |x|^2 + N(0, %.0e^2), n = %d, budget %ld evaluations (stagnation test\n"
         "off), x0 ~ U[-5,5]^n, sigma0 = 2.5; true f of the final mean over %ld seeds\n",
         noise, n, budget, runs);
  printf("  %-50s %10s %10s %10s %8s\n", "variant", "median", "min", "max", "closer");
  int st = OSP_OK;
  for (int v = 0; v < nv && st == OSP_OK; v++) {
    for (int r = 0; r < runs && st == OSP_OK; r++)
      st = run_noisy(&variants[v], n, noise, budget, (uint64_t)a->seed + 7919ULL * (uint64_t)r, &fv[v][r]);
    if (st) break;
    double mn = bench_min(fv[v], (int)runs), mx = fv[v][0];
    for (int r = 1; r < runs; r++) mx = fmax(mx, fv[v][r]);
    double med = bench_median(fv[v], (int)runs);
    if (v == 0) plain_med = med;
    printf("  %-50s %10.3e %10.3e %10.3e %7.2fx\n", variants[v].label, med, mn, mx, plain_med / med);
    fflush(stdout);
  }
  return st;
}

/* Part 3: the cost of one generation at the optimizer's sizes; an OSP_* status. */
static int update_cost_table(const cmaes_args *a)
{
  const int sizes[][2] = {{17, 0}, {17, 40}, {97, 0}, {97, 40}};
  int reps = a->quick ? 3 : 7, gens = a->quick ? 40 : 200;
  printf("\ncost of one generation (ask + tell, objective excluded; eigendecomposition included),\n"
         "median and minimum of %d runs of %d generations, one thread\n", reps, gens);
  printf("  %3s %6s %14s %14s\n", "n", "lambda", "us_median", "us_min");
  int st = OSP_OK;
  for (int i = 0; i < 4 && st == OSP_OK; i++) {
    int n = sizes[i][0], lam = sizes[i][1] ? sizes[i][1] : 4 + (int)floor(3 * log((double)n));
    double med = 0, mn = 0;
    st = time_update(n, lam, gens, reps, &med, &mn);
    if (st == OSP_OK) printf("  %3d %6d %14.1f %14.1f\n", n, lam, med, mn);
  }
  return st;
}

/* --json FILE: the convergence table after every part succeeded (st), else abandoned; the
 * status. */
static int finish_json(osp_afile *af, const char *path, json_t *list, int st)
{
  if (st != OSP_OK) {
    osp_afile_abort(af);
  } else if (json_dumpf(list, af->fp, JSON_INDENT(2)) != 0 || fputc('\n', af->fp) == EOF) {
    osp_afile_abort(af);
    st = OSP_ERROR(OSP_EIO, "cannot write '%s'", path);
  } else {
    st = osp_afile_commit(af);
  }
  return st;
}

int bench_cmaes_main(int argc, char **argv, const cli_context *cx)
{
  cmaes_args a;
  int bad = parse(argc, argv, &a);
  if (bad < 0) return 0;
  if (bad > 0) return 1;
  if (cx->check_only) return 0; /* the CLI fuzz target: arguments checked, nothing run */
  osp_afile af = {0};
  if (a.json && osp_afile_open(&af, a.json) != OSP_OK) { /* fail before the long runs */
    cli_error(CMD, "%s", osp_error_message());
    return 1;
  }
  printf("ospack bench cmaes (%s; %s)\n", OSP_COMPILER, OSP_BUILD_FLAGS);
  json_t *list = json_array();
  int st = convergence_table(&a, list);
  if (st == OSP_OK) st = noisy_table(&a);
  if (st == OSP_OK) st = update_cost_table(&a);
  if (a.json) st = finish_json(&af, a.json, list, st);
  json_decref(list);
  if (st != OSP_OK) {
    cli_error(CMD, "%s", osp_error_message());
    return 1;
  }
  return 0;
}
