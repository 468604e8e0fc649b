/** \file union.c  Exact volume, first and second moments of a union of overlapping spheres.
 *
 * Theory.  For a body B with outward surface normal n the divergence theorem gives
 *     V          = 1/3 ∮ x·n dA,
 *     ∫ x_a dV   = 1/4 ∮ x_a (x·n) dA,          (div(x_a x) = 4 x_a)
 *     ∫ x_a x_b dV = 1/5 ∮ x_a x_b (x·n) dA,    (div(x_a x_b x) = 5 x_a x_b)
 * with x measured from any fixed origin.  The surface of a union of spheres is the part of
 * each sphere i that no other sphere covers.  On sphere i (centre c, radius r) a point is
 * x = c + r n with |n| = 1 and dA = r^2 dΩ, so every integrand is a polynomial of degree <= 3
 * in n, and everything follows from the 20 moments of the exposed solid angle E_i:
 *     T0 = ∫_E dΩ,  T1_a = ∫_E n_a dΩ,  T2_ab = ∫_E n_a n_b dΩ,  T3_abc = ∫_E n_a n_b n_c dΩ.
 * Then (c relative to the origin)
 *     V_i   = r^2/3 (r T0 + c·T1)
 *     F_i,a = r^2/4 (c_a (c·T1) + r c_a T0 + r (T2 c)_a + r^2 T1_a)
 *     S_i,ab = r^2/5 (c_a c_b (c·T1 + r T0) + r c_a ((T2 c)_b + r T1_b) + r c_b ((T2 c)_a + r T1_a)
 *                     + r^2 ((T3 c)_ab + r T2_ab)).
 *
 * Covered parts.  Another sphere j at distance d covers the cap n·u_j > cos β_j of sphere i,
 * u_j = (c_j - c_i)/d, cos β_j = (r_i^2 + d^2 - r_j^2)/(2 r_i d) (β from a Kahan-Heron
 * triangle area, so tiny caps keep full relative accuracy).  If d + r_i <= r_j sphere i is
 * buried (of two identical spheres the lower index is kept); if d + r_j <= r_i or
 * d >= r_i + r_j there is no cap.  A cap inside another cap is dropped.
 *
 * Quadrature.  Sphere i is parametrised by the polar angle θ about an axis p and the azimuth
 * φ.  On the latitude circle θ, cap j (polar angle α_j, azimuth φ_j of its axis) covers the
 * arc |φ - φ_j| < ψ_j with tan(ψ_j/2) = sqrt(P/Q),
 *     P = sin((β+θ-α)/2) sin((β-θ+α)/2),   Q = sin((θ+α+β)/2) sin((θ+α-β)/2)
 * (P <= 0: nothing covered; Q <= 0: the whole circle).  This form has no cancellation near
 * tangency and stays exact for a cap axis at the pole (sin α = 0).  The exposed set on the
 * circle is the complement of the union of the arcs; the φ-integrals of 1, cos, sin, ...,
 * sin^3 over it are analytic.  The remaining θ-integrand is analytic except at
 *   - the latitudes where a cap boundary touches the circle, |α_j - β_j| and
 *     min(α_j + β_j, 2π - α_j - β_j) (square-root behaviour), and
 *   - the polar angles of the intersection points of two cap boundaries (kinks),
 * each dropped when the point lies strictly inside a third cap (no change there).  Between
 * breakpoints a <= θ <= b the substitution θ = (a+b)/2 - (b-a)/2 cos u, u in [0, π], makes the
 * integrand analytic in u (sqrt(θ - a) ∝ sin(u/2)), and Gauss–Legendre panels in u converge
 * exponentially.  Each panel is compared with its two halves; a panel whose halves disagree
 * with it by more than its share of the tolerance is bisected (at most max_depth times).
 * The polar axis p is chosen from a fixed set of directions to stay far from every cap
 * boundary, so no breakpoint crowds a pole.
 *
 * Error bound.  The accepted value on a panel is the sum of its halves; its error is taken as
 * |G(panel) - G(halves)| (the error of the coarser rule, which for an analytic integrand
 * exceeds the error of the finer one by orders of magnitude), mapped into volume units and
 * summed over panels and spheres, plus a rounding term.  This rests on the breakpoint list
 * being complete: with a kink left inside a panel the Gauss error oscillates with the kink's
 * position, coarse and fine rules can agree by accident, and an error of ~1e-9 goes unseen
 * (the tests catch exactly that when the intersection breakpoints are removed).  Tolerance: rel_tol
 * times a lower bound of the union volume (the larger of the biggest sphere and the Bonferroni
 * bound Σ V_i - Σ V_ij).
 *
 * Cost: per sphere with m caps, O(m^3) for breakpoints (pruning), then about
 * (pieces) x 3 x order integrand evaluations of O(m log m) each.  Spheres are independent
 * (OpenMP over spheres); the per-sphere sums are added in index order, so the result does not
 * depend on the number of threads. */
#include "ospack/shape.h"

#include "ospack/alloc.h"
#include "ospack/error.h"
#include "ospack/real.h"
#include "ospack/vec3.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#define NMOM 20 /* exposed solid-angle moments: 1 + 3 + 6 + 10 */
#define ORDER_MAX 64
#define DEPTH_MAX 60
#define PANELS_MAX 4096 /* bisections of one piece before the rest is accepted as it is */
#define TWO_PI (2.0 * OSP_PI)

/* ---------------------------------------------------------------------------------------- */
/* Gauss–Legendre rule on [-1, 1] (Newton on the three-term recurrence) */

typedef struct gl_rule {
  int n;
  double x[ORDER_MAX], w[ORDER_MAX];
} gl_rule;

