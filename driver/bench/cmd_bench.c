/** \file cmd_bench.c  `ospack bench [SUITE] [options]`: the benchmark suites (perf/).
 *
 * Suites: steps (default; one microbenchmark per step of the DEM loop on a settled bed), peak
 * (FMA, sqrt/division and triad ceilings), threads (2 threads on one simulation against two
 * 1-thread simulations at once), scaling (cost per sphere-step and bytes per sphere against N),
 * run (whole steps on a bed, optionally written as LAMMPS input first: the ospack side of
 * perf/compare-lammps), structure (g(r) and the S(q) FFT), cmaes (the CMA-ES reference table and
 * the cost of one update; its own options), collide, drift and approach (the time step: the
 * restitution of single impacts, the energy drift of a bed with the damping off, the approach
 * speeds over a pour; their own options, cmd_bench_dt.c), all (every suite in turn).
 *
 * Each suite accepts only the options that mean something to it; the others are reported as
 * unknown.  `--json FILE` writes (atomically, opened before the runs so a bad path fails
 * early) a list of entries {name, item, items, threads, median_s, min_s, ns_per_item,
 * ns_per_item_min, unit, ...}; the whole-step entries carry sphere_steps_per_second. */
#include "cli.h"
#include "commands.h"

#include "bench_bed.h"
#include "bench_peak.h"
#include "bench_scaling.h"
#include "bench_steps.h"
#include "bench_structure.h"
#include "bench_union.h"
#include "bench_threads.h"
#include "harness.h"

#include "ospack/contact.h"
#include "ospack/error.h"
#include "ospack/fileio.h"
#include "ospack/lammps_data.h"
#include "ospack/timer.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

enum {
  S_STEPS = 1 << 0,
  S_PEAK = 1 << 1,
  S_THREADS = 1 << 2,
  S_SCALING = 1 << 3,
  S_RUN = 1 << 4,
  S_STRUCTURE = 1 << 5,
  S_ALL = 1 << 6,
  S_UNION = 1 << 7,
};

typedef struct bench_opts {
  long particles, threads, repeats, seed, steps, template_n, relax;
  double template_time;
  const char *json, *csv, *lammps;
  int million, quick;
  int seen_particles, seen_repeats, seen_steps, seen_relax;
} bench_opts;

typedef struct bench_suite {
  const char *name;
  int mask;            //!< S_* of a suite run here; 0 for one with its own command line
  osp_command_fn main; //!< suites with their own command line
  const char *summary;
} bench_suite;

static const bench_suite suites[] = {
    {"steps", S_STEPS, NULL, "one microbenchmark per step on a settled bed (default)"},
    {"peak", S_PEAK, NULL, "this machine's ceilings: FMA, sqrt/division, triad bandwidth"},
    {"threads", S_THREADS, NULL, "2 threads on one simulation vs two 1-thread simulations at once"},
    {"scaling", S_SCALING, NULL, "cost per sphere-step and bytes per sphere from 1,000 to 100,000 particles"},
    {"run", S_RUN, NULL, "whole steps on a bed (--write-lammps: the same bed as LAMMPS input)"},
    {"structure", S_STRUCTURE, NULL, "g(r) and the S(q) FFT"},
    {"union", S_UNION, NULL, "union volume, centre of mass and inertia of 5, 25 and 100 spheres"},
    {"cmaes", 0, bench_cmaes_main, "CMA-ES on benchmark functions against Hansen's reference"},
    {"collide", 0, bench_collide_main, "realised restitution of single impacts against the time step"},
    {"drift", 0, bench_drift_main, "energy drift of a bed with the damping off against the time step"},
    {"approach", 0, bench_approach_main, "approach speeds and static contacts over a pour: could dt grow?"},
    {"all", S_ALL, NULL, "peak, steps, threads, scaling, structure, union and cmaes --quick in turn"},
};
static const int nsuites = (int)(sizeof suites / sizeof suites[0]);

typedef struct opt_entry {
  cli_opt opt;
  int mask; //!< suites that accept it
} opt_entry;

static void usage(FILE *fp)
{
  fprintf(fp, "usage: ospack bench [SUITE] [options]   (ospack bench SUITE --help for its options)\n\nsuites:\n");
  for (int i = 0; i < nsuites; i++) fprintf(fp, "  %-10s %s\n", suites[i].name, suites[i].summary);
  fprintf(fp, "\ncommon options: --particles N, --threads T, --repeats R, --json FILE\n");
}

