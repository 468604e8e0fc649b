/** \file cmd_bench_dt.c  The time-step suites of `ospack bench` (perf/bench_collide.c,
 *  perf/bench_drift.c), each with its own command line:
 *    collide   realised restitution of single impacts against dt_frac;
 *    drift     total-energy drift of a settled bed with the damping off, against dt_frac;
 *    approach  the largest approach speed and the stiffest static contact over a pour.
 * `--csv FILE` writes every measurement (atomically, opened before the runs). */
#include "cli.h"
#include "commands.h"

#include "bench_collide.h"
#include "bench_drift.h"

#include "ospack/error.h"
#include "ospack/fileio.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/* A comma-separated list of at most cap numbers in [lo, hi]; 0 on success. */
static int parse_list(const char *cmd, const char *flag, const char *text, double lo, double hi,
                      double *v, int cap, int *n)
{
  *n = cli_parse_list(cmd, flag, text, v, cap);
  if (*n < 0) return 1;
  for (int k = 0; k < *n; k++)
    if (!(v[k] >= lo && v[k] <= hi)) {
      cli_error(cmd, "--%s '%s': %g is outside [%g, %g]", flag, text, v[k], lo, hi);
      return 1;
    }
  return 0;
}

/* Open the CSV (atomically) before a long run; the caller commits or aborts it. */
static int open_csv(const char *cmd, const char *path, osp_afile *af)
{
  if (!path) return 0;
  if (osp_afile_open(af, path) != OSP_OK) {
    cli_error(cmd, "%s", osp_error_message());
    return 1;
  }
  return 0;
}

static int finish(const char *cmd, int st, const char *csv, osp_afile *af)
{
  if (csv) {
    if (st)
      osp_afile_abort(af);
    else
      st = osp_afile_commit(af);
  }
  if (st) {
    cli_error(cmd, "%s", osp_error_message()[0] ? osp_error_message() : osp_strerror(st));
    return 1;
  }
  return 0;
}

int bench_collide_main(int argc, char **argv, const cli_context *cx)
{
  const char *cmd = "bench collide";
  bench_collide_config c;
  bench_collide_defaults(&c);
  const char *fracs = NULL, *es = NULL, *speeds = NULL, *csv = NULL;
  long phases = c.phases;
  cli_opt opts[] = {
      {"fracs", 0, CLI_STRING, &fracs, 0, -1, "LIST", "dt fractions t_c / dt [50,30,20,15,10]", 0},
      {"restitution", 'e', CLI_STRING, &es, 0, -1, "LIST", "requested restitutions [0.2,0.5,0.9]",
       0},
      {"speeds", 0, CLI_STRING, &speeds, 0, -1, "LIST",
       "impact speeds of the head-on spheres [m/s], 0 = v_design [0.01,0.03,0.1,0.3,1,0,3]", 0},
      {"v-design", 0, CLI_REAL, &c.v_design, 0, 100, "V",
       "speed dt is chosen at [m/s] (0 = free fall from the default pour's column top) [0]", 0},
      {"stiffness", 0, CLI_REAL, &c.stiffness, 1e-6, 1, "X", "scale Young's modulus by X [0.01]",
       0},
      {"phases", 0, CLI_INT, &phases, 1, 64, "P", "first-touch phases within a step [8]", 0},
      {"ref-frac", 0, CLI_REAL, &c.ref_frac, 100, 1e5, "X",
       "t_c / dt of the dt -> 0 reference [2000]", 0},
      {"csv", 0, CLI_STRING, &csv, 0, -1, "FILE", "write every impact as CSV", 0},
  };
  int bad = cli_parse(cmd, argc, argv, 1, opts, (int)(sizeof opts / sizeof opts[0]), NULL, 0, NULL,
                      "[options]");
  if (bad < 0) return 0;
  if (fracs) bad += parse_list(cmd, "fracs", fracs, 2, 1e5, c.fracs, BENCH_COLLIDE_MAX, &c.nfrac);
  if (es) bad += parse_list(cmd, "restitution", es, 1e-3, 1, c.e, BENCH_COLLIDE_MAX, &c.ne);
  if (speeds) bad += parse_list(cmd, "speeds", speeds, 0, 100, c.v, BENCH_COLLIDE_MAX, &c.nv);
  if (bad) return 1;
  c.phases = (int)phases;
  c.exec = cx->exec;
  if (cx->check_only) return 0;
  osp_afile af;
  if (open_csv(cmd, csv, &af)) return 1;
  int st = bench_collide_run(&c, stdout, csv ? af.fp : NULL);
  return finish(cmd, st, csv, &af);
}

