/** \file pour.h  The pour protocol: insert, fall, settle, measure.
 *
 * 1. Insertion (osp_insert_layer): bodies at random non-overlapping positions with uniformly
 *    random orientations, at rest, in dilute layers of packing fraction phi_column.
 *    - rain (the default): layers at most layer_d volume-equivalent diameters tall (N / layers
 *      bodies each).  The first starts bound_r + 2 rmax above the floor; each next one the same
 *      distance above the highest sphere of the bed, once the layer before has fallen
 *      (t_fall of its top) and the bed has come to rest to land_ke x m g d per particle (or
 *      t_max after the layer before, if it does not).  So
 *      no body falls further than one layer, whatever N: the impact speed is bounded.  A bed
 *      that fits in one layer is exactly the column.
 *    - column: all N bodies in one column (the impact speed grows as sqrt(N)).
 * 2. Stiffness (stiffness = 0, the default: chosen here; > 0: E x stiffness as given).  The
 *    deepest overlaps a pour expects are those of (a) a head-on impact at the design speed
 *    v = sqrt(2 g z_top) (z_top: the highest the first layer's top can be) of the smallest
 *    sphere r_min of a body (not counting spheres inside another, which touch nothing; at least
 *    OSP_BUMP_FRAC r_max, as the health check counts bumps) on the floor, the body's whole mass behind it (m* = m, R* = r_min:
 *    deeper than on a like sphere; the damped Hertz collision, osp_hertz_impact_overlap), and (b) the static load at the bottom of the finished bed, the
 *    weight of the bed above a cross-section of one particle, P d_volume^2 with P = rho g N V /
 *    area, on one contact of two smallest spheres (osp_hertz_static_overlap).  E is scaled by the
 *    smallest factor >= stiffness_min that keeps (a) below overlap_impact r_min and (b) below
 *    overlap_static r_min (overlaps scale as E^-2/5 and E^-2/3), at most 1.
 * 3. Time step dt = t_c / dt_frac, t_c the elastic Hertz contact time of two bodies
 *    (m* = m/2, R* = rmax/2) at the design speed, with the chosen E.
 * 4. Fall and settling until the kinetic energy per particle falls below ke_threshold x m g d
 *    (after the last layer's fall time), or t_max after the last layer's insertion: the result
 *    says which.  Every check_every
 *    steps: NaN, deep overlaps and runaway energy (more kinetic energy than the potential
 *    energy released so far) stop the run with an error naming the step and the body; such a
 *    run is never measured.
 * 5. phi in the slab (phi.h). */
#ifndef OSPACK_POUR_H
#define OSPACK_POUR_H

#include "ospack/phi.h"
#include "ospack/shape.h"
#include "ospack/sim.h"
#include "ospack/system.h"

#include <stdint.h>

/** Insertion modes (osp_pour_config.insert). */
enum osp_insert_mode {
  OSP_INSERT_RAIN = 0,  //!< layers of at most layer_d, each once the bed below has landed
  OSP_INSERT_COLUMN = 1 //!< one dilute column of all bodies
};

