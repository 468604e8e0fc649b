/** \file testfns.c  Benchmark functions (see testfns.h). */
#include "testfns.h"

#include <math.h>
#include <string.h>

double testfn_sphere(const double *x, int n)
{
  double f = 0;
  for (int i = 0; i < n; i++) f += x[i] * x[i];
  return f;
}

double testfn_ellipsoid(const double *x, int n)
{
  if (n == 1) return x[0] * x[0];
  double f = 0;
  for (int i = 0; i < n; i++) f += pow(1e6, (double)i / (n - 1)) * x[i] * x[i];
  return f;
}

double testfn_rosenbrock(const double *x, int n)
{
  double f = 0;
  for (int i = 0; i + 1 < n; i++) {
    double a = x[i] * x[i] - x[i + 1], b = x[i] - 1;
    f += 100 * a * a + b * b;
  }
  return f;
}

double testfn_rastrigin(const double *x, int n)
{
  double f = 10.0 * n;
  for (int i = 0; i < n; i++) f += x[i] * x[i] - 10 * cos(6.283185307179586476925 * x[i]);
  return f;
}

testfn_fn testfn_by_name(const char *name)
{
  static const struct {
    const char *name;
    testfn_fn fn;
  } table[] = {{"sphere", testfn_sphere},
               {"ellipsoid", testfn_ellipsoid},
               {"rosenbrock", testfn_rosenbrock},
               {"rastrigin", testfn_rastrigin}};
  for (size_t i = 0; i < sizeof table / sizeof table[0]; i++)
    if (strcmp(name, table[i].name) == 0) return table[i].fn;
  return NULL;
}
