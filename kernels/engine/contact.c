/** \file contact.c  Vectorised frictionless Hertz pair forces (see hertz.h for the law).
 *
 * Two levels of lists.  The neighbour list (cells.c) holds every pair within ri + rj + skin;
 * from it osp_contact_candidates keeps the pairs within ri + rj + skin2 (skin2 < skin, chosen
 * by sim.c from the spheres' speed: the "candidates", 1.5-2 times the overlapping pairs), and
 * osp_contact_forces_cached runs over the candidates only, step after step, until a sphere
 * has moved skin2/2 (sim.c decides).  A
 * candidate that does not overlap gets an exact zero force (the Hertz law vanishes with the
 * overlap), so no per-step test is needed and the result is the same, bit for bit, as over
 * the overlapping pairs alone.
 *
 * The candidate scan (pass A) runs `omp simd` over blocks of OSP_PAIR_BLOCK listed pairs (a
 * flag per pair, gathers of x y z r of both members), then compacts the block's candidates'
 * members with a scalar branch-free loop.  The force loop (pass B) works on a block of
 * candidates, ~48 flops with 4 sqrt and 3 divisions per pair (2 and 1 when every sphere has
 * the same radius and mass: kn and m* are then computed once), results to a block buffer in L1;
 * then S scatters them, +f on i and -f on j, in pair order.  A sphere's forces are thus summed
 * from 0 in the order of the pairs that hold it: first those where it is the second member
 * (they come earlier in the list, since i < j), then its own.
 *
 * Pass B has two forms.  Portable: `omp simd` with 16 gathers per pair from the system's
 * arrays (x y z r vx vy vz invm of both members).  With AVX-512: the eight values of each
 * sphere sit in one 64-byte row (one cache line; written by the sphere update in a step, or
 * packed here when the loop is called on its own), and eight pairs at a time load 16 rows and
 * transpose them in registers (24 shuffles per 8 x 8 block) instead of gathering 128 doubles
 * (the gathers were ~3/4 of the loop's time), prefetching the rows 32 candidates ahead
 * (unless osp_exec.contact_packed is 0: then the gathers run on AVX-512 too).  Both
 * forms do the same operations in the same order, so they agree bit for bit
 * (tests/test_contact.c): the build forbids the compiler's own contraction
 * (-ffp-contract=off), and the fused multiply-adds are written out, _mm512_fmadd_pd in the
 * AVX-512 body and fma() at the same places in the portable loop (one rounding each, so the
 * same bits on every build; where the target has no FMA instruction, fma() is a correctly
 * rounded library call, slow but the same value).  The squares and sqrt/division stay IEEE
 * (rsqrt14 + Newton steps was slower and less exact: perf/results/step-ceiling.md).
 *
 * Threads: thread t owns the spheres [s_t, s_t+1), chosen so that each has about the same
 * work (spheres and listed pairs weighted by their share of a step) and begins at a body
 * boundary (sim.c gives the thread the bodies too), and writes only their forces.  Its candidates are first its "cross"
 * pairs, those of lower threads whose second member it owns (earlier in pair order than all
 * its own; recomputed by it, with only their -f applied), then its own pairs, of which it skips
 * the -f on second members above its range (the next thread's cross pairs).  Every sphere
 * receives the same contributions in the same order as on one thread: the result does not
 * depend on the number of threads.  The thread plan (ranges and cross pairs) is made once per
 * neighbour build and thread count (and again when the threads' measured speeds move); it is
 * kept with the candidates and the packed rows in an osp_pairplan (contact.h), which the
 * simulation owns beside its neighbour list.
 */
#include "ospack/contact.h"

#include "ospack/alloc.h"
#include "ospack/error.h"

#include <math.h>
#include <stdlib.h>
#include "simd8.h"

/* pairs per block: the block's gathered data stay in L1 between its passes */
#define OSP_PAIR_BLOCK 256
/* share of a step's work that goes with the spheres rather than the pairs, for the thread
 * split (the body and sphere passes against the pair loop in `bench run` timers at 10,000
 * trimers: ~0.6) */
#ifndef OSP_SPLIT_SPHERE_SHARE
#define OSP_SPLIT_SPHERE_SHARE 0.6
#endif
/* candidates ahead whose rows the AVX-512 loop prefetches */
#ifndef OSP_PREFETCH
#define OSP_PREFETCH 32
#endif
#ifdef _OPENMP
#include <omp.h>
#endif

