/** \file cmaes.c  CMA-ES: sampling, update, termination, bounds, checkpoint (see cmaes.h).
 *
 * Theory (N. Hansen, "The CMA Evolution Strategy: A Tutorial", arXiv:1604.00772, 2016;
 * equation numbers refer to it).  Minimise f: R^n -> R.  Generation g holds the mean m, the
 * step size sigma, the covariance C = B D^2 B^T (B orthonormal eigenvectors, D the square
 * roots of the eigenvalues) and two evolution paths p_sigma, p_c (both 0 at g = 0, C = I).
 *
 *   sample (39-40)   z_k ~ N(0, I),  y_k = B D z_k ~ N(0, C),  x_k = m + sigma y_k,
 *                    k = 1 .. lambda,  lambda = 4 + floor(3 ln n)
 *   select           sort by f; x_{i:lambda} is the i-th best; mu = floor(lambda/2) parents
 *   weights (49)     w'_i = ln((lambda + 1)/2) - ln i,  w_i = w'_i / sum_{j<=mu} w'_j,
 *                    mu_eff = 1 / sum w_i^2
 *   mean (41)        <y>_w = sum_{i<=mu} w_i y_{i:lambda},  m <- m + c_m sigma <y>_w, c_m = 1
 *   step size (43-44)
 *                    p_sigma <- (1 - c_s) p_sigma + sqrt(c_s (2 - c_s) mu_eff) C^{-1/2} <y>_w
 *                    sigma <- sigma exp( (c_s/d_s) (|p_sigma| / E|N(0,I)| - 1) )
 *                    with C^{-1/2} <y>_w = B <z>_w exactly, E|N(0,I)| ~ sqrt(n)(1 - 1/(4n)
 *                    + 1/(21 n^2))
 *   rank one (45)    p_c <- (1 - c_c) p_c + h_s sqrt(c_c (2 - c_c) mu_eff) <y>_w,
 *                    h_s = 1 if |p_sigma| / sqrt(1 - (1 - c_s)^(2(g+1))) < (1.4 + 2/(n+1)) E|N|
 *   covariance (47)  C <- (1 + c_1 dh - c_1 - c_mu) C + c_1 p_c p_c^T
 *                         + c_mu sum_{i<=mu} w_i y_{i:lambda} y_{i:lambda}^T,
 *                    dh = (1 - h_s) c_c (2 - c_c)       (positive weights sum to 1)
 *   constants (55-58)  c_s = (mu_eff + 2) / (n + mu_eff + 5)
 *                    d_s = 1 + 2 max(0, sqrt((mu_eff - 1)/(n + 1)) - 1) + c_s
 *                    c_c = (4 + mu_eff/n) / (n + 4 + 2 mu_eff/n)
 *                    c_1 = 2 / ((n + 1.3)^2 + mu_eff)
 *                    c_mu = min(1 - c_1, 2 (mu_eff - 2 + 1/mu_eff) / ((n + 2)^2 + mu_eff))
 *   eigensystem      C = B D^2 B^T by gsl_eigen_symmv, lazily: only every
 *                    max(1, floor(1 / (10 n (c_1 + c_mu)))) generations (tutorial B.2), so
 *                    the O(n^3) decomposition costs O(n^2) per generation amortised.  B and D
 *                    stay consistent with the samples drawn from them, so the C^{-1/2} above
 *                    is exact for the population it transforms.
 *
 * Termination (tutorial B.3; stop reason as string): ftarget, maxfevals, maxiter; tolfun
 * (range of the last 10 + ceil(30n/lambda) generations' best f and of this generation < 1e-12);
 * tolx (sigma |p_c,i| and sigma sqrt(C_ii) < tolx for all i); tolupsigma (sigma/sigma0 >
 * 1e20 max D); conditioncov (max D^2 / min D^2 > 1e14); noeffectaxis (m + 0.1 sigma D_i b_i
 * == m, axis i = g mod n); noeffectcoord (m_i + 0.2 sigma sqrt(C_ii) == m_i for some i);
 * stagnation (over the last 20% of generations, at least 120 + 30 n/lambda, at most 20000:
 * the median of the newest 30% of both the best and the median f is not below the median of
 * the oldest 30%); flat fitness (the best value equals the one of rank 1 + floor(0.1 +
 * lambda/4): sigma grows by exp(0.2 + c_s/d_s); more than tolflatfitness such generations in a
 * row stop).
 *
 * Bounds: CMA-ES works in an unconstrained internal space; a candidate is handed out as
 * T(x), Hansen's linear-quadratic periodic transformation (c-cmaes boundary_transformation.c).
 * Per coordinate, with a_l = min((u - l)/2, (1 + |l|)/20), a_u likewise:
 *   - shift x by whole periods 2 (u - l + a_l + a_u) into [l - a_l, u + a_u] (mirror once),
 *   - T(x) = l + (x - (l - a_l))^2 / (4 a_l)   for x < l + a_l,
 *     T(x) = u - (x - (u + a_u))^2 / (4 a_u)   for x > u - a_u,   T(x) = x between.
 * A one-sided bound mirrors at l - a_l (resp. u + a_u) and uses the one quadratic piece.  The
 * initial mean is the preimage of xstart in [l - a_l, u + a_u], so T(m_0) = xstart.
 *
 * Uncertainty handling: see cmaes_uh.c.  Failed evaluations: see cmaes.h. */
#include "ospack/cmaes.h"
#include "ospack/recio.h"

#include "ospack/rng.h"
#include "ospack/alloc.h"
#include "ospack/error.h"

#include <gsl/gsl_eigen.h>
#include <gsl/gsl_matrix.h>
#include <gsl/gsl_vector.h>
#include <float.h>
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#define HIST_CAP 20000       /* longest stagnation window (tutorial) */
#define CKPT_MAGIC "ospack-cmaes-checkpoint"
#define CKPT_VERSION 1
#define CKPT_MAX_BYTES ((size_t)1 << 30)

enum { PHASE_IDLE = 0, PHASE_ASKED = 1 };
/* slot status within a generation */
enum { SLOT_EMPTY = 0, SLOT_PENDING = 1, SLOT_DONE = 2, SLOT_FAILED = 3 };

enum {
  STOP_NONE = 0,
  STOP_FTARGET,
  STOP_MAXFEVALS,
  STOP_MAXITER,
  STOP_TOLFUN,
  STOP_TOLX,
  STOP_TOLUPSIGMA,
  STOP_CONDITIONCOV,
  STOP_NOEFFECTAXIS,
  STOP_NOEFFECTCOORD,
  STOP_STAGNATION,
  STOP_FLATFITNESS,
  STOP_NOFEASIBLE,
  STOP_NUMERICAL,
  STOP_COUNT
};
static const char *const stop_names[STOP_COUNT] = {
    NULL,         "ftarget",       "maxfevals",  "maxiter",     "tolfun",
    "tolx",       "tolupsigma",    "conditioncov", "noeffectaxis", "noeffectcoord",
    "stagnation", "flatfitness",   "nofeasible", "numerical"};

typedef struct rank_item {
  double f; //!< value used for ranking (+inf for a failed candidate)
  int i;    //!< slot index (ties broken by it)
} rank_item;

struct cmaes_t {
  cmaes_params p; //!< parameters (array pointers cleared; bounds live in lb/ub)

  /* bounds (internal space -> user space) */
  double *lb, *ub; //!< [n] bounds, +-inf where absent
  double *al, *au; //!< [n] widths of the quadratic pieces (0 where unbounded)
  int bounded;     //!< any finite bound

  /* strategy constants, recomputed from p (never saved) */
  double *w;         //!< [mu] recombination weights, sum 1
  double mueff;      //!< variance effective selection mass 1/sum w^2
  double cs, ds;     //!< step-size cumulation and damping
  double cc, c1, cmu;//!< rank-one cumulation, rank-one and rank-mu learning rates
  double chin;       //!< E|N(0, I)|
  long eigen_every;  //!< generations between eigendecompositions
  long maxiter;      //!< effective maxiter
  double tolx;       //!< effective tolx
  int hist_fun;      //!< tolfun history length 10 + ceil(30 n/lambda)
  int hist_min;      //!< shortest stagnation window 120 + ceil(30 n/lambda)
  double alpha_sigma, alpha_evals, alpha_down; //!< UH factors
  int evcap;         //!< capacity of the evaluation list (points)

