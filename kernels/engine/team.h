/** \file team.h  (private to kernels/) Running a range kernel over a system's items. */
#ifndef OSPACK_TEAM_H
#define OSPACK_TEAM_H

#ifdef _OPENMP
#include <omp.h>
#endif

/* OVER_RANGES(sys, par_min, n, call): run `call` (which uses lo and hi) on [0, n) split among an
 * OpenMP team when the system is threaded (more than par_min spheres: the simulation's
 * osp_exec.par_min, which the caller passes), or once on the whole range, without any OpenMP
 * region, when it is not: an empty region costs ~1.3 us in libgomp, ~10 % of a 2,700-sphere
 * step when each of its seven loops paid it. */
#ifdef _OPENMP
#define OVER_RANGES(sys, par_min, n, call)                                                     \
  do {                                                                                         \
    if ((sys)->nsph > (par_min)) {                                                             \
      _Pragma("omp parallel") {                                                                \
        const int t_ = omp_get_thread_num(), nt_ = omp_get_num_threads();                     \
        const int lo = (int)((long)(n) * t_ / nt_), hi = (int)((long)(n) * (t_ + 1) / nt_);   \
        call;                                                                                  \
      }                                                                                        \
    } else {                                                                                   \
      const int lo = 0, hi = (n);                                                              \
      call;                                                                                    \
    }                                                                                          \
  } while (0)
#else
#define OVER_RANGES(sys, par_min, n, call)                                                     \
  do {                                                                                         \
    (void)(par_min);                                                                           \
    const int lo = 0, hi = (n);                                                                \
    call;                                                                                      \
  } while (0)
#endif

#endif