typedef struct pair_ctx {
  const double *restrict x, *restrict y, *restrict z, *restrict r;
  const double *restrict vx, *restrict vy, *restrict vz, *restrict invm;
  double *restrict fx, *restrict fy, *restrict fz;
  double lx, ly, ilx, ily, c43E, alpha;
  double *restrict pk; //!< [8 n] x y z r vx vy vz invm of each sphere: one cache line (AVX-512 path)
  int uniform;         //!< every sphere has the same radius and mass: kn and m* are kn0, ms0
  double kn0, ms0;
} pair_ctx;

static pair_ctx make_ctx(osp_system *s, const osp_pairplan *plan)
{
  pair_ctx c = {s->x, s->y, s->z, s->r, s->vx, s->vy, s->vz, s->invm, s->fx, s->fy, s->fz,
                s->periodic ? s->lx : 0.0, s->periodic ? s->ly : 0.0,
                s->periodic ? 1.0 / s->lx : 0.0, s->periodic ? 1.0 / s->ly : 0.0,
                (4.0 / 3.0) * s->hertz.E_star, s->hertz.alpha, NULL, plan->cuniform, 0.0, 0.0};
  if (c.uniform && s->nsph > 0) { /* the same expressions as per pair, on the same inputs */
    const double ri = s->r[0], rj = s->r[0], rc = ri + rj;
    c.kn0 = c.c43E * sqrt(ri * rj / rc);
    c.ms0 = 1.0 / (s->invm[0] + s->invm[0]);
  }
  return c;
}

/* Threads for a system of n spheres. */
int osp_contact_team_size(int n, int par_min)
{
#ifdef _OPENMP
  if (n > par_min) return omp_get_max_threads();
#endif
  (void)n;
  (void)par_min;
  return 1;
}

#ifdef __AVX512F__
/* Pass B on 8 pairs from the packed rows: the same operations, in the same order, as the
 * `omp simd` loop (the same fused multiply-adds, fma() there), so the two paths agree bit for
 * bit.  ~48 flops of which 6 fused, 16 rows of 64 B loaded per 8 pairs. */
static inline void force8(const pair_ctx *restrict c, const int *restrict ib, const int *restrict jb,
                          double *restrict fbx, double *restrict fby, double *restrict fbz)
{
  __m512d ri_[8], rj_[8], a[8], b[8];
  for (int k = 0; k < 8; k++) {
    ri_[k] = _mm512_load_pd(c->pk + 8 * (size_t)ib[k]);
    rj_[k] = _mm512_load_pd(c->pk + 8 * (size_t)jb[k]);
  }
  transpose8(ri_, a);
  transpose8(rj_, b);
  const __m512d zero = _mm512_setzero_pd();
  __m512d dx = _mm512_sub_pd(a[0], b[0]), dy = _mm512_sub_pd(a[1], b[1]), dz = _mm512_sub_pd(a[2], b[2]);
  dx = _mm512_fnmadd_pd(_mm512_set1_pd(c->lx),
                        _mm512_roundscale_pd(_mm512_mul_pd(dx, _mm512_set1_pd(c->ilx)), OSP_ROUND_NEAREST), dx);
  dy = _mm512_fnmadd_pd(_mm512_set1_pd(c->ly),
                        _mm512_roundscale_pd(_mm512_mul_pd(dy, _mm512_set1_pd(c->ily)), OSP_ROUND_NEAREST), dy);
  const __m512d rc = _mm512_add_pd(a[3], b[3]);
  const __m512d d2 = _mm512_fmadd_pd(dz, dz, _mm512_fmadd_pd(dy, dy, _mm512_mul_pd(dx, dx)));
  const __m512d d = _mm512_add_pd(_mm512_sqrt_pd(d2), _mm512_set1_pd(1e-300));
  const __m512d delta = _mm512_sub_pd(rc, d);
  const __m512d dp = _mm512_mask_blend_pd(_mm512_cmp_pd_mask(delta, zero, _CMP_GT_OQ), zero, delta);
  const __m512d inv_d = _mm512_div_pd(_mm512_set1_pd(1.0), d);
  __m512d vn = _mm512_fmadd_pd(_mm512_sub_pd(b[6], a[6]), dz,
                               _mm512_fmadd_pd(_mm512_sub_pd(b[5], a[5]), dy,
                                               _mm512_mul_pd(_mm512_sub_pd(b[4], a[4]), dx)));
  vn = _mm512_mul_pd(vn, inv_d);
  const __m512d kn = c->uniform ? _mm512_set1_pd(c->kn0)
                                : _mm512_mul_pd(_mm512_set1_pd(c->c43E),
                                                _mm512_sqrt_pd(_mm512_div_pd(_mm512_mul_pd(a[3], b[3]), rc)));
  const __m512d ms = c->uniform ? _mm512_set1_pd(c->ms0)
                                : _mm512_div_pd(_mm512_set1_pd(1.0), _mm512_add_pd(a[7], b[7]));
  const __m512d sd = _mm512_sqrt_pd(dp);
  __m512d f = _mm512_fmadd_pd(
      _mm512_mul_pd(kn, dp), sd,
      _mm512_mul_pd(_mm512_mul_pd(_mm512_set1_pd(c->alpha), _mm512_sqrt_pd(_mm512_mul_pd(_mm512_mul_pd(ms, kn), sd))),
                    vn));
  f = _mm512_maskz_mul_pd(_mm512_cmp_pd_mask(f, zero, _CMP_GT_OQ), f, inv_d);
  _mm512_storeu_pd(fbx, _mm512_mul_pd(f, dx));
  _mm512_storeu_pd(fby, _mm512_mul_pd(f, dy));
  _mm512_storeu_pd(fbz, _mm512_mul_pd(f, dz));
}
#endif