  /* dynamic state (all saved) */
  double sigma;      //!< step size
  double *m;         //!< [n] mean, internal coordinates
  double *pc, *ps;   //!< [n] evolution paths
  double *C, *B;     //!< [n*n] covariance; eigenvectors as columns (row-major)
  double *D;         //!< [n] sqrt of the eigenvalues of C
  long gen;          //!< completed generations
  long fevals;       //!< values received
  long nfail;        //!< non-finite values received
  long eigen_gen;    //!< generation of the last eigendecomposition
  int phase;         //!< PHASE_IDLE or PHASE_ASKED
  int round;         //!< resampling round within the generation (0 = first ask)
  int nre;           //!< candidates re-evaluated this generation (UH)
  int kev;           //!< evaluations per candidate this generation
  int stop;          //!< STOP_* code
  int flatgens;      //!< flat-fitness generations in a row
  int failgens;      //!< all-failed generations in a row
  int nev;           //!< points handed out by the last ask
  long nhist;        //!< generations recorded in the histories
  double nevals;     //!< UH evaluations per candidate (real, >= 1)
  double sbar;       //!< UH smoothed noise measure
  double fbest;      //!< best f so far
  double gbest, gmed, gworst; //!< last generation's best, median, worst f
  double *xbest;     //!< [n] best point so far (user coordinates)
  int *slot;         //!< [lambda] SLOT_* status
  double *arz;       //!< [lambda*n] z_k
  double *ary;       //!< [lambda*n] y_k = B D z_k
  double *arxe;      //!< [lambda*n] T(m + sigma y_k), handed out
  double *arxr;      //!< [lambda*n] re-evaluation points (first nre rows)
  double *fit;       //!< [lambda] aggregated first values
  double *fitre;     //!< [lambda] aggregated re-evaluation values (NaN: none)
  double *evx;       //!< [evcap*n] the points of the last ask
  int *evown;        //!< [evcap] slot of each point, + lambda for a re-evaluation
  double *hbest, *hmed; //!< [HIST_CAP] ring buffers of best and median f per generation
  cmaes_rng rng;     //!< generator

  /* scratch (derived or temporary; not saved) */
  double *BD;        //!< [n*n] B diag(D)
  double *zw, *yw, *t; //!< [n]
  double *Yw;        //!< [mu*n] sqrt(w_i) y_{i:lambda}
  rank_item *rk;     //!< [lambda]
  double *fr, *frr;  //!< [lambda] first values and with re-evaluations, for UH
  double *uhw;       //!< [4 lambda]
  int *uhi;          //!< [6 lambda]
  int *reev;         //!< [lambda]
  double *agg;       //!< [uh_maxevals] values of one candidate
  double *hs;        //!< [HIST_CAP] scratch for medians of the histories
  gsl_eigen_symmv_workspace *ew;
  gsl_matrix *ea, *evec;
  gsl_vector *eval;
};

/* ------------------------------------------------------------------------------------ */
/* random numbers                                                                        */

void cmaes_rng_seed(cmaes_rng *r, uint64_t seed)
{
  uint64_t x = seed;
  for (int i = 0; i < 4; i++) r->s[i] = osp_splitmix64(&x);
  r->spare = 0.0;
  r->has_spare = 0;
}

static inline uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

uint64_t cmaes_rng_next(cmaes_rng *r)
{
  uint64_t *s = r->s;
  uint64_t result = rotl(s[1] * 5, 7) * 9, t = s[1] << 17;
  s[2] ^= s[0];
  s[3] ^= s[1];
  s[1] ^= s[2];
  s[0] ^= s[3];
  s[2] ^= t;
  s[3] = rotl(s[3], 45);
  return result;
}

double cmaes_rng_uniform(cmaes_rng *r) { return (double)(cmaes_rng_next(r) >> 11) * 0x1.0p-53; }

double cmaes_rng_normal(cmaes_rng *r)
{
  if (r->has_spare) {
    r->has_spare = 0;
    return r->spare;
  }
  double u1 = ((double)(cmaes_rng_next(r) >> 11) + 1.0) * 0x1.0p-53; /* (0, 1] */
  double u2 = cmaes_rng_uniform(r);
  double rad = sqrt(-2.0 * log(u1)), th = 6.283185307179586476925 * u2;
  r->spare = rad * sin(th);
  r->has_spare = 1;
  return rad * cos(th);
}

/* ------------------------------------------------------------------------------------ */
/* boundary transformation                                                               */

static double bound_transform(double x, double l, double u, double al, double au)
{
  int hl = isfinite(l), hu = isfinite(u);
  if (!hl && !hu) return x;
  double y = x;
  if (hl && hu) {
    double xlow = l - 2 * al - 0.5 * (u - l), xup = u + 2 * au + 0.5 * (u - l);
    double r = 2 * (u - l + al + au);
    if (y < xlow) y += r * (1.0 + floor((xlow - y) / r));
    if (y > xup) y -= r * (1.0 + floor((y - xup) / r));
  }
  if (hl && y < l - al) y += 2 * (l - al - y);
  if (hu && y > u + au) y -= 2 * (y - u - au);
  if (hl && y < l + al) y = l + (y - (l - al)) * (y - (l - al)) / (4 * al);
  else if (hu && y > u - au) y = u - (y - (u + au)) * (y - (u + au)) / (4 * au);
  if (hl && y < l) y = l; /* rounding only */
  if (hu && y > u) y = u;
  return y;
}

/* A preimage of x in [l - al, u + au] (x inside the box). */
static double bound_inverse(double x, double l, double u, double al, double au)
{
  if (isfinite(l) && x < l + al) return l - al + 2 * sqrt(al * (x - l));
  if (isfinite(u) && x > u - au) return u + au - 2 * sqrt(au * (u - x));
  return x;
}

static void to_user(const cmaes_t *es, const double *xi, double *xe)
{
  int n = es->p.n;
  if (!es->bounded) {
    memcpy(xe, xi, (size_t)n * sizeof *xe);
    return;
  }
  for (int i = 0; i < n; i++) xe[i] = bound_transform(xi[i], es->lb[i], es->ub[i], es->al[i], es->au[i]);
}

/* ------------------------------------------------------------------------------------ */
/* parameters and set-up                                                                 */

void cmaes_params_default(cmaes_params *p, int n)
{
  memset(p, 0, sizeof *p);
  p->n = n;
  p->sigma0 = 0.3;
  p->seed = 1;
  p->ftarget = -INFINITY;
  p->tolfun = 1e-12;
  p->tolupsigma = 1e20;
  p->tolconditioncov = 1e14;
  p->noeffect = 1;
  p->stagnation = 1;
  p->tolflatfitness = 1;
  p->maxresample = 5;
  p->maxfailgens = 3;
  p->uh_epsilon = 1e-7;
  p->uh_theta = 0.5;
  p->uh_cs = 0.3;
  p->uh_maxevals = 1;
}

static int default_lambda(int n) { return 4 + (int)floor(3.0 * log((double)n)); }

