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
    "screen-phi-points", "dt-adapt", "quench-force"};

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

/* Everything the command line says. */
typedef struct opt_args {
  osp_opt_config c;     //!< the run's configuration (a new run's)
  long spheres, population, generations, seed, replicas, every, threads, uh;
  long particles, points, check, quench, screen, screen_points, dt_adapt;
  const char *out;      //!< --out DIR
  const char *resume;   //!< --resume DIR
  const char *x0;       //!< --x0 LIST
  const char *insert;   //!< --insert rain|column
  int quiet;            //!< -q
  int generations_seen; //!< --generations given (with --resume: extend or shorten)
} opt_args;

/* The flags a resumed run may not take; the integer flags into the configuration; --insert,
 * --x0 and osp_opt_check.  The number of problems (each printed). */
static int check_args(opt_args *a, const cli_opt *opts, int nopts)
{
  int bad = 0;
  osp_opt_config *c = &a->c;
  if (a->resume) {
    for (int i = 0; i < nopts; i++)
      for (size_t k = 0; k < sizeof new_run_only / sizeof new_run_only[0]; k++)
        if (opts[i].seen && strcmp(opts[i].name, new_run_only[k]) == 0) {
          cli_error(CMD, "--%s cannot be given with --resume: the run keeps the settings of its checkpoint",
                    opts[i].name);
          bad++;
        }
    if (a->out && strcmp(a->out, a->resume) != 0) {
      cli_error(CMD, "--out %s and --resume %s differ: a resumed run writes into its own directory", a->out,
                a->resume);
      bad++;
    }
  } else if (!a->out) {
    cli_error(CMD, "--out DIR is required (or --resume DIR to continue a run)");
    bad++;
  }
  c->spheres = (int)a->spheres;
  c->population = (int)a->population;
  c->generations = a->generations;
  c->seed = (uint64_t)a->seed;
  c->replicas_incumbent = (int)a->replicas;
  c->incumbent_every = (int)a->every;
  c->uh_maxevals = (int)a->uh;
  c->pour.particles = (int)a->particles;
  c->pour.quench = (int)a->quench;
  c->pour.dt_adapt = (int)a->dt_adapt;
  c->screen = (int)a->screen;
  c->screen_phi_points = a->screen_points;
  if (!strcmp(a->insert, "rain")) c->pour.insert = OSP_INSERT_RAIN;
  else if (!strcmp(a->insert, "column")) c->pour.insert = OSP_INSERT_COLUMN;
  else {
    cli_error(CMD, "--insert '%s': rain or column", a->insert);
    bad++;
  }
  c->pour.phi_points = a->points;
  c->pour.check_every = (int)a->check;
  if (a->x0 && !a->resume) {
    int np = cli_parse_list(CMD, "x0", a->x0, c->x0, OSP_OPT_MAX_PARAMS);
    if (np < 0) bad++;
    else if (np != osp_opt_nparams(c->spheres)) {
      cli_error(CMD, "--x0 has %d numbers; %d spheres need %d (r0 then r, theta, phi, o per sphere)", np,
                c->spheres, osp_opt_nparams(c->spheres));
      bad++;
    } else {
      c->has_x0 = 1;
    }
  }
  if (!bad && !a->resume && osp_opt_check(c)) {
    report_lines(osp_error_message());
    bad++;
  }
  return bad;
}

/* Parse the command line into *a and check it: 0, -1 after --help, else the number of
 * problems (each printed). */
