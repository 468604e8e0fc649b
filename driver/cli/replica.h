/** \file replica.h  Mean and standard error of replicate pours (`ospack pour --replicas`,
 *  `ospack sweep --replicas`): one formula, so the two commands agree to the last bit. */
#ifndef OSPACK_REPLICA_H
#define OSPACK_REPLICA_H

/** The mean of v[0..m) (summed in order) in *mean and, for m >= 2, its standard error
 *  sqrt(max(0, (sum v^2 - m mean^2) / (m - 1)) / m) in *err (left unchanged for m < 2). */
void replica_mean_err(const double *v, int m, double *mean, double *err);

#endif