/* Every problem with p; returns the first as OSP_EINVAL (message lists all). */
static int check_params(const cmaes_params *p)
{
  char msg[900];
  size_t len = 0;
  int bad = 0;
#define PROBLEM(...)                                                                           \
  do {                                                                                         \
    if (len < sizeof msg)                                                                      \
      len += (size_t)snprintf(msg + len, sizeof msg - len, "%s", bad ? "; " : "");            \
    if (len < sizeof msg) len += (size_t)snprintf(msg + len, sizeof msg - len, __VA_ARGS__);   \
    bad++;                                                                                     \
  } while (0)
  if (p->n < 1 || p->n > 10000) PROBLEM("dimension n = %d not in [1, 10000]", p->n);
  int lambda = p->lambda ? p->lambda : (p->n >= 1 ? default_lambda(p->n) : 2);
  if (p->lambda != 0 && (p->lambda < 2 || p->lambda > (1 << 20)))
    PROBLEM("lambda = %d not in [2, 2^20]", p->lambda);
  if (p->mu != 0 && (p->mu < 1 || p->mu > lambda))
    PROBLEM("mu = %d not in [1, lambda = %d]", p->mu, lambda);
  if (!(p->sigma0 > 0 && isfinite(p->sigma0))) PROBLEM("sigma0 = %g is not positive", p->sigma0);
  if (p->maxfevals < 0) PROBLEM("maxfevals = %ld is negative", p->maxfevals);
  if (p->maxiter < 0) PROBLEM("maxiter = %ld is negative", p->maxiter);
  if (isnan(p->ftarget)) PROBLEM("ftarget is NaN");
  if (!(p->tolfun >= 0)) PROBLEM("tolfun = %g is negative", p->tolfun);
  if (!(p->tolx >= 0)) PROBLEM("tolx = %g is negative", p->tolx);
  if (!(p->tolupsigma > 0)) PROBLEM("tolupsigma = %g is not positive", p->tolupsigma);
  if (!(p->tolconditioncov > 1)) PROBLEM("tolconditioncov = %g is not > 1", p->tolconditioncov);
  if (p->tolflatfitness < 0) PROBLEM("tolflatfitness = %d is negative", p->tolflatfitness);
  if (p->maxresample < 0 || p->maxresample > 1000)
    PROBLEM("maxresample = %d not in [0, 1000]", p->maxresample);
  if (p->maxfailgens < 1) PROBLEM("maxfailgens = %d is not positive", p->maxfailgens);
  if (p->uh != 0 && p->uh != 1) PROBLEM("uh = %d is not 0 or 1", p->uh);
  if (!(p->uh_reevals >= 0 && p->uh_reevals <= lambda))
    PROBLEM("uh_reevals = %g not in [0, lambda]", p->uh_reevals);
  if (!(p->uh_epsilon >= 0 && isfinite(p->uh_epsilon))) PROBLEM("uh_epsilon = %g is negative", p->uh_epsilon);
  if (!(p->uh_theta > 0 && p->uh_theta <= 2)) PROBLEM("uh_theta = %g not in (0, 2]", p->uh_theta);
  if (!(p->uh_cs > 0 && p->uh_cs <= 1)) PROBLEM("uh_cs = %g not in (0, 1]", p->uh_cs);
  if (!(p->uh_alpha_sigma == 0 || (p->uh_alpha_sigma >= 1 && isfinite(p->uh_alpha_sigma))))
    PROBLEM("uh_alpha_sigma = %g is not >= 1", p->uh_alpha_sigma);
  if (!(p->uh_alpha_evals == 0 || (p->uh_alpha_evals >= 1 && isfinite(p->uh_alpha_evals))))
    PROBLEM("uh_alpha_evals = %g is not >= 1", p->uh_alpha_evals);
  if (p->uh_maxevals < 1 || p->uh_maxevals > 1000)
    PROBLEM("uh_maxevals = %d not in [1, 1000]", p->uh_maxevals);
  if (p->uh_mean != 0 && p->uh_mean != 1) PROBLEM("uh_mean = %d is not 0 or 1", p->uh_mean);
  if (p->n >= 1 && p->n <= 10000) {
    for (int i = 0; i < p->n; i++) {
      double l = p->lower ? p->lower[i] : -INFINITY, u = p->upper ? p->upper[i] : INFINITY;
      if (isnan(l) || isnan(u) || l == INFINITY || u == -INFINITY || !(l < u)) {
        PROBLEM("bounds of coordinate %d: [%g, %g] is not an interval (lower < upper)", i, l, u);
        continue;
      }
      if (p->xstart) {
        double x = p->xstart[i];
        if (!isfinite(x) || x < l || x > u)
          PROBLEM("xstart[%d] = %g is not finite or outside [%g, %g]", i, x, l, u);
      }
    }
  }
#undef PROBLEM
  if (bad) return OSP_ERROR(OSP_EINVAL, "cmaes: %s", msg);
  return OSP_OK;
}

/* Strategy constants from es->p (tutorial Table 1). */
static void setup_constants(cmaes_t *es)
{
  const cmaes_params *p = &es->p;
  double n = p->n;
  int mu = p->mu;
  double sw = 0, sw2 = 0;
  for (int i = 0; i < mu; i++) {
    es->w[i] = log((p->lambda + 1) / 2.0) - log(i + 1.0);
    sw += es->w[i];
  }
  for (int i = 0; i < mu; i++) {
    es->w[i] /= sw;
    sw2 += es->w[i] * es->w[i];
  }
  double me = 1.0 / sw2;
  es->mueff = me;
  es->cs = (me + 2) / (n + me + 5);
  es->ds = 1 + 2 * fmax(0.0, sqrt((me - 1) / (n + 1)) - 1) + es->cs;
  es->cc = (4 + me / n) / (n + 4 + 2 * me / n);
  es->c1 = 2 / ((n + 1.3) * (n + 1.3) + me);
  es->cmu = fmin(1 - es->c1, 2 * (me - 2 + 1 / me) / ((n + 2) * (n + 2) + me));
  es->chin = sqrt(n) * (1 - 1 / (4 * n) + 1 / (21 * n * n));
  double ee = floor(1.0 / (10 * n * (es->c1 + es->cmu)));
  es->eigen_every = ee < 1 ? 1 : (long)ee;
  es->maxiter = p->maxiter ? p->maxiter
                           : (long)floor(100 + 150 * (n + 3) * (n + 3) / sqrt((double)p->lambda));
  es->tolx = p->tolx > 0 ? p->tolx : 1e-11 * p->sigma0;
  int h = (int)ceil(30.0 * n / p->lambda);
  es->hist_fun = 10 + h;
  es->hist_min = 120 + h;
  if (es->hist_min > HIST_CAP) es->hist_min = HIST_CAP;
  if (es->hist_fun > HIST_CAP) es->hist_fun = HIST_CAP;
  es->alpha_sigma = p->uh_alpha_sigma > 0 ? p->uh_alpha_sigma : 1 + 2 / (n + 10);
  es->alpha_evals = p->uh_alpha_evals > 0 ? p->uh_alpha_evals : 1 + 2 / (n + 10);
  es->alpha_down = pow(es->alpha_evals, -0.25);
  es->evcap = 2 * p->lambda * (p->uh ? p->uh_maxevals : 1);
}

/* B diag(D), the sampling matrix. */
static void update_bd(cmaes_t *es)
{
  int n = es->p.n;
  for (int i = 0; i < n; i++)
    for (int k = 0; k < n; k++) es->BD[(size_t)i * n + k] = es->B[(size_t)i * n + k] * es->D[k];
}

void cmaes_free(cmaes_t **pes)
{
  if (!pes || !*pes) return;
  cmaes_t *es = *pes;
  double **dbl[] = {&es->lb,   &es->ub,   &es->al,    &es->au,   &es->w,    &es->m,   &es->pc,
                    &es->ps,   &es->C,    &es->B,     &es->D,    &es->xbest, &es->arz, &es->ary,
                    &es->arxe, &es->arxr, &es->fit,   &es->fitre, &es->evx, &es->hbest, &es->hmed,
                    &es->BD,   &es->zw,   &es->yw,    &es->t,    &es->Yw,   &es->fr,  &es->frr, &es->uhw,
                    &es->agg,  &es->hs};
  for (size_t i = 0; i < sizeof dbl / sizeof dbl[0]; i++) osp_free(dbl[i]);
  osp_free(&es->slot);
  osp_free(&es->evown);
  osp_free(&es->uhi);
  osp_free(&es->reev);
  osp_free(&es->rk);
  if (es->ew) gsl_eigen_symmv_free(es->ew);
  if (es->ea) gsl_matrix_free(es->ea);
  if (es->evec) gsl_matrix_free(es->evec);
  if (es->eval) gsl_vector_free(es->eval);
  free(es);
  *pes = NULL;
}

/* Allocate a state for checked parameters p (defaults resolved), constants set up, all
 * dynamic arrays zero. */
static int create(cmaes_t **out, const cmaes_params *pin)
{
  *out = NULL;
  cmaes_t *es = calloc(1, sizeof *es);
  if (!es) return OSP_ERROR(OSP_ENOMEM, "cmaes: out of memory");
  es->p = *pin;
  cmaes_params *p = &es->p;
  if (!p->lambda) p->lambda = default_lambda(p->n);
  if (!p->mu) p->mu = p->lambda / 2 > 0 ? p->lambda / 2 : 1;
  p->xstart = p->lower = p->upper = NULL;
  size_t n = (size_t)p->n, lam = (size_t)p->lambda, mu = (size_t)p->mu;
  int evcap = 2 * p->lambda * (p->uh ? p->uh_maxevals : 1);
  int ok = 1;
#define GET(ptr, cnt) ok &= ((ptr) = osp_alloc((cnt), sizeof *(ptr))) != NULL
  GET(es->lb, n); GET(es->ub, n); GET(es->al, n); GET(es->au, n); GET(es->w, mu);
  GET(es->m, n); GET(es->pc, n); GET(es->ps, n); GET(es->C, n * n); GET(es->B, n * n);
  GET(es->D, n); GET(es->xbest, n); GET(es->slot, lam); GET(es->arz, lam * n);
  GET(es->ary, lam * n); GET(es->arxe, lam * n); GET(es->arxr, lam * n); GET(es->fit, lam);
  GET(es->fitre, lam); GET(es->evx, (size_t)evcap * n); GET(es->evown, (size_t)evcap);
  GET(es->hbest, HIST_CAP); GET(es->hmed, HIST_CAP); GET(es->BD, n * n); GET(es->zw, n);
  GET(es->yw, n); GET(es->t, n); GET(es->Yw, mu * n); GET(es->rk, lam); GET(es->fr, lam); GET(es->frr, lam);
  GET(es->uhw, 4 * lam); GET(es->uhi, 6 * lam); GET(es->reev, lam);
  GET(es->agg, (size_t)p->uh_maxevals); GET(es->hs, HIST_CAP);
#undef GET
  if (ok) {
    es->ew = gsl_eigen_symmv_alloc(n);
    es->ea = gsl_matrix_alloc(n, n);
    es->evec = gsl_matrix_alloc(n, n);
    es->eval = gsl_vector_alloc(n);
    ok = es->ew && es->ea && es->evec && es->eval;
  }
  if (!ok) {
    cmaes_free(&es);
    return OSP_ERROR(OSP_ENOMEM, "cmaes: out of memory for n = %zu, lambda = %zu", n, lam);
  }
  setup_constants(es);
  *out = es;
  return OSP_OK;
}

