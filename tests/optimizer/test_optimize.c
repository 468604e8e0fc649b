/** \file test_optimize.c  The optimization loop with a cheap stand-in objective.
 *
 * The stand-in phi(p) = 0.7 - |p - p*|^2 / 10 (+ a small seed-dependent "noise") has its
 * maximum 0.7 at a known parameter vector p*, so the tests can check that the loop climbs
 * towards it; that a run stopped after g generations and resumed reaches exactly the files
 * of the uninterrupted run (on another thread count, too); that the pours get the execution
 * settings of the process, new or resumed, and the checkpoint does not keep them; that failed
 * candidates are logged and do not stop the run; that the parameter mapping, the seeds and the
 * checkpoint checks behave as documented. */
#include "optimize.h"
#include "testutil.h"

#include "ospack/error.h"
#include "ospack/fileio.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define PI 3.14159265358979323846

/* ---- stand-in objectives ---- */

/* p* for N = 2: r0, r1, theta1, phi1, o1 */
static const double target[5] = {0.6, 0.8, 1.0, 0.5, 0.4};

static double noise_of(uint64_t seed) { return 1e-5 * ((double)(seed >> 11) * 0x1.0p-53 - 0.5); }

static int quadratic(void *ctx, const osp_opt_config *c, const double *p, uint64_t seed, double *phi)
{
  (void)ctx;
  int n = osp_opt_nparams(c->spheres);
  double s = 0;
  for (int i = 0; i < n; i++) s += (p[i] - target[i % 5]) * (p[i] - target[i % 5]);
  *phi = 0.7 - s / 10 + noise_of(seed);
  return OSP_OK;
}

/* fails for one seed in four and whenever r0 < 0.3 (the radius is a real parameter) */
static int flaky(void *ctx, const osp_opt_config *c, const double *p, uint64_t seed, double *phi)
{
  if (seed % 4 == 0) return OSP_ERROR(OSP_EUNSTABLE, "stand-in blow-up (seed %llu)", (unsigned long long)seed);
  if (p[0] < 0.3) return OSP_ERROR(OSP_EFAILED, "stand-in insertion failure: r0 = %g", p[0]);
  return quadratic(ctx, c, p, seed, phi);
}

static int always_fails(void *ctx, const osp_opt_config *c, const double *p, uint64_t seed, double *phi)
{
  (void)ctx, (void)c, (void)p, (void)seed, (void)phi;
  return OSP_ERROR(OSP_EFAILED, "stand-in: nothing can be poured");
}

/* ---- helpers ---- */

static void small_config(osp_opt_config *c)
{
  osp_opt_defaults(c);
  c->spheres = 2;
  c->population = 10;
  c->generations = 12;
  c->seed = 7;
  c->replicas_incumbent = 3;
}

static char *make_tmpdir(void)
{
  const char *base = getenv("TMPDIR");
  char tmpl[512];
  snprintf(tmpl, sizeof tmpl, "%s/ospack-test-opt-XXXXXX", base && base[0] ? base : "/tmp");
  char *d = mkdtemp(tmpl);
  assert_non_null(d);
  return strdup(d);
}

static void rm_run(const char *dir)
{
  static const char *const files[] = {"checkpoint", "history.csv", "population.csv", "best.json",
                                      "mean.json", "log.txt"};
  char path[1024];
  for (size_t i = 0; i < sizeof files / sizeof files[0]; i++) {
    snprintf(path, sizeof path, "%s/%s", dir, files[i]);
    unlink(path);
  }
  rmdir(dir);
}

static char *slurp(const char *dir, const char *name)
{
  char path[1024], *buf = NULL;
  snprintf(path, sizeof path, "%s/%s", dir, name);
  if (osp_read_file(path, 1 << 26, &buf, NULL)) fail_msg("%s", osp_error_message());
  return buf;
}

/* history.csv without its last column (wall_seconds) */
static char *history_no_wall(const char *dir)
{
  char *h = slurp(dir, "history.csv");
  char *out = malloc(strlen(h) + 1), *w = out;
  for (char *line = h; *line;) {
    char *nl = strchr(line, '\n');
    size_t len = nl ? (size_t)(nl - line) : strlen(line);
    char *comma = NULL;
    for (size_t i = 0; i < len; i++)
      if (line[i] == ',') comma = line + i;
    size_t keep = comma ? (size_t)(comma - line) : len;
    memcpy(w, line, keep);
    w += keep;
    *w++ = '\n';
    line += len + (nl ? 1 : 0);
  }
  *w = '\0';
  free(h);
  return out;
}

