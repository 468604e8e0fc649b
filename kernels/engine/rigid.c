/** \file rigid.c  Rigid bodies: velocity Verlet + symplectic rotation.
 *
 * Translation is velocity Verlet: V += (h/2) F/m; X += h V; forces; V += (h/2) F/m.
 *
 * Rotation follows the splitting of Dullweber, Leimkuhler & McLachlan (1997), as in NO_SQUISH
 * (Miller et al. 2002).  State: the unit quaternion q (body -> space) and the angular
 * momentum in the principal body frame Lb.  The free-rotor Hamiltonian
 * H = sum_k Lb_k^2 / (2 I_k) splits into three exactly solvable pieces; piece k rotates the
 * body about its own axis k by phi = t Lb_k / I_k:
 *     q  <- q (cos(phi/2), sin(phi/2) e_k)          (quaternion product)
 *     Lb <- R_k(-phi) Lb                              (Euler's equations dLb/dt = Lb x w)
 * and the symmetric composition R1(h/2) R2(h/2) R3(h) R2(h/2) R1(h/2) is a second-order,
 * symplectic, time-reversible map that keeps |q| = 1 to rounding and conserves |L| exactly.
 * The torque kick is Lb += (h/2) A^T T with A = A(q) the rotation matrix.
 *
 * Each sphere's position and velocity are rebuilt from its body after every drift:
 *     x_i = X + A o_i,   v_i = V + w x (A o_i),   w = A (Lb / I)
 * and the body force and torque are F = sum f_i - m g e_z, T = sum (x_i - X) x f_i (a
 * frictionless force acts through the sphere centre, so its lever arm is the centre). */
#include "ospack/rigid.h"

#include "simd8.h"
#include "team.h"

#include <math.h>

void osp_quat_to_matrix(double q0, double q1, double q2, double q3, double A[9])
{
  A[0] = q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3;
  A[1] = 2.0 * (q1 * q2 - q0 * q3);
  A[2] = 2.0 * (q1 * q3 + q0 * q2);
  A[3] = 2.0 * (q1 * q2 + q0 * q3);
  A[4] = q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3;
  A[5] = 2.0 * (q2 * q3 - q0 * q1);
  A[6] = 2.0 * (q1 * q3 - q0 * q2);
  A[7] = 2.0 * (q2 * q3 + q0 * q1);
  A[8] = q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3;
}

static inline void kick_body(osp_system *s, int b, double h)
{
  double im = h / s->mass[b];
  s->VX[b] = fma(im, s->FX[b], s->VX[b]);
  s->VY[b] = fma(im, s->FY[b], s->VY[b]);
  s->VZ[b] = fma(im, s->FZ[b], s->VZ[b]);
  double A[9];
  osp_quat_to_matrix(s->q0[b], s->q1[b], s->q2[b], s->q3[b], A);
  double tx = s->TX[b], ty = s->TY[b], tz = s->TZ[b];
  s->Lb1[b] = fma(h, fma(A[6], tz, fma(A[3], ty, A[0] * tx)), s->Lb1[b]);
  s->Lb2[b] = fma(h, fma(A[7], tz, fma(A[4], ty, A[1] * tx)), s->Lb2[b]);
  s->Lb3[b] = fma(h, fma(A[8], tz, fma(A[5], ty, A[2] * tx)), s->Lb3[b]);
}

static void kick_range(osp_system *s, double h, int b0, int b1)
{
#pragma omp simd
  for (int b = b0; b < b1; b++) kick_body(s, b, h);
}

/* Largest |x| for which the Taylor polynomials below give cos and sin exact to rounding: the
 * first omitted terms are below 1e-20 |x|. */
#define SMALL_ANGLE 0.01

static inline void sincos_poly(double x, double *c, double *s)
{
  double x2 = x * x;
  /* Horner form with the reciprocals as constants (no division in the hot path), each level
   * one fused multiply-add: the products x2 / k are off the dependency chain */
  *s = x * fma(-x2 * (1.0 / 6.0),
               fma(-x2 * (1.0 / 20.0), fma(-x2 * (1.0 / 42.0), fma(-x2, 1.0 / 72.0, 1.0), 1.0), 1.0), 1.0);
  *c = fma(-x2 * 0.5,
           fma(-x2 * (1.0 / 12.0),
               fma(-x2 * (1.0 / 30.0), fma(-x2 * (1.0 / 56.0), fma(-x2, 1.0 / 90.0, 1.0), 1.0), 1.0), 1.0),
           1.0);
}

/* Free rotation about body axis k (0, 1, 2, a compile-time constant at every call) by the
 * angle t L_k / I, on scalars (arrays indexed by k keep GCC from vectorising the loop over
 * bodies); `poly` selects the polynomial cos/sin (valid below SMALL_ANGLE) or libm's. */