/* rint(v) for |v| < 2^51 in a form compilers vectorise without SSE4.1's round instruction
 * (the portable x86-64 build): adding and subtracting 1.5 2^52 rounds to an integer in the
 * current (nearest, ties to even) mode, the same value as rint for every v the minimum image
 * sees; only -0 comes out +0 (then dx = -0 - lx * 0 keeps its sign where rint's gives +0, a
 * difference in the sign of a zero, for two spheres both exactly at x = 0). */
static inline double round_nearest(double v)
{
#if defined(__x86_64__) && !defined(__SSE4_1__)
  const double big = 6755399441055744.0; /* 1.5 2^52 */
  return (v + big) - big;
#else
  return rint(v);
#endif
}

/* Pass B on np pairs (ib[q], jb[q]), `omp simd` over gathers from the arrays of the system:
 * the force on the first member, to fb.  `uniform` is a constant at each call (force_soa):
 * as a variable it is a branch in the loop, and GCC then vectorises nothing ("control flow
 * in loop"). */
static inline void force_soa_loop(const pair_ctx *restrict c, const int *restrict ib,
                                  const int *restrict jb, int np, double *restrict fbx,
                                  double *restrict fby, double *restrict fbz, const int uniform)
{
  const double *restrict x = c->x, *restrict y = c->y, *restrict z = c->z, *restrict r = c->r;
  const double *restrict vx = c->vx, *restrict vy = c->vy, *restrict vz = c->vz;
  const double *restrict invm = c->invm;
  const double lx = c->lx, ly = c->ly, ilx = c->ilx, ily = c->ily;
  const double c43E = c->c43E, alpha = c->alpha, kn0 = c->kn0, ms0 = c->ms0;
#pragma omp simd
  for (int q = 0; q < np; q++) {
    const int i = ib[q], j = jb[q];
    double dx = x[i] - x[j], dy = y[i] - y[j], dz = z[i] - z[j];
    dx = fma(-lx, round_nearest(dx * ilx), dx);
    dy = fma(-ly, round_nearest(dy * ily), dy);
    const double ri = r[i], rj = r[j], rc = ri + rj;
    const double d = sqrt(fma(dz, dz, fma(dy, dy, dx * dx))) + 1e-300; /* no 1/0 */
    const double delta = rc - d;
    const double dp = delta > 0.0 ? delta : 0.0;
    const double inv_d = 1.0 / d;
    /* closing speed along n = (xi - xj)/d */
    const double vn = fma(vz[j] - vz[i], dz, fma(vy[j] - vy[i], dy, (vx[j] - vx[i]) * dx)) * inv_d;
    const double kn = uniform ? kn0 : c43E * sqrt(ri * rj / rc);
    const double ms = uniform ? ms0 : 1.0 / (invm[i] + invm[j]);
    const double sd = sqrt(dp);
    const double f0 = fma(kn * dp, sd, alpha * sqrt(ms * kn * sd) * vn);
    /* 0 when apart (dp = 0) or pulling; the multiply outside the condition (the same bits as
     * f0 > 0 ? f0 * inv_d : 0, which GCC will not if-convert: a multiply under a condition
     * might raise an FP flag, and the loop stayed scalar, "control flow in loop") */
    const double f = (f0 > 0.0 ? f0 : 0.0) * inv_d;
    fbx[q] = f * dx;
    fby[q] = f * dy;
    fbz[q] = f * dz;
  }
}

