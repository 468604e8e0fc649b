/** \file optimize.c  The shape optimization loop (see optimize.h).
 *
 * One generation g (1-based), on the rank that holds the CMA-ES state:
 *
 *   round 0: ask lambda candidates; add K pours of the current distribution mean when the
 *            incumbent is due (g - 1 a multiple of incumbent_every); evaluate all tasks
 *            (threads x ranks), tell -phi (NaN for failures)
 *   round r: CMA-ES hands out replacements for the failed candidates of round r - 1 (at most
 *            maxresample = 5 rounds; then a candidate takes the worst rank); evaluate, tell
 *   done:    record the history row, then write checkpoint, history.csv, population.csv,
 *            best.json, mean.json, means.csv (each atomically, the checkpoint first), log.txt,
 *            progress.
 *
 * Seeds.  Pour seed = osp_opt_seed(run seed, g, r, k), a splitmix64 hash, so the pours of a
 * resumed run, of a run on another number of threads or ranks, and of the uninterrupted run are
 * the same pours.  The CMA-ES generator and the random start point have seeds hashed from the
 * run seed too; the CMA-ES state (generator included) is in the checkpoint.
 *
 * Checkpoint file: a text part of records "key count v1 v2 ..." (doubles as C99 hex floats,
 * exact), closed by "optimizer-end <FNV-1a of the part>", followed by the CMA-ES library's own
 * checkpoint (cmaes_save, with its own checksum).  It holds the configuration, the history
 * rows, the last generation's evaluations and the wall time of earlier sessions.
 *
 * MPI protocol (all collective on MPI_COMM_WORLD).  Rank 0 broadcasts a header {command,
 * tasks}, the parameter vectors and the seeds; rank q evaluates tasks q, q + size, ... on its
 * threads; MPI_Gatherv brings the results (fixed-size records) back to rank 0.  Command 0 ends
 * the run.  Creation and resumption broadcast rank 0's status and then the configuration. */
#include "optimize.h"

#include "ospack/cmaes.h"
#include "ospack/recio.h"

#include "ospack/rng.h"
#include "ospack/config.h"
#include "ospack/error.h"
#include "ospack/fileio.h"
#include "ospack/timer.h"

#include <dirent.h>
#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#ifdef _OPENMP
#include <omp.h>
#endif
#ifdef OSP_USE_MPI
#include <mpi.h>
#endif

#define CK_MAGIC "ospack-optimize-checkpoint"
#define CK_VERSION 4 /* 2: uh_maxevals; version 1 files are read as uh off.  3: the insertion,
                          * bed and stiffness rules; older files are read as the column pour
                          * with the stiffness they give.  4: dt_adapt; older files: fixed dt */
#define CK_END "optimizer-end"
#define CK_MAX_BYTES ((size_t)1 << 30)
#define NCOL 10 /* history columns */
#define PI 3.14159265358979323846

static const char *const hist_header =
    "generation,evaluations,best_phi,median_phi,worst_phi,incumbent_phi,incumbent_err,sigma,"
    "failures,wall_seconds";

/* the files of a run directory, in the order they are rewritten */
static const char *const run_files[] = {"checkpoint", "history.csv", "population.csv", "best.json",
                                        "mean.json", "means.csv"};

/* One evaluation of the last generation (population.csv). */
typedef struct opt_eval {
  int round;     //!< resampling round
  int k;         //!< index within the round
  int ok;        //!< 1 success, 0 failed
  uint64_t seed; //!< pour seed
  double phi;    //!< packing fraction (NaN when failed)
} opt_eval;

/* Result of one task, a fixed-size record (sent between ranks as bytes). */
typedef struct opt_result {
  double phi;       //!< packing fraction
  double seconds;   //!< wall time of the evaluation
  int status;       //!< osp status
  char reason[236]; //!< error message when status != 0
} opt_result;

struct osp_opt {
  osp_opt_config c;   //!< configuration
  osp_opt_env env;    //!< execution (env.exec is copied into exec)
  osp_exec exec;      //!< the pours' execution settings, use_ref aside (env.exec or the defaults; not saved)
  int n;              //!< parameter count
  int root;           //!< 1 on the rank holding the CMA-ES state
  int rank, size;     //!< MPI rank and size (0, 1 without MPI)
  char dir[4000];     //!< output directory
  cmaes_t *es;        //!< CMA-ES state (root)
  double *rows;       //!< [nrow * NCOL] history
  long nrow, caprow;
  opt_eval *pop;      //!< [npop] evaluations of the last generation
  double *pop_p;      //!< [npop * n] their parameter vectors
  int npop, cappop;
  double wall_before; //!< wall seconds of earlier sessions (up to their last checkpoint)
  double t_open;      //!< osp_wtime() when this session opened the run
  FILE *log;          //!< log.txt (root)
  const char *stop;   //!< stop reason or NULL
  int dirty;          //!< the configuration changed since the last checkpoint
};

/* ------------------------------------------------------------------------------------ */
/* small helpers                                                                          */

static uint64_t hash2(uint64_t a, uint64_t b)
{
  uint64_t x = a;
  uint64_t h = osp_splitmix64(&x);
  x = h ^ b;
  return osp_splitmix64(&x);
}

static int is_azimuth(int i) { return i >= 1 && (i - 1) % 4 == 2; }

/* kind of entry i: 0 radius, 1 theta, 2 azimuth, 3 overlap */
static int kind_of(int i) { return i == 0 ? 0 : (i - 1) % 4; }

/* "nan" for every NaN (printf may write "-nan"), else fmt */
static void put_num(FILE *fp, const char *fmt, double v)
{
  if (isnan(v)) fputs("nan", fp);
  else fprintf(fp, fmt, v);
}

static void join_path(char *out, size_t cap, const char *dir, const char *name)
{
  snprintf(out, cap, "%s/%s", dir, name);
}