static int parse(int argc, char **argv, opt_args *a)
{
  *a = (opt_args){.seed = 1, .insert = "rain"};
  osp_opt_config *c = &a->c;
  osp_opt_defaults(c);
  a->spheres = c->spheres;
  a->population = c->population;
  a->generations = c->generations;
  a->replicas = c->replicas_incumbent;
  a->every = c->incumbent_every;
  a->uh = c->uh_maxevals;
  a->particles = c->pour.particles;
  a->points = c->pour.phi_points;
  a->check = c->pour.check_every;
  a->quench = c->pour.quench;
  a->screen = c->screen;
  a->screen_points = c->screen_phi_points;
  a->dt_adapt = c->pour.dt_adapt;
  cli_opt opts[] = {
      {"spheres", 'n', CLI_INT, &a->spheres, 1, OSP_OPT_MAX_SPHERES, "N", "most spheres per particle [5]", 0},
      {"population", 'l', CLI_INT, &a->population, 2, 100000, "L", "candidates per generation (lambda) [40]", 0},
      {"generations", 'g', CLI_INT, &a->generations, 1, 1e8, "G", "generations to run (with --resume: extend or shorten) [300]", 0},
      {"seed", 's', CLI_INT, &a->seed, 0, 9.2e18, "S", "run seed: start point, sampling, every pour [1]", 0},
      {"out", 'o', CLI_STRING, &a->out, 1, 0, "DIR", "output directory (created; must not hold a run)", 0},
      {"resume", 0, CLI_STRING, &a->resume, 1, 0, "DIR", "continue the run in DIR from its checkpoint", 0},
      {"sigma0", 0, CLI_REAL, &a->c.sigma0, 1e-6, 1, "X", "initial step size, fraction of each parameter range [0.25]", 0},
      {"volume", 0, CLI_REAL, &a->c.volume, 1e-15, 1, "V", "particle volume after rescaling [m^3] [3.35103e-08 = sphere of 2 mm]", 0},
      {"r-min", 0, CLI_REAL, &a->c.r_min, 0, 0.99, "X", "radii below X r_max remove their sphere [0.05]", 0},
      {"overlap-max", 0, CLI_REAL, &a->c.overlap_max, 0.01, 0.99, "X", "upper bound of the overlaps [0.95]", 0},
      {"replicas-incumbent", 'K', CLI_INT, &a->replicas, 0, 1000, "K", "pours of the distribution mean per measurement (0 none) [4]", 0},
      {"incumbent-every", 0, CLI_INT, &a->every, 1, 1e8, "K", "measure the mean shape every K generations [1]", 0},
      {"uh", 0, CLI_INT, &a->uh, 0, 1000, "K",
       "uncertainty handling (UH-CMA-ES): re-pours measure the noise, and a candidate gets up to K "
       "pours while noise dominates the ranking (0 off, 1 measure only) [0]", 0},
      {"x0", 0, CLI_STRING, &a->x0, 1, 0, "LIST", "start point r0,r1,theta1,phi1,o1,... (r in r_max, angles in rad) [random]", 0},
      {"threads", 't', CLI_INT, &a->threads, 0, 1024, "T", "OpenMP threads, one pour each (0 = OMP_NUM_THREADS) [0]", 0},
      {"particles", 'N', CLI_INT, &a->particles, 1, 5000000, "P", "particles per pour [900]", 0},
      {"bed-d", 0, CLI_REAL, &a->c.pour.bed_d, 0, 1e4, "H",
       "instead of --particles: each candidate gets as many as make a bed H of its bounding "
       "diameters tall at phi 0.65 [0]", 0},
      {"insert", 0, CLI_STRING, &a->insert, 1, 0, "MODE", "rain or column (see ospack pour --help) [rain]", 0},
      {"screen", 0, CLI_INT, &a->screen, 0, 1, "0|1",
       "1: the candidates get the screening pour (a bed of --screen-bed-d bounding diameters in a "
       "box of --screen-box-d, phi from --screen-phi-points), which ranks shapes like the full pour "
       "(Spearman 0.95 over 40 shapes) at about a fifth of its sphere-steps (perf/screening-study); the distribution mean's re-pours "
       "get the full pour (--particles, --box-d, --phi-points); 0: every pour is the full pour [1]", 0},
      {"screen-bed-d", 0, CLI_REAL, &a->c.screen_bed_d, 5.5, 1e4, "H", "screening bed height in bounding diameters [8]", 0},
      {"screen-box-d", 0, CLI_REAL, &a->c.screen_box_d, 1, 1000, "X", "screening box side in volume-equivalent diameters (not a whole number: 4 sphere diameters let spheres crystallise) [4.5]", 0},
      {"screen-phi-points", 0, CLI_INT, &a->screen_points, 1000, 1e10, "P", "screening Sobol points for phi [1000000]", 0},
      {"quench", 0, CLI_INT, &a->quench, 0, 1, "0|1", "FIRE quench at the end of each pour (see ospack pour --help) [1]", 0},
      {"dt-adapt", 0, CLI_INT, &a->dt_adapt, 0, 1, "0|1", "time step re-chosen from the approach speeds before the quench (see ospack pour --help) [1]", 0},
      {"stiffness", 0, CLI_REAL, &a->c.pour.stiffness, 0, 1, "X",
       "scale Young's modulus by X; 0: chosen per candidate, as ospack pour does [0]", 0},
      {"t-max", 0, CLI_REAL, &a->c.pour.t_max, 1e-4, 1000, "S", "simulated-time limit of a pour [s] [1.5]", 0},
      {"phi-points", 0, CLI_INT, &a->points, 1000, 1e10, "P", "Sobol points for phi [4000000]", 0},
      {"box-d", 0, CLI_REAL, &a->c.pour.box_d, 1, 1000, "X", "box side in volume-equivalent diameters [7.2]", 0},
      {"ke-threshold", 0, CLI_REAL, &a->c.pour.ke_threshold, 0, 1, "X", "settled when KE/particle < X m g d; with the quench, every body's KE below X m g d at rest [1e-05]", 0},
      {"quench-force", 0, CLI_REAL, &a->c.pour.quench_force, 1e-8, 1, "X", "at rest when every body's net force < X m g and torque < X m g d (see ospack pour --help) [0.05]", 0},
      {"restitution", 'e', CLI_REAL, &a->c.par.e, 0.01, 1, "E", "coefficient of restitution [0.5]", 0},
      {"dt-frac", 0, CLI_REAL, &a->c.par.dt_frac, 5, 1e4, "X", "time step = contact time / X [20]", 0},
      {"check-every", 0, CLI_INT, &a->check, 1, 1e7, "STEPS", "steps between settling checks [500]", 0},
      {"quiet", 'q', CLI_FLAG, &a->quiet, 0, 0, NULL, "no progress line per generation", 0},
  };
  int nopts = (int)(sizeof opts / sizeof opts[0]);
  int bad = cli_parse(CMD, argc, argv, 1, opts, nopts, NULL, 0, NULL,
                      "--out DIR [options]  |  --resume DIR [--generations G] [--threads T]" MPI_NOTE);
  if (bad < 0) return -1;
  for (int i = 0; i < nopts; i++)
    if (opts[i].seen && strcmp(opts[i].name, "generations") == 0) a->generations_seen = 1;
  return bad + check_args(a, opts, nopts);
}

