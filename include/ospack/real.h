/** \file real.h  Shared numeric constants.
 *
 * Every quantity is double: positions, the rigid-body state, the per-pair contact arithmetic
 * and every accumulation.  (A float contact kernel was planned and never built; it would have
 * to be shown not to change phi.) */
#ifndef OSPACK_REAL_H
#define OSPACK_REAL_H

#define OSP_PI 3.14159265358979323846

#endif
