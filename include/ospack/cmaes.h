/** \file cmaes.h  CMA-ES with an ask-and-tell interface (Hansen's tutorial; c-cmaes naming).
 *
 * The library samples candidates and updates its search distribution; it never calls the
 * objective.  One generation, minimising f:
 *
 *     cmaes_params p;
 *     cmaes_params_default(&p, n);
 *     p.xstart = x0; p.sigma0 = 0.3; p.lower = lo; p.upper = hi; p.seed = 42;
 *     cmaes_t *es = NULL;
 *     if (cmaes_init(&es, &p) != OSP_OK) ...osp_error_message()...
 *     while (!cmaes_stop(es)) {
 *       const double *x; int count;
 *       cmaes_ask(es, &x, &count);                 // count points, point k at x + k*n
 *       for (int k = 0; k < count; k++) f[k] = objective(x + k * n);   // in parallel
 *       cmaes_tell(es, f, count);                  // NaN marks a failed evaluation
 *     }
 *     cmaes_mean(es, xfinal);  printf("%s\n", cmaes_stop(es));
 *     cmaes_free(&es);
 *
 * Usually count == lambda.  It differs when (a) uncertainty handling re-evaluates a few
 * candidates or evaluates each candidate several times, or (b) the previous tell reported
 * failures: the next ask then hands out only replacement samples for the failed candidates
 * (see "Failed evaluations").  The loop above handles every case unchanged; a generation is
 * complete when cmaes_generation() increases.
 *
 * Failed evaluations.  A value that is not finite (NaN, +-inf) marks a failed evaluation
 * (e.g. a pour that blew up).  The candidate is resampled from the same distribution and
 * handed out again by the next ask, at most `maxresample` times per generation; after that it
 * takes the worst rank (ties among failed candidates broken by index).  A generation in which
 * every candidate failed makes no update; `maxfailgens` such generations in a row stop the run
 * ("nofeasible").  Rejection by resampling keeps the update unbiased when failures are rare
 * and scattered; an objective that fails on a whole region should return a finite penalty.
 *
 * Bounds.  Box bounds lower[i] <= x_i <= upper[i] (either may be +-INFINITY) are handled by
 * Hansen's piecewise linear-quadratic transformation (c-cmaes boundary_transformation.c,
 * pycma BoxConstraintsLinQuadTransformation): CMA-ES runs unconstrained in an internal space
 * and every candidate handed out is T(x_internal), which lies inside the box.  T is the
 * identity at more than a margin a = min((ub - lb)/2, (1 + |bound|)/20) from the bounds,
 * quadratic within it and periodically mirrored beyond, so the objective never sees an
 * infeasible point and a minimum on a bound is approached smoothly.
 *
 * Noisy objectives (uh = 1, see cmaes_uh.c).  A few candidates per generation are evaluated
 * twice; when the noise changes their ranks more than chance allows, sigma and/or the number
 * of evaluations per candidate grow.  The defaults are pycma's: sigma treatment only
 * (alpha_sigma = 1 + 2/(n+10), one evaluation, median).  For additive noise, whose size does
 * not shrink near the optimum (a packing fraction), the evaluation treatment is the one that
 * helps: `ospack bench cmaes` (n = 10 sphere, noise 1e-3, 20000 evaluations, 11 seeds) finds
 * the final mean at f = 4.5e-4 with plain CMA-ES, 6.2e-5 with uh_alpha_sigma = 1,
 * uh_maxevals = 100, uh_mean = 1, and 8.9e-4 with the sigma treatment alone.
 *
 * Reproducibility.  The state holds its own generator (xoshiro256** with Box-Muller normals);
 * the same seed and the same f values give the same history bit for bit.  cmaes_save writes
 * every double as a C99 hex float, so save, load and continue reproduces the uninterrupted run
 * exactly, whether the save happened after a tell or between ask and tell.
 *
 * Errors follow ospack's library rules: int status from ospack/error.h, message via
 * osp_error_message(); nothing is printed, nothing exits, no file is written unless asked. */
#ifndef OSPACK_CMAES_H
#define OSPACK_CMAES_H

#include <stdint.h>
#include <stdio.h>

/* ---- random numbers: small, seedable, part of the saved state ---- */