static inline void rotate_axis(int k, double t, double invI, double *q0, double *q1, double *q2,
                               double *q3, double *L0, double *L1, double *L2, int poly)
{
  double Lk = k == 0 ? *L0 : (k == 1 ? *L1 : *L2);
  double half = 0.5 * t * Lk * invI;
  double c, sn;
  if (poly) sincos_poly(half, &c, &sn);
  else {
    c = cos(half);
    sn = sin(half);
  }
  double a = *q0, b = *q1, cq = *q2, d = *q3;
  /* q (c, sn e_k) */
  if (k == 0) {
    *q0 = fma(-b, sn, a * c); *q1 = fma(a, sn, b * c); *q2 = fma(d, sn, cq * c); *q3 = fma(-cq, sn, d * c);
  } else if (k == 1) {
    *q0 = fma(-cq, sn, a * c); *q1 = fma(-d, sn, b * c); *q2 = fma(a, sn, cq * c); *q3 = fma(b, sn, d * c);
  } else {
    *q0 = fma(-d, sn, a * c); *q1 = fma(cq, sn, b * c); *q2 = fma(-b, sn, cq * c); *q3 = fma(a, sn, d * c);
  }
  double cp = fma(-sn, sn, c * c), sp = 2.0 * sn * c; /* double angle */
  /* Lb <- R_k(-phi) Lb on the two other components (i, j) = (k+1, k+2) mod 3 */
  double *Li = k == 0 ? L1 : (k == 1 ? L2 : L0), *Lj = k == 0 ? L2 : (k == 1 ? L0 : L1);
  double li = *Li, lj = *Lj;
  *Li = fma(sp, lj, cp * li);
  *Lj = fma(cp, lj, -sp * li);
}

/* The symmetric splitting R1(dt/2) R2(dt/2) R3(dt) R2(dt/2) R1(dt/2) of one body, in place. */
static inline void rotate_one(double *q0, double *q1, double *q2, double *q3, double *L0,
                              double *L1, double *L2, double iI0, double iI1, double iI2,
                              double dt, int poly)
{
  rotate_axis(0, 0.5 * dt, iI0, q0, q1, q2, q3, L0, L1, L2, poly);
  rotate_axis(1, 0.5 * dt, iI1, q0, q1, q2, q3, L0, L1, L2, poly);
  rotate_axis(2, dt, iI2, q0, q1, q2, q3, L0, L1, L2, poly);
  rotate_axis(1, 0.5 * dt, iI1, q0, q1, q2, q3, L0, L1, L2, poly);
  rotate_axis(0, 0.5 * dt, iI0, q0, q1, q2, q3, L0, L1, L2, poly);
}

/* Is the polynomial exact for this body's rotation?  |L| is conserved by the rotation, so
 * 0.5 dt |L| / min I bounds every half angle. */
static inline int small_rotation(double L1, double L2, double L3, double I1, double I2, double I3,
                                 double dt)
{
  const double Imin = I1 < I2 ? (I1 < I3 ? I1 : I3) : (I2 < I3 ? I2 : I3);
  return 0.5 * dt * sqrt(L1 * L1 + L2 * L2 + L3 * L3) < SMALL_ANGLE * Imin;
}

static inline void translate_body(osp_system *s, int b, double dt)
{
  double X = s->X[b] + dt * s->VX[b];
  double Y = s->Y[b] + dt * s->VY[b];
  if (s->periodic) {
    const double lx = s->lx, ly = s->ly;
    X -= lx * floor(X / lx);
    Y -= ly * floor(Y / ly);
    X = X >= lx ? X - lx : X; /* floor rounding at the edge */
    Y = Y >= ly ? Y - ly : Y;
  }
  s->X[b] = X;
  s->Y[b] = Y;
  s->Z[b] += dt * s->VZ[b];
}

/* Rotate bodies [b0, b1): vectorised with the polynomial where it is exact (a select keeps
 * the old state of the others), then libm for the few bodies that spin too fast for it.  The
 * arithmetic of a body does not depend on its SIMD lane, so neither does the result. */
static void rotate_range(osp_system *s, double dt, int b0, int b1)
{
  double *restrict q0 = s->q0, *restrict q1 = s->q1, *restrict q2 = s->q2, *restrict q3 = s->q3;
  double *restrict L1 = s->Lb1, *restrict L2 = s->Lb2, *restrict L3 = s->Lb3;
  const double *restrict I1 = s->I1, *restrict I2 = s->I2, *restrict I3 = s->I3;
  const double *restrict iI1 = s->iI1, *restrict iI2 = s->iI2, *restrict iI3 = s->iI3;
  int *restrict ok = s->flag;
  int slow = 0;
#pragma omp simd reduction(+ : slow)
  for (int b = b0; b < b1; b++) {
    double a0 = q0[b], a1 = q1[b], a2 = q2[b], a3 = q3[b], l1 = L1[b], l2 = L2[b], l3 = L3[b];
    const int use = small_rotation(l1, l2, l3, I1[b], I2[b], I3[b], dt);
    ok[b] = use;
    slow += !use;
    rotate_one(&a0, &a1, &a2, &a3, &l1, &l2, &l3, iI1[b], iI2[b], iI3[b], dt, 1);
    q0[b] = use ? a0 : q0[b];
    q1[b] = use ? a1 : q1[b];
    q2[b] = use ? a2 : q2[b];
    q3[b] = use ? a3 : q3[b];
    L1[b] = use ? l1 : L1[b];
    L2[b] = use ? l2 : L2[b];
    L3[b] = use ? l3 : L3[b];
  }
  if (slow)
    for (int b = b0; b < b1; b++)
      if (!ok[b])
        rotate_one(&q0[b], &q1[b], &q2[b], &q3[b], &L1[b], &L2[b], &L3[b], iI1[b], iI2[b], iI3[b], dt, 0);
}

