/** \file optimize.h  The shape optimization loop: CMA-ES over the shape parameter vector, one
 *  pour per candidate, every generation checkpointed.  `ospack optimize` and the tests call it.
 *
 * Search space.  CMA-ES works in normalised coordinates u, one per entry of the shape
 * parameter vector p = [r0, r1, theta1, phi1, o1, r2, ...] of include/ospack/shape.h
 * (1 + 4 (N - 1) numbers for at most N spheres).  osp_opt_decode maps u to p:
 *
 *   radius   r = u r_max,  u in [0, 1]  (radii are relative: every candidate is rescaled to
 *            the fixed volume, so r_max = 1 only sets the unit; internally 1 mm).  A radius
 *            below r_min r_max (r_min = 0.05 by default) is set to 0: the sphere is removed
 *            and the chain goes on from where its centre would have been.  When every radius
 *            is removed the candidate fails.
 *   theta    theta = pi u,  u in [0, 1]  (polar angle of the bearing)
 *   phi      phi = 2 pi (u - floor(u + 1/2)) in [-pi, pi): periodic, u unbounded, so the
 *            azimuth has no boundary at all
 *   overlap  o = o_max u,  u in [0, 1]  (o_max = 0.95 by default)
 *
 * Box bounds are handled by the CMA-ES library (Hansen's linear-quadratic transformation), so
 * every candidate is feasible.  The start point is uniformly random in the box (drawn from the
 * run seed) or a given parameter vector; sigma0 is in units of u, i.e. a fraction of every
 * parameter's range (0.25: a quarter of r_max, pi/4 in theta, pi/2 in phi, 0.24 in overlap).
 *
 * Objective.  Build the shape (osp_shape_from_params), rescale it to the fixed volume
 * (osp_shape_scale_to_volume), pour it (osp_pour_run) with the seed
 * osp_opt_seed(run seed, generation, round, candidate) and minimise f = -phi.  A shape that
 * cannot be built or a pour that fails (any osp error) is a failed candidate: NaN for CMA-ES
 * (which resamples it), its reason in log.txt, and the run goes on.
 *
 * Incumbent.  Every `incumbent_every` generations the mean of the search distribution from
 * which the generation is sampled (CMA-ES's estimate of the optimum, unbiased by the lucky
 * noise that makes the best candidate look good) is poured `replicas_incumbent` more times
 * with seeds of its own, together with the candidates; the history records the mean and the
 * standard error of those pours.
 *
 * Parallelism.  The pours of one round run concurrently, one pour per OpenMP thread (each pour
 * itself single-threaded), and with MPI the tasks are dealt round-robin over the ranks; rank 0
 * holds the CMA-ES state and writes every file.  A pour's result depends only on its shape and
 * seed, so the history is the same bit for bit for any number of threads and ranks.
 *
 * Output directory (see osp_opt_create): checkpoint, history.csv, population.csv, best.json,
 * mean.json, log.txt.  The checkpoint is written first (atomically: temporary, fsync, rename),
 * then the other files (each atomically), so after a crash every row of history.csv is backed
 * by the checkpoint and the views trail it by at most one generation; --resume rewrites them
 * from the checkpoint and continues exactly where the run stopped. */
#ifndef OSPACK_OPTIMIZE_H
#define OSPACK_OPTIMIZE_H

#include "ospack/pour.h"
#include "ospack/shape.h"
#include "ospack/system.h"

#include <stdint.h>
#include <stdio.h>

#define OSP_OPT_MAX_SPHERES 64                              //!< largest N of the optimizer
#define OSP_OPT_MAX_PARAMS (1 + 4 * (OSP_OPT_MAX_SPHERES - 1)) //!< its parameter count
#define OSP_OPT_RADIUS_UNIT 1e-3 //!< r_max in metres while a shape is built (before rescaling)

/** Everything that determines a run (saved in the checkpoint; a resumed run uses these). */
typedef struct osp_opt_config {
  int spheres;            //!< N, the most spheres per particle (5)
  int population;         //!< lambda, candidates per generation (40)
  long generations;       //!< generations to run (300)
  uint64_t seed;          //!< run seed: start point, CMA-ES sampling, every pour seed (1)
  double sigma0;          //!< initial step size, fraction of each parameter range (0.25)
  double volume;          //!< particle volume after rescaling [m^3] (4/3 pi (2 mm)^3)
  double r_min;           //!< a radius below r_min r_max removes its sphere (0.05)
  double overlap_max;     //!< upper bound of the overlaps o_i (0.95)
  int replicas_incumbent; //!< K re-pours of the distribution mean (4; 0 = none)
  int incumbent_every;    //!< ... every this many generations (1)
  int uh_maxevals;        //!< uncertainty handling (UH-CMA-ES evaluation treatment): pours of a
                          //!< candidate grow up to this many while noise dominates the ranking
                          //!< (0 = off, plain CMA-ES; 1 = measure the noise only)
  int has_x0;             //!< 1: start at x0; 0: uniformly random point in the box
  double x0[OSP_OPT_MAX_PARAMS]; //!< start parameter vector (shape.h convention, r in r_max)
  osp_params par;         //!< material and integration parameters of every pour
  osp_pour_config pour;   //!< pour protocol (seed and progress are ignored): the full pour, of the
                          //!< distribution mean's re-pours (and of every candidate without screening)
  int screen;             //!< 1: the candidates get the screening pour: `pour` with a bed of
                          //!< screen_bed_d bounding diameters in a box of screen_box_d, phi from
                          //!< screen_phi_points (1)
  double screen_bed_d;    //!< (8)
  double screen_box_d;    //!< (4.5)
  long screen_phi_points; //!< (1000000)
} osp_opt_config;