typedef struct osp_pour_config {
  int particles;        //!< number of bodies (unless bed_d > 0)
  double bed_d;         //!< > 0: particles for a bed this many bounding diameters tall at phi_bed_guess
  double phi_bed_guess; //!< packing fraction assumed by bed_d (0.65)
  int insert;           //!< osp_insert_mode
  double layer_d;       //!< rain: layer height at most this many volume-equivalent diameters (40)
  double land_ke;       //!< rain: next layer when KE per particle < this x m g d (1e-2)
  uint64_t seed;        //!< insertion seed
  double box;           //!< lateral box side [m]; 0 = box_d x d_volume
  double box_d;         //!< box side in volume-equivalent diameters when box = 0
  double phi_column;    //!< packing fraction of the insertion column
  double ke_threshold;  //!< settled when KE per particle < this x m g d
  double t_max;         //!< simulated-time cap after the last layer's insertion (and on each layer's landing) [s]
  int check_every;      //!< steps between settling/health checks
  double max_overlap;   //!< health: largest allowed overlap / radius
  int quench;           //!< 1: once the impacts are over, FIRE takes the bed to rest (quench.h)
  double quench_ke;     //!< the quench begins when KE per particle < this x m g d (after the last layer's fall)
  double quench_force;  //!< at rest: on every body net force < this x m g, torque < this x m g d (1e-2) and kinetic energy < ke_threshold x m g d
  int fire_every;       //!< steps between FIRE looks (5), and between the looks of dt_adapt
  int dt_adapt;         //!< 1: before the quench, dt re-chosen every fire_every steps as t_c(bound) / dt_frac,
                        //!< bound = 2 x the fastest sphere + what gravity adds in 3 looks, at most
                        //!< the contact time / fire_tc_frac (never with an explicit dt); 0: dt fixed
  double fire_tc_frac;  //!< FIRE's largest step: the contact time / this (10), at least the MD step
  double stiffness;     //!< E scale factor (E_used = E x stiffness); 0: chosen by the pour (2.)
  double stiffness_min; //!< chosen stiffness: at least this (0.01)
  double overlap_impact;//!< chosen stiffness: deepest impact overlap / r_min at most this (0.09)
  double overlap_static;//!< chosen stiffness: static overlap at the bed bottom / r_min at most this (0.02)
  long phi_points;      //!< Sobol points for phi
  osp_exec exec;        //!< execution settings of the pour's simulations (osp_exec_defaults)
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

/** What bound the chosen stiffness (osp_pour_result.stiffness_by). */
enum osp_stiffness_by {
  OSP_STIFF_GIVEN = 0,  //!< set by the caller
  OSP_STIFF_FLOOR,      //!< stiffness_min: the impacts and the load allow softer
  OSP_STIFF_IMPACT,     //!< the impact overlap
  OSP_STIFF_STATIC,     //!< the static load at the bottom
  OSP_STIFF_REAL        //!< the real E (1), and still deeper than the targets
};

extern const char *const osp_stiffness_by_names[]; //!< "given", "floor", "impact", ...

/** What ended the settling (osp_pour_result.stop). */
enum osp_stop {
  OSP_STOP_TIME = 0,       //!< t_max
  OSP_STOP_KINETIC,        //!< kinetic energy below the threshold (no quench)
  OSP_STOP_EQUILIBRIUM     //!< quenched to rest: every body's force, torque and kinetic energy below the thresholds
};

extern const char *const osp_stop_names[]; //!< "t_max", "settled", "equilibrium"

typedef struct osp_pour_result {
  osp_phi_result phi;   //!< the measurement
  int phi_measured;     //!< 0: the bed was too thin (the packing is still handed over)
  int particles, spheres;
  int layers;           //!< insertion layers
  double column_stretch;//!< the insertion column's height / the one phi_column gives (> 1: random insertion jammed)
  double stiffness;     //!< E scale used
  int stiffness_by;     //!< osp_stiffness_by
  double v_design;      //!< impact speed the stiffness and dt were chosen for [m/s]
  double overlap_impact;//!< expected deepest impact overlap / r_min with the E used
  double overlap_static;//!< expected static overlap at the bottom / r_min with the E used
  double overlap_seen;  //!< deepest overlap met at the checks / radius
  double box;           //!< lateral box side [m]
  double dt;            //!< time step [s] (the design step t_contact / dt_frac, or the given one)
  double dt_min, dt_max;//!< smallest and largest step taken [s]
  double t_contact;     //!< contact time used for dt [s]
  double alpha;         //!< damping coefficient used for the restitution (hertz.h)
  double t_fall;        //!< free-fall time of the column top; no settling check before it [s]
  double sim_time;      //!< simulated time [s]
  long steps;
  int settled;          //!< 1: at rest (stop is not OSP_STOP_TIME)
  int stop;             //!< osp_stop
  double t_quench;      //!< the quench began at this simulated time [s] (0: none)
  long quench_steps;    //!< steps of the quench
  long fire_looks, fire_stops; //!< FIRE looks, and those that stopped the bed
  double ke_per_particle; //!< at the end [J]
  double ke_threshold;  //!< the settling threshold ke_threshold x m g d [J]
  double wall_seconds;  //!< whole pour (insertion to measurement)
  double step_seconds;  //!< in the step loop only
  double sphere_steps_per_second; //!< spheres x steps / step_seconds
  long neighbour_builds;
  double timers[OSP_T_COUNT]; //!< the step timer table [s]
} osp_pour_result;

/** Particle count of a bed bed_d bounding diameters tall (cfg->bed_d > 0), else cfg->particles;
 *  the box side from cfg (box or box_d x d_volume, or the cylinder). */
int osp_pour_particles(const osp_shape *shape, const osp_params *par, const osp_pour_config *cfg);

/** Run one pour.  If `keep` is not NULL the final simulation is handed over (for dumps) when
 *  the simulation itself succeeded, even if phi could not be measured; the caller destroys
 *  it. */
int osp_pour_run(const osp_shape *shape, const osp_params *par, const osp_pour_config *cfg,
                 osp_pour_result *res, osp_sim **keep);

/** Write the packing as a LAMMPS text dump (id mol type x y z radius), atomically. */
int osp_pour_write_dump(const osp_sim *sim, const char *path);

#endif
