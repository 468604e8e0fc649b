/** \file quench.h  FIRE relaxation of the rigid bodies to mechanical equilibrium.
 *
 * FIRE (Bitzek, Koskinen, Gähler, Moseler & Gumbsch, PRL 97, 170201, 2006) on the bodies'
 * generalised velocities: every few MD steps the power P = sum_b F_b . V_b + T_b . w_b (net
 * force with gravity, torque, centre-of-mass and angular velocity) is looked at.
 *   P > 0: V <- (1 - a) V + a |V| F/|F| over all bodies (and likewise w with T, in the body
 *          frames); after n_min such looks in a row dt <- min(f_inc dt, dt_max), a <- f_a a.
 *   P <= 0: every body stops (V = 0, L = 0), dt <- f_dec dt, a <- a_start.
 * So the bed runs downhill in its energy as fast as the integrator allows and never climbs:
 * it reaches a local minimum of the gravitational and elastic energy, the mechanically stable
 * state a long settle creeps towards.  The parameters are Bitzek's (n_min 5, f_inc 1.1,
 * f_dec 0.5, a_start 0.1, f_a 0.99), but for dt_max, which the caller bounds by the contact
 * time (Bitzek's 10 dt_md would be t_c / 2 at dt_md = t_c / 20: a pour blew up there). */
#ifndef OSPACK_QUENCH_H
#define OSPACK_QUENCH_H

#include "ospack/system.h"

typedef struct osp_fire {
  double dt_md;       //!< the MD time step the quench starts from [s]
  double dt_max;      //!< largest step [s]
  double dt_min;      //!< smallest step (dt_md / 4) [s]
  double a, a_start;  //!< mixing
  double f_inc, f_dec, f_a;
  int n_min, n_pos;
  long looks, stops;  //!< looks so far, of which P <= 0
} osp_fire;

/** Bitzek's parameters around the step dt_md (dt_max = dt_max_frac x dt_md). */
void osp_fire_init(osp_fire *f, double dt_md, double dt_max_frac);

/** One look at the bodies (their forces and torques of the last step): mix or stop them, and
 *  return the next time step. */
double osp_fire_look(osp_fire *f, osp_system *sys);

/** Largest net force [N] (gravity included) and torque [N m] on any body. */
void osp_system_max_load(const osp_system *sys, double *force, double *torque);

/** Largest kinetic energy (translation + rotation) of any body [J]. */
double osp_system_max_kinetic_energy(const osp_system *sys);

#endif