static int count_lines(const char *s)
{
  int n = 0;
  for (; *s; s++) n += *s == '\n';
  return n;
}

/* column k of data line `row` (1-based, after the header) of a CSV text */
static double csv_value(const char *text, int row, int k)
{
  const char *p = text;
  for (int r = 0; r < row; r++) {
    p = strchr(p, '\n');
    assert_non_null(p);
    p++;
  }
  for (int j = 0; j < k; j++) {
    p = strchr(p, ',');
    assert_non_null(p);
    p++;
  }
  return strtod(p, NULL);
}

static osp_opt *run_new(const osp_opt_config *c, const char *dir, osp_opt_objective f, int threads)
{
  osp_opt_env env = {.threads = threads, .objective = f};
  osp_opt *o = NULL;
  if (osp_opt_create(&o, c, dir, &env)) fail_msg("create: %s", osp_error_message());
  if (osp_opt_run(o)) fail_msg("run: %s", osp_error_message());
  return o;
}

/* ---- mapping, seeds, checks ---- */

static void test_mapping(void **unused)
{
  (void)unused;
  osp_opt_config c;
  small_config(&c);
  c.spheres = 3;
  int n = osp_opt_nparams(3);
  assert_int_equal(n, 9);
  double lo[9], hi[9];
  osp_opt_bounds(&c, lo, hi);
  for (int i = 0; i < n; i++) {
    int az = i == 3 || i == 7;
    assert_true(az ? (isinf(lo[i]) && isinf(hi[i])) : (lo[i] == 0 && hi[i] == 1));
  }
  double p[9] = {0.5, 1.0, PI, -PI, 0.95, 0.0, 0.0, 3.0, 0.0}, u[9], q[9];
  assert_int_equal(osp_opt_encode(&c, p, u), OSP_OK);
  osp_opt_decode(&c, u, q);
  for (int i = 0; i < n; i++) assert_abs(q[i], p[i], 1e-15, "decode(encode(p)) = p");
  /* the azimuth is periodic: u and u + 3 give the same angle */
  double u2[9];
  memcpy(u2, u, sizeof u);
  u2[3] += 3.0;
  osp_opt_decode(&c, u2, q);
  assert_abs(q[3], p[3], 1e-12, "azimuth has period 1 in u");
  /* radii below r_min r_max are removed, at r_min they stay */
  u2[0] = 0.049;
  u2[1] = 0.05;
  osp_opt_decode(&c, u2, q);
  assert_true(q[0] == 0.0);
  assert_abs(q[1], 0.05, 0, "radius at the threshold kept");
  /* outside the box */
  p[2] = 3.5;
  assert_int_equal(osp_opt_encode(&c, p, u), OSP_ERANGE);
  assert_non_null(strstr(osp_error_message(), "theta1"));
}

static void test_seeds(void **unused)
{
  (void)unused;
  enum { G = 20, R = 3, K = 40 };
  static uint64_t s[G * R * K];
  int m = 0;
  for (int g = 1; g <= G; g++)
    for (int r = 0; r < R; r++)
      for (int k = 0; k < K; k++) s[m++] = osp_opt_seed(11, g, r == 2 ? OSP_OPT_ROUND_INCUMBENT : r, k);
  for (int i = 0; i < m; i++)
    for (int j = i + 1; j < m; j++)
      if (s[i] == s[j]) fail_msg("seed collision %d %d", i, j);
  assert_true(osp_opt_seed(11, 3, 0, 5) == osp_opt_seed(11, 3, 0, 5));
  assert_true(osp_opt_seed(11, 3, 0, 5) != osp_opt_seed(12, 3, 0, 5));
}

