/** \file hertz.c  Calibration of the Hertz damping to a restitution coefficient.
 *
 * See hertz.h for the model.  The scaled collision
 *     x'' = -max(0, x^{3/2} + alpha x^{1/4} x'),  x(0) = 0, x'(0) = 1
 * is integrated with GSL's rk8pd at tight tolerance until x returns to 0; the exit speed is
 * the restitution e(alpha), which decreases monotonically from 1 at alpha = 0.  Bisection on
 * alpha finds the requested e to 1e-12.  Near x = 0 the damping term x^{1/4} x' has an
 * unbounded derivative; the adaptive stepper resolves it, and the crossing x = 0 is located
 * by bisection of the step size on the last step. */
#include "ospack/hertz.h"

#include "ospack/error.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_odeiv2.h>
#include <math.h>

typedef struct ode_par {
  double alpha;
  int clamp;
} ode_par;

static int collision_rhs(double s, const double y[], double dy[], void *params)
{
  (void)s;
  const ode_par *p = params;
  double x = y[0] > 0.0 ? y[0] : 0.0;
  double f = x * sqrt(x) + p->alpha * sqrt(sqrt(x)) * y[1];
  dy[0] = y[1];
  dy[1] = (f > 0.0 || !p->clamp) ? -f : 0.0;
  return GSL_SUCCESS;
}

int osp_hertz_restitution(double alpha, int clamp, double *e, double *s_contact)
{
  if (!(alpha >= 0.0) || !isfinite(alpha))
    return OSP_ERROR(OSP_EINVAL, "damping coefficient %g must be finite and >= 0", alpha);
  ode_par par = {alpha, clamp};
  gsl_odeiv2_system sys = {collision_rhs, NULL, 2, &par};
  const double h = 1e-3;
  gsl_odeiv2_driver *drv = gsl_odeiv2_driver_alloc_y_new(&sys, gsl_odeiv2_step_rk8pd, 1e-6, 1e-13, 1e-13);
  if (!drv) return OSP_ERROR(OSP_ENOMEM, "cannot allocate the ODE driver");
  double s = 0.0, y[2] = {0.0, 1.0};
  int status = OSP_OK;
  /* March in steps of h until x < 0, then bisect the last step for the crossing. */
  for (int k = 0; k < 100000; k++) {
    double s0 = s, y0[2] = {y[0], y[1]};
    double s1 = s + h;
    if (gsl_odeiv2_driver_apply(drv, &s, s1, y) != GSL_SUCCESS) {
      status = OSP_ERROR(OSP_EFAILED, "collision ODE failed at s = %g", s);
      break;
    }
    if (y[0] < 0.0 && k > 0) {
      double lo = 0.0, hi = h;
      for (int it = 0; it < 60; it++) {
        double mid = 0.5 * (lo + hi), ym[2] = {y0[0], y0[1]}, sm = s0;
        gsl_odeiv2_driver_reset(drv);
        gsl_odeiv2_driver_apply(drv, &sm, s0 + mid, ym);
        if (ym[0] < 0.0) hi = mid;
        else lo = mid;
        y[0] = ym[0];
        y[1] = ym[1];
      }
      *e = -y[1];
      if (s_contact) *s_contact = s0 + 0.5 * (lo + hi);
      gsl_odeiv2_driver_free(drv);
      return OSP_OK;
    }
  }
  gsl_odeiv2_driver_free(drv);
  if (status == OSP_OK) status = OSP_ERROR(OSP_EFAILED, "collision did not end (alpha = %g)", alpha);
  return status;
}

