/** \file pour.h  The pour protocol: insert, fall, settle, measure.
 *
 * 1. N bodies at random non-overlapping positions and uniformly random orientations in a
 *    dilute column (packing fraction phi_column) starting one sphere diameter above the
 *    floor, at rest (osp_insert_column).
 * 2. Time step dt = t_c / dt_frac, t_c the elastic Hertz contact time of two bodies
 *    (m* = m/2, R* = rmax/2) at the impact speed of a free fall from the column top.
 * 3. Free fall of the column top to the floor (t = sqrt(2 z_top / g)), then settling until
 *    the kinetic energy per particle falls below ke_threshold x m g d, or t_max: the result
 *    says which.  Every check_every steps: NaN, deep overlaps and runaway energy (more
 *    kinetic energy than the potential energy released so far) stop the run with an error
 *    naming the step and the body; such a run is never measured.
 * 4. phi in the slab (phi.h). */
#ifndef OSPACK_POUR_H
#define OSPACK_POUR_H

#include "ospack/phi.h"
#include "ospack/shape.h"
#include "ospack/sim.h"
#include "ospack/system.h"

#include <stdint.h>

typedef struct osp_pour_config {
  int particles;        //!< number of bodies
  uint64_t seed;        //!< insertion seed
  double box;           //!< lateral box side [m]; 0 = box_d x d_volume
  double box_d;         //!< box side in volume-equivalent diameters when box = 0
  double phi_column;    //!< packing fraction of the insertion column
  double ke_threshold;  //!< settled when KE per particle < this x m g d
  double t_max;         //!< simulated-time cap [s]
  int check_every;      //!< steps between settling/health checks
  double max_overlap;   //!< health: largest allowed overlap / radius
  double stiffness;     //!< E scale factor (E_used = E x stiffness)
  long phi_points;      //!< Sobol points for phi
  int use_ref;          //!< reference force kernel
  /** Optional progress callback, called every check with (sim time, KE per particle [J],
   *  bed height [m], steps per second). */
  void (*progress)(void *ctx, double t, double ke, double height, double steps_per_s);
  void *progress_ctx;
  /** Optional hook, called once after insertion and the choice of dt and before the first
   *  step (bodies in insertion order, at rest; s->dt set), e.g. to write the initial column.
   *  A non-zero return (an OSP status, message set) stops the pour with that status. */
  int (*on_start)(void *ctx, const osp_system *s);
  void *on_start_ctx;
} osp_pour_config;

void osp_pour_defaults(osp_pour_config *c);

typedef struct osp_pour_result {
  osp_phi_result phi;   //!< the measurement
  int particles, spheres;
  double box;           //!< lateral box side [m]
  double dt;            //!< time step [s]
  double t_contact;     //!< contact time used for dt [s]
  double alpha;         //!< damping coefficient used for the restitution (hertz.h)
  double t_fall;        //!< free-fall time of the column top; no settling check before it [s]
  double sim_time;      //!< simulated time [s]
  long steps;
  int settled;          //!< 1: KE threshold reached; 0: stopped at t_max
  double ke_per_particle; //!< at the end [J]
  double ke_threshold;  //!< the settling threshold ke_threshold x m g d [J]
  double wall_seconds;  //!< whole pour (insertion to measurement)
  double step_seconds;  //!< in the step loop only
  double sphere_steps_per_second; //!< spheres x steps / step_seconds
  long neighbour_builds;
  double timers[OSP_T_COUNT]; //!< the step timer table [s]
} osp_pour_result;

/** Run one pour.  If `keep` is not NULL the final simulation is handed over (for dumps) when
 *  the simulation itself succeeded, even if phi could not be measured; the caller destroys
 *  it. */
int osp_pour_run(const osp_shape *shape, const osp_params *par, const osp_pour_config *cfg,
                 osp_pour_result *res, osp_sim **keep);

/** Write the packing as a LAMMPS text dump (id mol type x y z radius), atomically. */
int osp_pour_write_dump(const osp_sim *sim, const char *path);

#endif