static void drift_range(osp_system *s, double dt, int b0, int b1)
{
#pragma omp simd
  for (int b = b0; b < b1; b++) translate_body(s, b, dt);
  rotate_range(s, dt, b0, b1);
}

void osp_rigid_kick(osp_system *s, const osp_exec *ex, double h)
{
  OVER_RANGES(s, ex->par_min, s->nbody, kick_range(s, h, lo, hi));
}

void osp_rigid_drift(osp_system *s, const osp_exec *ex, double dt)
{
  OVER_RANGES(s, ex->par_min, s->nbody, drift_range(s, dt, lo, hi));
}

void osp_rigid_kick_drift_range(osp_system *s, double h, double dt, int b0, int b1)
{
  kick_range(s, h, b0, b1);
  drift_range(s, dt, b0, b1);
}

void osp_rigid_kick_drift(osp_system *s, const osp_exec *ex, double h, double dt)
{
  OVER_RANGES(s, ex->par_min, s->nbody, osp_rigid_kick_drift_range(s, h, dt, lo, hi));
}

/* spheres ahead whose lines the AVX-512 sphere update prefetches (clamped to its range) */
#ifndef OSP_UPDATE_PREFETCH
#define OSP_UPDATE_PREFETCH 64
#endif

#ifdef __AVX512F__
/* The sphere update on 8 consecutive spheres at a time.  The bodies of 8 consecutive spheres
 * are at most 8 consecutive bodies (each owns at least one sphere), so each body field is one
 * load of 8 bodies and one permute by (body[i] - body of the first sphere) instead of a
 * gather; the outputs go to the arrays as they are and, transposed in registers, to the rows.
 * Each lane does the scalar loop's operations in its order, its fma() as _mm512_fmadd_pd, so
 * the two agree bit for bit; the last block is masked.  Each lane also rebuilds its body's
 * rotation matrix and angular velocity: computing them once per body (a chunk of 64 bodies,
 * one per lane, into an L1 buffer the spheres then permute from) ran 0.89-0.91x as fast, the
 * arithmetic hiding under the loads (perf/results/step-ceiling.md).  Per sphere (trimers):
 * 68 B read (8 sphere arrays and the body index), 112 B written (x y z vx vy vz and the
 * 64-byte row; as much again read for ownership), 176 B per body read (22 body arrays), 59 B a
 * sphere: 351 B with the reads for ownership. */