int bench_drift_main(int argc, char **argv, const cli_context *cx)
{
  const char *cmd = "bench drift";
  bench_drift_config c;
  bench_drift_defaults(&c);
  const char *fracs = NULL, *csv = NULL;
  long particles = c.particles, samples = c.samples;
  int soft_only = 0;
  cli_opt opts[] = {
      {"fracs", 0, CLI_STRING, &fracs, 0, -1, "LIST", "dt fractions t_c / dt [50,40,30,20,15,10]",
       0},
      {"particles", 'N', CLI_INT, &particles, 20, 20000, "N", "trimers in the bed [300]", 0},
      {"settle", 0, CLI_REAL, &c.settle, 0.05, 100, "S",
       "simulated time of the pour that makes the bed [s] [1]", 0},
      {"time", 0, CLI_REAL, &c.t_run, 1e-3, 100, "S", "simulated time at each fraction [s] [0.5]",
       0},
      {"samples", 0, CLI_INT, &samples, 4, 100000, "K", "energy samples per run [200]", 0},
      {"soft-only", 0, CLI_FLAG, &soft_only, 0, -1, NULL, "skip the bed at the real stiffness", 0},
      {"csv", 0, CLI_STRING, &csv, 0, -1, "FILE", "write every energy sample as CSV", 0},
  };
  int bad = cli_parse(cmd, argc, argv, 1, opts, (int)(sizeof opts / sizeof opts[0]), NULL, 0, NULL,
                      "[options]");
  if (bad < 0) return 0;
  if (fracs) bad += parse_list(cmd, "fracs", fracs, 0.5, 1e5, c.fracs, BENCH_DRIFT_MAX, &c.nfrac);
  if (bad) return 1;
  c.particles = (int)particles;
  c.samples = (int)samples;
  c.real = !soft_only;
  c.exec = cx->exec;
  if (cx->check_only) return 0;
  osp_afile af;
  if (open_csv(cmd, csv, &af)) return 1;
  int st = bench_drift_run(&c, stdout, csv ? af.fp : NULL);
  return finish(cmd, st, csv, &af);
}

int bench_approach_main(int argc, char **argv, const cli_context *cx)
{
  const char *cmd = "bench approach";
  bench_approach_config c;
  bench_approach_defaults(&c);
  const char *fracs = NULL, *csv = NULL;
  long particles = c.particles, seed = (long)c.seed, every = c.every, phi_points = c.phi_points;
  int adaptive = 0;
  cli_opt opts[] = {
      {"particles", 'N', CLI_INT, &particles, 20, 100000, "N", "trimers poured [900]", 0},
      {"seed", 's', CLI_INT, &seed, 0, 2147483647, "S", "insertion seed [1]", 0},
      {"dt-frac", 0, CLI_REAL, &c.dt_frac, 5, 1e4, "X", "time step of the pour = t_c / X [50]", 0},
      {"t-max", 0, CLI_REAL, &c.t_max, 1e-3, 100, "S", "simulated time [s] [1.5]", 0},
      {"window", 0, CLI_REAL, &c.window, 1e-4, 100, "S",
       "table row every S of simulated time [0.05]", 0},
      {"every", 0, CLI_INT, &every, 1, 1000, "K",
       "steps between looks at the approaching pairs [5]", 0},
      {"fracs", 0, CLI_STRING, &fracs, 0, -1, "LIST",
       "resolutions for the re-chosen dt [50,40,30,20,15,10]", 0},
      {"adaptive", 0, CLI_FLAG, &adaptive, 0, -1, NULL,
       "re-choose dt after every look: t_c(2 x the fastest sphere) / dt-frac", 0},
      {"phi-points", 0, CLI_INT, &phi_points, 0, 100000000, "P",
       "Sobol points for phi at the end (0 none) [4000000]", 0},
      {"csv", 0, CLI_STRING, &csv, 0, -1, "FILE", "write one line per window as CSV", 0},
  };
  int bad = cli_parse(cmd, argc, argv, 1, opts, (int)(sizeof opts / sizeof opts[0]), NULL, 0, NULL,
                      "[options]");
  if (bad < 0) return 0;
  if (fracs) bad += parse_list(cmd, "fracs", fracs, 2, 1e5, c.fracs, BENCH_DRIFT_MAX, &c.nfrac);
  if (bad) return 1;
  c.particles = (int)particles;
  c.seed = (uint64_t)seed;
  c.every = (int)every;
  c.adaptive = adaptive;
  c.phi_points = phi_points;
  c.exec = cx->exec;
  if (cx->check_only) return 0;
  osp_afile af;
  if (open_csv(cmd, csv, &af)) return 1;
  int st = bench_approach_run(&c, stdout, csv ? af.fp : NULL);
  return finish(cmd, st, csv, &af);
}