static void note_template(const bench_template *t, FILE *out)
{
  fprintf(out, "template: %d %s particles poured in %.1f s (%ld steps, E x 0.01, seed %llu), box %.1f mm, "
               "phi %.4f, KE %.2g m g d\n\n",
          t->nbody, t->shape.name, t->seconds, t->steps, (unsigned long long)t->seed, 1e3 * t->L,
          t->phi, t->ke_mgd);
}

static int suite_peak(const bench_opts *o, bench_peak *pk, bench_table *tab, int print_rows)
{
  bench_print_config(stdout, "bench peak", bench_threads());
  bench_table local = {0};
  int st = bench_peak_measure(pk, (int)o->repeats, o->quick, &local);
  if (!st) {
    if (print_rows) {
      printf("\n");
      bench_table_print(&local, stdout);
    }
    printf("\n");
    bench_peak_print(pk, stdout);
    printf("\n");
    for (int k = 0; k < local.n && !st; k++) st = bench_table_add(tab, &local.rows[k]);
  }
  bench_table_free(&local);
  return st;
}

static int suite_steps(const bench_opts *o, const osp_exec *ex, const bench_template *t,
                       const bench_peak *pk, bench_table *tab)
{
  bench_steps_config c;
  bench_steps_defaults(&c);
  c.exec = *ex;
  c.particles = (int)o->particles;
  c.threads = (int)o->threads;
  c.repeats = (int)o->repeats;
  c.steps = o->steps;
  c.relax = o->relax;
  if (o->quick) c.phi_points = 50000;
  bench_table local = {0};
  int st = bench_steps_run(&c, t, pk, &local, stdout);
  for (int k = 0; k < local.n && !st; k++) st = bench_table_add(tab, &local.rows[k]);
  bench_table_free(&local);
  printf("\n");
  return st;
}

static int suite_threads(const bench_opts *o, const osp_exec *ex, const bench_template *t,
                         const bench_peak *pk, bench_table *tab)
{
  bench_threads_result r;
  int st = bench_threads_run(t, (int)o->particles, o->steps, (int)o->repeats, o->relax, ex, pk, tab,
                             &r, stdout);
  printf("\n");
  return st;
}

static int suite_scaling(const bench_opts *o, const osp_exec *ex, const bench_template *t,
                         bench_table *tab)
{
  const int all[] = {1000, 3000, 10000, 30000, 100000};
  int sizes[BENCH_SCALING_MAX], n = 0;
  long top = o->seen_particles ? o->particles : 100000;
  for (int k = 0; k < 5; k++)
    if (all[k] <= top) sizes[n++] = all[k];
  if (n == 0 || (o->seen_particles && sizes[n - 1] != top)) sizes[n++] = (int)top;
  if (o->million) sizes[n++] = 333334; /* 1,000,002 trimer spheres */
  int st = bench_scaling_run(t, sizes, n, (int)o->repeats, o->steps, o->relax, ex, o->csv, tab, NULL,
                             stdout);
  printf("\n");
  return st;
}