static void test_check_lists_every_problem(void **unused)
{
  (void)unused;
  osp_opt_config c;
  osp_opt_defaults(&c);
  assert_int_equal(osp_opt_check(&c), OSP_OK);
  c.population = 1;
  c.sigma0 = 0;
  c.volume = -1;
  assert_int_equal(osp_opt_check(&c), OSP_EINVAL);
  const char *m = osp_error_message();
  assert_non_null(strstr(m, "population"));
  assert_non_null(strstr(m, "sigma0"));
  assert_non_null(strstr(m, "volume"));
  osp_opt_defaults(&c);
  c.spheres = 2;
  c.has_x0 = 1;
  double x0[5] = {0.01, 0.02, 1, 1, 0.5}; /* both radii below r_min */
  memcpy(c.x0, x0, sizeof x0);
  assert_int_equal(osp_opt_check(&c), OSP_EINVAL);
  assert_non_null(strstr(osp_error_message(), "removes every sphere"));
}

/* ---- the loop ---- */

static void test_climbs_towards_the_optimum(void **unused)
{
  (void)unused;
  osp_opt_config c;
  small_config(&c);
  c.generations = 60;
  char *dir = make_tmpdir();
  osp_opt *o = run_new(&c, dir, quadratic, 2);
  assert_int_equal(osp_opt_generation(o), 60);
  assert_string_equal(osp_opt_stop_reason(o), "generations");
  double p[5];
  double best = osp_opt_best(o, p);
  char *h = slurp(dir, "history.csv");
  assert_int_equal(count_lines(h), 61);
  const char *hdr = "generation,evaluations,best_phi,median_phi,worst_phi,incumbent_phi,"
                    "incumbent_err,sigma,failures,wall_seconds\n";
  assert_true(strncmp(h, hdr, strlen(hdr)) == 0);
  double med1 = csv_value(h, 1, 2 + 1), med60 = csv_value(h, 60, 3);
  double inc60 = csv_value(h, 60, 5);
  /* from a random start the median climbs to within 1e-3 of the maximum 0.7 */
  assert_true(med60 > med1);
  assert_true(med60 > 0.7 - 1e-3);
  assert_true(best > 0.7 - 2e-4 && best < 0.7 + 1e-5);
  /* the incumbent (distribution mean) is measured every generation and is near the top */
  assert_true(inc60 > 0.7 - 1e-3);
  assert_abs(csv_value(h, 60, 1), 600, 0, "evaluations = generations x population");
  for (int i = 0; i < 5; i++) assert_abs(p[i], target[i], 0.05, "best point near p*");
  /* the views exist: population of the last generation, best and mean shapes */
  char *pop = slurp(dir, "population.csv");
  assert_int_equal(count_lines(pop), 1 + c.population);
  assert_non_null(strstr(pop, "generation,round,candidate,seed,status,phi,r0,r1,theta1,azimuth1,o1\n"));
  free(pop);
  char *bj = slurp(dir, "best.json");
  assert_non_null(strstr(bj, "\"spheres\""));
  free(bj);
  free(h);
  osp_opt_free(&o);
  assert_null(o);
  rm_run(dir);
  free(dir);
}

static void test_resume_is_exact(void **unused)
{
  (void)unused;
  osp_opt_config c;
  small_config(&c);
  char *da = make_tmpdir(), *db = make_tmpdir();
  osp_opt *a = run_new(&c, da, quadratic, 2);
  /* the interrupted run: 5 generations on 1 thread, then resumed to 12 on 2 threads */
  c.generations = 5;
  osp_opt *b = run_new(&c, db, quadratic, 1);
  assert_int_equal(osp_opt_generation(b), 5);
  osp_opt_free(&b);
  osp_opt_env env = {.threads = 2, .objective = quadratic};
  assert_int_equal(osp_opt_resume(&b, db, &env), OSP_OK);
  assert_int_equal(osp_opt_generation(b), 5);
  assert_int_equal(osp_opt_get_config(b)->population, c.population);
  assert_int_equal(osp_opt_set_generations(b, 12), OSP_OK);
  assert_int_equal(osp_opt_run(b), OSP_OK);
  assert_int_equal(osp_opt_generation(b), 12);
  char *ha = history_no_wall(da), *hb = history_no_wall(db);
  assert_string_equal(ha, hb);
  char *pa = slurp(da, "population.csv"), *pb = slurp(db, "population.csv");
  assert_string_equal(pa, pb);
  double xa[5], xb[5];
  assert_true(osp_opt_best(a, xa) == osp_opt_best(b, xb));
  assert_memory_equal(xa, xb, sizeof xa);
  /* a finished run resumed without a larger budget does nothing */
  osp_opt_free(&b);
  assert_int_equal(osp_opt_resume(&b, db, &env), OSP_OK);
  assert_int_equal(osp_opt_run(b), OSP_OK);
  assert_int_equal(osp_opt_generation(b), 12);
  free(ha), free(hb), free(pa), free(pb);
  osp_opt_free(&a);
  osp_opt_free(&b);
  rm_run(da);
  rm_run(db);
  free(da);
  free(db);
}