static void log_line(osp_opt *o, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

static void log_line(osp_opt *o, const char *fmt, ...)
{
  if (!o->log) return;
  double t = o->wall_before + (osp_wtime() - o->t_open);
  fprintf(o->log, "[%9.1f s] ", t);
  va_list ap;
  va_start(ap, fmt);
  vfprintf(o->log, fmt, ap);
  va_end(ap);
  fputc('\n', o->log);
  fflush(o->log);
}

/* ------------------------------------------------------------------------------------ */
/* configuration, mapping, objective                                                      */

void osp_opt_defaults(osp_opt_config *c)
{
  memset(c, 0, sizeof *c);
  c->spheres = 5;
  c->population = 40;
  c->generations = 300;
  c->seed = 1;
  c->sigma0 = 0.25;
  c->volume = 4.0 / 3.0 * PI * 2e-3 * 2e-3 * 2e-3;
  c->r_min = 0.05;
  c->overlap_max = 0.95;
  c->replicas_incumbent = 4;
  c->incumbent_every = 1;
  c->uh_maxevals = 0;
  osp_params_defaults(&c->par);
  osp_pour_defaults(&c->pour);
  c->screen = 1;
  c->screen_bed_d = 8.0;
  c->screen_box_d = 4.5;
  c->screen_phi_points = 1000000;
}

osp_pour_config osp_opt_screen_pour(const osp_opt_config *c)
{
  osp_pour_config pc = c->pour;
  if (c->screen) {
    pc.bed_d = c->screen_bed_d;
    pc.box = 0.0;
    pc.box_d = c->screen_box_d;
    pc.phi_points = c->screen_phi_points;
  }
  return pc;
}

int osp_opt_nparams(int spheres) { return spheres >= 1 ? 1 + 4 * (spheres - 1) : 0; }

void osp_opt_bounds(const osp_opt_config *c, double *lo, double *hi)
{
  int n = osp_opt_nparams(c->spheres);
  for (int i = 0; i < n; i++) {
    lo[i] = is_azimuth(i) ? -INFINITY : 0.0;
    hi[i] = is_azimuth(i) ? INFINITY : 1.0;
  }
}

void osp_opt_decode(const osp_opt_config *c, const double *u, double *p)
{
  int n = osp_opt_nparams(c->spheres);
  for (int i = 0; i < n; i++) {
    switch (kind_of(i)) {
    case 0: p[i] = u[i] < c->r_min ? 0.0 : u[i]; break;
    case 1: p[i] = PI * u[i]; break;
    case 2: p[i] = 2.0 * PI * (u[i] - floor(u[i] + 0.5)); break;
    default: p[i] = c->overlap_max * u[i]; break;
    }
  }
}

static const char *param_name(int i, char *buf, size_t cap)
{
  static const char *const kinds[4] = {"r", "theta", "azimuth", "o"};
  int sphere = i == 0 ? 0 : 1 + (i - 1) / 4;
  snprintf(buf, cap, "%s%d", kinds[kind_of(i)], sphere);
  return buf;
}

int osp_opt_encode(const osp_opt_config *c, const double *p, double *u)
{
  int n = osp_opt_nparams(c->spheres);
  for (int i = 0; i < n; i++) {
    char nm[32];
    double v = p[i], lo, hi, scale;
    switch (kind_of(i)) {
    case 0: lo = 0, hi = 1, scale = 1; break;
    case 1: lo = 0, hi = PI, scale = PI; break;
    case 2: lo = -PI, hi = PI, scale = 2 * PI; break;
    default: lo = 0, hi = c->overlap_max, scale = c->overlap_max; break;
    }
    if (!(isfinite(v) && v >= lo && v <= hi))
      return OSP_ERROR(OSP_ERANGE, "start parameter %d (%s) = %g is outside [%g, %g]", i,
                       param_name(i, nm, sizeof nm), v, lo, hi);
    u[i] = v / scale;
  }
  return OSP_OK;
}

uint64_t osp_opt_seed(uint64_t run_seed, long gen, int round, int k)
{
  uint64_t key = ((uint64_t)(uint32_t)round << 32) | (uint64_t)(uint32_t)k;
  return hash2(hash2(run_seed ^ 0x6f7370616b6f7074ULL, (uint64_t)gen), key);
}

int osp_opt_shape(const osp_opt_config *c, const double *p, osp_shape *s)
{
  int n = osp_opt_nparams(c->spheres), any = 0;
  double q[OSP_OPT_MAX_PARAMS];
  for (int i = 0; i < n; i++) {
    q[i] = p[i];
    if (kind_of(i) == 0) {
      q[i] *= OSP_OPT_RADIUS_UNIT;
      any |= p[i] > 0;
    }
  }
  if (!any)
    return OSP_ERROR(OSP_EINVAL, "every radius is below the removal threshold %g r_max", c->r_min);
  OSP_TRY(osp_shape_from_params(s, c->spheres, q));
  return osp_shape_scale_to_volume(s, c->volume);
}

int osp_opt_pour_objective(void *ctx, const osp_opt_config *c, const double *p, uint64_t seed,
                           double *phi)
{
  (void)ctx;
  *phi = NAN;
  osp_shape s;
  int st = osp_opt_shape(c, p, &s);
  if (st) return st;
  osp_pour_config pc = c->pour;
  pc.seed = seed;
  pc.progress = NULL;
  pc.progress_ctx = NULL;
  osp_pour_result r;
  OSP_TRY(osp_pour_run(&s, &c->par, &pc, &r, NULL));
  *phi = r.phi.phi;
  return OSP_OK;
}

/* The material and pour settings of a study, one table that the checkpoint writes and reads
 * and osp_opt_check range-checks: in the checkpoint's order, each with where it lives, its
 * type, its range (lo > hi: checked on its own in osp_opt_check) and the checkpoint version
 * that first wrote it (older files keep the default, or what parse_state sets for them).
 * lo = 1, hi = 0: the range is checked on its own. */
typedef enum { SET_DOUBLE, SET_INT, SET_LONG } setting_type;
typedef enum { IN_PAR, IN_POUR, IN_STUDY } setting_home;
typedef struct setting {
  const char *key;
  setting_home home;
  size_t off;
  setting_type type;
  double lo, hi;
  int since;
} setting;
#define PAR(k, t, lo, hi) {#k, IN_PAR, offsetof(osp_params, k), t, lo, hi, 1}
#define POUR(k, t, lo, hi, v) {#k, IN_POUR, offsetof(osp_pour_config, k), t, lo, hi, v}
#define STUDY(k, t, lo, hi, v) {#k, IN_STUDY, offsetof(osp_opt_config, k), t, lo, hi, v}

static const setting settings[] = {
    PAR(E, SET_DOUBLE, 1e3, 1e13),
    PAR(nu, SET_DOUBLE, -0.99, 0.499),
    PAR(rho, SET_DOUBLE, 1, 1e5),
    PAR(e, SET_DOUBLE, 0.01, 1),
    PAR(g, SET_DOUBLE, 0.01, 1000),
    PAR(skin, SET_DOUBLE, 0, 10),
    PAR(dt, SET_DOUBLE, 0, 1),
    PAR(dt_frac, SET_DOUBLE, 5, 1e4),
    PAR(v_impact, SET_DOUBLE, 0, 1e4),
    PAR(sort_every, SET_INT, 0, 1e6),
    PAR(cyl_R, SET_DOUBLE, 0, 10),
    POUR(particles, SET_INT, 1, 0, 1),
    POUR(box, SET_DOUBLE, 0, 10, 1),
    POUR(box_d, SET_DOUBLE, 1, 1000, 1),
    POUR(phi_column, SET_DOUBLE, 0.01, 0.45, 1),
    POUR(ke_threshold, SET_DOUBLE, 0, 1, 1),
    POUR(t_max, SET_DOUBLE, 1e-4, 1000, 1),
    POUR(check_every, SET_INT, 1, 1e7, 1),
    POUR(max_overlap, SET_DOUBLE, 1e-4, 1, 1),
    POUR(stiffness, SET_DOUBLE, 1, 0, 1),
    POUR(phi_points, SET_LONG, 1000, 1e10, 1),
    {"use_ref", IN_POUR, offsetof(osp_pour_config, exec.use_ref), SET_INT, 0, 1, 1},
    STUDY(uh_maxevals, SET_INT, 1, 0, 2),
    POUR(insert, SET_INT, 1, 0, 3),
    POUR(bed_d, SET_DOUBLE, 0, 1e4, 3),
    POUR(phi_bed_guess, SET_DOUBLE, 0.05, 1, 3),
    POUR(layer_d, SET_DOUBLE, 1, 1e5, 3),
    POUR(land_ke, SET_DOUBLE, 1e-9, 1e3, 3),
    POUR(stiffness_min, SET_DOUBLE, 1e-6, 1, 3),
    POUR(overlap_impact, SET_DOUBLE, 1e-4, 0.5, 3),
    POUR(overlap_static, SET_DOUBLE, 1e-4, 0.5, 3),
    POUR(quench, SET_INT, 0, 1, 3),
    POUR(quench_ke, SET_DOUBLE, 1e-12, 1e3, 3),
    POUR(quench_force, SET_DOUBLE, 1e-8, 1, 3),
    POUR(fire_every, SET_INT, 1, 1e6, 3),
    POUR(fire_tc_frac, SET_DOUBLE, 2, 1e4, 3),
    STUDY(screen, SET_INT, 0, 1, 3),
    STUDY(screen_bed_d, SET_DOUBLE, 5.5, 1e4, 3),
    STUDY(screen_box_d, SET_DOUBLE, 1, 1000, 3),
    STUDY(screen_phi_points, SET_LONG, 1000, 1e10, 3),
    POUR(dt_adapt, SET_INT, 0, 1, 4),
};
#undef PAR
#undef POUR
#undef STUDY
#define NSETTINGS (sizeof settings / sizeof settings[0])

static void *setting_at(const setting *f, osp_opt_config *c)
{
  char *home = f->home == IN_PAR ? (char *)&c->par : f->home == IN_POUR ? (char *)&c->pour : (char *)c;
  return home + f->off;
}

static double setting_value(const setting *f, const osp_opt_config *c)
{
  const void *v = setting_at(f, (osp_opt_config *)c);
  return f->type == SET_DOUBLE ? *(const double *)v
         : f->type == SET_INT  ? (double)*(const int *)v
                               : (double)*(const long *)v;
}

int osp_opt_check(const osp_opt_config *c)
{
  char msg[1500];
  size_t len = 0;
  int bad = 0;
#define PROBLEM(...)                                                                           \
  do {                                                                                         \
    if (len < sizeof msg) len += (size_t)snprintf(msg + len, sizeof msg - len, "%s", bad ? "; " : ""); \
    if (len < sizeof msg) len += (size_t)snprintf(msg + len, sizeof msg - len, __VA_ARGS__);   \
    bad++;                                                                                     \
  } while (0)
  if (c->spheres < 1 || c->spheres > OSP_OPT_MAX_SPHERES)
    PROBLEM("spheres = %d not in [1, %d]", c->spheres, OSP_OPT_MAX_SPHERES);
  if (c->population < 2 || c->population > 100000)
    PROBLEM("population = %d not in [2, 100000]", c->population);
  if (c->generations < 1) PROBLEM("generations = %ld is not positive", c->generations);
  if (!(c->sigma0 > 0 && c->sigma0 <= 1)) PROBLEM("sigma0 = %g not in (0, 1]", c->sigma0);
  if (!(c->volume > 0 && isfinite(c->volume))) PROBLEM("volume = %g is not positive", c->volume);
  if (!(c->r_min >= 0 && c->r_min < 1)) PROBLEM("r_min = %g not in [0, 1)", c->r_min);
  if (!(c->overlap_max > 0 && c->overlap_max < 1))
    PROBLEM("overlap_max = %g not in (0, 1)", c->overlap_max);
  if (c->replicas_incumbent < 0 || c->replicas_incumbent > 1000)
    PROBLEM("replicas_incumbent = %d not in [0, 1000]", c->replicas_incumbent);
  if (c->uh_maxevals < 0 || c->uh_maxevals > 1000)
    PROBLEM("uh_maxevals = %d not in [0, 1000]", c->uh_maxevals);
  if (c->incumbent_every < 1) PROBLEM("incumbent_every = %d is not positive", c->incumbent_every);
  if (c->pour.particles < 1) PROBLEM("particles = %d is not positive", c->pour.particles);
  else if (c->pour.particles > 5000000) PROBLEM("particles = %d is more than 5000000", c->pour.particles);
  if (!(c->pour.stiffness >= 0 && c->pour.stiffness <= 1))
    PROBLEM("stiffness = %g not in [0, 1] (0: chosen per pour)", c->pour.stiffness);
  if (c->pour.insert != OSP_INSERT_RAIN && c->pour.insert != OSP_INSERT_COLUMN)
    PROBLEM("insert = %d is neither rain (0) nor column (1)", c->pour.insert);
  /* the pour and material settings within the ranges of the command line (a checkpoint holds
   * them all: check_every = 0 would hang every pour, a NaN modulus fail it) */
#define RANGE(name, v, lo, hi)                                                                 \
  do {                                                                                         \
    if (!((double)(v) >= (lo) && (double)(v) <= (hi)))                                         \
      PROBLEM("%s = %g not in [%g, %g]", name, (double)(v), (double)(lo), (double)(hi));       \
  } while (0)
  for (size_t k = 0; k < NSETTINGS; k++)
    if (settings[k].lo <= settings[k].hi)
      RANGE(settings[k].key, setting_value(&settings[k], c), settings[k].lo, settings[k].hi);
  if (c->pour.bed_d > 0 && c->pour.bed_d < 5.5)
    PROBLEM("bed_d = %g: a bed under 5.5 d leaves no slab to measure (3 d above the floor to 2 d "
            "below the surface)", c->pour.bed_d);
#undef RANGE
  if (c->has_x0 && c->spheres >= 1 && c->spheres <= OSP_OPT_MAX_SPHERES) {
    double u[OSP_OPT_MAX_PARAMS], p[OSP_OPT_MAX_PARAMS];
    if (osp_opt_encode(c, c->x0, u)) PROBLEM("%s", osp_error_message());
    else {
      osp_opt_decode(c, u, p);
      int any = 0;
      for (int i = 0; i < osp_opt_nparams(c->spheres); i += (i == 0 ? 1 : 4)) any |= p[i] > 0;
      if (!any) PROBLEM("the start point removes every sphere (all radii below %g)", c->r_min);
    }
  }
#undef PROBLEM
  if (bad) return OSP_ERROR(OSP_EINVAL, "%s", msg);
  return OSP_OK;
}

/* ------------------------------------------------------------------------------------ */
/* life cycle                                                                             */

static int opt_alloc(osp_opt **out, const osp_opt_config *c, const char *dir, const osp_opt_env *env)
{
  osp_opt *o = calloc(1, sizeof *o);
  if (!o) return OSP_ERROR(OSP_ENOMEM, "optimize: out of memory");
  o->c = *c;
  o->c.pour.progress = NULL;
  o->c.pour.progress_ctx = NULL;
  if (env) o->env = *env;
  if (o->env.exec) o->exec = *o->env.exec;
  else osp_exec_defaults(&o->exec);
  o->env.exec = NULL; /* the caller's: copied */
  o->n = osp_opt_nparams(c->spheres);
  o->root = 1;
  o->size = 1;
#ifdef OSP_USE_MPI
  if (o->env.mpi) {
    MPI_Comm_rank(MPI_COMM_WORLD, &o->rank);
    MPI_Comm_size(MPI_COMM_WORLD, &o->size);
    o->root = o->rank == 0;
  }
#else
  o->env.mpi = 0;
#endif
  snprintf(o->dir, sizeof o->dir, "%s", dir ? dir : ".");
  o->t_open = osp_wtime();
  *out = o;
  return OSP_OK;
}

void osp_opt_free(osp_opt **po)
{
  if (!po || !*po) return;
  osp_opt *o = *po;
  cmaes_free(&o->es);
  free(o->rows);
  free(o->pop);
  free(o->pop_p);
  if (o->log) fclose(o->log);
  free(o);
  *po = NULL;
}

long osp_opt_generation(const osp_opt *o) { return o->nrow; }
const char *osp_opt_stop_reason(const osp_opt *o) { return o->stop; }
const osp_opt_config *osp_opt_get_config(const osp_opt *o) { return &o->c; }
int osp_opt_is_root(const osp_opt *o) { return o->root; }

double osp_opt_best(const osp_opt *o, double *p)
{
  if (!o->es) return NAN;
  double u[OSP_OPT_MAX_PARAMS];
  double f = cmaes_best(o->es, u);
  if (!isfinite(f)) return NAN;
  if (p) osp_opt_decode(&o->c, u, p);
  return -f;
}

int osp_opt_set_generations(osp_opt *o, long generations)
{
  if (generations < 1) return OSP_ERROR(OSP_EINVAL, "generations = %ld is not positive", generations);
  if (generations != o->c.generations) o->dirty = 1; /* saved when the run starts */
  o->c.generations = generations;
  if (o->stop && strcmp(o->stop, "generations") == 0) o->stop = NULL;
  return OSP_OK;
}

static int cmaes_start(osp_opt *o)
{
  int n = o->n;
  double lo[OSP_OPT_MAX_PARAMS], hi[OSP_OPT_MAX_PARAMS], u0[OSP_OPT_MAX_PARAMS];
  osp_opt_bounds(&o->c, lo, hi);
  if (o->c.has_x0) OSP_TRY(osp_opt_encode(&o->c, o->c.x0, u0));
  else {
    cmaes_rng r;
    cmaes_rng_seed(&r, hash2(o->c.seed, 0x7374617274ULL)); /* "start" */
    for (int i = 0; i < n; i++) u0[i] = cmaes_rng_uniform(&r);
  }
  cmaes_params p;
  cmaes_params_default(&p, n);
  p.lambda = o->c.population;
  p.sigma0 = o->c.sigma0;
  p.xstart = u0;
  p.lower = lo;
  p.upper = hi;
  p.seed = hash2(o->c.seed, 0x636d616573ULL); /* "cmaes" */
  p.maxiter = 1000000000L; /* the run's own generation budget governs */
  p.stagnation = 0;        /* a noisy objective "stagnates" by design; run what was asked */
  if (o->c.uh_maxevals > 0) {
    /* UH-CMA-ES with the evaluation treatment: the noise of a packing fraction is additive (it
     * does not shrink near the optimum), where more pours per candidate help and a larger
     * sigma does not (cmaes.h; `ospack bench cmaes`) */
    p.uh = 1;
    p.uh_alpha_sigma = 1;
    p.uh_maxevals = o->c.uh_maxevals;
    p.uh_mean = 1;
  }
  return cmaes_init(&o->es, &p);
}

/* ------------------------------------------------------------------------------------ */
/* files                                                                                  */

static int write_checkpoint(osp_opt *o)
{
  char path[4096];
  join_path(path, sizeof path, o->dir, "checkpoint");
  osp_afile af;
  OSP_TRY(osp_afile_open(&af, path));
  const osp_opt_config *c = &o->c;
  osp_rec_writer wr, *w = &wr;
  osp_rec_writer_init(w, af.fp);
  osp_rec_put_header(w, CK_MAGIC, CK_VERSION);
  osp_rec_put_1l(w, "spheres", c->spheres);
  osp_rec_put_1l(w, "population", c->population);
  osp_rec_put_1l(w, "generations", c->generations);
  osp_rec_put_x64(w, "seed", &c->seed, 1);
  osp_rec_put_1d(w, "sigma0", c->sigma0);
  osp_rec_put_1d(w, "volume", c->volume);
  osp_rec_put_1d(w, "r_min", c->r_min);
  osp_rec_put_1d(w, "overlap_max", c->overlap_max);
  osp_rec_put_1l(w, "replicas_incumbent", c->replicas_incumbent);
  osp_rec_put_1l(w, "incumbent_every", c->incumbent_every);
  osp_rec_put_1l(w, "has_x0", c->has_x0);
  osp_rec_put_d(w, "x0", c->x0, o->n);
  for (size_t k = 0; k < NSETTINGS; k++) {
    const setting *f = &settings[k];
    if (f->type == SET_DOUBLE) osp_rec_put_1d(w, f->key, setting_value(f, c));
    else osp_rec_put_1l(w, f->key, (long)setting_value(f, c));
  }
  osp_rec_put_1d(w, "wall", o->wall_before + (osp_wtime() - o->t_open));
  osp_rec_put_1l(w, "nrow", o->nrow);
  osp_rec_put_d(w, "rows", o->rows, o->nrow * NCOL);
  osp_rec_put_1l(w, "npop", o->npop);
  osp_rec_begin(w, "pop", o->npop); /* npop groups of round, k, ok, seed, phi */
  for (int j = 0; j < o->npop; j++) {
    const opt_eval *e = &o->pop[j];
    osp_rec_l(w, e->round);
    osp_rec_l(w, e->k);
    osp_rec_l(w, e->ok);
    osp_rec_x64(w, e->seed);
    osp_rec_d(w, e->phi);
  }
  osp_rec_end(w);
  osp_rec_put_d(w, "pop_p", o->pop_p, (long)o->npop * o->n);
  if (osp_rec_put_trailer(w, CK_END)) {
    osp_afile_abort(&af);
    return OSP_ERROR(OSP_EIO, "cannot write '%s'", path);
  }
  int st = cmaes_save(o->es, af.fp);
  if (st) {
    osp_afile_abort(&af);
    return st;
  }
  return osp_afile_commit(&af);
}

static void print_row(FILE *fp, const double *r)
{
  fprintf(fp, "%ld,%ld,", (long)r[0], (long)r[1]);
  for (int k = 2; k <= 6; k++) {
    put_num(fp, "%.6f", r[k]);
    fputc(',', fp);
  }
  put_num(fp, "%.6g", r[7]);
  fprintf(fp, ",%ld,%.2f\n", (long)r[8], r[9]);
}

static int write_history(osp_opt *o)
{
  char path[4096];
  join_path(path, sizeof path, o->dir, "history.csv");
  osp_afile af;
  OSP_TRY(osp_afile_open(&af, path));
  fprintf(af.fp, "%s\n", hist_header);
  for (long i = 0; i < o->nrow; i++) print_row(af.fp, o->rows + i * NCOL);
  return osp_afile_commit(&af);
}

static int write_population(osp_opt *o)
{
  char path[4096], nm[32];
  join_path(path, sizeof path, o->dir, "population.csv");
  osp_afile af;
  OSP_TRY(osp_afile_open(&af, path));
  fprintf(af.fp, "generation,round,candidate,seed,status,phi");
  for (int i = 0; i < o->n; i++) fprintf(af.fp, ",%s", param_name(i, nm, sizeof nm));
  fputc('\n', af.fp);
  for (int j = 0; j < o->npop; j++) {
    const opt_eval *e = &o->pop[j];
    fprintf(af.fp, "%ld,%d,%d,%" PRIu64 ",%s,", o->nrow, e->round, e->k, e->seed, e->ok ? "ok" : "failed");
    put_num(af.fp, "%.6f", e->phi);
    for (int i = 0; i < o->n; i++) fprintf(af.fp, ",%.17g", o->pop_p[(size_t)j * o->n + i]);
    fputc('\n', af.fp);
  }
  return osp_afile_commit(&af);
}

/* Write the shape of normalised point u as dir/name.  A shape that cannot be built is only
 * logged (it is a view); a file that cannot be written is an error. */
static int write_shape(osp_opt *o, const double *u, const char *name, const char *label)
{
  double p[OSP_OPT_MAX_PARAMS];
  osp_opt_decode(&o->c, u, p);
  osp_shape s;
  /* built on one thread, as for the pours, so the file does not depend on the thread count */
  int st;
#ifdef _OPENMP
  int nthr = omp_get_max_threads();
  omp_set_num_threads(1);
  st = osp_opt_shape(&o->c, p, &s);
  omp_set_num_threads(nthr);
#else
  st = osp_opt_shape(&o->c, p, &s);
#endif
  if (st) {
    log_line(o, "note: %s shape not written: %s", label, osp_error_message());
    return OSP_OK;
  }
  snprintf(s.name, sizeof s.name, "optimize %s, generation %ld", label, o->nrow);
  char path[4096];
  join_path(path, sizeof path, o->dir, name);
  return osp_shape_write(&s, path);
}

/* means.csv: the distribution mean after each generation (its parameters as in
 * population.csv, and sigma), one row per generation.  The checkpoint does not hold the past
 * means, so the file keeps its own rows before this generation and this generation's row is
 * written from the state; a resume writes the checkpoint's generation again, so a row lost to a
 * stop between the checkpoint and this file comes back, and rows beyond the checkpoint (an
 * older checkpoint put back) are dropped. */
static int write_means(osp_opt *o)
{
  char path[4096], nm[32];
  join_path(path, sizeof path, o->dir, "means.csv");
  FILE *old = fopen(path, "r");
  osp_afile af;
  int st = osp_afile_open(&af, path);
  if (st) {
    if (old) fclose(old);
    return st;
  }
  fprintf(af.fp, "generation,sigma");
  for (int i = 0; i < o->n; i++) fprintf(af.fp, ",%s", param_name(i, nm, sizeof nm));
  fputc('\n', af.fp);
  if (old) {
    char *line = NULL;
    size_t cap = 0;
    int first = 1;
    while (getline(&line, &cap, old) > 0) {
      if (first) { /* the header */
        first = 0;
        continue;
      }
      char *end;
      long g = strtol(line, &end, 10);
      if (end != line && *end == ',' && g >= 1 && g < o->nrow) fputs(line, af.fp);
    }
    free(line);
    fclose(old);
  }
  double u[OSP_OPT_MAX_PARAMS], p[OSP_OPT_MAX_PARAMS];
  cmaes_mean(o->es, u);
  osp_opt_decode(&o->c, u, p);
  fprintf(af.fp, "%ld,%.17g", o->nrow, cmaes_sigma(o->es));
  for (int i = 0; i < o->n; i++) fprintf(af.fp, ",%.17g", p[i]);
  fputc('\n', af.fp);
  return osp_afile_commit(&af);
}

/* Every view of the state (after the checkpoint). */
static int write_views(osp_opt *o)
{
  OSP_TRY(write_history(o));
  if (o->nrow == 0) return OSP_OK;
  OSP_TRY(write_population(o));
  double u[OSP_OPT_MAX_PARAMS];
  if (isfinite(cmaes_best(o->es, u))) OSP_TRY(write_shape(o, u, "best.json", "best"));
  cmaes_mean(o->es, u);
  OSP_TRY(write_shape(o, u, "mean.json", "mean"));
  return write_means(o);
}

static int open_log(osp_opt *o)
{
  char path[4096];
  join_path(path, sizeof path, o->dir, "log.txt");
  o->log = fopen(path, "a");
  if (!o->log) return OSP_ERROR(OSP_EIO, "cannot open '%s': %s", path, strerror(errno));
  return OSP_OK;
}

static void log_config(osp_opt *o)
{
  const osp_opt_config *c = &o->c;
  int threads = o->env.threads;
#ifdef _OPENMP
  if (threads <= 0) threads = omp_get_max_threads();
#else
  threads = 1;
#endif
  log_line(o, "ospack %s (%s; %s)", OSP_VERSION, OSP_COMPILER, OSP_BUILD_FLAGS);
  log_line(o, "spheres %d, parameters %d, population %d, generations %ld, seed %" PRIu64
              ", sigma0 %g, volume %.6g m^3, r_min %g, overlap_max %g",
           c->spheres, o->n, c->population, c->generations, c->seed, c->sigma0, c->volume, c->r_min,
           c->overlap_max);
  log_line(o, "incumbent: %d pours of the distribution mean every %d generation(s)",
           c->replicas_incumbent, c->incumbent_every);
  if (c->uh_maxevals > 0)
    log_line(o, "uncertainty handling: re-pours measure the noise; up to %d pours per candidate",
             c->uh_maxevals);
  else
    log_line(o, "uncertainty handling: off (one pour per candidate)");
  log_line(o, "pour: %d particles, box %g m / %g d_volume, stiffness %g, t_max %g s, ke_threshold %g, "
              "phi_points %ld, E %g Pa, nu %g, rho %g, e %g, dt_frac %g",
           c->pour.particles, c->pour.box, c->pour.box_d, c->pour.stiffness, c->pour.t_max,
           c->pour.ke_threshold, c->pour.phi_points, c->par.E, c->par.nu, c->par.rho, c->par.e,
           c->par.dt_frac);
  log_line(o, "pour: %s insertion (layers of at most %g d_volume), bed %s%g d_bounding, stiffness %s "
              "(at least %g, impact overlap at most %g, static %g of the smallest radius)",
           c->pour.insert == OSP_INSERT_RAIN ? "rain" : "column", c->pour.layer_d,
           c->pour.bed_d > 0 ? "" : "from the particle count, not ", c->pour.bed_d,
           c->pour.stiffness > 0 ? "as given" : "chosen per candidate", c->pour.stiffness_min,
           c->pour.overlap_impact, c->pour.overlap_static);
  if (c->screen)
    log_line(o, "screening pour of the candidates: the pour above with a bed of %g bounding "
                "diameters in a box of %g d_volume, phi from %ld points; the mean's re-pours get "
                "the full pour",
             c->screen_bed_d, c->screen_box_d, c->screen_phi_points);
  else
    log_line(o, "no screening: every candidate gets the full pour");
  log_line(o, "pour: quench %s (from KE/particle < %g m g d, at rest below %g m g), dt %s",
           c->pour.quench ? "on" : "off", c->pour.quench_ke, c->pour.quench_force,
           c->pour.dt_adapt ? "re-chosen from the approach speeds until the quench" : "fixed");
  log_line(o, "execution: %d thread(s) x %d rank(s)", threads, o->size);
  if (c->has_x0) {
    char line[8192];
    size_t len = 0;
    for (int i = 0; i < o->n && len < sizeof line; i++)
      len += (size_t)snprintf(line + len, sizeof line - len, "%s%.17g", i ? "," : "", c->x0[i]);
    log_line(o, "start point: %s", line);
  } else {
    log_line(o, "start point: uniformly random in the box (from the seed)");
  }
}

/* Remove temporaries an interrupted write left behind ("<file>.tmpXXXXXX"). */
static void remove_stale_temporaries(const osp_opt *o)
{
  DIR *d = opendir(o->dir);
  if (!d) return;
  struct dirent *ent;
  while ((ent = readdir(d))) {
    for (size_t f = 0; f < sizeof run_files / sizeof run_files[0]; f++) {
      size_t l = strlen(run_files[f]);
      if (strncmp(ent->d_name, run_files[f], l) == 0 && strncmp(ent->d_name + l, ".tmp", 4) == 0 &&
          strlen(ent->d_name) == l + 10) {
        char path[4096];
        join_path(path, sizeof path, o->dir, ent->d_name);
        unlink(path);
      }
    }
  }
  closedir(d);
}

/* ------------------------------------------------------------------------------------ */
/* checkpoint reader                                                                      */

static int grow_rows(osp_opt *o, long need)
{
  if (need <= o->caprow) return OSP_OK;
  long cap = o->caprow ? o->caprow : 64;
  while (cap < need) cap *= 2;
  double *nr = realloc(o->rows, (size_t)cap * NCOL * sizeof *nr);
  if (!nr) return OSP_ERROR(OSP_ENOMEM, "optimize: out of memory");
  o->rows = nr;
  o->caprow = cap;
  return OSP_OK;
}

static int grow_pop(osp_opt *o, int need)
{
  if (need <= o->cappop) return OSP_OK;
  int cap = o->cappop ? o->cappop : 64;
  while (cap < need) cap *= 2;
  opt_eval *np = realloc(o->pop, (size_t)cap * sizeof *np);
  if (!np) return OSP_ERROR(OSP_ENOMEM, "optimize: out of memory");
  o->pop = np;
  double *pp = realloc(o->pop_p, (size_t)cap * o->n * sizeof *pp);
  if (!pp) return OSP_ERROR(OSP_ENOMEM, "optimize: out of memory");
  o->pop_p = pp;
  o->cappop = cap;
  return OSP_OK;
}

/* Parse the optimizer part [s, end) into o (config, history, population). */
static int parse_state(osp_opt *o, const char *s, const char *end, const char *path)
{
  osp_rec_reader rd, *r = &rd;
  osp_rec_reader_init(r, s, end);
  if (!osp_rec_get_word(r, CK_MAGIC))
    return OSP_ERROR(OSP_EFORMAT, "'%s' is not an ospack optimize checkpoint", path);
  long version = osp_rec_next_l(r);
  if (r->bad || version < 1 || version > CK_VERSION)
    return OSP_ERROR(OSP_EFORMAT, "'%s': unsupported checkpoint version", path);
  osp_opt_config *c = &o->c;
  osp_opt_defaults(c);
  c->spheres = (int)osp_rec_get_1l(r, "spheres");
  c->population = (int)osp_rec_get_1l(r, "population");
  c->generations = osp_rec_get_1l(r, "generations");
  if (osp_rec_get(r, "seed", 1) >= 0) c->seed = osp_rec_next_x64(r);
  c->sigma0 = osp_rec_get_1d(r, "sigma0");
  c->volume = osp_rec_get_1d(r, "volume");
  c->r_min = osp_rec_get_1d(r, "r_min");
  c->overlap_max = osp_rec_get_1d(r, "overlap_max");
  c->replicas_incumbent = (int)osp_rec_get_1l(r, "replicas_incumbent");
  c->incumbent_every = (int)osp_rec_get_1l(r, "incumbent_every");
  c->has_x0 = (int)osp_rec_get_1l(r, "has_x0");
  if (r->bad) return OSP_ERROR(OSP_EFORMAT, "'%s': bad or missing record '%s'", path, r->key);
  if (c->spheres < 1 || c->spheres > OSP_OPT_MAX_SPHERES)
    return OSP_ERROR(OSP_EFORMAT, "'%s': impossible sphere count %d", path, c->spheres);
  o->n = osp_opt_nparams(c->spheres);
  osp_rec_get_d(r, "x0", c->x0, o->n);
  for (size_t k = 0; k < NSETTINGS; k++) {
    const setting *f = &settings[k];
    if (f->since > version) continue;
    void *v = setting_at(f, c);
    if (f->type == SET_DOUBLE) *(double *)v = osp_rec_get_1d(r, f->key);
    else if (f->type == SET_INT) *(int *)v = (int)osp_rec_get_1l(r, f->key);
    else *(long *)v = osp_rec_get_1l(r, f->key);
  }
  if (version < 2) c->uh_maxevals = 0;
  if (version < 3) { /* the pour of the build that wrote it: one column, no quench, no screening */
    c->pour.insert = OSP_INSERT_COLUMN;
    c->pour.quench = 0;
    c->screen = 0;
  }
  if (version < 4) c->pour.dt_adapt = 0;
  o->wall_before = osp_rec_get_1d(r, "wall");
  long nrow = osp_rec_get_1l(r, "nrow");
  if (r->bad) return OSP_ERROR(OSP_EFORMAT, "'%s': bad or missing record '%s'", path, r->key);
  if (osp_opt_check(c)) {
    char msg[1024];
    snprintf(msg, sizeof msg, "%s", osp_error_message());
    return OSP_ERROR(OSP_EFORMAT, "'%s': settings rejected: %s", path, msg);
  }
  /* counts are checked against what the rest of the file can hold before allocating */
  if (nrow < 0 || nrow > 100000000L || (size_t)nrow * NCOL > osp_rec_room(r))
    return OSP_ERROR(OSP_EFORMAT, "'%s': impossible history length %ld", path, nrow);
  OSP_TRY(grow_rows(o, nrow));
  o->nrow = nrow;
  osp_rec_get_d(r, "rows", o->rows, nrow * NCOL);
  long npop = osp_rec_get_1l(r, "npop");
  if (r->bad || npop < 0 || npop > 100L * c->population)
    return OSP_ERROR(OSP_EFORMAT, "'%s': bad or missing record '%s'", path, r->bad ? r->key : "npop");
  if ((size_t)npop * (5 + (size_t)o->n) > osp_rec_room(r))
    return OSP_ERROR(OSP_EFORMAT, "'%s': impossible population size %ld", path, npop);
  OSP_TRY(grow_pop(o, (int)npop));
  o->npop = (int)npop;
  if (osp_rec_get(r, "pop", npop) >= 0)
    for (int j = 0; j < o->npop && !r->bad; j++) {
      opt_eval *e = &o->pop[j];
      e->round = (int)osp_rec_next_l(r);
      e->k = (int)osp_rec_next_l(r);
      e->ok = (int)osp_rec_next_l(r);
      e->seed = osp_rec_next_x64(r);
      e->phi = osp_rec_next_d(r);
    }
  osp_rec_get_d(r, "pop_p", o->pop_p, npop * o->n);
  if (r->bad) return OSP_ERROR(OSP_EFORMAT, "'%s': bad or missing record '%s'", path, r->key);
  if (!osp_rec_at_end(r))
    return OSP_ERROR(OSP_EFORMAT, "'%s': unexpected data after the last record", path);
  return OSP_OK;
}

/* Parse the whole checkpoint buf[0..len) (buf[len] == '\0') into o: both parts, both checksums. */
static int parse_checkpoint(osp_opt *o, const char *buf, size_t len, const char *path)
{
  /* the optimizer part ends with the line "optimizer-end <16 hex>" */
  const char *mark = NULL;
  for (const char *q = buf; (q = strstr(q, CK_END " ")) != NULL; q++)
    if (q == buf || q[-1] == '\n') {
      mark = q;
      break;
    }
  int st = OSP_OK;
  if (!mark || (size_t)(mark - buf) + strlen(CK_END) + 18 > len || mark[strlen(CK_END) + 17] != '\n') {
    st = OSP_ERROR(OSP_EFORMAT, "'%s' is truncated or not a checkpoint (no '%s' record)", path, CK_END);
  } else if (!osp_rec_sum_ok(mark + strlen(CK_END) + 1, buf, (size_t)(mark - buf))) {
    st = OSP_ERROR(OSP_EFORMAT, "'%s' is corrupt (checksum mismatch)", path);
  }
  if (!st) st = parse_state(o, buf, mark, path);
  if (!st) {
    const char *rest = mark + strlen(CK_END) + 18;
    size_t nrest = len - (size_t)(rest - buf);
    FILE *fp = nrest ? fmemopen((void *)rest, nrest, "r") : NULL;
    if (!fp) st = OSP_ERROR(OSP_EFORMAT, "'%s' is truncated (no CMA-ES state)", path);
    else {
      st = cmaes_load(fp, &o->es);
      fclose(fp);
      if (st) {
        char msg[1024];
        snprintf(msg, sizeof msg, "%s", osp_error_message());
        st = OSP_ERROR(OSP_EFORMAT, "'%s': %s", path, msg);
      }
    }
  }
  if (st) return st;
  if (cmaes_dim(o->es) != o->n || cmaes_lambda(o->es) != o->c.population ||
      cmaes_generation(o->es) != o->nrow)
    return OSP_ERROR(OSP_EFORMAT, "'%s': the CMA-ES state does not match the run (dimension %d, "
                                  "population %d, generation %ld vs %d, %d, %ld)",
                     path, cmaes_dim(o->es), cmaes_lambda(o->es), cmaes_generation(o->es), o->n,
                     o->c.population, o->nrow);
  return OSP_OK;
}

static int load_checkpoint(osp_opt *o)
{
  char path[4096];
  join_path(path, sizeof path, o->dir, "checkpoint");
  struct stat sb;
  if (stat(path, &sb) != 0)
    return OSP_ERROR(OSP_EIO, "cannot resume: '%s' not found (%s); is '%s' the --out directory of an "
                              "ospack optimize run?",
                     path, strerror(errno), o->dir);
  char *buf = NULL;
  size_t len = 0;
  OSP_TRY(osp_read_file(path, CK_MAX_BYTES, &buf, &len));
  int st = parse_checkpoint(o, buf, len, path);
  free(buf);
  return st;
}

/* ------------------------------------------------------------------------------------ */
/* creation and resumption                                                                */

static int dir_has_run(const char *dir)
{
  char path[4096];
  struct stat sb;
  join_path(path, sizeof path, dir, "checkpoint");
  if (stat(path, &sb) == 0) return 1;
  join_path(path, sizeof path, dir, "history.csv");
  return stat(path, &sb) == 0;
}

static int create_root(osp_opt *o)
{
  OSP_TRY(osp_opt_check(&o->c));
  struct stat sb;
  int made = 0;
  if (stat(o->dir, &sb) == 0) {
    if (!S_ISDIR(sb.st_mode)) return OSP_ERROR(OSP_EIO, "output '%s' exists and is not a directory", o->dir);
    if (dir_has_run(o->dir))
      return OSP_ERROR(OSP_EINVAL, "'%s' already holds an optimization run; continue it with --resume %s "
                                   "or choose another --out",
                       o->dir, o->dir);
  } else {
    if (mkdir(o->dir, 0777) != 0)
      return OSP_ERROR(OSP_EIO, "cannot create output directory '%s': %s", o->dir, strerror(errno));
    made = 1;
  }
  int st = cmaes_start(o);
  if (!st) st = write_checkpoint(o);
  if (!st) st = write_history(o);
  if (!st) st = open_log(o);
  if (st) { /* leave nothing behind: the files are new (dir_has_run), the directory maybe */
    char path[4096];
    join_path(path, sizeof path, o->dir, "checkpoint");
    unlink(path);
    join_path(path, sizeof path, o->dir, "history.csv");
    unlink(path);
    if (made) rmdir(o->dir);
    return st;
  }
  log_line(o, "new run in %s", o->dir);
  log_config(o);
  return OSP_OK;
}

static int resume_root(osp_opt *o)
{
  OSP_TRY(load_checkpoint(o));
  remove_stale_temporaries(o);
  OSP_TRY(write_views(o));
  OSP_TRY(open_log(o));
  log_line(o, "resumed at generation %ld of %ld", o->nrow, o->c.generations);
  log_config(o);
  return OSP_OK;
}

/* Rank 0's status and then the configuration to every rank. */
static int share_start(osp_opt *o, int st)
{
#ifdef OSP_USE_MPI
  if (o->env.mpi && o->size > 1) {
    MPI_Bcast(&st, 1, MPI_INT, 0, MPI_COMM_WORLD);
    if (st) {
      if (!o->root) return OSP_ERROR(st, "rank 0 could not start the run");
      return st;
    }
    MPI_Bcast(&o->c, (int)sizeof o->c, MPI_BYTE, 0, MPI_COMM_WORLD);
    o->c.pour.progress = NULL;
    o->c.pour.progress_ctx = NULL;
    o->n = osp_opt_nparams(o->c.spheres);
  }
#else
  (void)o;
#endif
  return st;
}

int osp_opt_create(osp_opt **out, const osp_opt_config *c, const char *dir, const osp_opt_env *env)
{
  if (!out || !c || !dir) return OSP_ERROR(OSP_EINVAL, "osp_opt_create: NULL argument");
  *out = NULL;
  osp_opt *o;
  OSP_TRY(opt_alloc(&o, c, dir, env));
  int st = o->root ? create_root(o) : OSP_OK;
  st = share_start(o, st);
  if (st) {
    osp_opt_free(&o);
    return st;
  }
  *out = o;
  return OSP_OK;
}

int osp_opt_resume(osp_opt **out, const char *dir, const osp_opt_env *env)
{
  if (!out || !dir) return OSP_ERROR(OSP_EINVAL, "osp_opt_resume: NULL argument");
  *out = NULL;
  osp_opt_config c;
  osp_opt_defaults(&c);
  osp_opt *o;
  OSP_TRY(opt_alloc(&o, &c, dir, env));
  int st = o->root ? resume_root(o) : OSP_OK;
  st = share_start(o, st);
  if (st) {
    osp_opt_free(&o);
    return st;
  }
  if (o->root && cmaes_stop(o->es)) o->stop = cmaes_stop(o->es);
  *out = o;
  return OSP_OK;
}

int osp_opt_load(osp_opt **out, const char *text, size_t len, const char *origin)
{
  if (!out || (!text && len)) return OSP_ERROR(OSP_EINVAL, "osp_opt_load: NULL argument");
  *out = NULL;
  if (!origin) origin = "<checkpoint>";
  if (len > CK_MAX_BYTES) return OSP_ERROR(OSP_EFORMAT, "'%s' is larger than %zu bytes", origin, CK_MAX_BYTES);
  char *buf = malloc(len + 1); /* the parser wants a terminated string */
  if (!buf) return OSP_ERROR(OSP_ENOMEM, "optimize: out of memory");
  if (len) memcpy(buf, text, len);
  buf[len] = '\0';
  osp_opt_config c;
  osp_opt_defaults(&c);
  osp_opt_env env = {.threads = 1, .progress = NULL, .mpi = 0};
  osp_opt *o;
  int st = opt_alloc(&o, &c, NULL, &env);
  if (!st) {
    st = parse_checkpoint(o, buf, len, origin);
    if (st) osp_opt_free(&o);
  }
  free(buf);
  if (st) return st;
  if (cmaes_stop(o->es)) o->stop = cmaes_stop(o->es);
  *out = o;
  return OSP_OK;
}

/* ------------------------------------------------------------------------------------ */
/* evaluation: threads within a rank, tasks dealt over ranks                              */

/* Evaluate tasks first, first + stride, ... of P (ntask x n) into out[0, 1, ...]. */
static void eval_local(const osp_opt *o, int ntask, int ncand, const double *P, const uint64_t *seeds,
                       int first, int stride, opt_result *out)
{
  int nloc = ntask > first ? (ntask - first + stride - 1) / stride : 0;
  if (nloc == 0) return;
  osp_opt_objective f = o->env.objective ? o->env.objective : osp_opt_pour_objective;
  void *ctx = o->env.objective_ctx;
  int nthr = 1;
#ifdef _OPENMP
  nthr = o->env.threads > 0 ? o->env.threads : omp_get_max_threads();
#endif
  if (nthr > nloc) nthr = nloc;
  /* the pours run with this process's execution settings and the study's use_ref; tasks
   * [0, ncand) are candidates (the screening pour), the rest re-pours of the mean */
  osp_opt_config full = o->c;
  full.pour.exec = o->exec;
  full.pour.exec.use_ref = o->c.pour.exec.use_ref;
  osp_opt_config cand = full;
  cand.pour = osp_opt_screen_pour(&full);
  int n = o->n;
#pragma omp parallel for num_threads(nthr) schedule(dynamic, 1)
  for (int j = 0; j < nloc; j++) {
#ifdef _OPENMP
    omp_set_num_threads(1); /* parallel regions inside a pour run on this one thread */
#endif
    int t = first + j * stride;
    opt_result *r = &out[j];
    osp_error_clear();
    double phi = NAN, t0 = osp_wtime();
    int st = f(ctx, t < ncand ? &cand : &full, P + (size_t)t * n, seeds[t], &phi);
    if (!st && !isfinite(phi)) st = OSP_ERROR(OSP_EFAILED, "the objective returned phi = %g", phi);
    r->seconds = osp_wtime() - t0;
    r->status = st;
    r->phi = st ? NAN : phi;
    snprintf(r->reason, sizeof r->reason, "%s", st ? osp_error_message() : "");
    if (st && !r->reason[0]) snprintf(r->reason, sizeof r->reason, "%s", osp_strerror(st));
  }
}

/* Root: evaluate all tasks (every rank takes its share). */
static int evaluate(osp_opt *o, int ntask, int ncand, const double *P, const uint64_t *seeds,
                    opt_result *res)
{
#ifdef OSP_USE_MPI
  if (o->env.mpi && o->size > 1) {
    long hdr[3] = {1, ntask, ncand};
    MPI_Bcast(hdr, 3, MPI_LONG, 0, MPI_COMM_WORLD);
    MPI_Bcast((void *)P, ntask * o->n, MPI_DOUBLE, 0, MPI_COMM_WORLD);
    MPI_Bcast((void *)seeds, ntask, MPI_UINT64_T, 0, MPI_COMM_WORLD);
    int size = o->size;
    int *cnt = malloc((size_t)size * sizeof *cnt), *dsp = malloc((size_t)size * sizeof *dsp);
    opt_result *all = malloc((size_t)ntask * sizeof *all + 1);
    opt_result *mine = malloc((size_t)(ntask / size + 1) * sizeof *mine);
    if (!cnt || !dsp || !all || !mine) {
      free(cnt), free(dsp), free(all), free(mine);
      return OSP_ERROR(OSP_ENOMEM, "optimize: out of memory");
    }
    int off = 0;
    for (int q = 0; q < size; q++) {
      int nq = ntask > q ? (ntask - q + size - 1) / size : 0;
      cnt[q] = nq * (int)sizeof(opt_result);
      dsp[q] = off;
      off += cnt[q];
    }
    eval_local(o, ntask, ncand, P, seeds, 0, size, mine);
    MPI_Gatherv(mine, cnt[0], MPI_BYTE, all, cnt, dsp, MPI_BYTE, 0, MPI_COMM_WORLD);
    for (int q = 0; q < size; q++) {
      const opt_result *src = (const opt_result *)((const char *)all + dsp[q]);
      int nq = cnt[q] / (int)sizeof(opt_result);
      for (int j = 0; j < nq; j++) res[q + j * size] = src[j];
    }
    free(cnt), free(dsp), free(all), free(mine);
    return OSP_OK;
  }
#endif
  eval_local(o, ntask, ncand, P, seeds, 0, 1, res);
  return OSP_OK;
}

#ifdef OSP_USE_MPI
/* Worker ranks: evaluate shares until rank 0 says stop. */
static int serve(osp_opt *o)
{
  int rank = o->rank, size = o->size, n = o->n, st = OSP_OK;
  for (;;) {
    long hdr[3];
    MPI_Bcast(hdr, 3, MPI_LONG, 0, MPI_COMM_WORLD);
    if (hdr[0] == 0) break;
    int ntask = (int)hdr[1], ncand = (int)hdr[2];
    double *P = malloc((size_t)ntask * n * sizeof *P + 1);
    uint64_t *seeds = malloc((size_t)ntask * sizeof *seeds + 1);
    int nloc = ntask > rank ? (ntask - rank + size - 1) / size : 0;
    opt_result *mine = malloc((size_t)nloc * sizeof *mine + 1);
    if (!P || !seeds || !mine) {
      /* cannot take part any more: the collectives below would hang; abort the job */
      fprintf(stderr, "ospack optimize: rank %d: out of memory\n", rank);
      MPI_Abort(MPI_COMM_WORLD, 1);
    }
    MPI_Bcast(P, ntask * n, MPI_DOUBLE, 0, MPI_COMM_WORLD);
    MPI_Bcast(seeds, ntask, MPI_UINT64_T, 0, MPI_COMM_WORLD);
    eval_local(o, ntask, ncand, P, seeds, rank, size, mine);
    MPI_Gatherv(mine, nloc * (int)sizeof(opt_result), MPI_BYTE, NULL, NULL, NULL, MPI_BYTE, 0,
                MPI_COMM_WORLD);
    free(P);
    free(seeds);
    free(mine);
  }
  return st;
}
#endif

static void end_workers(osp_opt *o)
{
#ifdef OSP_USE_MPI
  if (o->env.mpi && o->size > 1) {
    long hdr[3] = {0, 0, 0};
    MPI_Bcast(hdr, 3, MPI_LONG, 0, MPI_COMM_WORLD);
  }
#else
  (void)o;
#endif
}

/* ------------------------------------------------------------------------------------ */
/* the loop                                                                               */

static int cmp_double(const void *a, const void *b)
{
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

static double neg(double x) { return isnan(x) ? NAN : -x; }

/* One generation: every round until CMA-ES completes it.  row[NCOL] is filled. */
static int one_generation(osp_opt *o, double *row)
{
  const osp_opt_config *c = &o->c;
  int n = o->n, K = c->replicas_incumbent;
  long gen0 = cmaes_generation(o->es), g = gen0 + 1;
  long fail0 = cmaes_failures(o->es);
  int due = K > 0 && (g - 1) % c->incumbent_every == 0;
  double umean[OSP_OPT_MAX_PARAMS], pmean[OSP_OPT_MAX_PARAMS];
  cmaes_mean(o->es, umean);
  osp_opt_decode(c, umean, pmean);
  double *inc = malloc((size_t)(K + 1) * sizeof *inc);
  int ninc = 0, st = OSP_OK, npour = 0;
  double pour_sum = 0, pour_max = 0;
  if (!inc) return OSP_ERROR(OSP_ENOMEM, "optimize: out of memory");
  o->npop = 0;
  double *P = NULL, *f = NULL;
  uint64_t *seeds = NULL;
  opt_result *res = NULL;
  for (int round = 0; !st; round++) {
    const double *x;
    int count;
    st = cmaes_ask(o->es, &x, &count);
    if (st) break;
    int ninct = round == 0 && due ? K : 0, ntask = count + ninct;
    double *nP = realloc(P, (size_t)ntask * n * sizeof *P + 1);
    if (nP) P = nP;
    uint64_t *ns = realloc(seeds, (size_t)ntask * sizeof *seeds + 1);
    if (ns) seeds = ns;
    opt_result *nr = realloc(res, (size_t)ntask * sizeof *res + 1);
    if (nr) res = nr;
    double *nf = realloc(f, (size_t)count * sizeof *f + 1);
    if (nf) f = nf;
    if (!nP || !ns || !nr || !nf || grow_pop(o, o->npop + count)) {
      st = OSP_ERROR(OSP_ENOMEM, "optimize: out of memory");
      break;
    }
    for (int k = 0; k < count; k++) {
      osp_opt_decode(c, x + (size_t)k * n, P + (size_t)k * n);
      seeds[k] = osp_opt_seed(c->seed, g, round, k);
    }
    for (int j = 0; j < ninct; j++) {
      memcpy(P + (size_t)(count + j) * n, pmean, (size_t)n * sizeof *pmean);
      seeds[count + j] = osp_opt_seed(c->seed, g, OSP_OPT_ROUND_INCUMBENT, j);
    }
    st = evaluate(o, ntask, count, P, seeds, res);
    if (st) break;
    for (int t = 0; t < ntask; t++) {
      pour_sum += res[t].seconds;
      pour_max = fmax(pour_max, res[t].seconds);
    }
    npour += ntask;
    for (int k = 0; k < count; k++) {
      const opt_result *r = &res[k];
      f[k] = r->status ? NAN : -r->phi;
      opt_eval *e = &o->pop[o->npop];
      e->round = round;
      e->k = k;
      e->ok = r->status == 0;
      e->seed = seeds[k];
      e->phi = r->status ? NAN : r->phi;
      memcpy(o->pop_p + (size_t)o->npop * n, P + (size_t)k * n, (size_t)n * sizeof *P);
      o->npop++;
      if (r->status)
        log_line(o, "generation %ld round %d candidate %d (seed %" PRIu64 ") failed after %.1f s: %s", g,
                 round, k, seeds[k], r->seconds, r->reason);
    }
    for (int j = 0; j < ninct; j++) {
      const opt_result *r = &res[count + j];
      if (r->status)
        log_line(o, "generation %ld incumbent pour %d (seed %" PRIu64 ") failed: %s", g, j,
                 seeds[count + j], r->reason);
      else inc[ninc++] = r->phi;
    }
    st = cmaes_tell(o->es, f, count);
    if (st || cmaes_generation(o->es) > gen0 || cmaes_stop(o->es)) break;
  }
  free(P);
  free(seeds);
  free(res);
  free(f);
  if (npour > 0)
    log_line(o, "generation %ld: %d evaluations (incumbent included), %.1f s each on average, %.1f s the "
                "longest, %.1f s in all",
             g, npour, pour_sum / npour, pour_max, pour_sum);
  if (c->uh_maxevals > 0)
    log_line(o, "generation %ld: noise measure s = %.4g (> 0: noise dominates the ranking), %d pour(s) "
                "per candidate next",
             g, cmaes_noise_measure(o->es), cmaes_evals_per_candidate(o->es));
  if (!st && cmaes_generation(o->es) == gen0)
    st = OSP_ERROR(OSP_EFAILED, "CMA-ES stopped inside generation %ld (%s)", g,
                   cmaes_stop(o->es) ? cmaes_stop(o->es) : "?");
  if (st) {
    free(inc);
    return st;
  }
  double gb, gm, gw;
  cmaes_generation_f(o->es, &gb, &gm, &gw);
  double im = NAN, ie = NAN;
  if (ninc > 0) {
    qsort(inc, (size_t)ninc, sizeof *inc, cmp_double); /* a fixed summation order */
    double s = 0, s2 = 0;
    for (int j = 0; j < ninc; j++) s += inc[j];
    im = s / ninc;
    for (int j = 0; j < ninc; j++) s2 += (inc[j] - im) * (inc[j] - im);
    if (ninc > 1) ie = sqrt(s2 / (ninc - 1) / ninc);
  }
  free(inc);
  row[0] = (double)g;
  row[1] = (double)cmaes_fevals(o->es);
  row[2] = neg(gb);
  row[3] = neg(gm);
  row[4] = neg(gw);
  row[5] = im;
  row[6] = ie;
  row[7] = cmaes_sigma(o->es);
  row[8] = (double)(cmaes_failures(o->es) - fail0);
  row[9] = o->wall_before + (osp_wtime() - o->t_open);
  return OSP_OK;
}

static void progress_line(osp_opt *o, const double *r, double gen_seconds)
{
  char inc[96] = "";
  if (!isnan(r[5])) snprintf(inc, sizeof inc, "  mean-shape %.4f +- %.4f", r[5], isnan(r[6]) ? 0.0 : r[6]);
  char line[512];
  snprintf(line, sizeof line, "gen %ld/%ld  evals %ld  phi best %.4f median %.4f worst %.4f%s  sigma %.3g  "
                              "failed %ld  %.1f s",
           (long)r[0], o->c.generations, (long)r[1], r[2], r[3], r[4], inc, r[7], (long)r[8], gen_seconds);
  log_line(o, "%s", line);
  if (o->env.progress) {
    fprintf(o->env.progress, "ospack optimize: %s\n", line);
    fflush(o->env.progress);
  }
}

int osp_opt_run(osp_opt *o)
{
  if (!o) return OSP_ERROR(OSP_EINVAL, "osp_opt_run: NULL argument");
#ifdef OSP_USE_MPI
  if (!o->root) return serve(o);
#endif
  int st = OSP_OK;
  o->stop = NULL;
  if (o->dirty) {
    st = write_checkpoint(o);
    if (!st) log_line(o, "generations set to %ld", o->c.generations);
    o->dirty = 0;
  }
  while (!st) {
    if (cmaes_stop(o->es)) {
      o->stop = cmaes_stop(o->es);
      break;
    }
    if (o->nrow >= o->c.generations) {
      o->stop = "generations";
      break;
    }
    double t0 = osp_wtime(), row[NCOL];
    st = one_generation(o, row);
    if (st) break;
    st = grow_rows(o, o->nrow + 1);
    if (st) break;
    memcpy(o->rows + o->nrow * NCOL, row, sizeof row);
    o->nrow++;
    st = write_checkpoint(o);
    if (!st) st = write_views(o);
    if (st) break;
    progress_line(o, row, osp_wtime() - t0);
  }
  end_workers(o);
  if (st) {
    log_line(o, "stopped by an error: %s", osp_error_message());
    return st;
  }
  double pb[OSP_OPT_MAX_PARAMS];
  double best = osp_opt_best(o, pb);
  log_line(o, "finished after %ld generations (%s); best phi evaluated %.6f", o->nrow, o->stop, best);
  return OSP_OK;
}