/** The pour a candidate gets: c->pour, or with c->screen its screening variant. */
osp_pour_config osp_opt_screen_pour(const osp_opt_config *c);

/** Fill the defaults listed above (pour and material: osp_pour_defaults, osp_params_defaults). */
void osp_opt_defaults(osp_opt_config *c);

/** Every problem with c, each as one line appended to msg ("; "-separated), first as status. */
int osp_opt_check(const osp_opt_config *c);

/** The objective a test may inject: phi of parameter vector p (shape.h convention, radii in
 *  units of r_max, removed spheres already zero) poured with `seed`.  Returns an osp status;
 *  on failure the reason is in osp_error_message() of the calling thread.  Called
 *  concurrently from several threads. */
typedef int (*osp_opt_objective)(void *ctx, const osp_opt_config *c, const double *p, uint64_t seed,
                                 double *phi);

/** How a run is executed (never changes its results; not saved in the checkpoint). */
typedef struct osp_opt_env {
  int threads;                 //!< OpenMP threads over pours (0: the OpenMP default)
  const osp_exec *exec;        //!< execution settings of every pour (copied at creation or resume;
                               //!< NULL: osp_exec_defaults), but for use_ref, a setting of the
                               //!< study (c->pour.exec.use_ref, in the checkpoint)
  FILE *progress;              //!< one line per generation (NULL: silent)
  osp_opt_objective objective; //!< NULL: the pour objective (osp_opt_pour_objective)
  void *objective_ctx;         //!< passed to objective
  int mpi;                     //!< 1: spread pours over MPI_COMM_WORLD (MPI initialised by the caller)
} osp_opt_env;

/* ---- the mapping and the objective (stateless) ---- */

/** Number of parameters for at most `spheres` spheres (1 + 4 (N - 1)). */
int osp_opt_nparams(int spheres);
/** Bounds of the normalised coordinates: [0, 1], the azimuths +-infinity (periodic). */
void osp_opt_bounds(const osp_opt_config *c, double *lo, double *hi);
/** Normalised u -> parameter vector p (radii in units of r_max, small radii zeroed). */
void osp_opt_decode(const osp_opt_config *c, const double *u, double *p);
/** Parameter vector p -> normalised u; OSP_ERANGE (naming the entry) if p is outside the box. */
int osp_opt_encode(const osp_opt_config *c, const double *p, double *u);
/** The pour seed of candidate k of resampling round `round` of generation `gen` (1-based);
 *  the incumbent's j-th pour uses round OSP_OPT_ROUND_INCUMBENT. */
uint64_t osp_opt_seed(uint64_t run_seed, long gen, int round, int k);
#define OSP_OPT_ROUND_INCUMBENT 65535
/** Build the particle of parameter vector p, rescaled to c->volume. */
int osp_opt_shape(const osp_opt_config *c, const double *p, osp_shape *s);
/** The real objective: osp_opt_shape, then osp_pour_run with c->par, c->pour and `seed`. */
int osp_opt_pour_objective(void *ctx, const osp_opt_config *c, const double *p, uint64_t seed,
                           double *phi);

/* ---- a run ---- */

typedef struct osp_opt osp_opt; //!< opaque run state (optimize.c)

/** Start a new run in `dir` (created if missing; its parent must exist).  A directory that
 *  already holds a run (checkpoint or history.csv) is refused.  Writes the generation-0
 *  checkpoint and the history header before any pour; if that fails nothing is left behind.
 *  With env->mpi this is collective: rank 0 does the I/O, every rank gets the configuration. */
int osp_opt_create(osp_opt **o, const osp_opt_config *c, const char *dir, const osp_opt_env *env);

/** Continue the run in `dir` from its checkpoint (collective with MPI).  A missing or corrupt
 *  checkpoint is an error saying so.  Rewrites history.csv, population.csv, best.json and
 *  mean.json from the checkpoint. */
int osp_opt_resume(osp_opt **o, const char *dir, const osp_opt_env *env);

/** Read a checkpoint held in memory (text[0..len), the bytes of a checkpoint file; `origin`
 *  names it in messages) exactly as osp_opt_resume reads the file, touching no file: for
 *  inspecting a checkpoint (tests, the checkpoint fuzz target).  The state answers the
 *  queries below; it has no directory, so do not pass it to osp_opt_run. */
int osp_opt_load(osp_opt **o, const char *text, size_t len, const char *origin);

/** Change the number of generations to run (e.g. extend a finished run); >= 1. */
int osp_opt_set_generations(osp_opt *o, long generations);

/** Run generations until c->generations or a CMA-ES stop (collective with MPI).  Returns an
 *  error only when the run itself cannot go on (a file cannot be written). */
int osp_opt_run(osp_opt *o);

/** Completed generations. */
long osp_opt_generation(const osp_opt *o);
/** NULL while the run may go on, "generations" when the budget is used up, else the CMA-ES
 *  stop reason ("nofeasible", "tolx", ...). */
const char *osp_opt_stop_reason(const osp_opt *o);
/** The configuration of the run (from the checkpoint after a resume). */
const osp_opt_config *osp_opt_get_config(const osp_opt *o);
/** Best phi evaluated so far and its parameter vector p (may be NULL); NaN before any. */
double osp_opt_best(const osp_opt *o, double *p);
/** 1 on the rank that holds the CMA-ES state and writes the files (always without MPI). */
int osp_opt_is_root(const osp_opt *o);

/** Free the state and set *o = NULL. */
void osp_opt_free(osp_opt **o);

#endif