static void force_soa(const pair_ctx *restrict c, const int *restrict ib, const int *restrict jb,
                      int np, double *restrict fbx, double *restrict fby, double *restrict fbz)
{
  if (c->uniform) force_soa_loop(c, ib, jb, np, fbx, fby, fbz, 1);
  else force_soa_loop(c, ib, jb, np, fbx, fby, fbz, 0);
}

#ifdef __AVX512F__
/* Pass B from the packed rows, 8 pairs at a time; the tail padded with its last pair. */
static void force_packed(const pair_ctx *restrict c, const int *restrict ib, const int *restrict jb,
                         int np, double *restrict fbx, double *restrict fby, double *restrict fbz)
{
  int q = 0;
  for (; q + 8 <= np; q += 8) {
    /* the rows OSP_PREFETCH candidates ahead: far second members miss the caches at 100,000
     * trimers (1.20x there with 32 ahead, 1.09x with 16; prefetching the scatter's force
     * entries too gave nothing); no change at 10,000 */
    if (q + OSP_PREFETCH + 8 <= np) {
      /* written out (as a loop with its bound test it took ~10 % of the force body's samples),
       * and only the second members' rows: the first members' come in order, and the
       * hardware prefetcher follows them (pair loop 1.08x at 10,000 trimers, 1.14x at 100,000) */
      const int *jp = jb + q + OSP_PREFETCH;
#define PF(k) _mm_prefetch((const char *)(c->pk + 8 * (size_t)jp[k]), _MM_HINT_T0)
      PF(0), PF(1), PF(2), PF(3), PF(4), PF(5), PF(6), PF(7);
#undef PF
    } else
      for (int k = q + OSP_PREFETCH; k < np; k++) _mm_prefetch((const char *)(c->pk + 8 * (size_t)jb[k]), _MM_HINT_T0);
    force8(c, ib + q, jb + q, fbx + q, fby + q, fbz + q);
  }
  if (q < np) {
    int it[8], jt[8];
    double tx[8], ty[8], tz[8];
    for (int k = 0; k < 8; k++) {
      it[k] = ib[q + k < np ? q + k : np - 1];
      jt[k] = jb[q + k < np ? q + k : np - 1];
    }
    force8(c, it, jt, tx, ty, tz);
    for (int k = 0; q + k < np; k++) {
      fbx[q + k] = tx[k];
      fby[q + k] = ty[k];
      fbz[q + k] = tz[k];
    }
  }
}
#endif

/* Forces of the np pairs (ib[q], jb[q]): +f on the first member when `first` is set, -f on
 * the second member when it is below jend. */
static void pair_block(const pair_ctx *restrict c, const int *restrict ib, const int *restrict jb,
                       int np, int first, int jend)
{
  double *restrict fx = c->fx, *restrict fy = c->fy, *restrict fz = c->fz;
  double fbx[OSP_PAIR_BLOCK], fby[OSP_PAIR_BLOCK], fbz[OSP_PAIR_BLOCK];
#ifdef __AVX512F__
  if (c->pk) force_packed(c, ib, jb, np, fbx, fby, fbz);
  else
#endif
    force_soa(c, ib, jb, np, fbx, fby, fbz);
  if (!first) { /* S on cross pairs: only the second members are this thread's */
    for (int q = 0; q < np; q++) {
      const int j = jb[q];
      if (j < jend) {
        fx[j] -= fbx[q];
        fy[j] -= fby[q];
        fz[j] -= fbz[q];
      }
    }
    return;
  }
  /* In pair order, straight read-modify-writes: no other pair of the block touches a first
   * member between its pairs (every second member j of the block's pairs is above its first
   * member, and the later first members are above i), so its sum rounds as if kept in a
   * register; keeping it in registers while it repeats ran 1.19x slower (the branch on "same
   * first member" follows the contacts' random count and mispredicts). */
  for (int q = 0; q < np; q++) {
    const int i = ib[q], j = jb[q];
    fx[i] += fbx[q];
    fy[i] += fby[q];
    fz[i] += fbz[q];
    if (j < jend) {
      fx[j] -= fbx[q];
      fy[j] -= fby[q];
      fz[j] -= fbz[q];
    }
  }
}