/* phi tells which pour a task got: 0.6 the screening pour, 0.5 the full one */
static int which_pour(void *ctx, const osp_opt_config *c, const double *p, uint64_t seed, double *phi)
{
  (void)ctx, (void)p, (void)seed;
  int screening = c->pour.bed_d == c->screen_bed_d && c->pour.box_d == c->screen_box_d &&
                  c->pour.phi_points == c->screen_phi_points;
  *phi = screening ? 0.6 : 0.5;
  return OSP_OK;
}

/* The candidates get the screening pour, the re-pours of the mean the full pour; without
 * screening every task gets the full pour. */
static void test_screening_pour(void **unused)
{
  (void)unused;
  osp_opt_config c;
  small_config(&c);
  c.generations = 2;
  assert_int_equal(c.screen, 1);
  osp_pour_config sp = osp_opt_screen_pour(&c);
  assert_true(sp.bed_d == c.screen_bed_d && sp.box_d == c.screen_box_d && sp.box == 0.0);
  assert_true(sp.phi_points == c.screen_phi_points && sp.t_max == c.pour.t_max);
  for (int screen = 1; screen >= 0; screen--) {
    c.screen = screen;
    char *dir = make_tmpdir();
    osp_opt *o = run_new(&c, dir, which_pour, 2);
    osp_opt_free(&o);
    char *h = slurp(dir, "history.csv");
    for (int row = 1; row <= 2; row++) {
      assert_rel(csv_value(h, row, 3), screen ? 0.6 : 0.5, 1e-12, "median candidate: its pour");
      assert_rel(csv_value(h, row, 5), 0.5, 1e-12, "the mean's re-pours: the full pour");
    }
    free(h);
    rm_run(dir);
    free(dir);
  }
}

/* What the pours of a run must see of their execution settings, and what they saw. */
typedef struct exec_probe {
  int par_min, use_ref; //!< what every pour must get
  int calls, wrong;     //!< pours, and pours that got something else
} exec_probe;

static int exec_probe_objective(void *ctx, const osp_opt_config *c, const double *p, uint64_t seed,
                                double *phi)
{
  exec_probe *e = ctx;
  e->calls++;
  e->wrong += c->pour.exec.par_min != e->par_min || c->pour.exec.use_ref != e->use_ref;
  return quadratic(NULL, c, p, seed, phi);
}

/* Resume the run in dir with env to `generations` generations: every pour saw what the probe
 * expects. */
static void resume_and_probe(const char *dir, const osp_opt_env *env, int generations,
                             const exec_probe *probe)
{
  osp_opt *o = NULL;
  assert_int_equal(osp_opt_resume(&o, dir, env), OSP_OK);
  assert_int_equal(osp_opt_set_generations(o, generations), OSP_OK);
  assert_int_equal(osp_opt_run(o), OSP_OK);
  assert_true(probe->calls > 0);
  assert_int_equal(probe->wrong, 0);
  osp_opt_free(&o);
}

/* The pours run with the execution settings the process gives (env.exec, copied), on a new run
 * and on a resumed one alike, and with the study's use_ref; neither the run's configuration nor
 * the checkpoint holds them. */