static int suite_run(const bench_opts *o, const osp_exec *ex, const bench_template *t,
                     bench_table *tab)
{
  if (o->threads > 0) bench_set_threads((int)o->threads);
  osp_sim *sim = NULL;
  bench_bed_info bi;
  OSP_TRY(bench_bed_create(&sim, t, (int)o->particles, NULL, ex, o->relax, &bi));
  const osp_system *s = sim->sys;
  char what[160];
  snprintf(what, sizeof what, "bench run: %d %s particles, %d spheres, %ld steps", s->nbody,
           t->shape.name, s->nsph, o->steps);
  bench_print_config(stdout, what, bench_threads());
  printf("  bed      %d x %d tiles, box %.3f x %.3f mm, %ld relaxation steps\n", bi.nx, bi.ny,
         1e3 * bi.lx, 1e3 * bi.ly, o->relax);
  /* machine-readable parameters, for the LAMMPS input of the same run */
  printf("dt_s: %.12e\nskin_m: %.12e\nyoungs_modulus_pa: %.12e\npoisson: %.6f\nrestitution: %.6f\n"
         "gravity: %.6f\nspheres: %d\nparticles: %d\n",
         s->dt, s->par.skin, s->par.E, s->par.nu, s->par.e, s->par.g, s->nsph, s->nbody);
  int st = OSP_OK;
  if (o->lammps) {
    char comment[160];
    snprintf(comment, sizeof comment, "ospack bench bed, %d %s particles, seed %llu, %d x %d tiles",
             s->nbody, t->shape.name, (unsigned long long)t->seed, bi.nx, bi.ny);
    st = osp_lammps_data_write(s, o->lammps, comment);
    if (!st) printf("lammps: %s.data %s.rigid\n", o->lammps, o->lammps);
  }
  double sec[BENCH_REPEATS_CAP];
  int reps = (int)o->repeats;
  for (int k = 0; k < reps && !st; k++) {
    double t0 = osp_wtime();
    st = osp_sim_run(sim, o->steps);
    sec[k] = osp_wtime() - t0;
  }
  if (!st) st = osp_sim_check(sim, 0.1);
  if (!st) {
    bench_row r;
    memset(&r, 0, sizeof r);
    snprintf(r.name, sizeof r.name, "whole step");
    snprintf(r.item, sizeof r.item, "sphere-step");
    r.items = (double)s->nsph * o->steps;
    r.threads = bench_threads();
    r.min = bench_min(sec, reps);
    r.median = bench_median(sec, reps);
    r.sphere_steps_per_second = r.items / r.median;
    bench_table_add(tab, &r);
    long cands = 0;
    for (int u = 0; u < sim->plan->nt; u++) cands += sim->plan->cn[u] - sim->plan->cx[u];
    printf("thread_shares:"); /* per thread: spheres, candidates (cross ones included) */
    for (int u = 0; u < sim->plan->nt; u++)
      printf(" %d/%d", sim->plan->split[u + 1] - sim->plan->split[u], sim->plan->cn[u]);
    printf("\n");
    printf("thread_repartitions: %ld\n", sim->reparts);
    printf("neighbour_builds: %ld\ncandidate_scans: %ld\nlisted_pairs_per_sphere: %.3f\n"
           "candidates_per_sphere: %.3f\ncontacts_per_sphere: %.3f\nkinetic_energy_j: %.6e\n",
           sim->nl->builds, sim->scans, (double)sim->nl->npairs / s->nsph, (double)cands / s->nsph,
           (double)osp_contact_count(s, sim->nl) / s->nsph, osp_system_kinetic_energy(s));
    osp_sim_print_timers(sim, stdout);
    printf("sphere_steps_per_second: %.6e\n", r.sphere_steps_per_second);
  }
  osp_sim_destroy(&sim);
  return st;
}

/* The suite argv[1] names (steps without one).  0: go on with *suite; 1: --help printed; 2:
 * unknown suite (problem printed); 3: a suite with its own command line, run it. */
static int choose_suite(int argc, char **argv, const bench_suite **suite)
{
  *suite = &suites[0];
  if (argc >= 2 && (strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0 ||
                    strcmp(argv[1], "help") == 0)) {
    usage(stdout);
    return 1;
  }
  if (argc < 2 || argv[1][0] == '-') return 0;
  *suite = NULL;
  for (int i = 0; i < nsuites; i++)
    if (strcmp(argv[1], suites[i].name) == 0) *suite = &suites[i];
  if (!*suite) {
    cli_error("bench", "unknown suite '%s' (see ospack bench --help)", argv[1]);
    return 2;
  }
  return (*suite)->main ? 3 : 0;
}

/* The suites run on a bed (they take the template and bed options). */
#define BED_SUITES (S_STEPS | S_THREADS | S_SCALING | S_RUN | S_ALL)

/* Parse the options the suite accepts, from argv[first], into *o and check them: 0, -1 after
 * --help, else the number of problems (each printed as "ospack CMD: ..."). */