/* Pass A on np pairs (ib[q], jb[q]): append those within ri + rj + skin2 to (oi, oj). */
static int scan_block(const pair_ctx *restrict c, const int *restrict ib, const int *restrict jb,
                      int np, double skin2, int *restrict oi, int *restrict oj)
{
  const double *restrict x = c->x, *restrict y = c->y, *restrict z = c->z, *restrict r = c->r;
  const double lx = c->lx, ly = c->ly, ilx = c->ilx, ily = c->ily;
  int ov[OSP_PAIR_BLOCK];
#pragma omp simd
  for (int q = 0; q < np; q++) {
    const int i = ib[q], j = jb[q];
    double dx = x[i] - x[j], dy = y[i] - y[j], dz = z[i] - z[j];
    dx -= lx * rint(dx * ilx);
    dy -= ly * rint(dy * ily);
    const double rc = r[i] + r[j] + skin2;
    ov[q] = dx * dx + dy * dy + dz * dz < rc * rc;
  }
  int m = 0;
  for (int q = 0; q < np; q++) {
    oi[m] = ib[q];
    oj[m] = jb[q];
    m += ov[q];
  }
  return m;
}

/* Free the plan's per-thread arrays (ranges, speeds, candidate lists) and mark it absent. */
static void free_threads(osp_pairplan *plan)
{
  for (int t = 0; t < plan->cap_t; t++) {
    osp_free(&plan->ci[t]);
    osp_free(&plan->cj[t]);
  }
  free(plan->ci);
  free(plan->cj);
  free(plan->ccap);
  free(plan->cn);
  free(plan->cx);
  plan->ci = plan->cj = NULL;
  plan->ccap = NULL;
  plan->cn = plan->cx = NULL;
  osp_free(&plan->split);
  free(plan->speed);
  plan->speed = NULL;
  osp_free(&plan->xstart);
  plan->cap_t = 0;
  plan->nt = 0;
}

int osp_pairplan_create(osp_pairplan **out)
{
  *out = NULL;
  osp_pairplan *plan = calloc(1, sizeof *plan);
  if (!plan) return OSP_ERROR(OSP_ENOMEM, "out of memory for the pair loop's plan");
  plan->build = plan->cbuild = -1; /* made on no list yet */
  *out = plan;
  return OSP_OK;
}

void osp_pairplan_destroy(osp_pairplan **planp)
{
  osp_pairplan *plan = *planp;
  if (!plan) return;
  free_threads(plan);
  osp_free(&plan->xk);
  osp_free(&plan->pk);
  osp_free(&plan->pk2);
  free(plan);
  *planp = NULL;
}

size_t osp_pairplan_bytes(const osp_pairplan *plan)
{
  size_t b = plan->xcap * sizeof(int);
  for (int t = 0; t < plan->cap_t; t++) b += plan->ccap[t] * 2 * sizeof(int);
  b += (size_t)plan->cap_pk * (plan->pk2 ? 16 : 8) * sizeof(double);
  return b;
}

/* Thread ranges (by work, each beginning at a body boundary, so that a thread owns whole
 * bodies), each thread's cross pairs and room for its candidates, for nt
 * threads; OSP_ENOMEM (without a message: the caller reports it) when they cannot be
 * allocated. */