int cmaes_init(cmaes_t **out, const cmaes_params *p)
{
  if (!out) return OSP_ERROR(OSP_EINVAL, "cmaes_init: no output pointer");
  *out = NULL;
  if (!p) return OSP_ERROR(OSP_EINVAL, "cmaes_init: no parameters");
  OSP_TRY(check_params(p));
  cmaes_t *es;
  OSP_TRY(create(&es, p));
  int n = es->p.n;
  for (int i = 0; i < n; i++) {
    double l = p->lower ? p->lower[i] : -INFINITY, u = p->upper ? p->upper[i] : INFINITY;
    es->lb[i] = l;
    es->ub[i] = u;
    es->al[i] = isfinite(l) ? (isfinite(u) ? fmin(0.5 * (u - l), (1 + fabs(l)) / 20) : (1 + fabs(l)) / 20) : 0;
    es->au[i] = isfinite(u) ? (isfinite(l) ? fmin(0.5 * (u - l), (1 + fabs(u)) / 20) : (1 + fabs(u)) / 20) : 0;
    if (isfinite(l) || isfinite(u)) es->bounded = 1;
    double x0 = p->xstart ? p->xstart[i]
                : isfinite(l) && isfinite(u) ? 0.5 * (l + u)
                : isfinite(l) ? fmax(0.0, l) : isfinite(u) ? fmin(0.0, u) : 0.0;
    es->m[i] = bound_inverse(x0, l, u, es->al[i], es->au[i]);
    es->C[(size_t)i * n + i] = 1.0;
    es->B[(size_t)i * n + i] = 1.0;
    es->D[i] = 1.0;
  }
  update_bd(es);
  es->sigma = es->p.sigma0;
  es->nevals = 1.0;
  es->kev = 1;
  es->fbest = INFINITY;
  es->gbest = es->gmed = es->gworst = NAN;
  for (int j = 0; j < es->p.lambda; j++) {
    es->fit[j] = NAN;
    es->fitre[j] = NAN;
  }
  to_user(es, es->m, es->xbest);
  cmaes_rng_seed(&es->rng, es->p.seed);
  *out = es;
  return OSP_OK;
}

/* ------------------------------------------------------------------------------------ */
/* ask                                                                                   */

/* Draw candidate j (and its re-evaluation point) from N(m, sigma^2 C). */
static void sample_slot(cmaes_t *es, int j)
{
  int n = es->p.n;
  double *z = es->arz + (size_t)j * n, *y = es->ary + (size_t)j * n, *t = es->t;
  for (int k = 0; k < n; k++) z[k] = cmaes_rng_normal(&es->rng);
  for (int i = 0; i < n; i++) {
    const double *row = es->BD + (size_t)i * n;
    double s = 0;
    for (int k = 0; k < n; k++) s += row[k] * z[k];
    y[i] = s;
  }
  for (int i = 0; i < n; i++) t[i] = es->m[i] + es->sigma * y[i];
  to_user(es, t, es->arxe + (size_t)j * n);
  if (j < es->nre) {
    double *xr = es->arxr + (size_t)j * n;
    if (es->p.uh_epsilon > 0) {
      double *z2 = es->zw; /* scratch */
      for (int k = 0; k < n; k++) z2[k] = cmaes_rng_normal(&es->rng);
      double *t2 = es->yw; /* scratch */
      for (int i = 0; i < n; i++) {
        const double *row = es->BD + (size_t)i * n;
        double s = 0;
        for (int k = 0; k < n; k++) s += row[k] * z2[k];
        t2[i] = t[i] + es->p.uh_epsilon * es->sigma * s;
      }
      to_user(es, t2, xr);
    } else {
      memcpy(xr, es->arxe + (size_t)j * n, (size_t)n * sizeof *xr);
    }
  }
}

int cmaes_ask(cmaes_t *es, const double **x, int *count)
{
  if (!es || !x || !count) return OSP_ERROR(OSP_EINVAL, "cmaes_ask: NULL argument");
  *x = NULL;
  *count = 0;
  if (es->stop) return OSP_ERROR(OSP_EINVAL, "cmaes_ask: the run has stopped (%s)", stop_names[es->stop]);
  int n = es->p.n, lam = es->p.lambda;
  if (es->phase == PHASE_IDLE) {
    if (es->round == 0) { /* a new generation */
      es->nre = 0;
      if (es->p.uh) {
        double r = es->p.uh_reevals > 0 ? es->p.uh_reevals : 2 + lam / 20.0;
        int nr = (int)floor(r);
        if (r - nr > cmaes_rng_uniform(&es->rng)) nr++;
        es->nre = nr > lam ? lam : nr;
      }
      es->kev = es->p.uh ? (int)floor(es->nevals) : 1;
      if (es->kev < 1) es->kev = 1;
      for (int j = 0; j < lam; j++) {
        es->slot[j] = SLOT_EMPTY;
        es->fit[j] = NAN;
        es->fitre[j] = NAN;
      }
    }
    for (int j = 0; j < lam; j++)
      if (es->slot[j] == SLOT_EMPTY) {
        sample_slot(es, j);
        es->slot[j] = SLOT_PENDING;
      }
    int k = 0;
    for (int pass = 0; pass < 2; pass++)
      for (int j = 0; j < lam; j++) {
        if (es->slot[j] != SLOT_PENDING || (pass == 1 && j >= es->nre)) continue;
        const double *src = (pass ? es->arxr : es->arxe) + (size_t)j * n;
        for (int c = 0; c < es->kev; c++, k++) {
          memcpy(es->evx + (size_t)k * n, src, (size_t)n * sizeof *src);
          es->evown[k] = j + pass * lam;
        }
      }
    es->nev = k;
    es->phase = PHASE_ASKED;
  }
  *x = es->evx;
  *count = es->nev;
  return OSP_OK;
}

/* ------------------------------------------------------------------------------------ */
/* tell: update                                                                          */

static int cmp_rank(const void *a, const void *b)
{
  const rank_item *x = a, *y = b;
  if (x->f < y->f) return -1;
  if (x->f > y->f) return 1;
  return (x->i > y->i) - (x->i < y->i);
}