static void test_exec_settings(void **unused)
{
  (void)unused;
  osp_opt_config c;
  small_config(&c);
  c.generations = 2;
  c.pour.exec.use_ref = 1;
  osp_exec ex;
  osp_exec_defaults(&ex);
  ex.par_min = 123;
  ex.use_ref = 0; /* the study's use_ref wins */
  exec_probe probe = {123, 1, 0, 0};
  osp_opt_env env = {.threads = 1, .exec = &ex, .objective = exec_probe_objective,
                     .objective_ctx = &probe};
  char *dir = make_tmpdir();
  osp_opt *o = NULL;
  assert_int_equal(osp_opt_create(&o, &c, dir, &env), OSP_OK);
  ex.par_min = 7; /* copied at creation: not seen */
  assert_int_equal(osp_opt_run(o), OSP_OK);
  assert_true(probe.calls > 0);
  assert_int_equal(probe.wrong, 0);
  assert_int_equal(osp_opt_get_config(o)->pour.exec.par_min, 16384); /* the default, untouched */
  osp_opt_free(&o);
  char *ck = slurp(dir, "checkpoint");
  assert_null(strstr(ck, "par_min"));
  free(ck);
  /* resumed with other settings: the pours get those */
  ex.par_min = 0;
  probe = (exec_probe){0, 1, 0, 0};
  resume_and_probe(dir, &env, 3, &probe);
  /* ... and without any, the defaults */
  env.exec = NULL;
  probe = (exec_probe){16384, 1, 0, 0};
  resume_and_probe(dir, &env, 4, &probe);
  rm_run(dir);
  free(dir);
}

static void test_failures_do_not_stop_the_run(void **unused)
{
  (void)unused;
  osp_opt_config c;
  small_config(&c);
  c.generations = 8;
  c.has_x0 = 1;
  double x0[5] = {0.35, 0.8, 1.0, 0.5, 0.4}; /* near the failing region r0 < 0.3 */
  memcpy(c.x0, x0, sizeof x0);
  char *dir = make_tmpdir();
  osp_opt *o = run_new(&c, dir, flaky, 2);
  assert_int_equal(osp_opt_generation(o), 8);
  char *h = slurp(dir, "history.csv");
  double fails = 0, evals = csv_value(h, 8, 1);
  for (int g = 1; g <= 8; g++) fails += csv_value(h, g, 8);
  assert_true(fails > 0);
  /* failures are resampled (at most 5 times): almost every slot ends with a success */
  assert_true(evals - fails <= 80 && evals - fails >= 70);
  char *log = slurp(dir, "log.txt");
  assert_non_null(strstr(log, "stand-in blow-up"));
  assert_non_null(strstr(log, "failed"));
  char *pop = slurp(dir, "population.csv");
  assert_non_null(strstr(pop, ",failed,nan,"));
  free(h), free(log), free(pop);
  osp_opt_free(&o);
  rm_run(dir);
  free(dir);

  /* nothing ever succeeds: CMA-ES gives up after 3 all-failed generations, cleanly */
  dir = make_tmpdir();
  c.generations = 20;
  o = run_new(&c, dir, always_fails, 2);
  assert_string_equal(osp_opt_stop_reason(o), "nofeasible");
  assert_int_equal(osp_opt_generation(o), 3);
  h = slurp(dir, "history.csv");
  assert_non_null(strstr(h, "\n1,60,nan,nan,nan,nan,nan,"));
  free(h);
  osp_opt_free(&o);
  rm_run(dir);
  free(dir);
}