static int plan_threads(osp_pairplan *plan, const osp_neigh *nl, int nt, const osp_system *s)
{
  if (plan->nt == nt && plan->build == nl->builds && !plan->dirty) return OSP_OK;
  plan->dirty = 0;
  plan->nt = 0;
  const int n = nl->n;
  const long P = (long)nl->npairs;
  if (plan->cap_t < nt) {
    plan->speed_nt = 0; /* the speeds go with the old arrays */
    free_threads(plan);
    plan->ci = calloc((size_t)nt, sizeof *plan->ci);
    plan->cj = calloc((size_t)nt, sizeof *plan->cj);
    plan->ccap = calloc((size_t)nt, sizeof *plan->ccap);
    plan->cn = calloc((size_t)nt, sizeof *plan->cn);
    plan->cx = calloc((size_t)nt, sizeof *plan->cx);
    plan->split = osp_alloc((size_t)nt + 1, sizeof(int));
    plan->xstart = osp_alloc((size_t)nt + 1, sizeof(int));
    plan->speed = calloc((size_t)nt, sizeof *plan->speed);
    int ok = plan->ci && plan->cj && plan->ccap && plan->cn && plan->cx && plan->split && plan->xstart && plan->speed;
    plan->cap_t = ok ? nt : 0;
    if (!ok) return OSP_ENOMEM;
  }
  int *split = plan->split, *xs = plan->xstart;
  split[0] = 0;
  split[nt] = n;
  double wsum = 0.0;
  for (int t = 0; t < nt; t++) wsum += osp_pairplan_speed(plan, nt, t);
  /* shares of the step's work in proportion to the threads' speeds (equal until the
   * simulation measures them), the work counted as about OSP_SPLIT_SPHERE_SHARE of it per
   * sphere (the body and sphere passes) and the rest per listed pair (the pair loop); the
   * split changes which thread computes what, never a result */
  const double ws = OSP_SPLIT_SPHERE_SHARE / (n > 0 ? n : 1), wp = (1.0 - OSP_SPLIT_SPHERE_SHARE) / (P > 0 ? P : 1);
  double wcum = 0.0;
  for (int t = 1; t < nt; t++) { /* first sphere whose work before it reaches the share of threads < t */
    wcum += osp_pairplan_speed(plan, nt, t - 1);
    const double target = wcum / wsum;
    int lo = split[t - 1], hi = n;
    while (lo < hi) {
      int mid = lo + (hi - lo) / 2;
      if (ws * mid + wp * nl->start[mid] < target) lo = mid + 1;
      else hi = mid;
    }
    if (lo < n) lo = s->first[s->body[lo]]; /* back to the first sphere of its body */
    split[t] = lo > split[t - 1] ? lo : split[t - 1];
  }
  /* cross pairs: k < start[split[t]] with split[t] <= J[k] < split[t+1], in pair order */
  size_t cnt = 0;
  for (int t = 1; t < nt; t++)
    for (long k = 0; k < nl->start[split[t]]; k++)
      cnt += nl->list[k] >= split[t] && nl->list[k] < split[t + 1];
  if (cnt > plan->xcap) {
    osp_free(&plan->xk);
    plan->xk = osp_alloc(cnt + cnt / 8 + 64, sizeof(int));
    plan->xcap = plan->xk ? cnt + cnt / 8 + 64 : 0;
    if (!plan->xk) return OSP_ENOMEM;
  }
  xs[0] = xs[1] = 0;
  int q = 0;
  for (int t = 1; t < nt; t++) {
    for (long k = 0; k < nl->start[split[t]]; k++)
      if (nl->list[k] >= split[t] && nl->list[k] < split[t + 1]) plan->xk[q++] = (int)k;
    xs[t + 1] = q;
  }
  for (int t = 0; t < nt; t++) { /* room for every listed pair a thread scans */
    size_t need = (size_t)(xs[t + 1] - xs[t]) + (size_t)(nl->start[split[t + 1]] - nl->start[split[t]]);
    if (need > plan->ccap[t]) {
      osp_free(&plan->ci[t]);
      osp_free(&plan->cj[t]);
      size_t cap = need + need / 8 + 64;
      plan->ci[t] = osp_alloc(cap, sizeof(int));
      plan->cj[t] = osp_alloc(cap, sizeof(int));
      plan->ccap[t] = plan->ci[t] && plan->cj[t] ? cap : 0;
      if (!plan->ccap[t]) return OSP_ENOMEM;
    }
  }
  plan->nt = nt;
  plan->build = nl->builds;
  return OSP_OK;
}

/* Thread t's candidates: its cross pairs, then its own. */
static void scan_thread(const pair_ctx *c, const osp_neigh *nl, osp_pairplan *plan, int t, double skin2)
{
  const int *I = nl->pi, *J = nl->list;
  int *oi = plan->ci[t], *oj = plan->cj[t];
  int m = 0, ib[OSP_PAIR_BLOCK], jb[OSP_PAIR_BLOCK];
  const int x1 = plan->xstart[t + 1];
  for (int q = plan->xstart[t]; q < x1; q += OSP_PAIR_BLOCK) {
    const int np = q + OSP_PAIR_BLOCK < x1 ? OSP_PAIR_BLOCK : x1 - q;
    for (int p = 0; p < np; p++) {
      ib[p] = I[plan->xk[q + p]];
      jb[p] = J[plan->xk[q + p]];
    }
    m += scan_block(c, ib, jb, np, skin2, oi + m, oj + m);
  }
  plan->cx[t] = m;
  const long k1 = nl->start[plan->split[t + 1]];
  for (long kb = nl->start[plan->split[t]]; kb < k1; kb += OSP_PAIR_BLOCK) {
    const int np = (int)(kb + OSP_PAIR_BLOCK < k1 ? OSP_PAIR_BLOCK : k1 - kb);
    m += scan_block(c, I + kb, J + kb, np, skin2, oi + m, oj + m);
  }
  plan->cn[t] = m;
}