static double update_spheres_avx512(osp_system *s, int b0, int b1, double *restrict rows, double h)
{
  if (b0 >= b1) return 0.0;
  const double *restrict q0 = s->q0, *restrict q1 = s->q1, *restrict q2 = s->q2, *restrict q3 = s->q3;
  const double *restrict L1 = s->Lb1, *restrict L2 = s->Lb2, *restrict L3 = s->Lb3;
  const double *restrict iI1 = s->iI1, *restrict iI2 = s->iI2, *restrict iI3 = s->iI3;
  const double *restrict PX = s->X, *restrict PY = s->Y, *restrict PZ = s->Z;
  const double *restrict VX = s->VX, *restrict VY = s->VY, *restrict VZ = s->VZ;
  const double *restrict FX = s->FX, *restrict FY = s->FY, *restrict FZ = s->FZ;
  const double *restrict TX = s->TX, *restrict TY = s->TY, *restrict TZ = s->TZ;
  const double *restrict ox = s->ox, *restrict oy = s->oy, *restrict oz = s->oz;
  const double *restrict x0 = s->x0, *restrict y0 = s->y0, *restrict z0 = s->z0;
  const double *restrict r = s->r, *restrict invm = s->invm;
  const int *restrict body = s->body;
  const __m512d hv = _mm512_set1_pd(h);
  double *restrict x = s->x, *restrict y = s->y, *restrict z = s->z;
  double *restrict vx = s->vx, *restrict vy = s->vy, *restrict vz = s->vz;
  const __m512d lx = _mm512_set1_pd(s->periodic ? s->lx : 0.0), ly = _mm512_set1_pd(s->periodic ? s->ly : 0.0);
  const __m512d ilx = _mm512_set1_pd(s->periodic ? 1.0 / s->lx : 0.0);
  const __m512d ily = _mm512_set1_pd(s->periodic ? 1.0 / s->ly : 0.0);
  const __m512d two = _mm512_set1_pd(2.0), zero = _mm512_setzero_pd();
  __m512d m = zero, probe = zero;
  const int i0 = s->first[b0], iend = s->first[b1 - 1] + s->count[b1 - 1];
  for (int i = i0; i < iend; i += 8) {
    const int n = iend - i < 8 ? iend - i : 8;
    const __mmask8 sm = (__mmask8)((1u << n) - 1u);
    { /* 30 streams are more than the hardware prefetcher follows from memory (1.10x at
       * 100,000 trimers): each array's line OSP_UPDATE_PREFETCH spheres ahead */
      const int ip = i + OSP_UPDATE_PREFETCH < iend ? i + OSP_UPDATE_PREFETCH : iend - 1;
      /* written out: from arrays of pointers GCC copied the pointers through the stack at
       * every block (~8 % of the update's samples) */
#define PF(a, k) _mm_prefetch((const char *)((a) + (k)), _MM_HINT_T0)
      PF(ox, ip), PF(oy, ip), PF(oz, ip), PF(x0, ip), PF(y0, ip), PF(z0, ip), PF(r, ip);
      PF(invm, ip), PF(x, ip), PF(y, ip), PF(z, ip), PF(vx, ip), PF(vy, ip), PF(vz, ip);
      if (((i - i0) & 15) == 0) { /* the bodies' lines, at least as often as the spheres use them */
        const int bp = body[ip];
        PF(q0, bp), PF(q1, bp), PF(q2, bp), PF(q3, bp), PF(L1, bp), PF(L2, bp), PF(L3, bp);
        PF(iI1, bp), PF(iI2, bp), PF(iI3, bp), PF(PX, bp), PF(PY, bp), PF(PZ, bp), PF(VX, bp);
        PF(VY, bp), PF(VZ, bp), PF(FX, bp), PF(FY, bp), PF(FZ, bp), PF(TX, bp), PF(TY, bp), PF(TZ, bp);
      }
#undef PF
    }
    const int bb = body[i], nb = b1 - bb < 8 ? b1 - bb : 8;
    const __mmask8 bm = (__mmask8)((1u << nb) - 1u);
    const __m512i bi = _mm512_maskz_loadu_epi32((__mmask16)sm, body + i);
    const __m512i idx = _mm512_cvtepi32_epi64(_mm512_castsi512_si256(_mm512_sub_epi32(bi, _mm512_set1_epi32(bb))));
#define BODY8(a) _mm512_maskz_loadu_pd(bm, (a) + bb)
#define SPREAD(v) _mm512_permutexvar_pd(idx, (v))
#define SPH8(a) _mm512_maskz_loadu_pd(sm, (a) + i)
    const __m512d a0 = SPREAD(BODY8(q0)), a1 = SPREAD(BODY8(q1)), a2 = SPREAD(BODY8(q2)), a3 = SPREAD(BODY8(q3));
    const __m512d X = SPREAD(BODY8(PX)), Y = SPREAD(BODY8(PY)), Z = SPREAD(BODY8(PZ));
    /* osp_quat_to_matrix */
    const __m512d p00 = _mm512_mul_pd(a0, a0), p11 = _mm512_mul_pd(a1, a1);
    const __m512d p22 = _mm512_mul_pd(a2, a2), p33 = _mm512_mul_pd(a3, a3);
    const __m512d p12 = _mm512_mul_pd(a1, a2), p03 = _mm512_mul_pd(a0, a3), p13 = _mm512_mul_pd(a1, a3);
    const __m512d p02 = _mm512_mul_pd(a0, a2), p23 = _mm512_mul_pd(a2, a3), p01 = _mm512_mul_pd(a0, a1);
    const __m512d A0 = _mm512_sub_pd(_mm512_sub_pd(_mm512_add_pd(p00, p11), p22), p33);
    const __m512d A1 = _mm512_mul_pd(two, _mm512_sub_pd(p12, p03));
    const __m512d A2 = _mm512_mul_pd(two, _mm512_add_pd(p13, p02));
    const __m512d A3 = _mm512_mul_pd(two, _mm512_add_pd(p12, p03));
    const __m512d A4 = _mm512_sub_pd(_mm512_add_pd(_mm512_sub_pd(p00, p11), p22), p33);
    const __m512d A5 = _mm512_mul_pd(two, _mm512_sub_pd(p23, p01));
    const __m512d A6 = _mm512_mul_pd(two, _mm512_sub_pd(p13, p02));
    const __m512d A7 = _mm512_mul_pd(two, _mm512_add_pd(p23, p01));
    const __m512d A8 = _mm512_add_pd(_mm512_sub_pd(_mm512_sub_pd(p00, p11), p22), p33);
#define DOT3(a, b, c, u, v, w) _mm512_fmadd_pd(c, w, _mm512_fmadd_pd(b, v, _mm512_mul_pd(a, u)))
    /* the velocities the damping sees, predicted to the end of the step (see the scalar loop) */
    const __m512d im = SPH8(invm);
    const __m512d U = _mm512_fmadd_pd(hv, _mm512_mul_pd(SPREAD(BODY8(FX)), im), SPREAD(BODY8(VX)));
    const __m512d V = _mm512_fmadd_pd(hv, _mm512_mul_pd(SPREAD(BODY8(FY)), im), SPREAD(BODY8(VY)));
    const __m512d W = _mm512_fmadd_pd(hv, _mm512_mul_pd(SPREAD(BODY8(FZ)), im), SPREAD(BODY8(VZ)));
    const __m512d tsx = SPREAD(BODY8(TX)), tsy = SPREAD(BODY8(TY)), tsz = SPREAD(BODY8(TZ));
    const __m512d tb1 = DOT3(A0, A3, A6, tsx, tsy, tsz);
    const __m512d tb2 = DOT3(A1, A4, A7, tsx, tsy, tsz);
    const __m512d tb3 = DOT3(A2, A5, A8, tsx, tsy, tsz);
    const __m512d wb1 = _mm512_mul_pd(_mm512_fmadd_pd(hv, tb1, SPREAD(BODY8(L1))), SPREAD(BODY8(iI1)));
    const __m512d wb2 = _mm512_mul_pd(_mm512_fmadd_pd(hv, tb2, SPREAD(BODY8(L2))), SPREAD(BODY8(iI2)));
    const __m512d wb3 = _mm512_mul_pd(_mm512_fmadd_pd(hv, tb3, SPREAD(BODY8(L3))), SPREAD(BODY8(iI3)));
    const __m512d wx = DOT3(A0, A1, A2, wb1, wb2, wb3);
    const __m512d wy = DOT3(A3, A4, A5, wb1, wb2, wb3);
    const __m512d wz = DOT3(A6, A7, A8, wb1, wb2, wb3);
    const __m512d ox_ = SPH8(ox), oy_ = SPH8(oy), oz_ = SPH8(oz);
    const __m512d dx = DOT3(A0, A1, A2, ox_, oy_, oz_);
    const __m512d dy = DOT3(A3, A4, A5, ox_, oy_, oz_);
    const __m512d dz = DOT3(A6, A7, A8, ox_, oy_, oz_);
#undef DOT3
    const __m512d xi = _mm512_add_pd(X, dx), yi = _mm512_add_pd(Y, dy), zi = _mm512_add_pd(Z, dz);
    const __m512d ui = _mm512_fnmadd_pd(wz, dy, _mm512_fmadd_pd(wy, dz, U));
    const __m512d vi = _mm512_fnmadd_pd(wx, dz, _mm512_fmadd_pd(wz, dx, V));
    const __m512d wi = _mm512_fnmadd_pd(wy, dx, _mm512_fmadd_pd(wx, dy, W));
    __m512d ex = _mm512_sub_pd(xi, SPH8(x0)), ey = _mm512_sub_pd(yi, SPH8(y0));
    const __m512d ez = _mm512_sub_pd(zi, SPH8(z0));
    ex = _mm512_fnmadd_pd(lx, _mm512_roundscale_pd(_mm512_mul_pd(ex, ilx), OSP_ROUND_NEAREST), ex);
    ey = _mm512_fnmadd_pd(ly, _mm512_roundscale_pd(_mm512_mul_pd(ey, ily), OSP_ROUND_NEAREST), ey);
    const __m512d e2 = _mm512_maskz_mov_pd(sm, _mm512_fmadd_pd(ez, ez, _mm512_fmadd_pd(ey, ey, _mm512_mul_pd(ex, ex))));
    m = _mm512_max_pd(e2, m); /* e2 > m ? e2 : m, as the scalar loop */
    probe = _mm512_add_pd(probe, _mm512_mul_pd(zero, e2));
    _mm512_mask_storeu_pd(x + i, sm, xi);
    _mm512_mask_storeu_pd(y + i, sm, yi);
    _mm512_mask_storeu_pd(z + i, sm, zi);
    _mm512_mask_storeu_pd(vx + i, sm, ui);
    _mm512_mask_storeu_pd(vy + i, sm, vi);
    _mm512_mask_storeu_pd(vz + i, sm, wi);
    if (rows) {
      const __m512d c[8] = {xi, yi, zi, SPH8(r), ui, vi, wi, im};
      __m512d rw[8];
      transpose8(c, rw);
      /* the full block with a constant count: GCC made the variable-count loop a call to
       * memcpy (the rows are contiguous), through the stack and a vzeroupper */
      if (n == 8)
        for (int k = 0; k < 8; k++) _mm512_store_pd(rows + 8 * (size_t)(i + k), rw[k]);
      else
        for (int k = 0; k < n; k++) _mm512_store_pd(rows + 8 * (size_t)(i + k), rw[k]);
    }
#undef BODY8
#undef SPREAD
#undef SPH8
  }
  return _mm512_reduce_max_pd(m) + _mm512_reduce_add_pd(probe);
}
#endif