static void test_bad_directories_and_checkpoints(void **unused)
{
  (void)unused;
  osp_opt_config c;
  small_config(&c);
  c.generations = 2;
  osp_opt_env env = {.threads = 1, .objective = quadratic};
  char *dir = make_tmpdir();
  osp_opt *o = run_new(&c, dir, quadratic, 1);
  osp_opt_free(&o);
  /* a directory holding a run is not overwritten */
  assert_int_equal(osp_opt_create(&o, &c, dir, &env), OSP_EINVAL);
  assert_non_null(strstr(osp_error_message(), "--resume"));
  assert_null(o);
  /* a corrupt checkpoint: one byte changed */
  char path[1024];
  snprintf(path, sizeof path, "%s/checkpoint", dir);
  char *ck = slurp(dir, "checkpoint");
  size_t len = strlen(ck);
  char *bad = strdup(ck);
  bad[len / 10] = bad[len / 10] == '1' ? '2' : '1';
  FILE *fp = fopen(path, "w");
  fputs(bad, fp);
  fclose(fp);
  assert_int_equal(osp_opt_resume(&o, dir, &env), OSP_EFORMAT);
  assert_non_null(strstr(osp_error_message(), "corrupt"));
  /* ... in the CMA-ES part */
  strcpy(bad, ck);
  bad[len - 40] = bad[len - 40] == '1' ? '2' : '1';
  fp = fopen(path, "w");
  fputs(bad, fp);
  fclose(fp);
  assert_int_equal(osp_opt_resume(&o, dir, &env), OSP_EFORMAT);
  /* truncated */
  fp = fopen(path, "w");
  fwrite(ck, 1, len / 2, fp);
  fclose(fp);
  assert_int_equal(osp_opt_resume(&o, dir, &env), OSP_EFORMAT);
  assert_null(o);
  /* the intact file resumes */
  fp = fopen(path, "w");
  fputs(ck, fp);
  fclose(fp);
  assert_int_equal(osp_opt_resume(&o, dir, &env), OSP_OK);
  osp_opt_free(&o);
  free(ck);
  free(bad);
  /* missing checkpoint */
  unlink(path);
  assert_int_equal(osp_opt_resume(&o, dir, &env), OSP_EIO);
  assert_non_null(strstr(osp_error_message(), "not found"));
  rm_run(dir);
  /* an output below a regular file cannot be created; nothing is left behind */
  char file[1024], sub[1100];
  snprintf(file, sizeof file, "%s", dir);
  mkdir(dir, 0777);
  snprintf(file, sizeof file, "%s/plain", dir);
  fp = fopen(file, "w");
  fclose(fp);
  snprintf(sub, sizeof sub, "%s/run", file);
  assert_int_equal(osp_opt_create(&o, &c, sub, &env), OSP_EIO);
  assert_non_null(strstr(osp_error_message(), "cannot create output directory"));
  struct stat sb;
  assert_true(stat(sub, &sb) != 0);
  unlink(file);
  rmdir(dir);
  free(dir);
}

/* The checkpoint fuzz target's regression inputs for the unchecked settings of a resumed run
 * (tests/fuzz/README.md, bug 2) are refused with the message each was added for: every one
 * would hang or "finish" with phi = nan if the settings check were gone. */
static void test_fuzz_settings_regressions(void **unused)
{
  (void)unused;
  static const char *const cases[][2] = {
      {"regress-hang-check-every-0", "settings rejected: check_every = 0 not in [1, 1e+07]"},
      {"regress-modulus-nan", "settings rejected: E = nan not in [1000, 1e+13]"},
      {"regress-t-max-inf", "settings rejected: t_max = inf not in [0.0001, 1000]"},
  };
  const char *dir = OSP_TESTS_DIR;
  for (unsigned k = 0; k < sizeof cases / sizeof cases[0]; k++) {
    char path[4200];
    snprintf(path, sizeof path, "%s/fuzz/corpus/fuzz_checkpoint/%s", dir, cases[k][0]);
    char *text = NULL;
    size_t len = 0;
    if (osp_read_file(path, (size_t)1 << 20, &text, &len)) fail_msg("%s", osp_error_message());
    osp_opt *o = NULL;
    const int st = osp_opt_load(&o, text, len, cases[k][0]);
    free(text);
    if (st == OSP_OK) {
      osp_opt_free(&o);
      fail_msg("%s: loaded; want the refusal '%s'", cases[k][0], cases[k][1]);
    }
    assert_int_equal(st, OSP_EFORMAT);
    assert_null(o);
    if (!strstr(osp_error_message(), cases[k][1]))
      fail_msg("%s: refused with '%s', want '%s'", cases[k][0], osp_error_message(), cases[k][1]);
  }
}

int main(void)
{
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_mapping),
      cmocka_unit_test(test_seeds),
      cmocka_unit_test(test_check_lists_every_problem),
      cmocka_unit_test(test_climbs_towards_the_optimum),
      cmocka_unit_test(test_resume_is_exact),
      cmocka_unit_test(test_exec_settings),
      cmocka_unit_test(test_failures_do_not_stop_the_run),
      cmocka_unit_test(test_screening_pour),
      cmocka_unit_test(test_bad_directories_and_checkpoints),
      cmocka_unit_test(test_fuzz_settings_regressions),
  };
  return osp_run_tests(tests);
}