/* Every rank parses; only rank 0 speaks: on the other ranks stdout and stderr go to /dev/null
 * from silence() to speak(). */
typedef struct silenced {
  int out, err; //!< the saved descriptors (-1: not silenced)
} silenced;

static silenced silence(int rank)
{
  silenced sv = {-1, -1};
  if (rank == 0) return sv;
  fflush(stdout);
  fflush(stderr);
  int nul = open("/dev/null", O_WRONLY);
  sv.out = dup(1);
  sv.err = dup(2);
  if (nul >= 0) {
    dup2(nul, 1);
    dup2(nul, 2);
    close(nul);
  }
  return sv;
}

static void speak(int rank, silenced sv)
{
  if (rank == 0) return;
  fflush(stdout);
  fflush(stderr);
  dup2(sv.out, 1);
  dup2(sv.err, 2);
  close(sv.out);
  close(sv.err);
}

/* A new run in --out DIR, or the run in --resume DIR (with --generations, extended or
 * shortened), its pours with the execution settings ex; rank 0 says which.  0 or 1 (problem
 * printed on rank 0). */
static int start(const opt_args *a, const osp_exec *ex, int mpi, int rank, int nranks, osp_opt **o)
{
  osp_opt_env env = {.threads = (int)a->threads, .exec = ex,
                     .progress = a->quiet || rank != 0 ? NULL : stderr, .mpi = mpi};
  int nthr = 1;
#ifdef _OPENMP
  nthr = a->threads > 0 ? (int)a->threads : omp_get_max_threads();
#endif
  const char *dir = a->resume ? a->resume : a->out;
  int st = a->resume ? osp_opt_resume(o, dir, &env) : osp_opt_create(o, &a->c, dir, &env);
  if (st) {
    if (rank == 0) cli_error(CMD, "%s", osp_error_message());
    return 1;
  }
  const osp_opt_config *rc = osp_opt_get_config(*o);
  if (a->resume && a->generations_seen) osp_opt_set_generations(*o, a->generations);
  if (rank == 0) {
    if (a->resume && osp_opt_generation(*o) >= rc->generations)
      fprintf(stderr, "ospack optimize: the run in %s has completed %ld of %ld generations; give "
                      "--generations G to extend it\n",
              dir, osp_opt_generation(*o), rc->generations);
    fprintf(stderr, "ospack optimize: %s %s: %d spheres (%d parameters), population %d, generation %ld of %ld, "
                    "seed %" PRIu64 ", %d particles per pour, %d thread%s x %d rank%s\n",
            a->resume ? "resuming" : "new run in", dir, rc->spheres, osp_opt_nparams(rc->spheres),
            rc->population, osp_opt_generation(*o), rc->generations, rc->seed, rc->pour.particles, nthr,
            nthr > 1 ? "s" : "", nranks, nranks > 1 ? "s" : "");
  }
  return 0;
}