static int cmp_double(const void *a, const void *b)
{
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* Median of the finite values among v[0..k) (NaN when none); v is reordered. */
static double median_finite(double *v, int k)
{
  int m = 0;
  for (int i = 0; i < k; i++)
    if (isfinite(v[i])) v[m++] = v[i];
  if (m == 0) return NAN;
  if (m == 1) return v[0];
  qsort(v, (size_t)m, sizeof *v, cmp_double);
  return m % 2 ? v[m / 2] : 0.5 * (v[m / 2 - 1] + v[m / 2]);
}

/* Aggregated value of slot j (pass 0) or its re-evaluation (pass 1) from the told f. */
static double aggregate(cmaes_t *es, const double *f, int own)
{
  int k = 0;
  for (int i = 0; i < es->nev; i++)
    if (es->evown[i] == own) es->agg[k++] = f[i];
  if (!es->p.uh_mean || k == 1) return median_finite(es->agg, k);
  double s = 0;
  int m = 0;
  for (int i = 0; i < k; i++)
    if (isfinite(es->agg[i])) {
      s += es->agg[i];
      m++;
    }
  return m ? s / m : NAN;
}

/* Eigendecomposition of C into B, D (and BD).  Returns 0, or 1 if C is not usable. */
static int decompose(cmaes_t *es)
{
  int n = es->p.n;
  for (size_t i = 0; i < (size_t)n * n; i++)
    if (!isfinite(es->C[i])) return 1;
  for (int i = 0; i < n; i++)
    for (int k = 0; k <= i; k++) gsl_matrix_set(es->ea, (size_t)i, (size_t)k, es->C[(size_t)i * n + k]);
  gsl_eigen_symmv(es->ea, es->eval, es->evec, es->ew);
  gsl_eigen_symmv_sort(es->eval, es->evec, GSL_EIGEN_SORT_VAL_ASC);
  double emax = gsl_vector_get(es->eval, (size_t)n - 1);
  if (!(emax > 0 && isfinite(emax))) return 1;
  for (int k = 0; k < n; k++) {
    double e = gsl_vector_get(es->eval, (size_t)k);
    if (!(e > emax * 1e-20)) e = emax * 1e-20; /* rounding made C indefinite: floor it */
    es->D[k] = sqrt(e);
    for (int i = 0; i < n; i++) es->B[(size_t)i * n + k] = gsl_matrix_get(es->evec, (size_t)i, (size_t)k);
  }
  update_bd(es);
  es->eigen_gen = es->gen;
  return 0;
}

/* The CMA update from the ranked population (order in es->rk). */
static void update_distribution(cmaes_t *es)
{
  int n = es->p.n, mu = es->p.mu;
  const double *w = es->w;
  double *zw = es->zw, *yw = es->yw, *t = es->t;
  memset(zw, 0, (size_t)n * sizeof *zw);
  memset(yw, 0, (size_t)n * sizeof *yw);
  for (int l = 0; l < mu; l++) {
    int j = es->rk[l].i;
    const double *z = es->arz + (size_t)j * n, *y = es->ary + (size_t)j * n;
    double sw = sqrt(w[l]);
    double *Y = es->Yw + (size_t)l * n;
    for (int i = 0; i < n; i++) {
      zw[i] += w[l] * z[i];
      yw[i] += w[l] * y[i];
      Y[i] = sw * y[i];
    }
  }
  /* mean */
  for (int i = 0; i < n; i++) es->m[i] += es->sigma * yw[i];
  /* step-size path: C^{-1/2} <y>_w = B <z>_w */
  double cfs = sqrt(es->cs * (2 - es->cs) * es->mueff), nps = 0;
  for (int i = 0; i < n; i++) {
    const double *row = es->B + (size_t)i * n;
    double s = 0;
    for (int k = 0; k < n; k++) s += row[k] * zw[k];
    t[i] = s;
  }
  for (int i = 0; i < n; i++) {
    es->ps[i] = (1 - es->cs) * es->ps[i] + cfs * t[i];
    nps += es->ps[i] * es->ps[i];
  }
  nps = sqrt(nps);
  double gnorm = sqrt(1 - pow(1 - es->cs, 2.0 * (double)(es->gen + 1)));
  int hsig = nps / gnorm < (1.4 + 2.0 / (n + 1)) * es->chin;
  /* rank-one path */
  double cfc = hsig ? sqrt(es->cc * (2 - es->cc) * es->mueff) : 0.0;
  for (int i = 0; i < n; i++) es->pc[i] = (1 - es->cc) * es->pc[i] + cfc * yw[i];
  /* covariance: lower triangle, then mirror */
  double c1 = es->c1, cmu = es->cmu;
  double a = 1 - c1 - cmu + (hsig ? 0.0 : c1 * es->cc * (2 - es->cc));
  for (int i = 0; i < n; i++) {
    double *Ci = es->C + (size_t)i * n;
    double pci = c1 * es->pc[i];
    for (int k = 0; k <= i; k++) Ci[k] = a * Ci[k] + pci * es->pc[k];
    for (int l = 0; l < mu; l++) {
      const double *Y = es->Yw + (size_t)l * n;
      double yi = cmu * Y[i];
      for (int k = 0; k <= i; k++) Ci[k] += yi * Y[k];
    }
  }
  for (int i = 0; i < n; i++)
    for (int k = 0; k < i; k++) es->C[(size_t)k * n + i] = es->C[(size_t)i * n + k];
  /* step size */
  es->sigma *= exp((es->cs / es->ds) * (nps / es->chin - 1));
}

static double ring_get(const double *h, long idx) { return h[idx % HIST_CAP]; }

/* Median of the history entries [from, from + cnt). */
static double hist_median(cmaes_t *es, const double *h, long from, int cnt)
{
  for (int i = 0; i < cnt; i++) es->hs[i] = ring_get(h, from + i);
  return median_finite(es->hs, cnt);
}

static int check_stop(cmaes_t *es, int valid)
{
  const cmaes_params *p = &es->p;
  int n = p->n;
  if (valid > 0 && es->gbest <= p->ftarget) return STOP_FTARGET;
  if (p->maxfevals && es->fevals >= p->maxfevals) return STOP_MAXFEVALS;
  if (es->gen >= es->maxiter) return STOP_MAXITER;
  if (valid > 0 && es->nhist >= es->hist_fun) {
    double lo = fmin(es->gbest, es->gworst), hi = fmax(es->gbest, es->gworst);
    for (long g = es->nhist - es->hist_fun; g < es->nhist; g++) {
      double v = ring_get(es->hbest, g);
      if (isfinite(v)) {
        lo = fmin(lo, v);
        hi = fmax(hi, v);
      }
    }
    if (hi - lo < p->tolfun) return STOP_TOLFUN;
  }
  int small = 1;
  for (int i = 0; i < n && small; i++)
    small = es->sigma * fabs(es->pc[i]) < es->tolx && es->sigma * sqrt(es->C[(size_t)i * n + i]) < es->tolx;
  if (small) return STOP_TOLX;
  double dmax = es->D[n - 1], dmin = es->D[0];
  if (es->sigma / p->sigma0 > p->tolupsigma * dmax) return STOP_TOLUPSIGMA;
  if ((dmax / dmin) * (dmax / dmin) > p->tolconditioncov) return STOP_CONDITIONCOV;
  if (p->noeffect) {
    int ax = (int)(es->gen % n), same = 1;
    double fac = 0.1 * es->sigma * es->D[ax];
    for (int i = 0; i < n && same; i++) same = es->m[i] == es->m[i] + fac * es->B[(size_t)i * n + ax];
    if (same) return STOP_NOEFFECTAXIS;
    for (int i = 0; i < n; i++)
      if (es->m[i] == es->m[i] + 0.2 * es->sigma * sqrt(es->C[(size_t)i * n + i])) return STOP_NOEFFECTCOORD;
  }
  if (p->stagnation) {
    long L = (long)ceil(0.2 * (double)es->gen);
    if (L < es->hist_min) L = es->hist_min;
    if (L > HIST_CAP) L = HIST_CAP;
    if (es->nhist >= L) {
      int k30 = (int)floor(0.3 * (double)L);
      long old = es->nhist - L, recent = es->nhist - k30;
      if (hist_median(es, es->hbest, recent, k30) >= hist_median(es, es->hbest, old, k30) &&
          hist_median(es, es->hmed, recent, k30) >= hist_median(es, es->hmed, old, k30))
        return STOP_STAGNATION;
    }
  }
  if (es->flatgens > p->tolflatfitness) return STOP_FLATFITNESS;
  return STOP_NONE;
}

/* All lambda slots are decided: rank, update, treat noise, test termination. */
static void complete_generation(cmaes_t *es)
{
  const cmaes_params *p = &es->p;
  int lam = p->lambda, valid = 0;
  for (int j = 0; j < lam; j++) {
    es->rk[j].f = es->slot[j] == SLOT_DONE ? es->fit[j] : INFINITY;
    es->rk[j].i = j;
    valid += es->slot[j] == SLOT_DONE;
  }
  es->round = 0;
  if (valid == 0) {
    es->gen++;
    es->failgens++;
    es->gbest = es->gmed = es->gworst = NAN;
    es->stop = es->failgens >= p->maxfailgens ? STOP_NOFEASIBLE : check_stop(es, 0);
    return;
  }
  es->failgens = 0;
  qsort(es->rk, (size_t)lam, sizeof *es->rk, cmp_rank);
  es->gbest = es->rk[0].f;
  es->gworst = es->rk[valid - 1].f;
  es->gmed = valid % 2 ? es->rk[valid / 2].f : 0.5 * (es->rk[valid / 2 - 1].f + es->rk[valid / 2].f);
  int kflat = (int)floor(0.1 + lam / 4.0); /* c-cmaes */
  if (kflat > valid - 1) kflat = valid - 1;
  int flat = valid >= 2 && es->rk[0].f == es->rk[kflat].f;

  update_distribution(es);
  if (flat) {
    es->sigma *= exp(0.2 + es->cs / es->ds);
    es->flatgens++;
  } else {
    es->flatgens = 0;
  }

  if (p->uh && es->nre > 0) {
    /* first values (failed: +inf) and the same with the re-evaluations in place */
    int nr = 0;
    for (int j = 0; j < lam; j++) {
      es->fr[j] = es->slot[j] == SLOT_DONE ? es->fit[j] : INFINITY;
      es->frr[j] = es->fr[j];
    }
    for (int j = 0; j < es->nre; j++)
      if (es->slot[j] == SLOT_DONE && isfinite(es->fitre[j])) {
        es->frr[j] = es->fitre[j];
        es->reev[nr++] = j;
      }
    if (nr > 0) {
      double s = cmaes_uh_measure(lam, es->fr, es->frr, es->reev, nr, p->uh_theta, es->uhw, es->uhi);
      es->sbar += p->uh_cs * (s - es->sbar);
      if (es->sbar > 0) {
        es->sigma *= es->alpha_sigma;
        es->nevals = fmin(es->nevals * es->alpha_evals, (double)p->uh_maxevals);
      } else {
        es->nevals = fmax(es->nevals * es->alpha_down, 1.0);
      }
    }
  }

  es->gen++;
  if (!(isfinite(es->sigma) && es->sigma > 0)) {
    es->stop = STOP_NUMERICAL;
    return;
  }
  if (es->gen - es->eigen_gen >= es->eigen_every && decompose(es)) {
    es->stop = STOP_NUMERICAL;
    return;
  }
  es->hbest[es->nhist % HIST_CAP] = es->gbest;
  es->hmed[es->nhist % HIST_CAP] = es->gmed;
  es->nhist++;
  es->stop = check_stop(es, valid);
}

int cmaes_tell(cmaes_t *es, const double *f, int count)
{
  if (!es || (!f && count > 0)) return OSP_ERROR(OSP_EINVAL, "cmaes_tell: NULL argument");
  if (es->phase != PHASE_ASKED) return OSP_ERROR(OSP_EINVAL, "cmaes_tell: no points were asked for");
  if (count != es->nev)
    return OSP_ERROR(OSP_EINVAL, "cmaes_tell: %d values for %d points", count, es->nev);
  int n = es->p.n, lam = es->p.lambda;
  es->fevals += count;
  for (int i = 0; i < count; i++) es->nfail += !isfinite(f[i]);
  es->phase = PHASE_IDLE;
  int open = 0;
  for (int j = 0; j < lam; j++) {
    if (es->slot[j] != SLOT_PENDING) continue;
    double fj = aggregate(es, f, j);
    if (isfinite(fj)) {
      es->fit[j] = fj;
      es->fitre[j] = j < es->nre ? aggregate(es, f, j + lam) : NAN;
      es->slot[j] = SLOT_DONE;
      if (fj < es->fbest) {
        es->fbest = fj;
        memcpy(es->xbest, es->arxe + (size_t)j * n, (size_t)n * sizeof *es->xbest);
      }
    } else if (es->round < es->p.maxresample) {
      es->slot[j] = SLOT_EMPTY; /* resampled by the next ask */
      open++;
    } else {
      es->fit[j] = INFINITY;
      es->slot[j] = SLOT_FAILED;
    }
  }
  if (open) {
    es->round++;
    if (es->p.maxfevals && es->fevals >= es->p.maxfevals) es->stop = STOP_MAXFEVALS;
    return OSP_OK;
  }
  complete_generation(es);
  return OSP_OK;
}

/* ------------------------------------------------------------------------------------ */
/* views                                                                                 */

const char *cmaes_stop(const cmaes_t *es) { return es && es->stop ? stop_names[es->stop] : NULL; }
int cmaes_dim(const cmaes_t *es) { return es->p.n; }
int cmaes_lambda(const cmaes_t *es) { return es->p.lambda; }
int cmaes_mu(const cmaes_t *es) { return es->p.mu; }
double cmaes_mueff(const cmaes_t *es) { return es->mueff; }
const double *cmaes_weights(const cmaes_t *es) { return es->w; }
double cmaes_sigma(const cmaes_t *es) { return es->sigma; }
long cmaes_generation(const cmaes_t *es) { return es->gen; }
long cmaes_fevals(const cmaes_t *es) { return es->fevals; }
long cmaes_failures(const cmaes_t *es) { return es->nfail; }
double cmaes_noise_measure(const cmaes_t *es) { return es->sbar; }
int cmaes_evals_per_candidate(const cmaes_t *es) { return es->p.uh ? (int)floor(es->nevals) : 1; }
void cmaes_mean(const cmaes_t *es, double *x) { to_user(es, es->m, x); }
double cmaes_axis_ratio(const cmaes_t *es) { return es->D[es->p.n - 1] / es->D[0]; }

double cmaes_best(const cmaes_t *es, double *x)
{
  if (x) memcpy(x, es->xbest, (size_t)es->p.n * sizeof *x);
  return es->fbest;
}

void cmaes_generation_f(const cmaes_t *es, double *best, double *median, double *worst)
{
  if (best) *best = es->gbest;
  if (median) *median = es->gmed;
  if (worst) *worst = es->gworst;
}

/* ------------------------------------------------------------------------------------ */
/* checkpoint: text records "key count v1 v2 ...", doubles as %a, FNV-1a checksum (recio.h)
 *
 * One table lists every record in file order: its key, where the value lives (a cmaes_params
 * member, a member of the state, or an array the state points to), its type, how many values
 * (from n, lambda and the points of the last ask), and what a loaded value must satisfy.
 * cmaes_save and cmaes_load both walk it, so a field is declared once.  The bounds are the
 * arrays es->lb, es->ub (the loader reads them into a holder before cmaes_init needs them);
 * the two history rings, oldest first, close the file outside the table. */

enum ck_group {
  CK_PARAM, //!< a member of cmaes_params (read before cmaes_init)
  CK_BOUND, //!< an array of n doubles the state points to, read before cmaes_init
  CK_STATE, //!< a member of the state
  CK_ARRAY  //!< an array the state points to
};
enum ck_type {
  CK_INT,  //!< int, written as a decimal long
  CK_LONG, //!< long
  CK_DBL,  //!< double (%a)
  CK_X64,  //!< uint64_t words, 16 hex digits
  CK_DARR, //!< double * (CK_BOUND, CK_ARRAY)
  CK_IARR  //!< int * (CK_ARRAY)
};
enum ck_count { CK_1, CK_4, CK_N, CK_NN, CK_LAM, CK_LAMN, CK_NEV, CK_NEVN };
enum ck_check {
  CK_ANY = 0,    //!< no check
  CK_RANGE = 1,  //!< lo <= v <= hi (NaN fails); scalars of CK_STATE
  CK_FINITE = 2, //!< finite (with CK_RANGE: both); CK_STATE scalars and CK_ARRAY doubles
  CK_EVOWN = 4   //!< int array in [0, 2 lambda - 1] (else CK_RANGE's [lo, hi] for int arrays)
};

typedef struct ck_field {
  const char *key;     //!< record key
  unsigned char group; //!< ck_group
  unsigned char type;  //!< ck_type
  unsigned char count; //!< ck_count
  unsigned char check; //!< ck_check bits
  size_t off;          //!< offset in cmaes_params (CK_PARAM) or struct cmaes_t
  double lo, hi;       //!< CK_RANGE bounds, inclusive
} ck_field;

#define CKP(key, type) {#key, CK_PARAM, type, CK_1, CK_ANY, offsetof(cmaes_params, key), 0, 0}
#define CKS(key, type, check, lo, hi) {#key, CK_STATE, type, CK_1, check, offsetof(struct cmaes_t, key), lo, hi}
#define CKA(key, type, count, check) {#key, CK_ARRAY, type, count, check, offsetof(struct cmaes_t, key), 0, 0}

static const ck_field ck_fields[] = {
    /* parameters: checked by check_params and cmaes_init */
    CKP(n, CK_INT), CKP(lambda, CK_INT), CKP(mu, CK_INT), CKP(sigma0, CK_DBL), CKP(seed, CK_X64),
    CKP(maxfevals, CK_LONG), CKP(maxiter, CK_LONG), CKP(ftarget, CK_DBL), CKP(tolfun, CK_DBL),
    CKP(tolx, CK_DBL), CKP(tolupsigma, CK_DBL), CKP(tolconditioncov, CK_DBL), CKP(noeffect, CK_INT),
    CKP(stagnation, CK_INT), CKP(tolflatfitness, CK_INT), CKP(maxresample, CK_INT),
    CKP(maxfailgens, CK_INT), CKP(uh, CK_INT), CKP(uh_reevals, CK_DBL), CKP(uh_epsilon, CK_DBL),
    CKP(uh_theta, CK_DBL), CKP(uh_cs, CK_DBL), CKP(uh_alpha_sigma, CK_DBL),
    CKP(uh_alpha_evals, CK_DBL), CKP(uh_maxevals, CK_INT), CKP(uh_mean, CK_INT),
    {"lower", CK_BOUND, CK_DARR, CK_N, CK_ANY, offsetof(struct cmaes_t, lb), 0, 0},
    {"upper", CK_BOUND, CK_DARR, CK_N, CK_ANY, offsetof(struct cmaes_t, ub), 0, 0},
    /* dynamic state: the ranges here, the relations between fields in state_consistent() */
    CKS(sigma, CK_DBL, CK_RANGE | CK_FINITE, DBL_TRUE_MIN, INFINITY),
    CKS(gen, CK_LONG, CK_RANGE, 0, INFINITY),
    CKS(fevals, CK_LONG, CK_RANGE, 0, INFINITY),
    CKS(nfail, CK_LONG, CK_RANGE, 0, INFINITY),
    CKS(eigen_gen, CK_LONG, CK_RANGE, 0, INFINITY),
    CKS(phase, CK_INT, CK_RANGE, PHASE_IDLE, PHASE_ASKED),
    CKS(round, CK_INT, CK_RANGE, 0, INFINITY),
    CKS(nre, CK_INT, CK_RANGE, 0, INFINITY),
    CKS(kev, CK_INT, CK_RANGE, 1, INFINITY),
    CKS(stop, CK_INT, CK_RANGE, 0, STOP_COUNT - 1),
    CKS(flatgens, CK_INT, CK_RANGE, 0, INFINITY),
    CKS(failgens, CK_INT, CK_RANGE, 0, INFINITY),
    CKS(nev, CK_INT, CK_RANGE, 0, INFINITY),
    CKS(nhist, CK_LONG, CK_RANGE, 0, INFINITY),
    CKS(nevals, CK_DBL, CK_RANGE, 1, INFINITY),
    CKS(sbar, CK_DBL, CK_FINITE, 0, 0),
    CKS(fbest, CK_DBL, CK_RANGE, -INFINITY, INFINITY),
    CKS(gbest, CK_DBL, CK_ANY, 0, 0),
    CKS(gmed, CK_DBL, CK_ANY, 0, 0),
    CKS(gworst, CK_DBL, CK_ANY, 0, 0),
    {"rng", CK_STATE, CK_X64, CK_4, CK_ANY, offsetof(struct cmaes_t, rng.s), 0, 0},
    {"rng_spare", CK_STATE, CK_DBL, CK_1, CK_FINITE, offsetof(struct cmaes_t, rng.spare), 0, 0},
    {"rng_has_spare", CK_STATE, CK_INT, CK_1, CK_RANGE, offsetof(struct cmaes_t, rng.has_spare), 0, 1},
    /* distribution and population */
    CKA(m, CK_DARR, CK_N, CK_FINITE), CKA(pc, CK_DARR, CK_N, CK_FINITE),
    CKA(ps, CK_DARR, CK_N, CK_FINITE), CKA(C, CK_DARR, CK_NN, CK_FINITE),
    CKA(B, CK_DARR, CK_NN, CK_FINITE), CKA(D, CK_DARR, CK_N, CK_FINITE),
    CKA(xbest, CK_DARR, CK_N, CK_ANY),
    {"slot", CK_ARRAY, CK_IARR, CK_LAM, CK_RANGE, offsetof(struct cmaes_t, slot), SLOT_EMPTY, SLOT_FAILED},
    CKA(arz, CK_DARR, CK_LAMN, CK_FINITE), CKA(ary, CK_DARR, CK_LAMN, CK_FINITE),
    CKA(arxe, CK_DARR, CK_LAMN, CK_FINITE), CKA(arxr, CK_DARR, CK_LAMN, CK_FINITE),
    CKA(fit, CK_DARR, CK_LAM, CK_ANY), CKA(fitre, CK_DARR, CK_LAM, CK_ANY),
    CKA(evown, CK_IARR, CK_NEV, CK_EVOWN), CKA(evx, CK_DARR, CK_NEVN, CK_FINITE),
};
static const int ck_nfields = (int)(sizeof ck_fields / sizeof ck_fields[0]);

#undef CKP
#undef CKS
#undef CKA

/* values in a field of n dimensions, lambda candidates and nev points of the last ask */
static long ck_count(const ck_field *f, long n, long lam, long nev)
{
  switch (f->count) {
  case CK_4: return 4;
  case CK_N: return n;
  case CK_NN: return n * n;
  case CK_LAM: return lam;
  case CK_LAMN: return lam * n;
  case CK_NEV: return nev;
  case CK_NEVN: return nev * n;
  default: return 1;
  }
}

/* where a field's value lives: in *p (CK_PARAM), in *es, or where *es points */
static void *ck_where(const ck_field *f, cmaes_params *p, cmaes_t *es)
{
  if (f->group == CK_PARAM) return (char *)p + f->off;
  void *at = (char *)es + f->off;
  if (f->type == CK_DARR) return *(double **)at;
  if (f->type == CK_IARR) return *(int **)at;
  return at;
}

static void ck_put(osp_rec_writer *w, const ck_field *f, const void *v, long cnt)
{
  switch (f->type) {
  case CK_INT: osp_rec_put_1l(w, f->key, *(const int *)v); break;
  case CK_LONG: osp_rec_put_1l(w, f->key, *(const long *)v); break;
  case CK_DBL: osp_rec_put_1d(w, f->key, *(const double *)v); break;
  case CK_X64: osp_rec_put_x64(w, f->key, v, cnt); break;
  case CK_DARR: osp_rec_put_d(w, f->key, v, cnt); break;
  case CK_IARR: osp_rec_put_i(w, f->key, v, cnt); break;
  }
}

static void ck_get(osp_rec_reader *r, const ck_field *f, void *v, long cnt, long lam)
{
  switch (f->type) {
  case CK_INT: *(int *)v = (int)osp_rec_get_1l(r, f->key); break;
  case CK_LONG: *(long *)v = osp_rec_get_1l(r, f->key); break;
  case CK_DBL: *(double *)v = osp_rec_get_1d(r, f->key); break;
  case CK_X64:
    if (osp_rec_get(r, f->key, cnt) >= 0)
      for (long i = 0; i < cnt; i++) ((uint64_t *)v)[i] = osp_rec_next_x64(r);
    break;
  case CK_DARR: osp_rec_get_d(r, f->key, v, cnt); break;
  case CK_IARR:
    if (f->check & CK_EVOWN) osp_rec_get_i(r, f->key, v, cnt, 0, (int)(2 * lam - 1));
    else osp_rec_get_i(r, f->key, v, cnt, (int)f->lo, (int)f->hi);
    break;
  }
}

/* Read the fields of `group` (p for CK_PARAM, es otherwise), sizes n, lam. */
static void ck_read_group(osp_rec_reader *r, int group, cmaes_params *p, cmaes_t *es, long n, long lam)
{
  for (int k = 0; k < ck_nfields; k++) {
    const ck_field *f = &ck_fields[k];
    if (f->group != group) continue;
    ck_get(r, f, ck_where(f, p, es), ck_count(f, n, lam, es ? es->nev : 0), lam);
  }
}

static int all_finite(const double *v, long cnt)
{
  for (long i = 0; i < cnt; i++)
    if (!isfinite(v[i])) return 0;
  return 1;
}

/* A CK_STATE scalar's checks (ck_check) hold for its loaded value. */
static int ck_value_ok(const ck_field *f, cmaes_t *es)
{
  const void *v = ck_where(f, NULL, es);
  double x = f->type == CK_INT ? *(const int *)v : f->type == CK_LONG ? (double)*(const long *)v
           : f->type == CK_DBL ? *(const double *)v : 0.0;
  if ((f->check & CK_RANGE) && !(x >= f->lo && x <= f->hi)) return 0;
  if ((f->check & CK_FINITE) && !isfinite(x)) return 0;
  return 1;
}

/* The loaded state's counters: every field in its range, and the relations between them. */
static int state_consistent(cmaes_t *es, const cmaes_params *p)
{
  for (int k = 0; k < ck_nfields; k++)
    if (ck_fields[k].group == CK_STATE && !ck_value_ok(&ck_fields[k], es)) return 0;
  return es->nfail <= es->fevals && es->eigen_gen <= es->gen && es->round <= p->maxresample &&
         es->nre <= p->lambda && es->kev <= (p->uh ? p->uh_maxevals : 1) && es->nev <= es->evcap &&
         es->nhist <= es->gen && es->nevals <= p->uh_maxevals &&
         (es->rng.s[0] | es->rng.s[1] | es->rng.s[2] | es->rng.s[3]) != 0;
}

/* Every CK_FINITE array of the loaded state holds finite numbers only. */
static int arrays_finite(cmaes_t *es, long n, long lam)
{
  for (int k = 0; k < ck_nfields; k++) {
    const ck_field *f = &ck_fields[k];
    if (f->group == CK_ARRAY && f->type == CK_DARR && (f->check & CK_FINITE) &&
        !all_finite(ck_where(f, NULL, es), ck_count(f, n, lam, es->nev)))
      return 0;
  }
  return 1;
}

int cmaes_save(const cmaes_t *es, FILE *out)
{
  if (!es || !out) return OSP_ERROR(OSP_EINVAL, "cmaes_save: NULL argument");
  long n = es->p.n, lam = es->p.lambda;
  /* the history ring oldest first, gathered before anything is written */
  long nh = es->nhist < HIST_CAP ? es->nhist : HIST_CAP;
  double *hb = malloc((size_t)(nh ? nh : 1) * 2 * sizeof *hb);
  if (!hb) return OSP_ERROR(OSP_ENOMEM, "cmaes_save: out of memory");
  for (long i = 0; i < nh; i++) {
    hb[i] = ring_get(es->hbest, es->nhist - nh + i);
    hb[nh + i] = ring_get(es->hmed, es->nhist - nh + i);
  }
  osp_rec_writer wr, *w = &wr;
  osp_rec_writer_init(w, out);
  osp_rec_put_header(w, CKPT_MAGIC, CKPT_VERSION);
  /* the table only reads through these pointers */
  cmaes_t *st = (cmaes_t *)es;
  for (int k = 0; k < ck_nfields; k++) {
    const ck_field *f = &ck_fields[k];
    ck_put(w, f, ck_where(f, &st->p, st), ck_count(f, n, lam, es->nev));
  }
  osp_rec_put_d(w, "hbest", hb, nh);
  osp_rec_put_d(w, "hmed", hb + nh, nh);
  free(hb);
  if (osp_rec_put_trailer(w, "end")) return OSP_ERROR(OSP_EIO, "cmaes_save: write failed");
  return OSP_OK;
}

/* The whole of `in` in a NUL-terminated buffer (*buf, *len); a message on failure. */
static int read_all(FILE *in, char **buf_out, size_t *len_out)
{
  size_t cap = 1 << 16, len = 0;
  char *buf = malloc(cap + 1);
  if (!buf) return OSP_ERROR(OSP_ENOMEM, "cmaes_load: out of memory");
  for (;;) {
    if (len == cap) {
      if (cap >= CKPT_MAX_BYTES) {
        free(buf);
        return OSP_ERROR(OSP_EFORMAT, "cmaes checkpoint: larger than %zu bytes", CKPT_MAX_BYTES);
      }
      char *nb = realloc(buf, 2 * cap + 1);
      if (!nb) {
        free(buf);
        return OSP_ERROR(OSP_ENOMEM, "cmaes_load: out of memory");
      }
      buf = nb;
      cap *= 2;
    }
    size_t got = fread(buf + len, 1, cap - len, in);
    len += got;
    if (got == 0) break;
  }
  if (ferror(in)) {
    free(buf);
    return OSP_ERROR(OSP_EIO, "cmaes checkpoint: read error");
  }
  buf[len] = '\0';
  *buf_out = buf;
  *len_out = len;
  return OSP_OK;
}

#define LOADFAIL(...)                                                                          \
  do {                                                                                         \
    cmaes_free(&es);                                                                           \
    free(buf);                                                                                 \
    return OSP_ERROR(OSP_EFORMAT, __VA_ARGS__);                                                \
  } while (0)

int cmaes_load(FILE *in, cmaes_t **out)
{
  if (!out) return OSP_ERROR(OSP_EINVAL, "cmaes_load: no output pointer");
  *out = NULL;
  if (!in) return OSP_ERROR(OSP_EINVAL, "cmaes_load: no input");
  cmaes_t *es = NULL;
  char *buf = NULL;
  size_t len = 0;
  OSP_TRY(read_all(in, &buf, &len));
  if (memchr(buf, '\0', len)) LOADFAIL("cmaes checkpoint: binary data (not a checkpoint)");
  /* trailer "end <16 hex>\n" and checksum */
  const char *tr = NULL;
  if (len >= 21 && buf[len - 1] == '\n') {
    tr = buf + len - 21;
    if (tr != buf && tr[-1] != '\n') tr = NULL;
  }
  if (!tr || strncmp(tr, "end ", 4) != 0)
    LOADFAIL("cmaes checkpoint: truncated (no end record)");
  if (!osp_rec_sum_ok(tr + 4, buf, (size_t)(tr - buf)))
    LOADFAIL("cmaes checkpoint: checksum mismatch (corrupt file)");

  osp_rec_reader rd, *r = &rd;
  osp_rec_reader_init(r, buf, tr);
  if (!osp_rec_get_word(r, CKPT_MAGIC))
    LOADFAIL("cmaes checkpoint: not an ospack CMA-ES checkpoint");
  if (osp_rec_next_l(r) != CKPT_VERSION || r->bad)
    LOADFAIL("cmaes checkpoint: unsupported version");
  cmaes_params p;
  cmaes_params_default(&p, 1);
  ck_read_group(r, CK_PARAM, &p, NULL, 0, 0);
  if (r->bad) LOADFAIL("cmaes checkpoint: bad or missing record '%s'", r->key);
  if (p.n < 1 || p.n > 10000 || p.lambda < 2 || p.lambda > (1 << 20) || p.mu < 1 || p.mu > p.lambda ||
      (double)p.n * p.n > 1e8 || (double)p.lambda * p.n > 1e8 ||
      2.0 * p.lambda * (p.uh ? p.uh_maxevals : 1) * p.n > 1e8)
    LOADFAIL("cmaes checkpoint: impossible sizes n = %d, lambda = %d, mu = %d", p.n, p.lambda, p.mu);
  /* the records to come hold at least 2 n^2 + 4 lambda n values (C, B, arz, ary, arxe, arxr):
   * sizes the rest of the file cannot hold are refused before they are allocated */
  if (2.0 * p.n * p.n + 4.0 * p.lambda * p.n > (double)osp_rec_room(r))
    LOADFAIL("cmaes checkpoint: sizes n = %d, lambda = %d do not fit in the file (truncated or corrupt)",
             p.n, p.lambda);
  long n = p.n, lam = p.lambda;
  /* the bounds, into a holder that stands in for the state cmaes_init will make of them */
  struct cmaes_t hold = {.lb = malloc((size_t)n * sizeof(double)), .ub = malloc((size_t)n * sizeof(double))};
  if (!hold.lb || !hold.ub) {
    free(hold.lb);
    free(hold.ub);
    free(buf);
    return OSP_ERROR(OSP_ENOMEM, "cmaes_load: out of memory");
  }
  ck_read_group(r, CK_BOUND, NULL, &hold, n, lam);
  if (r->bad) {
    free(hold.lb);
    free(hold.ub);
    LOADFAIL("cmaes checkpoint: bad or missing record '%s'", r->key);
  }
  p.lower = hold.lb;
  p.upper = hold.ub;
  int st = check_params(&p);
  if (st == OSP_OK) st = cmaes_init(&es, &p);
  free(hold.lb);
  free(hold.ub);
  if (st != OSP_OK) {
    char msg[512];
    snprintf(msg, sizeof msg, "%s", osp_error_message());
    LOADFAIL("cmaes checkpoint: parameters rejected: %s", msg);
  }
  ck_read_group(r, CK_STATE, NULL, es, n, lam);
  if (r->bad) LOADFAIL("cmaes checkpoint: bad or missing record '%s'", r->key);
  if (!state_consistent(es, &p)) LOADFAIL("cmaes checkpoint: inconsistent counters or step size");
  ck_read_group(r, CK_ARRAY, NULL, es, n, lam);
  long nh = es->nhist < HIST_CAP ? es->nhist : HIST_CAP;
  double *hb = malloc((size_t)(nh ? nh : 1) * 2 * sizeof *hb);
  if (!hb) LOADFAIL("cmaes_load: out of memory");
  osp_rec_get_d(r, "hbest", hb, nh);
  osp_rec_get_d(r, "hmed", hb + nh, nh);
  for (long i = 0; i < nh && !r->bad; i++) {
    es->hbest[(es->nhist - nh + i) % HIST_CAP] = hb[i];
    es->hmed[(es->nhist - nh + i) % HIST_CAP] = hb[nh + i];
  }
  free(hb);
  if (r->bad) LOADFAIL("cmaes checkpoint: bad or missing record '%s'", r->key);
  if (!osp_rec_at_end(r)) LOADFAIL("cmaes checkpoint: unexpected data after the last record");
  if (!arrays_finite(es, n, lam)) LOADFAIL("cmaes checkpoint: non-finite distribution or population");
  for (long i = 0; i < n; i++)
    if (!(es->D[i] > 0)) LOADFAIL("cmaes checkpoint: non-positive axis length D[%ld]", i);
  for (long i = 0; i < n; i++)
    for (long k = 0; k < i; k++)
      if (es->C[i * n + k] != es->C[k * n + i]) LOADFAIL("cmaes checkpoint: covariance not symmetric");
  /* points handed out must be consistent with the pending slots */
  if (es->phase == PHASE_ASKED) {
    int want = 0;
    for (long j = 0; j < lam; j++)
      if (es->slot[j] == SLOT_PENDING) want += es->kev * (1 + (j < es->nre));
    if (want != es->nev) LOADFAIL("cmaes checkpoint: pending points do not match the population");
  }
  update_bd(es);
  free(buf);
  *out = es;
  return OSP_OK;
}