double osp_system_update_spheres_range(osp_system *s, const osp_exec *exec, int b0, int b1,
                                       double *restrict rows, double h)
{
#ifdef __AVX512F__
  if (exec->rigid_simd) return update_spheres_avx512(s, b0, b1, rows, h);
#else
  (void)exec;
#endif
  /* restrict locals: through s-> every store to x[i] could alias every array, and GCC then
   * reloads them all for each sphere */
  const double *restrict q0 = s->q0, *restrict q1 = s->q1, *restrict q2 = s->q2, *restrict q3 = s->q3;
  const double *restrict L1 = s->Lb1, *restrict L2 = s->Lb2, *restrict L3 = s->Lb3;
  const double *restrict iI1 = s->iI1, *restrict iI2 = s->iI2, *restrict iI3 = s->iI3;
  const double *restrict PX = s->X, *restrict PY = s->Y, *restrict PZ = s->Z;
  const double *restrict VX = s->VX, *restrict VY = s->VY, *restrict VZ = s->VZ;
  const double *restrict FX = s->FX, *restrict FY = s->FY, *restrict FZ = s->FZ;
  const double *restrict TX = s->TX, *restrict TY = s->TY, *restrict TZ = s->TZ;
  const double *restrict ox = s->ox, *restrict oy = s->oy, *restrict oz = s->oz;
  const double *restrict x0 = s->x0, *restrict y0 = s->y0, *restrict z0 = s->z0;
  const double *restrict r = s->r, *restrict invm = s->invm;
  const int *restrict first = s->first, *restrict count = s->count;
  double *restrict x = s->x, *restrict y = s->y, *restrict z = s->z;
  double *restrict vx = s->vx, *restrict vy = s->vy, *restrict vz = s->vz;
  const double lx = s->periodic ? s->lx : 0.0, ly = s->periodic ? s->ly : 0.0;
  const double ilx = s->periodic ? 1.0 / s->lx : 0.0, ily = s->periodic ? 1.0 / s->ly : 0.0;
  double m = 0.0, probe = 0.0; /* probe: NaN once a displacement is not finite */
  for (int b = b0; b < b1; b++) {
    double A[9];
    osp_quat_to_matrix(q0[b], q1[b], q2[b], q3[b], A);
    /* the damping sees the velocities at the end of the step, predicted from the body's last
     * force and torque: V + h F/m, w = (Lb + h A^T T) / I (h = dt/2 in a step: the body
     * velocities here are the half step's, and a half-step velocity in the damping makes the
     * restitution err to first order in dt; h = 0: the body velocities as they are) */
    const double tb1 = fma(A[6], TZ[b], fma(A[3], TY[b], A[0] * TX[b]));
    const double tb2 = fma(A[7], TZ[b], fma(A[4], TY[b], A[1] * TX[b]));
    const double tb3 = fma(A[8], TZ[b], fma(A[5], TY[b], A[2] * TX[b]));
    const double wb1 = fma(h, tb1, L1[b]) * iI1[b], wb2 = fma(h, tb2, L2[b]) * iI2[b];
    const double wb3 = fma(h, tb3, L3[b]) * iI3[b];
    const double wx = fma(A[2], wb3, fma(A[1], wb2, A[0] * wb1));
    const double wy = fma(A[5], wb3, fma(A[4], wb2, A[3] * wb1));
    const double wz = fma(A[8], wb3, fma(A[7], wb2, A[6] * wb1));
    const double X = PX[b], Y = PY[b], Z = PZ[b];
    const int i0 = first[b], i1 = i0 + count[b];
    for (int i = i0; i < i1; i++) {
      const double U = fma(h, FX[b] * invm[i], VX[b]), V = fma(h, FY[b] * invm[i], VY[b]);
      const double W = fma(h, FZ[b] * invm[i], VZ[b]);
      const double dx = fma(A[2], oz[i], fma(A[1], oy[i], A[0] * ox[i]));
      const double dy = fma(A[5], oz[i], fma(A[4], oy[i], A[3] * ox[i]));
      const double dz = fma(A[8], oz[i], fma(A[7], oy[i], A[6] * ox[i]));
      const double xi = X + dx, yi = Y + dy, zi = Z + dz;
      const double ui = fma(-wz, dy, fma(wy, dz, U)), vi = fma(-wx, dz, fma(wz, dx, V));
      const double wi = fma(-wy, dx, fma(wx, dy, W));
      double ex = xi - x0[i], ey = yi - y0[i], ez = zi - z0[i];
      ex = fma(-lx, rint(ex * ilx), ex);
      ey = fma(-ly, rint(ey * ily), ey);
      const double e2 = fma(ez, ez, fma(ey, ey, ex * ex));
      m = e2 > m ? e2 : m; /* a max instruction, no branch */
      probe += 0.0 * e2;
      x[i] = xi;
      y[i] = yi;
      z[i] = zi;
      vx[i] = ui;
      vy[i] = vi;
      vz[i] = wi;
      if (rows) {
        double *row = rows + 8 * (size_t)i;
        row[0] = xi;
        row[1] = yi;
        row[2] = zi;
        row[3] = r[i];
        row[4] = ui;
        row[5] = vi;
        row[6] = wi;
        row[7] = invm[i];
      }
    }
  }
  return m + probe;
}