/** xoshiro256** (Blackman & Vigna 2018) plus a cached Box-Muller deviate. */
typedef struct cmaes_rng {
  uint64_t s[4]; //!< generator state (never all zero)
  double spare;  //!< second normal deviate of the last Box-Muller pair
  int has_spare; //!< 1 when `spare` is unused
} cmaes_rng;

/** Seed from any 64-bit value (splitmix64 expands it to the state). */
void cmaes_rng_seed(cmaes_rng *r, uint64_t seed);
/** Next 64 random bits. */
uint64_t cmaes_rng_next(cmaes_rng *r);
/** Uniform deviate in [0, 1) with 53 random bits. */
double cmaes_rng_uniform(cmaes_rng *r);
/** Standard normal deviate (Box-Muller, pairs cached). */
double cmaes_rng_normal(cmaes_rng *r);

/* ---- parameters ---- */

/** Everything the caller may choose.  cmaes_params_default() fills in the tutorial's
 *  defaults; a value of 0 for lambda/mu/... means "the default".  Arrays are copied by
 *  cmaes_init and may be freed afterwards. */
typedef struct cmaes_params {
  int n;                 //!< dimension of the search space (>= 1)
  int lambda;            //!< population size; 0: 4 + floor(3 ln n)
  int mu;                //!< parents; 0: floor(lambda/2)
  double sigma0;         //!< initial step size, in units of x (> 0)
  const double *xstart;  //!< initial mean [n], inside the bounds; NULL: box centre, else 0
  const double *lower;   //!< lower bounds [n] (-INFINITY allowed) or NULL for none
  const double *upper;   //!< upper bounds [n] (+INFINITY allowed) or NULL for none
  uint64_t seed;         //!< generator seed; equal seeds give equal runs

  /* termination (Hansen's tutorial, appendix B.3) */
  long maxfevals;        //!< stop after this many evaluations; 0: no limit
  long maxiter;          //!< stop after this many generations; 0: 100 + 150 (n+3)^2 / sqrt(lambda)
  double ftarget;        //!< stop when a candidate has f <= ftarget; -INFINITY: off
  double tolfun;         //!< stop when the f range of the last 10 + ceil(30 n/lambda)
                         //!< generations' best values and of this generation is < tolfun (1e-12)
  double tolx;           //!< stop when sigma*|p_c,i| and sigma*sqrt(C_ii) are all < tolx
                         //!< (0: 1e-11 sigma0)
  double tolupsigma;     //!< stop when sigma/sigma0 > tolupsigma * sqrt(max eig C) (1e20)
  double tolconditioncov;//!< stop when cond(C) > tolconditioncov (1e14)
  int noeffect;          //!< 1: stop on "noeffectaxis" / "noeffectcoord" (default 1)
  int stagnation;        //!< 1: stop on the tutorial's stagnation test (default 1)
  int tolflatfitness;    //!< stop after more than this many flat-fitness generations in a row (1)
  int maxresample;       //!< resampling rounds per generation for failed candidates (5)
  int maxfailgens;       //!< stop after this many all-failed generations in a row (3)

  /* uncertainty handling (UH-CMA-ES, Hansen et al. 2009; see cmaes_uh.c) */
  int uh;                //!< 1: measure the noise by re-evaluations and treat it; 0: off
  double uh_reevals;     //!< candidates re-evaluated per generation; 0: 2 + lambda/20
  double uh_epsilon;     //!< re-evaluate at x + epsilon sigma y', y' ~ N(0, C) (1e-7)
  double uh_theta;       //!< rank-change limit percentile / 50 (0.5)
  double uh_cs;          //!< smoothing of the measure s (0.3)
  double uh_alpha_sigma; //!< sigma factor when s > 0; 0: 1 + 2/(n + 10)
  double uh_alpha_evals; //!< evaluations-per-candidate factor when s > 0; 0: 1 + 2/(n + 10)
  int uh_maxevals;       //!< cap on evaluations per candidate (1: sigma treatment only)
  int uh_mean;           //!< 1: aggregate repeated evaluations by their mean; 0: median (robust)
} cmaes_params;

/** Fill p with the defaults for dimension n (no bounds, xstart NULL, sigma0 = 0.3, seed 1). */
void cmaes_params_default(cmaes_params *p, int n);

/* ---- life cycle ---- */

typedef struct cmaes_t cmaes_t; //!< opaque optimizer state (cmaes.c)

