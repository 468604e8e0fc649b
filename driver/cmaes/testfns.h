/** \file testfns.h  Benchmark functions for the optimizer (minimum 0; Hansen's test suite).
 *
 *   sphere      f = sum x_i^2                                        minimum at 0
 *   ellipsoid   f = sum 1e6^{(i-1)/(n-1)} x_i^2  (condition 1e6)      minimum at 0
 *   rosenbrock  f = sum_{i<n} 100 (x_i^2 - x_{i+1})^2 + (x_i - 1)^2    minimum at 1 (a local
 *               minimum near x_1 = -1 for n >= 4)
 *   rastrigin   f = 10 n + sum (x_i^2 - 10 cos(2 pi x_i))              minimum at 0, ~10^n local
 *
 * All take (x, n) and are pure. */
#ifndef OSPACK_TESTFNS_H
#define OSPACK_TESTFNS_H

typedef double (*testfn_fn)(const double *x, int n);

double testfn_sphere(const double *x, int n);
double testfn_ellipsoid(const double *x, int n);
double testfn_rosenbrock(const double *x, int n);
double testfn_rastrigin(const double *x, int n);

/** The function called `name` ("sphere", ...), or NULL. */
testfn_fn testfn_by_name(const char *name);

#endif