/* bodies a fused pass kicks, drifts, rotates and then updates the spheres of at a time: their
 * ~30 arrays (~120 KB at 512 bodies) are still in L2 when the sphere update reads them back
 * (1.075x on the whole step at 100,000 trimers, 1.007x at 10,000; 64 bodies ran 0.93x at
 * 10,000: the update's prefetches stop at the end of its range, a third of the time there) */
#ifndef OSP_FUSE_CHUNK
#define OSP_FUSE_CHUNK 512
#endif

double osp_rigid_kick_drift_update_range(osp_system *s, const osp_exec *ex, double h, double dt,
                                         int b0, int b1, double *restrict rows, double hp)
{
  double m = 0.0;
  for (int c0 = b0; c0 < b1; c0 += OSP_FUSE_CHUNK) {
    const int c1 = c0 + OSP_FUSE_CHUNK < b1 ? c0 + OSP_FUSE_CHUNK : b1;
    osp_rigid_kick_drift_range(s, h, dt, c0, c1);
    const double r = osp_system_update_spheres_range(s, ex, c0, c1, rows, hp);
    m = m != m ? m : (r > m || r != r ? r : m); /* the largest, NaN once any is */
  }
  return m;
}

void osp_system_update_spheres(osp_system *s, const osp_exec *ex)
{
  OVER_RANGES(s, ex->par_min, s->nbody, osp_system_update_spheres_range(s, ex, lo, hi, NULL, 0.0));
}