/* Rank 0: why the run stopped (st: osp_opt_run's status); the exit status. */
static int report(const osp_opt *o, int st, const char *dir)
{
  if (st) {
    cli_error(CMD, "%s", osp_error_message());
    return 1;
  }
  const char *why = osp_opt_stop_reason(o);
  double best = osp_opt_best(o, NULL);
  fprintf(stderr, "ospack optimize: stopped after %ld generations (%s); best phi evaluated %.4f; "
                  "files in %s\n",
          osp_opt_generation(o), why ? why : "?", best, dir);
  if (why && strcmp(why, "nofeasible") == 0) {
    cli_error(CMD, "every candidate failed in several generations in a row; the reasons are in %s/log.txt",
              dir);
    return 1;
  }
  return 0;
}

static int run(int argc, char **argv, const cli_context *cx, int mpi, int rank, int nranks)
{
  opt_args a;
  silenced sv = silence(rank);
  int bad = parse(argc, argv, &a);
  speak(rank, sv);
  if (bad < 0) return 0;
  if (bad) return 1;
  if (cx->check_only) return 0; /* the CLI fuzz target: arguments checked, nothing run */
  osp_opt *o = NULL;
  if (start(&a, &cx->exec, mpi, rank, nranks, &o)) return 1;
  int st = osp_opt_run(o);
  int ret = rank == 0 ? report(o, st, a.resume ? a.resume : a.out) : 0;
  osp_opt_free(&o);
#ifdef OSP_USE_MPI
  if (mpi) MPI_Bcast(&ret, 1, MPI_INT, 0, MPI_COMM_WORLD);
#endif
  return ret;
}

int cmd_optimize(int argc, char **argv, const cli_context *cx)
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
  int rc = run(argc, argv, cx, mpi, rank, nranks);
#ifdef OSP_USE_MPI
  if (mpi) MPI_Finalize();
#endif
  return rc;
}
