/* The dropped rsqrt14 lever of issue #19: the pair loop's Hertz force with _mm512_rsqrt14_pd and one or
 * two Newton steps against IEEE sqrt and division, on random overlaps 1e-9..3e-5 m of two
 * 1 mm spheres (real E, e = 0.5, approach speeds up to 5 cm/s).  Output: rsqrt-accuracy.txt. */
#include <immintrin.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
static inline __m512d rsqrt_nr(__m512d x, int steps) {
  const __m512d xh = _mm512_mul_pd(_mm512_set1_pd(0.5), x), c15 = _mm512_set1_pd(1.5);
  __m512d y = _mm512_rsqrt14_pd(x);
  for (int k = 0; k < steps; k++) y = _mm512_mul_pd(y, _mm512_fnmadd_pd(_mm512_mul_pd(xh, y), y, c15));
  return y;
}
int main(void) {
  srand(1);
  const double r = 1e-3, kn = (4.0/3.0)*0.5*1.3e9/(2*(1-0.35*0.35))*sqrt(r/2), ms = 1.0e-5, alpha = 0.5708;
  for (int steps = 1; steps <= 2; steps++) {
    double worst = 0, worst_rs = 0, sumsq = 0; long n = 0, nbit = 0;
    for (int it = 0; it < 2000000 / 8; it++) {
      double d2a[8], dpa[8], vna[8];
      for (int k = 0; k < 8; k++) {
        double delta = pow(10.0, -9 + 4.5 * rand() / (double)RAND_MAX);  /* 1e-9 .. 3e-5 m */
        double d = 2 * r - delta;
        d2a[k] = d * d; vna[k] = (rand() / (double)RAND_MAX - 0.5) * 0.1;
      }
      __m512d d2 = _mm512_loadu_pd(d2a), vn = _mm512_loadu_pd(vna), rc = _mm512_set1_pd(2 * r), zero = _mm512_setzero_pd();
      __m512d tiny = _mm512_set1_pd(1e-300);
      /* exact path */
      __m512d d = _mm512_sqrt_pd(d2), dp = _mm512_max_pd(_mm512_sub_pd(rc, d), zero), sd = _mm512_sqrt_pd(dp);
      __m512d mk = _mm512_set1_pd(ms * kn);
      __m512d f1 = _mm512_fmadd_pd(_mm512_mul_pd(_mm512_set1_pd(kn), dp), sd, _mm512_mul_pd(_mm512_mul_pd(_mm512_set1_pd(alpha), _mm512_sqrt_pd(_mm512_mul_pd(mk, sd))), vn));
      __m512d f1n = _mm512_div_pd(f1, d);
      /* rsqrt path */
      __m512d id = rsqrt_nr(_mm512_max_pd(d2, tiny), steps), d_ = _mm512_mul_pd(d2, id);
      __m512d dp_ = _mm512_max_pd(_mm512_sub_pd(rc, d_), zero), sd_ = _mm512_mul_pd(dp_, rsqrt_nr(_mm512_max_pd(dp_, tiny), steps));
      __m512d x = _mm512_mul_pd(mk, sd_);
      __m512d f2 = _mm512_fmadd_pd(_mm512_mul_pd(_mm512_set1_pd(kn), dp_), sd_, _mm512_mul_pd(_mm512_mul_pd(_mm512_set1_pd(alpha), _mm512_mul_pd(x, rsqrt_nr(_mm512_max_pd(x, tiny), steps))), vn));
      __m512d f2n = _mm512_mul_pd(f2, id);
      double a[8], b[8], ra[8], rb[8], sc[8];
      { __m512d el = _mm512_mul_pd(_mm512_mul_pd(_mm512_set1_pd(kn), dp), sd);
        __m512d dm = _mm512_mul_pd(_mm512_mul_pd(_mm512_set1_pd(alpha), _mm512_sqrt_pd(_mm512_mul_pd(mk, sd))), vn);
        _mm512_storeu_pd(sc, _mm512_div_pd(_mm512_add_pd(el, _mm512_abs_pd(dm)), d)); }
      _mm512_storeu_pd(a, f1n); _mm512_storeu_pd(b, f2n);
      _mm512_storeu_pd(ra, _mm512_div_pd(_mm512_set1_pd(1.0), _mm512_sqrt_pd(d2))); _mm512_storeu_pd(rb, id);
      for (int k = 0; k < 8; k++) {
        if (a[k] <= 0 && b[k] <= 0) continue;
        double e = fabs(b[k] - a[k]) / sc[k]; /* relative to |elastic| + |damping| */
        if (e > worst) worst = e;
        sumsq += e * e; n++; nbit += a[k] != b[k];
        double er = fabs(rb[k] - ra[k]) / ra[k]; if (er > worst_rs) worst_rs = er;
      }
    }
    printf("%d Newton step(s): %ld forces, Hertz force (f/d) error relative to |elastic|+|damping|: worst %.3e, rms %.3e; differ from sqrt/div in %.1f%%; 1/d worst rel error %.3e\n",
           steps, n, worst, sqrt(sumsq / n), 100.0 * nbit / n, worst_rs);
  }
}