/** Check p, allocate and initialise *es.  Every problem with p is an OSP_EINVAL. */
int cmaes_init(cmaes_t **es, const cmaes_params *p);

/** Free the state and set *es = NULL (NULL and *es == NULL are allowed). */
void cmaes_free(cmaes_t **es);

/* ---- ask and tell ---- */

/** Points to evaluate: *x gets count*n doubles (point k at *x + k*n), valid until the next
 *  tell.  Asking twice without a tell hands out the same points.  Error if stopped. */
int cmaes_ask(cmaes_t *es, const double **x, int *count);

/** Objective values of the points of the last ask (minimisation).  A value that is not finite
 *  marks a failure.  count must equal the count of that ask.  Updates the distribution when
 *  the generation is complete and evaluates the termination criteria. */
int cmaes_tell(cmaes_t *es, const double *f, int count);

/** NULL while running, else the stop reason: "ftarget", "maxfevals", "maxiter", "tolfun",
 *  "tolx", "tolupsigma", "conditioncov", "noeffectaxis", "noeffectcoord", "stagnation",
 *  "flatfitness", "nofeasible" or "numerical" (covariance no longer finite). */
const char *cmaes_stop(const cmaes_t *es);

/* ---- read-only views ---- */

int cmaes_dim(const cmaes_t *es);
int cmaes_lambda(const cmaes_t *es);
int cmaes_mu(const cmaes_t *es);
double cmaes_mueff(const cmaes_t *es);            //!< 1 / sum w_i^2
const double *cmaes_weights(const cmaes_t *es);   //!< recombination weights [mu], sum 1
double cmaes_sigma(const cmaes_t *es);            //!< current step size sigma
long cmaes_generation(const cmaes_t *es);         //!< completed generations
long cmaes_fevals(const cmaes_t *es);             //!< objective values received so far
/** Distribution mean in user coordinates, T(m) (inside the bounds). */
void cmaes_mean(const cmaes_t *es, double *x);
/** Best point evaluated so far (user coordinates) and its f; +inf before the first value. */
double cmaes_best(const cmaes_t *es, double *x);
/** f of the last completed generation: best, median and worst of its successful candidates
 *  (NaN before the first generation or when all failed).  Any pointer may be NULL. */
void cmaes_generation_f(const cmaes_t *es, double *best, double *median, double *worst);
/** sqrt(max eig C / min eig C): ratio of the longest to the shortest principal axis. */
double cmaes_axis_ratio(const cmaes_t *es);
/** Smoothed rank-change noise measure s of UH-CMA-ES (0 when uh is off; > 0: noise dominates). */
double cmaes_noise_measure(const cmaes_t *es);
/** Evaluations per candidate the uncertainty handling currently asks for (1 when off). */
int cmaes_evals_per_candidate(const cmaes_t *es);
/** Failed evaluations received so far (non-finite f). */
long cmaes_failures(const cmaes_t *es);

/* ---- checkpoint ---- */

/** Write the complete state (parameters, distribution, generator, histories, the pending
 *  population) as text, every double in "%a".  Does not close fp. */
int cmaes_save(const cmaes_t *es, FILE *fp);

/** Read a state written by cmaes_save into a new *es.  A truncated, corrupt (checksum) or
 *  inconsistent file gives OSP_EFORMAT and *es == NULL. */
int cmaes_load(FILE *fp, cmaes_t **es);

/* ---- uncertainty handling maths (stateless, cmaes_uh.c) ---- */

/** Rank-change measure of UH-CMA-ES for one generation.  f[lambda]: first values of all
 *  candidates; fre[lambda]: the same values with the re-evaluated ones replaced; reev[nreev]:
 *  indices of the re-evaluated candidates.  Ranks the 2 lambda values together and returns
 *  s = mean_i (|Delta_i| - max(1, Delta_lim(theta))), Delta_i the rank change of candidate i
 *  (see cmaes_uh.c).  s > 0: the noise changes the ranking more than chance level allows.
 *  work: 4*lambda doubles, iwork: 6*lambda ints. */
double cmaes_uh_measure(int lambda, const double *f, const double *fre, const int *reev,
                        int nreev, double theta, double *work, int *iwork);

/** The percentile of pycma's Mh.prctile: sorted data[n], p in [0, 100]; linear interpolation
 *  between the points (i + 0.5)/n, clamped to the end values. */
double cmaes_prctile(const double *sorted, int n, double p);

#endif