static int parse(int argc, char **argv, int first, const bench_suite *suite, const char *cmd,
                 bench_opts *o)
{
  *o = (bench_opts){10000, 0, 5, 1, 0, 300, 200, 0.4, NULL, NULL, NULL, 0, 0, 0, 0, 0, 0};
  const int M = BED_SUITES;
  opt_entry table[] = {
      {{"particles", 'N', CLI_INT, &o->particles, 1, 400000, "N",
        "particles in the bed [10000; scaling: the largest size, 100000]", 0}, M},
      {{"threads", 't', CLI_INT, &o->threads, 0, 1024, "T", "OpenMP threads (0 = OMP_NUM_THREADS) [0]", 0},
       S_STEPS | S_SCALING | S_RUN | S_STRUCTURE | S_ALL},
      {{"repeats", 'r', CLI_INT, &o->repeats, 1, BENCH_REPEATS_CAP, "R", "samples per measurement [5; run: 1]", 0},
       S_STEPS | S_PEAK | S_THREADS | S_SCALING | S_RUN | S_ALL},
      {{"json", 0, CLI_STRING, &o->json, 0, -1, "FILE", "write the results as a JSON list", 0},
       S_STEPS | S_PEAK | S_THREADS | S_SCALING | S_RUN | S_ALL},
      {{"seed", 's', CLI_INT, &o->seed, 0, 2147483647, "S", "seed of the template pour [1]", 0}, M},
      {{"steps", 0, CLI_INT, &o->steps, 1, 100000000, "K",
        "whole steps per sample [about 3e6 sphere-steps; run: 2000; scaling: 40 at every size]", 0},
       S_STEPS | S_THREADS | S_SCALING | S_RUN},
      {{"template", 0, CLI_INT, &o->template_n, 60, 20000, "N", "particles in the template pour [300]", 0}, M},
      {{"template-time", 0, CLI_REAL, &o->template_time, 0.05, 10, "S",
        "simulated time of the template pour [s] [0.4]", 0}, M},
      {{"relax", 0, CLI_INT, &o->relax, 0, 1000000, "K",
        "steps at the real stiffness before timing (enough for the candidate skin to narrow) [200; run: 0]", 0}, M},
      {{"million", 0, CLI_FLAG, &o->million, 0, -1, NULL, "add the 1,000,002-sphere bed (333,334 trimers)", 0},
       S_SCALING},
      {{"csv", 0, CLI_STRING, &o->csv, 0, -1, "FILE", "write the scaling points as CSV", 0}, S_SCALING},
      {{"write-lammps", 0, CLI_STRING, &o->lammps, 0, -1, "PREFIX",
        "write the bed as PREFIX.data + PREFIX.rigid (LAMMPS) before running", 0}, S_RUN},
      {{"quick", 0, CLI_FLAG, &o->quick, 0, -1, NULL, "shorter ceiling loops and phi samples", 0},
       S_STEPS | S_PEAK | S_THREADS | S_SCALING | S_ALL},
  };
  const int ntable = (int)(sizeof table / sizeof table[0]);
  cli_opt opts[sizeof table / sizeof table[0]];
  int nopts = 0, idx[sizeof table / sizeof table[0]];
  for (int i = 0; i < ntable; i++)
    if (table[i].mask & suite->mask) {
      idx[nopts] = i;
      opts[nopts++] = table[i].opt;
    }
  int bad = cli_parse(cmd, argc, argv, first, opts, nopts, NULL, 0, NULL, "[options]");
  if (bad != 0) return bad;
  for (int k = 0; k < nopts; k++) {
    const char *nm = table[idx[k]].opt.name;
    if (!opts[k].seen) continue;
    if (!strcmp(nm, "particles")) o->seen_particles = 1;
    if (!strcmp(nm, "repeats")) o->seen_repeats = 1;
    if (!strcmp(nm, "steps")) o->seen_steps = 1;
    if (!strcmp(nm, "relax")) o->seen_relax = 1;
  }
  if (suite->mask == S_RUN) {
    if (!o->seen_repeats) o->repeats = 1;
    if (!o->seen_steps) o->steps = 2000;
    if (!o->seen_relax) o->relax = 0;
  }
  if (suite->mask & S_SCALING && o->million && o->seen_particles && o->particles > 100000) {
    cli_error(cmd, "--particles %ld with --million: the largest regular size is 100000", o->particles);
    return 1;
  }
  return 0;
}

/* --json opened and --csv tried before the long runs, so that a bad path fails early.  0 or
 * 1 (problem printed; nothing left open). */
static int open_outputs(const bench_opts *o, const char *cmd, osp_afile *af)
{
  osp_afile afc;
  memset(af, 0, sizeof *af);
  if (o->json && osp_afile_open(af, o->json) != OSP_OK) {
    cli_error(cmd, "%s", osp_error_message());
    return 1;
  }
  if (o->csv && osp_afile_open(&afc, o->csv) != OSP_OK) {
    cli_error(cmd, "%s", osp_error_message());
    if (o->json) osp_afile_abort(af);
    return 1;
  }
  if (o->csv) osp_afile_abort(&afc); /* writable: the suite writes it at the end */
  return 0;
}