/* Body force and torque (+ gravity) of bodies [b0, b1), on restrict locals (through s-> every
 * store could alias every array); reduce_range then kicks.  (One body per SIMD lane with a
 * masked gather per sphere ran 1.25x slower than this loop: see sums_avx512.) */
static void sums_range(osp_system *s, int b0, int b1)
{
  const double *restrict x = s->x, *restrict y = s->y, *restrict z = s->z;
  const double *restrict fxs = s->fx, *restrict fys = s->fy, *restrict fzs = s->fz;
  const double *restrict PX = s->X, *restrict PY = s->Y, *restrict PZ = s->Z, *restrict mass = s->mass;
  double *restrict FX = s->FX, *restrict FY = s->FY, *restrict FZ = s->FZ;
  double *restrict TX = s->TX, *restrict TY = s->TY, *restrict TZ = s->TZ;
  const int *restrict first = s->first, *restrict count = s->count;
  const double g = s->par.g;
  for (int b = b0; b < b1; b++) {
    double fx = 0, fy = 0, fz = 0, tx = 0, ty = 0, tz = 0;
    const double X = PX[b], Y = PY[b], Z = PZ[b];
    const int i0 = first[b], i1 = i0 + count[b];
    for (int i = i0; i < i1; i++) {
      const double dx = x[i] - X, dy = y[i] - Y, dz = z[i] - Z;
      const double ax = fxs[i], ay = fys[i], az = fzs[i];
      fx += ax;
      fy += ay;
      fz += az;
      tx += dy * az - dz * ay;
      ty += dz * ax - dx * az;
      tz += dx * ay - dy * ax;
    }
    FX[b] = fx;
    FY[b] = fy;
    FZ[b] = fz - mass[b] * g;
    TX[b] = tx;
    TY[b] = ty;
    TZ[b] = tz;
  }
}

#ifdef __AVX512F__
/* The body sums of sums_range for bodies of n <= 8 spheres each, 8 bodies at a time: the 8n
 * consecutive values of an array are n loads, and the k-th sphere of the 8 bodies (element
 * n j + k for body j) comes out of them by ceil(n/2) two-vector permutes; each body's sums
 * then run over its spheres in their order, as in sums_range, bit for bit.  Returns the first
 * body it did not do (the rest, fewer than 8, or all when the bodies' sphere counts differ, go
 * to sums_range). */
