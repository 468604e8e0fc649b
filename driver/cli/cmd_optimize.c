/** \file cmd_optimize.c  `ospack optimize`: CMA-ES shape optimization, one pour per candidate.
 *
 * The loop, the search space, the files and the checkpoint are described in optimize.h.  This
 * file parses and checks the command line, starts MPI when the program was launched by an MPI
 * launcher (mpirun, mpiexec, srun), and reports. */
#include "cli.h"
#include "commands.h"
#include "optimize.h"

#include "ospack/error.h"

#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#ifdef _OPENMP
#include <omp.h>
#endif
#ifdef OSP_USE_MPI
#include <mpi.h>
#endif

static const char *CMD = "optimize";

#ifdef OSP_USE_MPI
#define MPI_NOTE "\n\nMPI: built in; `mpirun -np R ospack optimize ...` deals the pours over R ranks, rank 0 " \
                 "writes DIR;\nthe history does not depend on R or on --threads."
#else
#define MPI_NOTE "\n\nMPI: not built in (configure with -DOSP_MPI=ON where an MPI library is installed)."
#endif

/* Flags that only a new run may set: with --resume the checkpoint's settings hold. */
static const char *const new_run_only[] = {
    "spheres",    "population", "seed",         "sigma0",     "volume",      "r-min",
    "overlap-max", "replicas-incumbent", "incumbent-every", "x0", "particles", "stiffness",
    "t-max",      "phi-points", "box-d",        "ke-threshold", "restitution", "dt-frac",
    "check-every", "uh", "bed-d", "insert", "quench", "screen", "screen-bed-d", "screen-box-d",
    "screen-phi-points", "dt-adapt"};

/* Print an osp_opt_check message one problem per line. */
static void report_lines(const char *msg)
{
  const char *p = msg;
  for (;;) {
    const char *q = strstr(p, "; ");
    if (!q) {
      cli_error(CMD, "%s", p);
      return;
    }
    cli_error(CMD, "%.*s", (int)(q - p), p);
    p = q + 2;
  }
}

#ifdef OSP_USE_MPI
static int launched_by_mpi(void)
{
  static const char *const vars[] = {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "PMI_RANK",
                                     "MPI_LOCALNRANKS", "MV2_COMM_WORLD_SIZE"};
  for (size_t i = 0; i < sizeof vars / sizeof vars[0]; i++)
    if (getenv(vars[i])) return 1;
  return 0;
}
#endif

