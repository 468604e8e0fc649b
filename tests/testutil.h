/** \file testutil.h  cmocka plus relative/absolute comparisons that say what failed (GSL style). */
#ifndef OSPACK_TESTUTIL_H
#define OSPACK_TESTUTIL_H

#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

/** Fail unless |got - want| <= tol |want| (and both finite). */
#define assert_rel(got, want, tol, desc)                                                       \
  do {                                                                                         \
    double g_ = (got), w_ = (want), t_ = (tol);                                                \
    if (!(isfinite(g_) && fabs(g_ - w_) <= t_ * fabs(w_)))                                     \
      fail_msg("%s: got %.15g, want %.15g (rel err %.3g > %.3g)", (desc), g_, w_,              \
               fabs(g_ - w_) / fabs(w_), t_);                                                  \
  } while (0)

/** Fail unless |got - want| <= tol. */
#define assert_abs(got, want, tol, desc)                                                       \
  do {                                                                                         \
    double g_ = (got), w_ = (want), t_ = (tol);                                                \
    if (!(isfinite(g_) && fabs(g_ - w_) <= t_))                                                \
      fail_msg("%s: got %.15g, want %.15g (abs err %.3g > %.3g)", (desc), g_, w_,              \
               fabs(g_ - w_), t_);                                                             \
  } while (0)

/* ---- skips: a test that cannot check something in this build says so ----
 * A test executable whose tests passed but skipped something exits 77, which ctest reports as
 * "Skipped" (SKIP_RETURN_CODE in tests/CMakeLists.txt); .ci/run fails on any skip that is not
 * on its allow-list.  cmocka itself counts a skip as a pass. */

/** How many tests (or parts of tests) this executable has skipped. */
static inline int *osp_test_skips(void)
{
  static int n;
  return &n;
}

/** Record that part of a test cannot run in this build, and why; the rest of it goes on. */
static inline void osp_skip_part(const char *why)
{
  ++*osp_test_skips();
  print_message("[  SKIP    ] %s\n", why);
}

/** Stop the current test as skipped, saying why. */
#define osp_skip(why)                                                                          \
  do {                                                                                         \
    osp_skip_part(why);                                                                        \
    skip();                                                                                    \
  } while (0)

/** The exit status of a test executable from cmocka's count of failed tests: 1 on a failure,
 *  else 77 when something was skipped, else 0. */
static inline int osp_test_status(int failed)
{
  return failed ? 1 : *osp_test_skips() ? 77 : 0;
}

/** cmocka_run_group_tests(tests, NULL, NULL) with skips reported as exit 77. */
#define osp_run_tests(tests) osp_test_status(cmocka_run_group_tests(tests, NULL, NULL))

#endif