static void gl_init(gl_rule *g, int n)
{
  g->n = n;
  for (int i = 0; i < (n + 1) / 2; i++) {
    double z = cos(OSP_PI * (i + 0.75) / (n + 0.5)), pp = 1, z1;
    for (int it = 0; it < 100; it++) {
      double p1 = 1, p2 = 0;
      for (int j = 1; j <= n; j++) {
        double p3 = p2;
        p2 = p1;
        p1 = ((2.0 * j - 1.0) * z * p2 - (j - 1.0) * p3) / j;
      }
      pp = n * (z * p1 - p2) / (z * z - 1.0);
      z1 = z;
      z = z1 - p1 / pp;
      if (fabs(z - z1) < 1e-16) break;
    }
    g->x[i] = -z;
    g->x[n - 1 - i] = z;
    g->w[i] = g->w[n - 1 - i] = 2.0 / ((1.0 - z * z) * pp * pp);
  }
}

/* ---------------------------------------------------------------------------------------- */
/* per-sphere data */

typedef struct cap {
  double u[3];             /* axis, global frame */
  double beta;             /* angular radius */
  double alpha;            /* polar angle of the axis in the local frame */
  double phi0, cphi, sphi; /* azimuth of the axis, its cos and sin */
  double sA, cA, sB, cB;   /* sin/cos of (β-α)/2 and (β+α)/2 */
} cap;

typedef struct arc {
  double s, e;           /* start and end azimuth, s in [0, 2π), e > s */
  double cs, ss, ce, se; /* cos/sin at s and e */
} arc;

typedef struct scratch {
  cap *caps, *act; /* all caps of the sphere; those active on the current piece */
  arc *arcs, *merged;
  int *drop;
  double *bp; /* breakpoints */
  size_t bpcap;
  long evals, pieces;
  int depth;
} scratch;

/* Antiderivatives of 1, c, s, cc, cs, ss, ccc, ccs, css, sss (c = cos φ, s = sin φ). */
static void antider(double phi, double c, double s, double *F)
{
  F[0] = phi;
  F[1] = s;
  F[2] = -c;
  F[3] = 0.5 * (phi + s * c);
  F[4] = 0.5 * s * s;
  F[5] = 0.5 * (phi - s * c);
  F[6] = s - s * s * s / 3.0;
  F[7] = -c * c * c / 3.0;
  F[8] = s * s * s / 3.0;
  F[9] = -c + c * c * c / 3.0;
}

/* φ-integrals J[10] over the exposed part of the latitude circle θ (h = θ/2). */
static void phi_integrals(const cap *caps, int m, double theta, arc *arcs, arc *mg, double *J)
{
  double sh = sin(0.5 * theta), ch = cos(0.5 * theta);
  int na = 0;
  for (int k = 0; k < 10; k++)
    J[k] = 0;
  for (int j = 0; j < m; j++) {
    const cap *q = &caps[j];
    double Q = (q->sB * ch + q->cB * sh) * (sh * q->cA - ch * q->sA);
    if (Q <= 0) return; /* the whole circle is covered */
    double P = (q->sA * ch + q->cA * sh) * (q->sB * ch - q->cB * sh);
    if (P <= 0) continue; /* nothing covered */
    double psi = 2.0 * atan2(sqrt(P), sqrt(Q));
    double cpsi = (Q - P) / (Q + P), spsi = 2.0 * sqrt(P * Q) / (Q + P);
    arc *a = &arcs[na++];
    a->s = q->phi0 - psi;
    if (a->s < 0) a->s += TWO_PI;
    if (a->s < 0) a->s += TWO_PI;
    a->e = a->s + 2.0 * psi;
    a->cs = q->cphi * cpsi + q->sphi * spsi;
    a->ss = q->sphi * cpsi - q->cphi * spsi;
    a->ce = q->cphi * cpsi - q->sphi * spsi;
    a->se = q->sphi * cpsi + q->cphi * spsi;
  }
  if (na == 0) {
    J[0] = TWO_PI;
    J[3] = OSP_PI;
    J[5] = OSP_PI;
    return;
  }
  /* insertion sort on the start angle */
  for (int k = 1; k < na; k++) {
    arc t = arcs[k];
    int l = k - 1;
    while (l >= 0 && arcs[l].s > t.s) {
      arcs[l + 1] = arcs[l];
      l--;
    }
    arcs[l + 1] = t;
  }
  int nm = 0;
  mg[nm++] = arcs[0];
  for (int k = 1; k < na; k++) {
    arc *cur = &mg[nm - 1];
    if (arcs[k].s <= cur->e) {
      if (arcs[k].e > cur->e) {
        cur->e = arcs[k].e;
        cur->ce = arcs[k].ce;
        cur->se = arcs[k].se;
      }
    } else
      mg[nm++] = arcs[k];
  }
  /* wrap-around: the last interval may reach past 2π into the first ones */
  int first = 0;
  arc *last = &mg[nm - 1];
  while (first < nm - 1 && last->e >= mg[first].s + TWO_PI) {
    if (mg[first].e + TWO_PI > last->e) {
      last->e = mg[first].e + TWO_PI;
      last->ce = mg[first].ce;
      last->se = mg[first].se;
    }
    first++;
  }
  if (last->e - mg[first].s >= TWO_PI) return; /* covered all round */
  double Fa[10], Fb[10];
  for (int k = first; k < nm; k++) {
    const arc *a = &mg[k];
    double s_next, c_next, sn_next;
    if (k + 1 < nm) {
      s_next = mg[k + 1].s;
      c_next = mg[k + 1].cs;
      sn_next = mg[k + 1].ss;
    } else {
      s_next = mg[first].s + TWO_PI;
      c_next = mg[first].cs;
      sn_next = mg[first].ss;
    }
    if (s_next <= a->e) continue;
    antider(a->e, a->ce, a->se, Fa);
    antider(s_next, c_next, sn_next, Fb);
    for (int l = 0; l < 10; l++)
      J[l] += Fb[l] - Fa[l];
  }
}

