/** \file exec.h  Execution settings of a simulation: which variant of a kernel runs, from what
 *  size a system runs on the OpenMP team, and how often the step loop looks at the balance of
 *  its threads.
 *
 * A simulation gets them at creation (osp_sim_create; a pour passes osp_pour_config.exec) and
 * hands them to the kernels that have variants or threads (contact.h, rigid.h, cells.h).  All
 * but use_ref leave every result as it is: the variants of a kernel agree bit for bit (the
 * tests compare them), and the thread split only changes which thread computes what.  use_ref
 * swaps the fast pair loop for the scalar reference (contact_ref.c): the same physics, summed in
 * another order, so a pour with it differs from the fast one by rounding (and then by the chaos
 * of a pour). */
#ifndef OSPACK_EXEC_H
#define OSPACK_EXEC_H

typedef struct osp_exec {
  int contact_packed; //!< 1: on AVX-512 the fast pair loop reads one packed 64-byte row per sphere; 0: the `omp simd` gathers from eight arrays
  int rigid_simd;     //!< 1: on AVX-512 the sphere update and the body sums run 8 lanes per instruction; 0: the scalar loops
  long repart_every;  //!< team steps between looks at the threads' balance (> 0)
  int use_ref;        //!< 1: the scalar reference pair loop on one thread instead of the fast one; 0: the fast loop
  double repart_tol;  //!< a look that finds one thread slower per share than another by more than this fraction (>= 0) deals the candidates out again (osp_contact_repartition)
  int par_min;        //!< systems of at most this many spheres run every loop of the step on one thread, larger ones on the OpenMP team [spheres] (>= 0; 0: threaded however small)
} osp_exec;

/* par_min: one decision per system, on its sphere count, not one per loop on the loop's
 * length; the body, sphere and pair loops, the neighbour-list build and the pair loop's thread
 * plan all follow it.  On this machine's two vCPUs of one core, 900 trimers (2,700 spheres) ran
 * 1.5-2x slower on two threads when their loops were threaded (the ~6 fork/joins of a step cost
 * more than the second vCPU gives), 3,000 trimers broke even, and 10,000 trimers (30,000
 * spheres) ran 1.25x faster on two threads than on one once the body loops (10,000 bodies,
 * below the old per-loop limit of 32,768 items) were threaded too: hence 16384.  The
 * environment variable OSPACK_PAR_MIN sets it for the `ospack` commands; the tests set 0 to run
 * the threaded paths on small systems. */

/** The defaults: the fast pair loop with packed rows, SIMD sphere update and body sums, a look
 *  at the balance every 100 team steps with a tolerance of 0.05 (the tests look more often),
 *  systems above 16384 spheres on the OpenMP team. */
void osp_exec_defaults(osp_exec *ex);

#endif