static int run(int argc, char **argv, int mpi, int rank, int nranks)
{
  osp_opt_config c;
  osp_opt_defaults(&c);
  long spheres = c.spheres, population = c.population, generations = c.generations, seed = 1;
  long replicas = c.replicas_incumbent, every = c.incumbent_every, threads = 0, uh = c.uh_maxevals;
  long particles = c.pour.particles, points = c.pour.phi_points, check = c.pour.check_every;
  long quench = c.pour.quench, screen = c.screen, screen_points = c.screen_phi_points;
  long dt_adapt = c.pour.dt_adapt;
  const char *out = NULL, *resume = NULL, *x0 = NULL, *insert = "rain";
  int quiet = 0;
  cli_opt opts[] = {
      {"spheres", 'n', CLI_INT, &spheres, 1, OSP_OPT_MAX_SPHERES, "N", "most spheres per particle [5]", 0},
      {"population", 'l', CLI_INT, &population, 2, 100000, "L", "candidates per generation (lambda) [40]", 0},
      {"generations", 'g', CLI_INT, &generations, 1, 1e8, "G", "generations to run (with --resume: extend or shorten) [300]", 0},
      {"seed", 's', CLI_INT, &seed, 0, 9.2e18, "S", "run seed: start point, sampling, every pour [1]", 0},
      {"out", 'o', CLI_STRING, &out, 1, 0, "DIR", "output directory (created; must not hold a run)", 0},
      {"resume", 0, CLI_STRING, &resume, 1, 0, "DIR", "continue the run in DIR from its checkpoint", 0},
      {"sigma0", 0, CLI_REAL, &c.sigma0, 1e-6, 1, "X", "initial step size, fraction of each parameter range [0.25]", 0},
      {"volume", 0, CLI_REAL, &c.volume, 1e-15, 1, "V", "particle volume after rescaling [m^3] [3.35103e-08 = sphere of 2 mm]", 0},
      {"r-min", 0, CLI_REAL, &c.r_min, 0, 0.99, "X", "radii below X r_max remove their sphere [0.05]", 0},
      {"overlap-max", 0, CLI_REAL, &c.overlap_max, 0.01, 0.99, "X", "upper bound of the overlaps [0.95]", 0},
      {"replicas-incumbent", 'K', CLI_INT, &replicas, 0, 1000, "K", "pours of the distribution mean per measurement (0 none) [4]", 0},
      {"incumbent-every", 0, CLI_INT, &every, 1, 1e8, "K", "measure the mean shape every K generations [1]", 0},
      {"uh", 0, CLI_INT, &uh, 0, 1000, "K",
       "uncertainty handling (UH-CMA-ES): re-pours measure the noise, and a candidate gets up to K "
       "pours while noise dominates the ranking (0 off, 1 measure only) [0]", 0},
      {"x0", 0, CLI_STRING, &x0, 1, 0, "LIST", "start point r0,r1,theta1,phi1,o1,... (r in r_max, angles in rad) [random]", 0},
      {"threads", 't', CLI_INT, &threads, 0, 1024, "T", "OpenMP threads, one pour each (0 = OMP_NUM_THREADS) [0]", 0},
      {"particles", 'N', CLI_INT, &particles, 1, 5000000, "P", "particles per pour [900]", 0},
      {"bed-d", 0, CLI_REAL, &c.pour.bed_d, 0, 1e4, "H",
       "instead of --particles: each candidate gets as many as make a bed H of its bounding "
       "diameters tall at phi 0.65 [0]", 0},
      {"insert", 0, CLI_STRING, &insert, 1, 0, "MODE", "rain or column (see ospack pour --help) [rain]", 0},
      {"screen", 0, CLI_INT, &screen, 0, 1, "0|1",
       "1: the candidates get the screening pour (a bed of --screen-bed-d bounding diameters in a "
       "box of --screen-box-d, phi from --screen-phi-points), which ranks shapes like the full pour "
       "at a tenth of its cost or less (perf/screening-study); the distribution mean's re-pours "
       "get the full pour (--particles, --box-d, --phi-points); 0: every pour is the full pour [1]", 0},
      {"screen-bed-d", 0, CLI_REAL, &c.screen_bed_d, 5.5, 1e4, "H", "screening bed height in bounding diameters [8]", 0},
      {"screen-box-d", 0, CLI_REAL, &c.screen_box_d, 1, 1000, "X", "screening box side in volume-equivalent diameters (not a whole number: 4 sphere diameters let spheres crystallise) [4.5]", 0},
      {"screen-phi-points", 0, CLI_INT, &screen_points, 1000, 1e10, "P", "screening Sobol points for phi [1000000]", 0},
      {"quench", 0, CLI_INT, &quench, 0, 1, "0|1", "FIRE quench at the end of each pour (see ospack pour --help) [1]", 0},
      {"dt-adapt", 0, CLI_INT, &dt_adapt, 0, 1, "0|1", "time step re-chosen from the approach speeds before the quench (see ospack pour --help) [0]", 0},
      {"stiffness", 0, CLI_REAL, &c.pour.stiffness, 0, 1, "X",
       "scale Young's modulus by X; 0: chosen per candidate, as ospack pour does [0]", 0},
      {"t-max", 0, CLI_REAL, &c.pour.t_max, 1e-4, 1000, "S", "simulated-time limit of a pour [s] [1.5]", 0},
      {"phi-points", 0, CLI_INT, &points, 1000, 1e10, "P", "Sobol points for phi [4000000]", 0},
      {"box-d", 0, CLI_REAL, &c.pour.box_d, 1, 1000, "X", "box side in volume-equivalent diameters [7.2]", 0},
      {"ke-threshold", 0, CLI_REAL, &c.pour.ke_threshold, 0, 1, "X", "settled when KE/particle < X m g d [1e-06]", 0},
      {"restitution", 'e', CLI_REAL, &c.par.e, 0.01, 1, "E", "coefficient of restitution [0.5]", 0},
      {"dt-frac", 0, CLI_REAL, &c.par.dt_frac, 5, 1e4, "X", "time step = contact time / X [20]", 0},
      {"check-every", 0, CLI_INT, &check, 1, 1e7, "STEPS", "steps between settling checks [500]", 0},
      {"quiet", 'q', CLI_FLAG, &quiet, 0, 0, NULL, "no progress line per generation", 0},
  };
  int nopts = (int)(sizeof opts / sizeof opts[0]);
  /* every rank parses; only rank 0 speaks */
  int saved_out = -1, saved_err = -1;
  if (rank != 0) {
    fflush(stdout);
    fflush(stderr);
    int nul = open("/dev/null", O_WRONLY);
    saved_out = dup(1);
    saved_err = dup(2);
    if (nul >= 0) {
      dup2(nul, 1);
      dup2(nul, 2);
      close(nul);
    }
  }
  int bad = cli_parse(CMD, argc, argv, 1, opts, nopts, NULL, 0, NULL,
                      "--out DIR [options]  |  --resume DIR [--generations G] [--threads T]" MPI_NOTE);
  if (bad >= 0) {
    if (resume) {
      for (int i = 0; i < nopts; i++)
        for (size_t k = 0; k < sizeof new_run_only / sizeof new_run_only[0]; k++)
          if (opts[i].seen && strcmp(opts[i].name, new_run_only[k]) == 0) {
            cli_error(CMD, "--%s cannot be given with --resume: the run keeps the settings of its checkpoint",
                      opts[i].name);
            bad++;
          }
      if (out && strcmp(out, resume) != 0) {
        cli_error(CMD, "--out %s and --resume %s differ: a resumed run writes into its own directory", out,
                  resume);
        bad++;
      }
    } else if (!out) {
      cli_error(CMD, "--out DIR is required (or --resume DIR to continue a run)");
      bad++;
    }
    c.spheres = (int)spheres;
    c.population = (int)population;
    c.generations = generations;
    c.seed = (uint64_t)seed;
    c.replicas_incumbent = (int)replicas;
    c.incumbent_every = (int)every;
    c.uh_maxevals = (int)uh;
    c.pour.particles = (int)particles;
    c.pour.quench = (int)quench;
    c.pour.dt_adapt = (int)dt_adapt;
    c.screen = (int)screen;
    c.screen_phi_points = screen_points;
    if (!strcmp(insert, "rain")) c.pour.insert = OSP_INSERT_RAIN;
    else if (!strcmp(insert, "column")) c.pour.insert = OSP_INSERT_COLUMN;
    else {
      cli_error(CMD, "--insert '%s': rain or column", insert);
      bad++;
    }
    c.pour.phi_points = points;
    c.pour.check_every = (int)check;
    if (x0 && !resume) {
      int np = cli_parse_list(CMD, "x0", x0, c.x0, OSP_OPT_MAX_PARAMS);
      if (np < 0) bad++;
      else if (np != osp_opt_nparams(c.spheres)) {
        cli_error(CMD, "--x0 has %d numbers; %d spheres need %d (r0 then r, theta, phi, o per sphere)", np,
                  c.spheres, osp_opt_nparams(c.spheres));
        bad++;
      } else {
        c.has_x0 = 1;
      }
    }
    if (!bad && !resume && osp_opt_check(&c)) {
      report_lines(osp_error_message());
      bad++;
    }
  }
  if (rank != 0) {
    fflush(stdout);
    fflush(stderr);
    dup2(saved_out, 1);
    dup2(saved_err, 2);
    close(saved_out);
    close(saved_err);
  }
  if (bad < 0) return 0;
  if (bad) return 1;
  if (cli_check_only) return 0; /* the CLI fuzz target: arguments checked, nothing run */

  osp_opt_env env = {.threads = (int)threads, .progress = quiet || rank != 0 ? NULL : stderr, .mpi = mpi};
  int nthr = 1;
#ifdef _OPENMP
  nthr = threads > 0 ? (int)threads : omp_get_max_threads();
#endif
  osp_opt *o = NULL;
  const char *dir = resume ? resume : out;
  int st = resume ? osp_opt_resume(&o, dir, &env) : osp_opt_create(&o, &c, dir, &env);
  if (st) {
    if (rank == 0) cli_error(CMD, "%s", osp_error_message());
    return 1;
  }
  const osp_opt_config *rc = osp_opt_get_config(o);
  for (int i = 0; i < nopts; i++)
    if (resume && opts[i].seen && strcmp(opts[i].name, "generations") == 0)
      osp_opt_set_generations(o, generations);
  if (rank == 0) {
    if (resume && osp_opt_generation(o) >= rc->generations)
      fprintf(stderr, "ospack optimize: the run in %s has completed %ld of %ld generations; give "
                      "--generations G to extend it\n",
              dir, osp_opt_generation(o), rc->generations);
    fprintf(stderr, "ospack optimize: %s %s: %d spheres (%d parameters), population %d, generation %ld of %ld, "
                    "seed %" PRIu64 ", %d particles per pour, %d thread%s x %d rank%s\n",
            resume ? "resuming" : "new run in", dir, rc->spheres, osp_opt_nparams(rc->spheres),
            rc->population, osp_opt_generation(o), rc->generations, rc->seed, rc->pour.particles, nthr,
            nthr > 1 ? "s" : "", nranks, nranks > 1 ? "s" : "");
  }
  st = osp_opt_run(o);
  int ret = 0;
  if (rank == 0) {
    if (st) {
      cli_error(CMD, "%s", osp_error_message());
      ret = 1;
    } else {
      const char *why = osp_opt_stop_reason(o);
      double best = osp_opt_best(o, NULL);
      fprintf(stderr, "ospack optimize: stopped after %ld generations (%s); best phi evaluated %.4f; "
                      "files in %s\n",
              osp_opt_generation(o), why ? why : "?", best, dir);
      if (why && strcmp(why, "nofeasible") == 0) {
        cli_error(CMD, "every candidate failed in several generations in a row; the reasons are in %s/log.txt",
                  dir);
        ret = 1;
      }
    }
  }
  osp_opt_free(&o);
#ifdef OSP_USE_MPI
  if (mpi) MPI_Bcast(&ret, 1, MPI_INT, 0, MPI_COMM_WORLD);
#endif
  return ret;
}

int cmd_optimize(int argc, char **argv)
{
  int mpi = 0, rank = 0, nranks = 1;
#ifdef OSP_USE_MPI
  if (launched_by_mpi()) {
    int provided;
    MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &nranks);
    mpi = nranks > 1;
    if (!mpi) {
      MPI_Finalize();
    }
  }
#endif
  int rc = run(argc, argv, mpi, rank, nranks);
#ifdef OSP_USE_MPI
  if (mpi) MPI_Finalize();
#endif
  return rc;
}