/* The 20 local moments of the exposed solid angle at polar angle θ (times sin θ). */
static void latitude_moments(const cap *caps, int m, double theta, arc *arcs, arc *mg, double *M)
{
  double J[10];
  phi_integrals(caps, m, theta, arcs, mg, J);
  double s = sin(theta), c = cos(theta);
  double s2 = s * s, s3 = s2 * s, s4 = s3 * s, c2 = c * c;
  M[0] = s * J[0];
  M[1] = s2 * J[1];
  M[2] = s2 * J[2];
  M[3] = s * c * J[0];
  M[4] = s3 * J[3];          /* xx */
  M[5] = s3 * J[4];          /* xy */
  M[6] = s2 * c * J[1];      /* xz */
  M[7] = s3 * J[5];          /* yy */
  M[8] = s2 * c * J[2];      /* yz */
  M[9] = s * c2 * J[0];      /* zz */
  M[10] = s4 * J[6];         /* xxx */
  M[11] = s4 * J[7];         /* xxy */
  M[12] = s3 * c * J[3];     /* xxz */
  M[13] = s4 * J[8];         /* xyy */
  M[14] = s3 * c * J[4];     /* xyz */
  M[15] = s2 * c2 * J[1];    /* xzz */
  M[16] = s4 * J[9];         /* yyy */
  M[17] = s3 * c * J[5];     /* yyz */
  M[18] = s2 * c2 * J[2];    /* yzz */
  M[19] = s * c2 * c * J[0]; /* zzz */
}

typedef struct piece_ctx {
  const cap *caps;
  int m;
  double mid, hw; /* θ = mid - hw cos u */
  const gl_rule *g;
  scratch *sc;
} piece_ctx;

/* Gauss–Legendre panel [u0, u1] of the substituted integrand. */
static void panel(const piece_ctx *pc, double u0, double u1, double *out)
{
  double M[NMOM];
  double um = 0.5 * (u0 + u1), uh = 0.5 * (u1 - u0);
  for (int k = 0; k < NMOM; k++)
    out[k] = 0;
  for (int q = 0; q < pc->g->n; q++) {
    double u = um + uh * pc->g->x[q];
    double theta = pc->mid - pc->hw * cos(u);
    double wq = pc->g->w[q] * uh * pc->hw * sin(u);
    latitude_moments(pc->caps, pc->m, theta, pc->sc->arcs, pc->sc->merged, M);
    for (int k = 0; k < NMOM; k++)
      out[k] += wq * M[k];
  }
  pc->sc->evals += pc->g->n;
}

typedef struct seg {
  double u0, u1, tol;
  int depth;
  double val[NMOM];
} seg;

/* Adaptive integration of one smooth θ-piece; adds into T, returns the error estimate in
 * volume units (wscale converts a moment difference into a volume difference). */
static double integrate_piece(const piece_ctx *pc, double tol, double wscale, int max_depth,
                              double *T, double *err_round)
{
  seg stack[DEPTH_MAX + 2];
  int top = 0;
  long npanel = 0;
  double err = 0;
  stack[0].u0 = 0;
  stack[0].u1 = OSP_PI;
  stack[0].tol = tol;
  stack[0].depth = 0;
  panel(pc, 0, OSP_PI, stack[0].val);
  top = 1;
  while (top > 0) {
    seg s = stack[--top];
    double um = 0.5 * (s.u0 + s.u1), L[NMOM], R[NMOM], diff = 0;
    panel(pc, s.u0, um, L);
    panel(pc, um, s.u1, R);
    for (int k = 0; k < NMOM; k++) {
      double d = fabs(s.val[k] - (L[k] + R[k]));
      if (d > diff) diff = d;
    }
    double e = wscale * diff;
    /* rounding level: the φ-integrals carry an absolute error of a few ε x 2π whatever the
     * exposed length, so the floor scales with the panel's θ-width, not with its value */
    double dtheta = pc->hw * (cos(s.u0) - cos(s.u1));
    double floor_ = 64.0 * DBL_EPSILON * wscale * 4.0 * OSP_PI * fabs(dtheta);
    npanel++;
    if (e <= s.tol || e <= floor_ || s.depth >= max_depth || top + 2 > DEPTH_MAX + 1 ||
        npanel > PANELS_MAX) {
      for (int k = 0; k < NMOM; k++)
        T[k] += L[k] + R[k];
      if (e > s.tol && e <= floor_)
        *err_round += e; /* at the rounding level */
      else
        err += e;
      if (s.depth > pc->sc->depth) pc->sc->depth = s.depth;
    } else {
      seg *a = &stack[top++], *b = &stack[top++];
      a->u0 = um;
      a->u1 = s.u1;
      a->tol = 0.5 * s.tol;
      a->depth = s.depth + 1;
      memcpy(a->val, R, sizeof R);
      b->u0 = s.u0;
      b->u1 = um;
      b->tol = 0.5 * s.tol;
      b->depth = s.depth + 1;
      memcpy(b->val, L, sizeof L);
    }
  }
  return err;
}