int osp_hertz_peak_overlap(double alpha, double *x_peak)
{
  if (!(alpha >= 0.0) || !isfinite(alpha))
    return OSP_ERROR(OSP_EINVAL, "damping coefficient %g must be finite and >= 0", alpha);
  ode_par par = {alpha, 1};
  gsl_odeiv2_system sys = {collision_rhs, NULL, 2, &par};
  const double h = 1e-3;
  gsl_odeiv2_driver *drv = gsl_odeiv2_driver_alloc_y_new(&sys, gsl_odeiv2_step_rk8pd, 1e-6, 1e-13, 1e-13);
  if (!drv) return OSP_ERROR(OSP_ENOMEM, "cannot allocate the ODE driver");
  double s = 0.0, y[2] = {0.0, 1.0};
  /* march until the approach speed x' changes sign, then bisect that step for x' = 0 */
  for (int k = 0; k < 100000; k++) {
    double s0 = s, y0[2] = {y[0], y[1]};
    if (gsl_odeiv2_driver_apply(drv, &s, s + h, y) != GSL_SUCCESS) break;
    if (y[1] < 0.0) {
      double lo = 0.0, hi = h, xm = y0[0];
      for (int it = 0; it < 60; it++) {
        double mid = 0.5 * (lo + hi), ym[2] = {y0[0], y0[1]}, sm = s0;
        gsl_odeiv2_driver_reset(drv);
        gsl_odeiv2_driver_apply(drv, &sm, s0 + mid, ym);
        if (ym[1] < 0.0) hi = mid;
        else lo = mid;
        xm = ym[0];
      }
      gsl_odeiv2_driver_free(drv);
      *x_peak = xm;
      return OSP_OK;
    }
  }
  gsl_odeiv2_driver_free(drv);
  return OSP_ERROR(OSP_EFAILED, "collision ODE did not reach its turning point (alpha = %g)", alpha);
}

double osp_hertz_impact_overlap(double m_star, double R_star, double E_star, double x_peak, double v)
{
  double kn = (4.0 / 3.0) * E_star * sqrt(R_star);
  return x_peak * pow(m_star * v * v / kn, 0.4);
}

double osp_hertz_static_overlap(double force, double R_star, double E_star)
{
  double kn = (4.0 / 3.0) * E_star * sqrt(R_star);
  return pow(force / kn, 2.0 / 3.0);
}

int osp_hertz_alpha(double e, double *alpha)
{
  if (!(e > 0.0 && e <= 1.0))
    return OSP_ERROR(OSP_ERANGE, "coefficient of restitution %g must be in (0, 1]", e);
  if (e == 1.0) {
    *alpha = 0.0;
    return OSP_OK;
  }
  double lo = 0.0, hi = 1.0, eh;
  OSP_TRY(osp_hertz_restitution(hi, 1, &eh, NULL));
  while (eh > e) {
    lo = hi;
    hi *= 2.0;
    if (hi > 1e6) return OSP_ERROR(OSP_ERANGE, "restitution %g is too small to reach", e);
    OSP_TRY(osp_hertz_restitution(hi, 1, &eh, NULL));
  }
  for (int it = 0; it < 200 && hi - lo > 1e-13 * hi; it++) {
    double mid = 0.5 * (lo + hi), em;
    OSP_TRY(osp_hertz_restitution(mid, 1, &em, NULL));
    if (em > e) lo = mid;
    else hi = mid;
  }
  *alpha = 0.5 * (lo + hi);
  return OSP_OK;
}

int osp_hertz_init(osp_hertz *h, double E, double nu, double e)
{
  if (!(E > 0.0) || !isfinite(E)) return OSP_ERROR(OSP_ERANGE, "Young's modulus %g must be > 0", E);
  if (!(nu > -1.0 && nu < 0.5)) return OSP_ERROR(OSP_ERANGE, "Poisson ratio %g must be in (-1, 0.5)", nu);
  h->E_star = E / (2.0 * (1.0 - nu * nu));
  h->e = e;
  return osp_hertz_alpha(e, &h->alpha);
}

double osp_hertz_contact_time(double m_star, double R_star, double E_star, double v)
{
  return 2.868 * pow(m_star * m_star / (R_star * E_star * E_star * v), 0.2);
}