/* The template pour the bed suites tile their beds from; its note on stdout. */
static int template_pour(const bench_opts *o, const osp_exec *ex, bench_template *tmpl)
{
  bench_template_config tc;
  bench_template_defaults(&tc);
  tc.exec = *ex;
  tc.seed = (uint64_t)o->seed;
  tc.t_max = o->template_time;
  if (o->template_n != tc.particles) tc.box_d *= sqrt((double)o->template_n / tc.particles);
  tc.particles = (int)o->template_n;
  int st = bench_template_pour(tmpl, NULL, &tc);
  if (!st) note_template(tmpl, stdout);
  return st;
}

/* The suite (every one in turn for all), its rows into tab, every simulation with the execution
 * settings cx->exec; an OSP_* status. */
static int run_suites(const bench_suite *suite, const bench_opts *o, const cli_context *cx,
                      bench_table *tab)
{
  const osp_exec *ex = &cx->exec;
  const int mask = suite->mask;
  bench_peak pk;
  bench_template tmpl;
  memset(&tmpl, 0, sizeof tmpl);
  int st = OSP_OK;
  if (mask & (S_PEAK | S_STEPS | S_THREADS | S_ALL)) {
    bench_opts po = *o;
    if (!(mask & (S_PEAK | S_ALL))) po.quick = 1, po.repeats = 7; /* ceilings for the limits */
    st = suite_peak(&po, &pk, tab, mask & (S_PEAK | S_ALL));
  }
  if (!st && mask & BED_SUITES) st = template_pour(o, ex, &tmpl);
  if (!st && mask & (S_STEPS | S_ALL)) st = suite_steps(o, ex, &tmpl, &pk, tab);
  if (!st && mask & (S_THREADS | S_ALL)) st = suite_threads(o, ex, &tmpl, &pk, tab);
  if (!st && mask & (S_SCALING | S_ALL)) {
    bench_opts so = *o;
    if (mask & S_ALL) so.million = 0;
    if (!o->seen_steps) so.steps = 40; /* about one candidate-scan period, at every size */
    st = suite_scaling(&so, ex, &tmpl, tab);
  }
  if (!st && mask & S_RUN) st = suite_run(o, ex, &tmpl, tab);
  if (!st && mask & (S_STRUCTURE | S_ALL)) st = bench_structure_run(stdout) ? OSP_EFAILED : OSP_OK;
  if (!st && mask & (S_UNION | S_ALL)) st = bench_union_run(stdout) ? OSP_EFAILED : OSP_OK;
  if (!st && mask & S_ALL) {
    char a0[] = "cmaes", a1[] = "--quick";
    char *av[] = {a0, a1, NULL};
    printf("\n");
    st = bench_cmaes_main(2, av, cx) ? OSP_EFAILED : OSP_OK;
    if (st) osp_error_set(st, __FILE__, __LINE__, "the cmaes suite failed");
  }
  bench_template_free(&tmpl);
  return st;
}

int cmd_bench(int argc, char **argv, const cli_context *cx)
{
  const bench_suite *suite;
  int ch = choose_suite(argc, argv, &suite);
  if (ch == 1) return 0;
  if (ch == 2) return 1;
  if (ch == 3) return suite->main(argc - 1, argv + 1, cx);
  const int first = argc >= 2 && argv[1][0] != '-' ? 2 : 1;
  char cmd[32];
  snprintf(cmd, sizeof cmd, "bench %s", suite->name);
  bench_opts o;
  int bad = parse(argc, argv, first, suite, cmd, &o);
  if (bad < 0) return 0;
  if (bad > 0) return 1;
  if (cx->check_only) return 0; /* the CLI fuzz target: arguments checked, nothing run */
  if (o.threads > 0) bench_set_threads((int)o.threads);
  osp_afile af;
  if (open_outputs(&o, cmd, &af)) return 1;
  bench_table tab = {0};
  int st = run_suites(suite, &o, cx, &tab);
  if (o.json) {
    if (st) {
      osp_afile_abort(&af);
    } else {
      json_t *list = json_array();
      bench_table_json(&tab, list);
      st = bench_json_commit(list, &af);
      json_decref(list);
    }
  }
  bench_table_free(&tab);
  if (st) {
    cli_error(cmd, "%s", osp_error_message()[0] ? osp_error_message() : osp_strerror(st));
    return 1;
  }
  return 0;
}