int osp_contact_candidates(osp_system *s, const osp_neigh *nl, osp_pairplan *plan, double skin2,
                           const osp_exec *ex)
{
  if (!(skin2 >= 0.0) || skin2 > nl->skin)
    return OSP_ERROR(OSP_EINVAL, "candidate skin %g m outside [0, the list's skin %g m]", skin2,
                     nl->skin);
  if (nl->n != s->nsph)
    return OSP_ERROR(OSP_EINVAL, "the neighbour list holds %d spheres, the system %d: rebuild it first",
                     nl->n, s->nsph);
  const int nt = osp_contact_team_size(s->nsph, ex->par_min);
  if (plan_threads(plan, nl, nt, s))
    return OSP_ERROR(OSP_ENOMEM, "out of memory for the pair loop's thread plan (%d threads)", nt);
#ifdef __AVX512F__
  if (plan->cap_pk < s->nsph) { /* the packed rows of the force loop */
    osp_free(&plan->pk);
    osp_free(&plan->pk2);
    plan->pk = osp_alloc(8 * ((size_t)s->nsph + s->nsph / 8 + 64), sizeof(double));
    plan->cap_pk = plan->pk ? s->nsph + s->nsph / 8 + 64 : 0;
    if (!plan->pk) return OSP_ERROR(OSP_ENOMEM, "out of memory for the packed rows of %d spheres", s->nsph);
  }
  if (nt > 1 && !plan->pk2) { /* a team's second set of rows (sim.c) */
    plan->pk2 = osp_alloc(8 * (size_t)plan->cap_pk, sizeof(double));
    if (!plan->pk2) return OSP_ERROR(OSP_ENOMEM, "out of memory for the packed rows of %d spheres", s->nsph);
  }
#endif
  const pair_ctx c = make_ctx(s, plan);
#pragma omp parallel num_threads(nt) if (nt > 1)
  {
#ifdef _OPENMP
    const int t = omp_get_thread_num(), team = omp_get_num_threads();
#else
    const int t = 0, team = 1;
#endif
    if (team == nt) scan_thread(&c, nl, plan, t, skin2);
    else if (t == 0) /* a smaller team than planned: thread 0 scans for all */
      for (int u = 0; u < nt; u++) scan_thread(&c, nl, plan, u, skin2);
  }
  int uniform = 1; /* one radius and one mass: the force loop then skips 1 sqrt and 2 divisions */
  for (int i = 1; i < s->nsph && uniform; i++) uniform = s->r[i] == s->r[0] && s->invm[i] == s->invm[0];
  plan->cuniform = uniform;
  plan->cskin = skin2;
  plan->cbuild = nl->builds;
  plan->nscan++;
  return OSP_OK;
}

/* The candidates (or their thread plan) were scanned from an older list, or for another system. */
static int candidates_stale(const osp_system *s, const osp_neigh *nl, const osp_pairplan *plan)
{
  return plan->cbuild != nl->builds || plan->build != nl->builds || nl->n != s->nsph;
}

int osp_contact_repartition(osp_system *s, const osp_neigh *nl, osp_pairplan *plan)
{
  if (candidates_stale(s, nl, plan))
    return OSP_ERROR(OSP_EINVAL, "the candidates to deal out again are older than the neighbour "
                                 "list: scan them first (osp_contact_candidates)");
  const int nt = plan->nt;
  if (nt <= 1 || !plan->dirty) return OSP_OK;
  /* every candidate in pair order: each thread's own, in thread order */
  size_t total = 0;
  for (int t = 0; t < nt; t++) total += (size_t)(plan->cn[t] - plan->cx[t]);
  int *gi = osp_alloc(total, sizeof(int)), *gj = osp_alloc(total, sizeof(int));
  if (!gi || !gj) {
    osp_free(&gi);
    osp_free(&gj);
    return OSP_ERROR(OSP_ENOMEM, "out of memory for the pair loop's new thread split");
  }
  size_t m = 0;
  for (int t = 0; t < nt; t++)
    for (int q = plan->cx[t]; q < plan->cn[t]; q++, m++) {
      gi[m] = plan->ci[t][q];
      gj[m] = plan->cj[t][q];
    }
  /* the ranges for the new speeds (and room: a thread's candidates are among its listed
   * pairs, cross and own, which the plan counts) */
  if (plan_threads(plan, nl, nt, s)) {
    osp_free(&gi);
    osp_free(&gj);
    plan->cbuild = -1; /* the old lists are gone: the next force loop refuses them */
    return OSP_ERROR(OSP_ENOMEM, "out of memory for the pair loop's thread plan (%d threads)", nt);
  }
  /* thread t: the cross pairs (first member below its range, second in it), then its own
   * (first member in its range), each in pair order, as a scan would deal them */
  size_t lo = 0;
  for (int t = 0; t < nt; t++) {
    const int s0 = plan->split[t], s1 = plan->split[t + 1];
    int *oi = plan->ci[t], *oj = plan->cj[t], c = 0;
    while (lo < total && gi[lo] < s0) lo++;
    for (size_t q = 0; q < lo; q++)
      if (gj[q] >= s0 && gj[q] < s1) {
        oi[c] = gi[q];
        oj[c++] = gj[q];
      }
    plan->cx[t] = c;
    for (size_t q = lo; q < total && gi[q] < s1; q++) {
      oi[c] = gi[q];
      oj[c++] = gj[q];
    }
    plan->cn[t] = c;
  }
  osp_free(&gi);
  osp_free(&gj);
  plan->nrepart++;
  return OSP_OK;
}