static int cmp_double(const void *a, const void *b)
{
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* Is unit vector v strictly inside any cap other than skip1, skip2 (by margin)? */
static int buried_point(const cap *caps, int m, const double *v, int skip1, int skip2)
{
  for (int l = 0; l < m; l++) {
    if (l == skip1 || l == skip2) continue;
    if (osp_angle3(v, caps[l].u) < caps[l].beta - 1e-9) return 1;
  }
  return 0;
}

static int push_bp(scratch *sc, size_t *nb, double t)
{
  if (*nb >= sc->bpcap) {
    size_t nc = sc->bpcap * 2 + 16;
    double *nbp = osp_alloc(nc, sizeof *nbp);
    if (!nbp) return -1;
    if (*nb) memcpy(nbp, sc->bp, *nb * sizeof *nbp);
    osp_free(&sc->bp);
    sc->bp = nbp;
    sc->bpcap = nc;
  }
  sc->bp[(*nb)++] = t;
  return 0;
}

/* Candidate polar axes: the coordinate axes, then a Fibonacci set on the upper hemisphere. */
#define NAXES 35
static void axis_candidate(int k, double *p)
{
  if (k < 3) {
    p[0] = p[1] = p[2] = 0;
    p[k] = 1;
    return;
  }
  int j = k - 3, nf = NAXES - 3;
  double z = 1.0 - (j + 0.5) / nf;                            /* (0, 1) */
  double rho = sqrt(1.0 - z * z), ph = j * 2.399963229728653; /* golden angle */
  p[0] = rho * cos(ph);
  p[1] = rho * sin(ph);
  p[2] = z;
}

/* The spheres of one union computation (centres about the working origin) and the settings
 * of its quadrature: the inputs every sphere's contribution shares. */
typedef struct union_in {
  int n;
  const double (*c)[3];
  const double *r;
  const gl_rule *g;
  double tol_i; /* quadrature tolerance of one sphere, volume units */
  int max_depth;
  int fixed_axis; /* 1: polar axis z for every sphere (tests) */
} union_in;

/* What one sphere adds to the union: its exposed surface's share of V, ∫x, ∫xx, and the
 * quadrature and rounding error bounds (volume units). */
typedef struct sphere_out {
  double vol, first[3], second[9], err, err_round;
} sphere_out;

/* Caps that the other spheres cut from sphere i, into caps[]; returns their number, or -1
 * when sphere i is buried in another one (nothing of it is exposed). */
static int sphere_caps(const union_in *in, int i, cap *caps)
{
  const double(*c)[3] = in->c;
  const double *r = in->r, *ci = c[i];
  double ri = r[i];
  int m = 0;
  for (int j = 0; j < in->n; j++) {
    if (j == i || !(r[j] > 0)) continue;
    double dv[3] = {c[j][0] - ci[0], c[j][1] - ci[1], c[j][2] - ci[2]};
    double d = osp_norm3(dv);
    double rj = r[j];
    if (d >= ri + rj) continue; /* apart or touching from outside */
    if (d + ri <= rj) {         /* i inside j */
      if (d + rj <= ri) {       /* identical: keep the lower index */
        if (j < i) return -1;
        continue;
      }
      return -1;
    }
    if (d + rj <= ri) continue; /* j inside i: no cap */
    cap *q = &caps[m++];
    for (int k = 0; k < 3; k++)
      q->u[k] = dv[k] / d;
    q->beta = osp_triangle_angle(ri, d, rj);
  }
  return m;
}

/* Drop caps contained in another cap (of identical caps the first is kept); drop[] is m
 * ints of scratch.  Returns the number kept, at the front of caps[] in their order. */
static int drop_nested_caps(cap *caps, int m, int *drop)
{
  for (int k = 0; k < m; k++) {
    drop[k] = 0;
    for (int j = 0; j < m; j++) {
      if (j == k) continue;
      double gam = osp_angle3(caps[j].u, caps[k].u);
      if (gam + caps[k].beta <= caps[j].beta) {
        int mutual = gam + caps[j].beta <= caps[k].beta;
        if (mutual && j > k) continue;
        drop[k] = 1;
        break;
      }
    }
  }
  int keep = 0;
  for (int k = 0; k < m; k++)
    if (!drop[k]) caps[keep++] = caps[k];
  return keep;
}

/* Polar axis p far from every cap boundary (and from the antipode): the candidate whose
 * smallest angular distance to a boundary is largest; z when fixed_axis is set. */
static void choose_axis(const cap *caps, int m, int fixed_axis, double p[3])
{
  double best = -1;
  p[0] = 0;
  p[1] = 0;
  p[2] = 1;
  for (int k = 0; k < (fixed_axis ? 0 : NAXES); k++) {
    double a[3], score = 1e300;
    axis_candidate(k, a);
    for (int j = 0; j < m && score > best; j++) {
      double gam = osp_angle3(a, caps[j].u), b = caps[j].beta;
      double d1 = fabs(gam - b), d2 = fabs(OSP_PI - gam - b);
      if (d1 < score) score = d1;
      if (d2 < score) score = d2;
    }
    if (score > best) {
      best = score;
      memcpy(p, a, sizeof a);
    }
  }
}

/* Local frame with e3 = p: rows of E are e1, e2, e3 in the global frame. */
static void local_frame(const double p[3], double E[3][3])
{
  double t[3] = {1, 0, 0};
  if (fabs(p[0]) > 0.6) {
    t[0] = 0;
    t[1] = 1;
  }
  double pt = osp_dot3(t, p);
  for (int k = 0; k < 3; k++)
    t[k] -= pt * p[k];
  double tn = osp_norm3(t);
  for (int k = 0; k < 3; k++)
    E[0][k] = t[k] / tn;
  osp_cross3(p, E[0], E[1]);
  memcpy(E[2], p, 3 * sizeof *p);
}

/* Each cap's axis in the local frame: polar angle α, azimuth φ0 (with its cos and sin), and
 * the half-angle sines and cosines of the latitude-circle formulas. */
static void caps_to_local(cap *caps, int m, const double E[3][3])
{
  for (int j = 0; j < m; j++) {
    cap *q = &caps[j];
    double x = osp_dot3(q->u, E[0]), y = osp_dot3(q->u, E[1]), z = osp_dot3(q->u, E[2]);
    double rho = hypot(x, y);
    q->alpha = atan2(rho, z);
    if (rho > 0) {
      q->cphi = x / rho;
      q->sphi = y / rho;
    } else {
      q->cphi = 1;
      q->sphi = 0;
    }
    q->phi0 = atan2(q->sphi, q->cphi);
    double A = 0.5 * (q->beta - q->alpha), B = 0.5 * (q->beta + q->alpha);
    q->sA = sin(A);
    q->cA = cos(A);
    q->sB = sin(B);
    q->cB = cos(B);
  }
}

/* Breakpoints where a cap boundary touches a latitude circle (|α - β| and
 * min(α + β, 2π - α - β)), unless the touching point is buried in another cap.  Appends to
 * sc->bp; returns 0 or -1 (no memory). */
static int touch_breakpoints(scratch *sc, int m, const double E[3][3], size_t *nb)
{
  for (int j = 0; j < m; j++) {
    const cap *q = &sc->caps[j];
    double al = q->alpha, be = q->beta, sal = sin(al);
    double tops[2] = {fabs(al - be), fmin(al + be, TWO_PI - al - be)};
    for (int s = 0; s < 2; s++) {
      double th = tops[s];
      if (sal > 1e-9) {
        /* the touching point lies on the meridian of the cap axis or its opposite */
        double ph_c = q->cphi, ph_s = q->sphi;
        int opposite = (s == 0) ? (be > al) : (al + be > OSP_PI);
        if (opposite) {
          ph_c = -ph_c;
          ph_s = -ph_s;
        }
        double v[3];
        for (int k = 0; k < 3; k++)
          v[k] = sin(th) * (ph_c * E[0][k] + ph_s * E[1][k]) + cos(th) * E[2][k];
        if (buried_point(sc->caps, m, v, j, -1)) continue;
      }
      if (push_bp(sc, nb, th)) return -1;
    }
  }
  return 0;
}

/* Breakpoints at the polar angles of the intersection points of two cap boundaries (kinks),
 * unless the point is buried in a third cap.  Appends to sc->bp; returns 0 or -1. */
static int crossing_breakpoints(scratch *sc, int m, const double E[3][3], size_t *nb)
{
  for (int j = 0; j < m; j++) {
    for (int k = j + 1; k < m; k++) {
      const cap *a = &sc->caps[j], *b = &sc->caps[k];
      double gam = osp_angle3(a->u, b->u);
      if (gam < 1e-12 || gam > OSP_PI - 1e-12) continue; /* coaxial circles */
      if (gam < fabs(a->beta - b->beta) - 1e-14 || gam > a->beta + b->beta + 1e-14 ||
          a->beta + b->beta + gam > TWO_PI + 1e-14)
        continue;
      double sg = sin(gam), cg = cos(gam);
      double cosA = (cos(b->beta) - cos(a->beta) * cg) / (sin(a->beta) * sg);
      if (cosA > 1) cosA = 1;
      if (cosA < -1) cosA = -1;
      double sinA = sqrt(fmax(0.0, 1.0 - cosA * cosA));
      double tv[3], bv[3];
      for (int l = 0; l < 3; l++)
        tv[l] = (b->u[l] - cg * a->u[l]) / sg;
      osp_cross3(a->u, tv, bv);
      for (int sgn = -1; sgn <= 1; sgn += 2) {
        double v[3];
        for (int l = 0; l < 3; l++)
          v[l] = cos(a->beta) * a->u[l] + sin(a->beta) * (cosA * tv[l] + sgn * sinA * bv[l]);
        if (buried_point(sc->caps, m, v, j, k)) continue;
        double z = osp_dot3(v, E[2]), x = osp_dot3(v, E[0]), y = osp_dot3(v, E[1]);
        if (push_bp(sc, nb, atan2(hypot(x, y), z))) return -1;
      }
    }
  }
  return 0;
}

/* Integrate the exposed moments over the θ-pieces between consecutive breakpoints
 * sc->bp[0..nb), adding into T (local frame) and into out->err, out->err_round. */
static void integrate_pieces(const union_in *in, scratch *sc, int m, size_t nb, double wscale,
                             double *T, sphere_out *out)
{
  piece_ctx pc = {.caps = sc->act, .m = 0, .g = in->g, .sc = sc};
  for (size_t k = 0; k + 1 < nb; k++) {
    double a = sc->bp[k], b = sc->bp[k + 1];
    if (a < 0) a = 0;
    if (b > OSP_PI) b = OSP_PI;
    if (!(b - a > 4.0 * DBL_EPSILON)) continue;
    /* caps whose own latitude range [lo, hi] misses the piece cover whole circles in it
     * (the piece is buried: skip) or nothing (leave them out); decided from each cap's
     * geometry, not from the pruned breakpoints, so this is exact */
    int full = 0, na = 0;
    for (int j = 0; j < m && !full; j++) {
      const cap *q = &sc->caps[j];
      double lo = fabs(q->alpha - q->beta),
             hi = fmin(q->alpha + q->beta, TWO_PI - q->alpha - q->beta);
      if (b <= lo) {
        if (q->beta > q->alpha) full = 1; /* the cap holds the north pole */
      } else if (a >= hi) {
        if (q->alpha + q->beta > OSP_PI) full = 1; /* ... the south pole */
      } else
        sc->act[na++] = *q;
    }
    if (full) continue;
    pc.m = na;
    pc.mid = 0.5 * (a + b);
    pc.hw = 0.5 * (b - a);
    out->err += integrate_piece(&pc, in->tol_i * (b - a) / OSP_PI, wscale, in->max_depth, T,
                                &out->err_round);
    sc->pieces++;
  }
}

/* The exposed solid-angle moments T of a sphere with m > 0 caps (in sc->caps, global frame):
 * choose the polar axis, express the caps in its frame E, collect and sort the breakpoints,
 * integrate.  Returns 0 or -1 (no memory). */
static int exposed_moments(const union_in *in, scratch *sc, int m, double wscale, double *T,
                           double E[3][3], sphere_out *out)
{
  double p[3];
  choose_axis(sc->caps, m, in->fixed_axis, p);
  local_frame(p, E);
  caps_to_local(sc->caps, m, (const double(*)[3])E);
  size_t nb = 0;
  if (push_bp(sc, &nb, 0.0) || push_bp(sc, &nb, OSP_PI)) return -1;
  if (touch_breakpoints(sc, m, (const double(*)[3])E, &nb)) return -1;
  if (crossing_breakpoints(sc, m, (const double(*)[3])E, &nb)) return -1;
  qsort(sc->bp, nb, sizeof *sc->bp, cmp_double);
  integrate_pieces(in, sc, m, nb, wscale, T, out);
  return 0;
}

/* The local moments T (NMOM, the layout of latitude_moments) rotated to the global frame
 * (rows of E: the local axes): T1_a, T2_ab, T3_abc. */
static void moments_to_global(const double *T, const double E[3][3], double T1[3], double T2[3][3],
                              double T3[3][3][3])
{
  const double *l1 = &T[1];
  double l2[3][3] = {{T[4], T[5], T[6]}, {T[5], T[7], T[8]}, {T[6], T[8], T[9]}};
  double l3[3][3][3];
  /* symmetric index map for the 10 third moments */
  static const int idx3[3][3][3] = {{{10, 11, 12}, {11, 13, 14}, {12, 14, 15}},
                                    {{11, 13, 14}, {13, 16, 17}, {14, 17, 18}},
                                    {{12, 14, 15}, {14, 17, 18}, {15, 18, 19}}};
  for (int a = 0; a < 3; a++)
    for (int b = 0; b < 3; b++)
      for (int d = 0; d < 3; d++)
        l3[a][b][d] = T[idx3[a][b][d]];
  for (int a = 0; a < 3; a++) {
    T1[a] = 0;
    for (int k = 0; k < 3; k++)
      T1[a] += E[k][a] * l1[k];
  }
  double tmp[3][3];
  for (int a = 0; a < 3; a++)
    for (int l = 0; l < 3; l++) {
      tmp[a][l] = 0;
      for (int k = 0; k < 3; k++)
        tmp[a][l] += E[k][a] * l2[k][l];
    }
  for (int a = 0; a < 3; a++)
    for (int b = 0; b < 3; b++) {
      T2[a][b] = 0;
      for (int l = 0; l < 3; l++)
        T2[a][b] += tmp[a][l] * E[l][b];
    }
  double t1[3][3][3], t2[3][3][3];
  for (int a = 0; a < 3; a++)
    for (int l = 0; l < 3; l++)
      for (int q = 0; q < 3; q++) {
        t1[a][l][q] = 0;
        for (int k = 0; k < 3; k++)
          t1[a][l][q] += E[k][a] * l3[k][l][q];
      }
  for (int a = 0; a < 3; a++)
    for (int b = 0; b < 3; b++)
      for (int q = 0; q < 3; q++) {
        t2[a][b][q] = 0;
        for (int l = 0; l < 3; l++)
          t2[a][b][q] += E[l][b] * t1[a][l][q];
      }
  for (int a = 0; a < 3; a++)
    for (int b = 0; b < 3; b++)
      for (int d = 0; d < 3; d++) {
        T3[a][b][d] = 0;
        for (int q = 0; q < 3; q++)
          T3[a][b][d] += E[q][d] * t2[a][b][q];
      }
}

/* Volume, first and second moments of the sphere (centre ci, radius ri) from the global
 * solid-angle moments (the formulas of the file comment), into out. */
static void sphere_volume_moments(double ri, const double *ci, double T0, const double T1[3],
                                  const double T2[3][3], const double T3[3][3][3], sphere_out *out)
{
  double cT1 = osp_dot3(ci, T1);
  double T2c[3], T3c[3][3];
  for (int a = 0; a < 3; a++) {
    T2c[a] = osp_dot3(T2[a], ci);
    for (int b = 0; b < 3; b++)
      T3c[a][b] = osp_dot3(T3[a][b], ci);
  }
  double r2 = ri * ri;
  out->vol = r2 / 3.0 * (ri * T0 + cT1);
  for (int a = 0; a < 3; a++)
    out->first[a] = r2 / 4.0 * (ci[a] * cT1 + ri * ci[a] * T0 + ri * T2c[a] + r2 * T1[a]);
  for (int a = 0; a < 3; a++)
    for (int b = 0; b < 3; b++)
      out->second[3 * a + b] =
          r2 / 5.0 *
          (ci[a] * ci[b] * (cT1 + ri * T0) + ri * ci[a] * (T2c[b] + ri * T1[b]) +
           ri * ci[b] * (T2c[a] + ri * T1[a]) + r2 * (T3c[a][b] + ri * T2[a][b]));
}

/* What sphere i adds to the union (out; zero when it is buried or has radius 0): caps, the
 * exposed solid-angle moments (analytic for a whole sphere), then volume and moments.
 * Returns 0 or -1 (no memory). */
static int sphere_contrib(const union_in *in, int i, scratch *sc, sphere_out *out)
{
  double ri = in->r[i];
  const double *ci = in->c[i];
  memset(out, 0, sizeof *out);
  if (!(ri > 0)) return 0;
  int m = sphere_caps(in, i, sc->caps);
  if (m < 0) return 0; /* buried */
  m = drop_nested_caps(sc->caps, m, sc->drop);

  double T[NMOM];
  memset(T, 0, sizeof T);
  double E[3][3]; /* rows: local axes in the global frame */
  double cn = osp_norm3(ci);
  double wscale = ri * ri * (ri + 2.0 * cn) / 3.0;
  if (m == 0) {
    /* a whole sphere, analytic */
    T[0] = 4.0 * OSP_PI;
    T[4] = T[7] = T[9] = 4.0 * OSP_PI / 3.0;
    memset(E, 0, sizeof E);
    E[0][0] = E[1][1] = E[2][2] = 1;
  } else if (exposed_moments(in, sc, m, wscale, T, E, out))
    return -1;

  double T1[3], T2[3][3], T3[3][3][3];
  moments_to_global(T, (const double(*)[3])E, T1, T2, T3);
  sphere_volume_moments(ri, ci, T[0], T1, (const double(*)[3])T2, (const double(*)[3][3])T3, out);
  /* rounding: every panel sum carries a few ulps of the full-sphere scale */
  out->err_round += 16.0 * DBL_EPSILON * 4.0 * OSP_PI * wscale;
  return 0;
}

/* Lens volume of two balls (for the Bonferroni lower bound of the union). */
static double lens_volume(double r1, double r2, double d)
{
  if (d >= r1 + r2) return 0;
  double rmin = r1 < r2 ? r1 : r2;
  if (d <= fabs(r1 - r2)) return 4.0 / 3.0 * OSP_PI * rmin * rmin * rmin;
  double t = r1 + r2 - d;
  return OSP_PI * t * t * (d * d + 2.0 * d * (r1 + r2) - 3.0 * (r1 - r2) * (r1 - r2)) / (12.0 * d);
}

/* The quadrature settings: opts (NULL or zero fields: the defaults), checked. */
typedef struct union_cfg {
  double rel_tol;
  int order, max_depth, threads, fixed_axis;
} union_cfg;

static int union_config(const osp_union_opts *opts, union_cfg *cfg)
{
  cfg->rel_tol = 1e-10;
  cfg->order = 12;
  cfg->max_depth = 40;
  cfg->threads = 0;
  cfg->fixed_axis = 0;
  if (opts) {
    if (opts->rel_tol < 0 || !isfinite(opts->rel_tol))
      return OSP_ERROR(OSP_EINVAL, "union moments: tolerance %g is not a non-negative number",
                       opts->rel_tol);
    if (opts->rel_tol > 0) cfg->rel_tol = opts->rel_tol;
    if (opts->order) cfg->order = opts->order;
    if (opts->max_depth) cfg->max_depth = opts->max_depth;
    cfg->threads = opts->threads;
    cfg->fixed_axis = opts->fixed_axis;
  }
  if (cfg->rel_tol < 1e-13) cfg->rel_tol = 1e-13;
  if (cfg->order < 2 || cfg->order > ORDER_MAX)
    return OSP_ERROR(OSP_EINVAL, "union moments: quadrature order %d outside [2, %d]", cfg->order,
                     ORDER_MAX);
  if (cfg->max_depth < 1 || cfg->max_depth > DEPTH_MAX)
    return OSP_ERROR(OSP_EINVAL, "union moments: depth %d outside [1, %d]", cfg->max_depth,
                     DEPTH_MAX);
  return OSP_OK;
}

/* Every centre finite, every radius finite and >= 0. */
static int union_check_spheres(int n, const double (*c)[3], const double *r)
{
  for (int i = 0; i < n; i++) {
    for (int k = 0; k < 3; k++)
      if (!isfinite(c[i][k]))
        return OSP_ERROR(OSP_EINVAL, "union moments: sphere %d has a non-finite centre", i);
    if (!isfinite(r[i]) || r[i] < 0)
      return OSP_ERROR(OSP_EINVAL, "union moments: sphere %d has radius %g (need finite, >= 0)", i,
                       r[i]);
  }
  return OSP_OK;
}

/* The r^3-weighted centroid p of the centres with positive radius (rmax: the largest). */
static void weighted_centroid(int n, const double (*c)[3], const double *r, double rmax,
                              double p[3])
{
  double w = 0;
  p[0] = p[1] = p[2] = 0;
  for (int i = 0; i < n; i++) {
    if (!(r[i] > 0)) continue;
    double wi = (r[i] / rmax) * (r[i] / rmax) * (r[i] / rmax);
    w += wi;
    for (int k = 0; k < 3; k++)
      p[k] += wi * c[i][k];
  }
  for (int k = 0; k < 3; k++)
    p[k] /= w;
}

/* A lower bound of the union volume: the larger of the biggest ball and the Bonferroni bound
 * Σ V_i - Σ V_ij. */
static double union_volume_lower_bound(int n, const double (*c)[3], const double *r, double rmax)
{
  double vsum = 0, vlens = 0, vmax = 4.0 / 3.0 * OSP_PI * rmax * rmax * rmax;
  for (int i = 0; i < n; i++) {
    if (!(r[i] > 0)) continue;
    vsum += 4.0 / 3.0 * OSP_PI * r[i] * r[i] * r[i];
    for (int j = i + 1; j < n; j++) {
      if (!(r[j] > 0)) continue;
      double dv[3] = {c[j][0] - c[i][0], c[j][1] - c[i][1], c[j][2] - c[i][2]};
      vlens += lens_volume(r[i], r[j], osp_norm3(dv));
    }
  }
  return vsum - vlens > vmax ? vsum - vlens : vmax;
}

static int scratch_alloc(scratch *sc, int n)
{
  memset(sc, 0, sizeof *sc);
  sc->caps = osp_alloc((size_t)n, sizeof *sc->caps);
  sc->arcs = osp_alloc((size_t)n, sizeof *sc->arcs);
  sc->merged = osp_alloc((size_t)n, sizeof *sc->merged);
  sc->drop = osp_alloc((size_t)n, sizeof *sc->drop);
  sc->act = osp_alloc((size_t)n, sizeof *sc->act);
  return sc->caps && sc->arcs && sc->merged && sc->drop && sc->act ? 0 : -1;
}

static void scratch_free(scratch *sc)
{
  osp_free(&sc->caps);
  osp_free(&sc->arcs);
  osp_free(&sc->merged);
  osp_free(&sc->drop);
  osp_free(&sc->act);
  osp_free(&sc->bp);
}

/* Every sphere's contribution into res[0..n) (OpenMP over spheres, each thread with its own
 * scratch); work counters into stats (may be NULL).  Returns 0 or -1 (no memory). */
static int all_contribs(const union_in *in, int nact, int threads, sphere_out *res,
                        osp_union_stats *stats)
{
  const int n = in->n;
  int fail = 0;
  long evals = 0, pieces = 0;
  int depth = 0;
#ifdef _OPENMP
  int nthr = threads > 0 ? threads : omp_get_max_threads();
  if (nact < 4) nthr = 1;
#pragma omp parallel num_threads(nthr) reduction(+ : evals, pieces) reduction(max : depth) \
    reduction(| : fail)
#else
  (void)threads;
  (void)nact;
#endif
  {
    scratch sc;
    if (scratch_alloc(&sc, n)) fail = 1;
#ifdef _OPENMP
#pragma omp for schedule(dynamic, 1)
#endif
    for (int i = 0; i < n; i++) {
      if (fail) continue;
      if (sphere_contrib(in, i, &sc, &res[i])) fail = 1;
    }
    evals += sc.evals;
    pieces += sc.pieces;
    if (sc.depth > depth) depth = sc.depth;
    scratch_free(&sc);
  }
  if (stats) {
    stats->evaluations = evals;
    stats->pieces = pieces;
    stats->max_depth = depth;
  }
  return fail ? -1 : 0;
}

/* The contributions summed in sphere order (independent of the thread count), symmetrised and
 * shifted from the centroid p to the origin o (x - o = (x - p) + t) into out; returns the
 * quadrature error (without the rounding term) and the number of exposed spheres. */
static double sum_contribs(int n, const sphere_out *res, const double p[3], const double o[3],
                           osp_moments *out, int *exposed)
{
  double V = 0, F[3] = {0, 0, 0}, S[3][3] = {{0}}, err = 0, err_round = 0;
  *exposed = 0;
  for (int i = 0; i < n; i++) {
    const sphere_out *ri = &res[i];
    V += ri->vol;
    for (int a = 0; a < 3; a++)
      F[a] += ri->first[a];
    for (int a = 0; a < 3; a++)
      for (int b = 0; b < 3; b++)
        S[a][b] += ri->second[3 * a + b];
    err += ri->err;
    err_round += ri->err_round;
    if (ri->vol != 0) (*exposed)++;
  }
  double t[3] = {p[0] - o[0], p[1] - o[1], p[2] - o[2]};
  out->volume = V;
  for (int a = 0; a < 3; a++)
    out->first[a] = F[a] + V * t[a];
  for (int a = 0; a < 3; a++)
    for (int b = 0; b < 3; b++) {
      double sab = 0.5 * (S[a][b] + S[b][a]);
      out->second[a][b] = sab + t[a] * F[b] + F[a] * t[b] + V * t[a] * t[b];
    }
  out->abs_err = err + err_round;
  return err;
}

int osp_union_moments_ex(int n, const double (*c)[3], const double *r, const double *origin,
                         const osp_union_opts *opts, osp_moments *out, osp_union_stats *stats)
{
  if (!out) return OSP_ERROR(OSP_EINVAL, "union moments: no output");
  memset(out, 0, sizeof *out);
  if (stats) memset(stats, 0, sizeof *stats);
  if (n < 0) return OSP_ERROR(OSP_EINVAL, "union moments: negative sphere count %d", n);
  if (n > 0 && (!c || !r)) return OSP_ERROR(OSP_EINVAL, "union moments: missing centres or radii");
  double o[3] = {0, 0, 0};
  if (origin) {
    for (int k = 0; k < 3; k++) {
      if (!isfinite(origin[k])) return OSP_ERROR(OSP_EINVAL, "union moments: origin is not finite");
      o[k] = origin[k];
    }
  }
  union_cfg cfg;
  OSP_TRY(union_config(opts, &cfg));
  OSP_TRY(union_check_spheres(n, c, r));
  int nact = 0;
  double rmax = 0, p[3];
  for (int i = 0; i < n; i++) {
    if (!(r[i] > 0)) continue;
    nact++;
    if (r[i] > rmax) rmax = r[i];
  }
  if (nact == 0) return OSP_OK;

  /* work about the r^3-weighted centroid of the centres (well conditioned), shift at the end */
  weighted_centroid(n, c, r, rmax, p);
  double(*cc)[3] = osp_alloc((size_t)n, sizeof *cc);
  sphere_out *res = osp_alloc((size_t)n, sizeof *res);
  if (!cc || !res) {
    osp_free(&cc);
    osp_free(&res);
    return OSP_ERROR(OSP_ENOMEM, "union moments: out of memory for %d spheres", n);
  }
  for (int i = 0; i < n; i++)
    for (int k = 0; k < 3; k++)
      cc[i][k] = c[i][k] - p[k];

  /* tolerance in volume units from a lower bound of the union volume */
  double vlb = union_volume_lower_bound(n, (const double(*)[3])cc, r, rmax);
  gl_rule g;
  gl_init(&g, cfg.order);
  union_in in = {.n = n,
                 .c = (const double(*)[3])cc,
                 .r = r,
                 .g = &g,
                 .tol_i = 0.5 * cfg.rel_tol * vlb / nact,
                 .max_depth = cfg.max_depth,
                 .fixed_axis = cfg.fixed_axis};
  int fail = all_contribs(&in, nact, cfg.threads, res, stats);
  int exposed = 0;
  double err = 0;
  if (!fail) err = sum_contribs(n, res, p, o, out, &exposed);
  osp_free(&cc);
  osp_free(&res);
  if (fail) {
    if (stats) memset(stats, 0, sizeof *stats);
    return OSP_ERROR(OSP_ENOMEM, "union moments: out of memory for %d spheres", n);
  }
  if (stats) stats->exposed = exposed;
  double V = out->volume;
  if (err > cfg.rel_tol * (V > vlb ? V : vlb))
    return OSP_ERROR(OSP_EFAILED,
                     "union moments: error estimate %.3g exceeds the tolerance %.3g (volume %.6g)",
                     err, cfg.rel_tol * V, V);
  return OSP_OK;
}

int osp_union_moments(int n, const double (*c)[3], const double *r, double rel_tol,
                      osp_moments *out)
{
  osp_union_opts o = {.rel_tol = rel_tol};
  return osp_union_moments_ex(n, c, r, NULL, &o, out, NULL);
}