static inline int sums_avx512_n(osp_system *s, int b0, int b1, const int n)
{
  __m512i idx[8][4];
  __mmask8 msk[8][4];
  for (int k = 0; k < n; k++)
    for (int p = 0; p < (n + 1) / 2; p++) {
      long long e[8];
      unsigned mk = 0;
      for (int j = 0; j < 8; j++) {
        const int el = n * j + k;
        e[j] = el & 15;
        if (el >> 4 == p) mk |= 1u << j;
      }
      idx[k][p] = _mm512_loadu_si512(e);
      msk[k][p] = (__mmask8)mk;
    }
  const double *arr[6] = {s->x, s->y, s->z, s->fx, s->fy, s->fz};
  const double g = s->par.g;
  const __m512d zero = _mm512_setzero_pd();
  int b = b0;
  for (; b + 8 <= b1; b += 8) {
    const int i0 = s->first[b];
    __m512d col[6][8];
    for (int a = 0; a < 6; a++) {
      __m512d L[9];
      for (int v = 0; v < n; v++) L[v] = _mm512_loadu_pd(arr[a] + i0 + 8 * v);
      L[n] = zero;
      for (int k = 0; k < n; k++) {
        __m512d c = _mm512_permutex2var_pd(L[0], idx[k][0], L[1]);
        for (int p = 1; p < (n + 1) / 2; p++)
          c = _mm512_mask_mov_pd(c, msk[k][p], _mm512_permutex2var_pd(L[2 * p], idx[k][p], L[2 * p + 1]));
        col[a][k] = c;
      }
    }
    const __m512d X = _mm512_loadu_pd(s->X + b), Y = _mm512_loadu_pd(s->Y + b), Z = _mm512_loadu_pd(s->Z + b);
    __m512d fx = zero, fy = zero, fz = zero, tx = zero, ty = zero, tz = zero;
    for (int k = 0; k < n; k++) {
      const __m512d dx = _mm512_sub_pd(col[0][k], X), dy = _mm512_sub_pd(col[1][k], Y);
      const __m512d dz = _mm512_sub_pd(col[2][k], Z);
      const __m512d ax = col[3][k], ay = col[4][k], az = col[5][k];
      fx = _mm512_add_pd(fx, ax);
      fy = _mm512_add_pd(fy, ay);
      fz = _mm512_add_pd(fz, az);
      tx = _mm512_add_pd(tx, _mm512_sub_pd(_mm512_mul_pd(dy, az), _mm512_mul_pd(dz, ay)));
      ty = _mm512_add_pd(ty, _mm512_sub_pd(_mm512_mul_pd(dz, ax), _mm512_mul_pd(dx, az)));
      tz = _mm512_add_pd(tz, _mm512_sub_pd(_mm512_mul_pd(dx, ay), _mm512_mul_pd(dy, ax)));
    }
    fz = _mm512_sub_pd(fz, _mm512_mul_pd(_mm512_loadu_pd(s->mass + b), _mm512_set1_pd(g)));
    _mm512_storeu_pd(s->FX + b, fx);
    _mm512_storeu_pd(s->FY + b, fy);
    _mm512_storeu_pd(s->FZ + b, fz);
    _mm512_storeu_pd(s->TX + b, tx);
    _mm512_storeu_pd(s->TY + b, ty);
    _mm512_storeu_pd(s->TZ + b, tz);
  }
  return b;
}

/* n a constant in each copy: with a variable n GCC turned the n contiguous loads of each array
 * into a call to memcpy (through the stack, after a vzeroupper), six a block of 8 bodies */
static int sums_avx512(osp_system *s, int b0, int b1)
{
  const int n = s->nmax;
  /* every body of n spheres (nmax is the largest count, so the total says whether all are) */
  if (n < 1 || n > 8 || s->nsph != s->nbody * n) return b0;
  switch (n) {
  case 1: return sums_avx512_n(s, b0, b1, 1);
  case 2: return sums_avx512_n(s, b0, b1, 2);
  case 3: return sums_avx512_n(s, b0, b1, 3);
  case 4: return sums_avx512_n(s, b0, b1, 4);
  case 5: return sums_avx512_n(s, b0, b1, 5);
  case 6: return sums_avx512_n(s, b0, b1, 6);
  case 7: return sums_avx512_n(s, b0, b1, 7);
  default: return sums_avx512_n(s, b0, b1, 8);
  }
}
#endif

static void reduce_range(osp_system *s, const osp_exec *ex, double h, int b0, int b1, int kick)
{
#ifdef __AVX512F__
  if (ex->rigid_simd) sums_range(s, sums_avx512(s, b0, b1), b1);
  else
#else
  (void)ex;
#endif
    sums_range(s, b0, b1);
  if (kick) kick_range(s, h, b0, b1);
}

void osp_rigid_reduce(osp_system *s, const osp_exec *ex)
{
  OVER_RANGES(s, ex->par_min, s->nbody, reduce_range(s, ex, 0.0, lo, hi, 0));
}

void osp_rigid_reduce_kick_range(osp_system *s, const osp_exec *ex, double h, int b0, int b1)
{
  reduce_range(s, ex, h, b0, b1, 1);
}

void osp_rigid_reduce_kick(osp_system *s, const osp_exec *ex, double h)
{
  OVER_RANGES(s, ex->par_min, s->nbody, osp_rigid_reduce_kick_range(s, ex, h, lo, hi));
}