/* Thread t's forces: zero its spheres, then its cross and own candidates. */
static void force_thread(const pair_ctx *c, const osp_pairplan *plan, int t)
{
  const int s0 = plan->split[t], s1 = plan->split[t + 1];
  for (int i = s0; i < s1; i++) {
    c->fx[i] = 0.0;
    c->fy[i] = 0.0;
    c->fz[i] = 0.0;
  }
  const int *oi = plan->ci[t], *oj = plan->cj[t];
  const int cx = plan->cx[t], cn = plan->cn[t];
  for (int q = 0; q < cx; q += OSP_PAIR_BLOCK)
    pair_block(c, oi + q, oj + q, q + OSP_PAIR_BLOCK < cx ? OSP_PAIR_BLOCK : cx - q, 0, s1);
  for (int q = cx; q < cn; q += OSP_PAIR_BLOCK)
    pair_block(c, oi + q, oj + q, q + OSP_PAIR_BLOCK < cn ? OSP_PAIR_BLOCK : cn - q, 1, s1);
}

/* The packed rows of spheres [i0, i1). */
static void pack_rows(const pair_ctx *c, int i0, int i1)
{
  double *restrict pk = c->pk;
  for (int i = i0; i < i1; i++) {
    double *row = pk + 8 * (size_t)i;
    row[0] = c->x[i];
    row[1] = c->y[i];
    row[2] = c->z[i];
    row[3] = c->r[i];
    row[4] = c->vx[i];
    row[5] = c->vy[i];
    row[6] = c->vz[i];
    row[7] = c->invm[i];
  }
}

void osp_contact_forces_team(osp_system *s, const osp_pairplan *plan, const osp_exec *ex, int t,
                             int team, double *rows)
{
  const int nt = plan->nt, n = s->nsph;
  pair_ctx c = make_ctx(s, plan);
#ifdef __AVX512F__
  if (ex->contact_packed && plan->cap_pk >= n) c.pk = rows ? rows : plan->pk;
#else
  (void)ex;
#endif
  if (c.pk && !rows) {
    pack_rows(&c, (int)((long)n * t / team), (int)((long)n * (t + 1) / team));
    if (team > 1) {
#pragma omp barrier
    }
  }
  if (team == nt) force_thread(&c, plan, t);
  else if (t == 0) /* a team other than the one planned for: thread 0 does every share */
    for (int u = 0; u < nt; u++) force_thread(&c, plan, u);
}

int osp_contact_forces_cached(osp_system *s, const osp_neigh *nl, const osp_pairplan *plan,
                              const osp_exec *ex)
{
  if (candidates_stale(s, nl, plan))
    return OSP_ERROR(OSP_EINVAL, "the pair loop's candidates are older than the neighbour list: "
                                 "scan them first (osp_contact_candidates)");
  const int nt = plan->nt;
  if (nt <= 1) {
    osp_contact_forces_team(s, plan, ex, 0, 1, NULL);
    return OSP_OK;
  }
#pragma omp parallel num_threads(nt)
  {
#ifdef _OPENMP
    osp_contact_forces_team(s, plan, ex, omp_get_thread_num(), omp_get_num_threads(), NULL);
#endif
  }
  return OSP_OK;
}

int osp_contact_forces(osp_system *s, const osp_neigh *nl, osp_pairplan *plan, const osp_exec *ex)
{
  OSP_TRY(osp_contact_candidates(s, nl, plan, 0.0, ex));
  return osp_contact_forces_cached(s, nl, plan, ex);
}
