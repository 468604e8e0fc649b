/** \file hertz.h  Frictionless Hertz normal contact with restitution damping: the pair physics.
 *
 * Two spheres (radii ri, rj) of bodies of masses mi, mj overlap by delta = ri + rj - |xi - xj|.
 *   1/R* = 1/ri + 1/rj,  E* = E / (2 (1 - nu^2)),  1/m* = 1/mi + 1/mj,
 *   kn = (4/3) E* sqrt(R*)                 (so the elastic force is kn delta^{3/2}),
 *   F  = max(0, kn delta^{3/2} + alpha sqrt(m* kn) delta^{1/4} vn)
 * with vn the approach speed along the normal (positive when closing).  The damping has the
 * standard Hertzian form (Tsuji et al. 1992; the gamma = 2 sqrt(5/6) beta sqrt(Sn m*) of
 * DESIGN.md is this form with alpha = sqrt(5) beta), for which the coefficient of restitution
 * does not depend on the impact speed.  In the scaled variables x = delta/delta0,
 * s = t v0/delta0, delta0 = (m* v0^2 / kn)^{2/5}, a collision obeys
 *   x'' = -max(0, x^{3/2} + alpha x^{1/4} x'),   x(0) = 0, x'(0) = 1,
 * and e = -x'(s_end).  Without the clamp, alpha = sqrt(5) |beta| with
 * beta = ln e / sqrt(ln^2 e + pi^2) (DESIGN.md's formula) gives exactly e; but the clamp removes
 * the attractive end of the damping force, and the realised restitution is then higher (0.55 for
 * a requested 0.5).  osp_hertz_alpha() therefore solves the ODE for the alpha that gives the
 * requested e *with* the clamp (alpha = 0.5708 for e = 0.5, instead of 0.4818), so the
 * realised restitution is exactly e.  The floor is a sphere of infinite radius and mass:
 * R* = ri, m* = mi.
 *
 * Elastic contact time (e = 1) at impact speed v: t_c = 2.868 (m*^2 / (R* E*^2 v))^{1/5}.
 */
#ifndef OSPACK_HERTZ_H
#define OSPACK_HERTZ_H

#include <math.h>

/** Contact constants shared by every pair of one simulation. */
typedef struct osp_hertz {
  double E_star; //!< E / (2 (1 - nu^2)) [Pa]
  double alpha;  //!< damping coefficient for restitution e (dimensionless)
  double e;      //!< requested coefficient of restitution
} osp_hertz;

/** Set E*, and alpha for restitution e in (0, 1]. */
int osp_hertz_init(osp_hertz *h, double E, double nu, double e);

/** The alpha that gives restitution e (0 < e <= 1) with the no-attraction clamp. */
int osp_hertz_alpha(double e, double *alpha);

/** Restitution and scaled contact duration of the scaled collision ODE for a given alpha,
 *  with (clamp = 1) or without (clamp = 0) the no-attraction clamp, integrated to relative
 *  accuracy ~1e-10 (GSL odeiv2, rk8pd). */
int osp_hertz_restitution(double alpha, int clamp, double *e, double *s_contact);

/** Deepest scaled overlap x_peak = delta_max / delta0 of the damped collision (with the clamp),
 *  delta0 = (m* v^2 / kn)^{2/5}: (5/4)^{2/5} = 1.0934 without damping, 0.8286 for the alpha of
 *  e = 0.5.  Integrated like osp_hertz_restitution, the turning point x' = 0 bisected. */
int osp_hertz_peak_overlap(double alpha, double *x_peak);

/** Deepest overlap [m] of a head-on impact at speed v: x_peak (m* v^2 / kn)^{2/5}. */
double osp_hertz_impact_overlap(double m_star, double R_star, double E_star, double x_peak, double v);

/** Overlap [m] of a contact carrying a static load force [N]: (force / kn)^{2/3}. */
double osp_hertz_static_overlap(double force, double R_star, double E_star);

/** Elastic Hertz contact time 2.868 (m*^2 / (R* E*^2 v))^{1/5} [s]. */
double osp_hertz_contact_time(double m_star, double R_star, double E_star, double v);

/** Normal force magnitude for overlap delta > 0 and approach speed vn (closing > 0):
 *  max(0, kn delta^{3/2} + alpha sqrt(m* kn) delta^{1/4} vn), kn = (4/3) E* sqrt(R*).
 *  ~12 flops and 2 sqrt. */
static inline double osp_hertz_force(double delta, double vn, double R_star, double m_star,
                                     double E_star, double alpha)
{
  double kn = (4.0 / 3.0) * E_star * sqrt(R_star);
  double sd = sqrt(delta);
  double f = kn * delta * sd + alpha * sqrt(m_star * kn * sd) * vn;
  return f > 0.0 ? f : 0.0;
}

#endif
