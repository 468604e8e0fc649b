/** \file replica.c  Mean and standard error of replicate pours (replica.h). */
#include "replica.h"

#include <math.h>

void replica_mean_err(const double *v, int m, double *mean, double *err)
{
  double s = 0, s2 = 0;
  for (int i = 0; i < m; i++) {
    s += v[i];
    s2 += v[i] * v[i];
  }
  *mean = s / m;
  if (m > 1) *err = sqrt(fmax(0.0, (s2 - m * *mean * *mean) / (m - 1)) / m);
}
