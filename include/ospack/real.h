/** \file real.h  Shared numeric constants and the threading limit of a system.
 *
 * Every quantity is double: positions, the rigid-body state, the per-pair contact arithmetic
 * and every accumulation.  (A float contact kernel was planned and never built; it would have
 * to be shown not to change phi.) */
#ifndef OSPACK_REAL_H
#define OSPACK_REAL_H

#define OSP_PI 3.14159265358979323846

/** Systems of at most osp_par_min spheres run every loop of the step on one thread; larger
 *  ones run all of them (body, sphere and pair loops alike) on the OpenMP team.  One decision
 *  per system, on its sphere count, not one per loop on the loop's length: on this machine's
 *  two vCPUs of one core, 900 trimers (2,700 spheres) ran 1.5-2x slower on two threads when
 *  their loops were threaded (the ~6 fork/joins of a step cost more than the second vCPU
 *  gives), 3,000 trimers broke even, and 10,000 trimers (30,000 spheres) ran 1.25x faster on
 *  two threads than on one once the body loops (10,000 bodies, below the old per-loop limit
 *  of 32,768 items) were threaded too.  Default 16384; the environment variable
 *  OSPACK_PAR_MIN sets it; tests set it to 0 to run the threaded paths on small systems. */
extern int osp_par_min;
#define OSP_PAR_MIN osp_par_min

#endif
