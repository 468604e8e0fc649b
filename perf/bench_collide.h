/** \file bench_collide.h  Time-step resolution of single impacts: the realised restitution of
 *  head-on sphere-sphere and sphere-floor collisions and of trimer impacts, at dt = t_c / frac.
 *
 * The pour chooses dt = t_c(v_design) / dt_frac, t_c = 2.868 (m*^2 / (R* E*^2 v))^{1/5} the
 * elastic Hertz contact time of two bodies (m* = m/2, R* = rmax/2) at the free-fall speed
 * v_design from the column top (pour.h).  An impact at another speed v, or with another
 * effective mass, has another contact time: t_c ∝ m_eff^{2/5} R*^{-1/5} v^{-1/5}, so a slow
 * impact is better resolved and the floor (m* = m, R* = r) is resolved 2^{1/5} times better
 * than a sphere pair at the same speed.  The restitution of one collision depends on dt only
 * through dt / t_c(v) (the scaled ODE of hertz.h has no other parameter), so the tables hold
 * at any stiffness.
 *
 * Each impact runs in the real engine (osp_system + osp_sim: the fast pair loop, the floor,
 * velocity Verlet and the rigid rotation) with g = 0, from a first touch placed at a fraction
 * (k + 1/2) / phases of a step (the error depends on where the touch falls in a step).  The
 * realised normal restitution of the first contact is
 *     e_n = -(v_i - v_j) . n |after / (v_i - v_j) . n |before
 * with v the velocity of the contact point (for a frictionless contact: of the sphere centre,
 * V + w x (x_i - X), from the body state at the end of the step), n the contact normal at the
 * first touch (+z for the floor), "after" the end of the first contact episode (every sphere
 * force zero again).
 *
 * A rigid body touched off its centre of mass responds with the effective mass
 *     1/m_eff = sum over the two bodies of 1/m + (r x n) . I^-1 (r x n)    (r = x_i - X)
 * while the damping uses the body masses (1/m* = 1/mi + 1/mj, hertz.h).  In the scaled ODE
 * this multiplies alpha by sqrt(m* / m_eff): the contact restitutes e(alpha sqrt(m* / m_eff)) < e
 * even as dt -> 0 (k contacts at once, symmetric about the centre of mass: m_eff = m* / k), and
 * lasts t_c (m_eff/m*)^{2/5}, i.e. fewer steps.  The tables give that prediction, the dt -> 0
 * reference (dt = t_c / ref_frac) and the error of each frac against both. */
#ifndef OSPACK_PERF_BENCH_COLLIDE_H
#define OSPACK_PERF_BENCH_COLLIDE_H

#include "ospack/exec.h"
#include "ospack/shape.h"
#include "ospack/system.h"

#include <stdio.h>

#define BENCH_COLLIDE_MAX 16 //!< entries of each list of the configuration

typedef struct bench_collide_config {
  double fracs[BENCH_COLLIDE_MAX]; //!< t_c / dt to measure (50 30 20 15 10)
  int nfrac;
  double e[BENCH_COLLIDE_MAX]; //!< requested restitutions (0.2 0.5 0.9)
  int ne;
  double v[BENCH_COLLIDE_MAX]; //!< normal approach speeds of the head-on impacts [m/s] (0.01 ... 3,
                               //!< with v_design)
  int nv;
  double v_design;  //!< speed dt is chosen at [m/s]; 0: free fall from the default trimer pour's
                    //!< column top
  double stiffness; //!< E scale (0.01, the pour's default)
  int phases;       //!< first-touch phases within a step (8)
  double ref_frac;  //!< t_c / dt of the dt -> 0 reference (2000)
  osp_exec exec;    //!< execution settings of every impact's simulation (osp_exec_defaults)
} bench_collide_config;

void bench_collide_defaults(bench_collide_config *c);

/** One impact. */
typedef struct bench_impact {
  double e_n;          //!< realised normal restitution of the first contact
  double energy_ratio; //!< kinetic energy after / before the first contact episode
  double vn;           //!< normal approach speed of the first contact [m/s]
  double m_eff;  //!< effective mass of the first contact along its normal [kg] (one contact alone)
  double m_star; //!< the m* the damping uses for it [kg]
  long steps;    //!< steps with a contact force in the first episode
  int touched;   //!< contacts in the first episode (the most spheres of one body that touched)
  int first_touch; //!< the same at the first step with a force
  int episodes;    //!< contact episodes seen (the first + any within 3 of its durations after it)
} bench_impact;

/** Geometry of an impact: one body falling onto the floor (nbody 1) or two bodies approaching
 *  along x (nbody 2: body 0 at +v/2, body 1 at -v/2, body 1 displaced by offset[1], offset[2]
 *  in y and z), in orientations q[b] (body -> space). */
typedef struct bench_impact_case {
  const char *name; //!< "apex down", ...
  const osp_shape *shape;
  int nbody;        //!< 1: floor; 2: pair
  double q[2][4];   //!< orientations
  double offset[3]; //!< body 1's lateral offset [m] (pairs)
  int symmetric;    //!< > 1: that many spheres touch at once, symmetric about the centre of mass
} bench_impact_case;

/** Run one impact at approach speed v (of the bodies: the falling body's speed, or the
 *  relative speed of the pair) with time step dt, the first touch at `phase` in (0, 1) of a
 *  step after the first full step.  par: material and e (g is set to 0); ex: the execution
 *  settings of its simulation (NULL: osp_exec_defaults). */
int bench_impact_run(const bench_impact_case *ic, const osp_params *par, const osp_exec *ex,
                     double v, double dt, double phase, bench_impact *out);

/** The collision suite: the head-on sphere tables, the trimer table, printed to `out` with the
 *  parameters; every impact as one CSV line to `csv` when not NULL.  Returns OSP_OK or the
 *  error of a failed run. */
int bench_collide_run(const bench_collide_config *c, FILE *out, FILE *csv);

/** The design speed of the default trimer pour: sqrt(2 g z_top), z_top the column top of its
 *  insertion (seed 1). */
int bench_collide_design_speed(double *v);

#endif
