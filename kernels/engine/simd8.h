/** \file simd8.h  (private to kernels/) AVX-512 helpers shared by the packed-row kernels. */
#ifndef OSPACK_SIMD8_H
#define OSPACK_SIMD8_H

#ifdef __AVX512F__
#include <immintrin.h>

/* roundscale's mode for rint in the default rounding mode: a macro, since the intrinsic needs
 * an integer constant expression (clang refuses a const variable) */
#define OSP_ROUND_NEAREST (_MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC)

/* Rows r[0..7] (8 doubles each) to columns c[0..7]: c[k] holds element k of every row. */
static inline void transpose8(const __m512d r[8], __m512d c[8])
{
  __m512d t[8], u[8];
  for (int k = 0; k < 4; k++) {
    t[2 * k] = _mm512_unpacklo_pd(r[2 * k], r[2 * k + 1]);     /* elements 0 2 4 6 of a row pair */
    t[2 * k + 1] = _mm512_unpackhi_pd(r[2 * k], r[2 * k + 1]); /* elements 1 3 5 7 */
  }
  for (int k = 0; k < 2; k++) { /* k = 0: even elements, 1: odd */
    u[4 * k] = _mm512_shuffle_f64x2(t[k], t[2 + k], 0x88);     /* elements 0, 4 (or 1, 5) of rows 0-3 */
    u[4 * k + 1] = _mm512_shuffle_f64x2(t[k], t[2 + k], 0xdd); /* elements 2, 6 (or 3, 7) */
    u[4 * k + 2] = _mm512_shuffle_f64x2(t[4 + k], t[6 + k], 0x88); /* the same of rows 4-7 */
    u[4 * k + 3] = _mm512_shuffle_f64x2(t[4 + k], t[6 + k], 0xdd);
  }
  for (int k = 0; k < 2; k++) {
    c[k] = _mm512_shuffle_f64x2(u[4 * k], u[4 * k + 2], 0x88);
    c[4 + k] = _mm512_shuffle_f64x2(u[4 * k], u[4 * k + 2], 0xdd);
    c[2 + k] = _mm512_shuffle_f64x2(u[4 * k + 1], u[4 * k + 3], 0x88);
    c[6 + k] = _mm512_shuffle_f64x2(u[4 * k + 1], u[4 * k + 3], 0xdd);
  }
}

#endif
#endif
