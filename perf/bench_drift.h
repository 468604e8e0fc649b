/** \file bench_drift.h  The time step in a bed: energy drift with the damping off, and the
 *  approach speeds and static contacts over a pour.
 *
 * drift: a settled periodic bed (a pour of 300 trimers at the pour's stiffness, E x 0.01; and
 * the benchmark template at the real E, bench_bed.h) is integrated with the damping off
 * (e = 1, alpha = 0) and gravity on, at dt = t_c(v_design) / frac for each frac, from the same
 * state.  The total energy
 *     E = sum_b (1/2 m V^2 + 1/2 L.I^-1 L + m g Z) + sum over contacts (2/5) kn delta^{5/2}
 * (sphere pairs of different bodies and spheres on the floor; kn = (4/3) E* sqrt(R*), the
 * elastic energy of F = kn delta^{3/2}) is conserved by the dynamics; velocity Verlet with the
 * symplectic rotation should keep its error bounded (O(dt^2) oscillation, no secular drift)
 * except where the force is not smooth (contacts opening and closing: F'' is singular at
 * delta = 0).  Reported: the energy error in units of N m g d, its largest excursion over the
 * first quarter, half and all of the run (a bounded error stays put, a drift doubles, a random
 * walk grows by sqrt 2), and the least-squares drift rate, also relative to the total energy
 * and to the elastic energy.
 *
 * approach: the default 900-trimer pour (the insertion, dt and stop rule of pour.c, E x 0.01)
 * stepped in chunks of `every` steps; after each chunk every listed pair and floor contact that
 * closes at speed vn and will touch within the next chunk (0 < gap < vn x every x dt) counts as an
 * impact at vn.  Per window of simulated time: impacts, their largest and 99th-percentile speed,
 * and at the window's end the contacts, the deepest overlap and the stiffest static oscillation:
 * the linearised contact stiffness k = (3/2) kn delta^{1/2} (omega^2 = k / m* for one contact) and
 * the Gershgorin bound omega^2 <= 2 max_b sum_c k_c / m_b on the bed's highest translational
 * mode.  A contact of impact speed v lasts t_c(v) ~ pi / omega_eq; resolving it and the static
 * oscillations alike with `frac` steps needs dt <= min(t_c(v_max), pi / omega_max) / frac: the
 * table gives the steps that a dt re-chosen from each window's (known-after-the-fact) largest
 * approach speed would have taken, and those of a causal rule: after each look, the next chunk's
 * approach speeds are bounded by 2 |v|max (the fastest sphere) + 2 g x 3 chunks, and dt could be
 * t_c(that bound) / frac.  With `adaptive` the pour steps so (pour.c's stop rule, checked at the
 * same simulated times), and its phi is measured: the experiment that says whether the rule is
 * safe for phi. */
#ifndef OSPACK_PERF_BENCH_DRIFT_H
#define OSPACK_PERF_BENCH_DRIFT_H

#include "ospack/cells.h"
#include "ospack/exec.h"
#include "ospack/system.h"

#include <stdint.h>
#include <stdio.h>

#define BENCH_DRIFT_MAX 16 //!< entries of the frac list

/** Elastic energy sum (2/5) kn delta^{5/2} of the overlapping listed pairs and of the floor
 *  contacts [J]; *contacts (if not NULL) gets their number.  The list must be valid (sim.c
 *  keeps it so between steps). */
double bench_elastic_energy(const osp_system *s, const osp_neigh *nl, long *contacts);

/** Kinetic + gravitational (m g Z) + elastic energy [J]. */
double bench_total_energy(const osp_system *s, const osp_neigh *nl);

typedef struct bench_drift_config {
  double fracs[BENCH_DRIFT_MAX]; //!< t_c / dt (50 40 30 20 15 10)
  int nfrac;
  int particles; //!< bodies of the bed (300)
  double box_d;  //!< box side in volume-equivalent diameters (4.2)
  double settle; //!< simulated time of the pour that makes the soft bed [s] (1.0)
  double t_run;  //!< simulated time at each frac [s] (0.5)
  int samples;   //!< energy samples per run (200)
  int real;      //!< 1: also the bed at the real E (1)
  osp_exec exec; //!< execution settings of every pour and simulation of the suite (osp_exec_defaults)
} bench_drift_config;

void bench_drift_defaults(bench_drift_config *c);

/** Run the drift suite: the table to `out`, every energy sample to `csv` (if not NULL). */
int bench_drift_run(const bench_drift_config *c, FILE *out, FILE *csv);

typedef struct bench_approach_config {
  int particles;                 //!< bodies (900, the default pour)
  uint64_t seed;                 //!< insertion seed (1)
  double dt_frac;                //!< t_c / dt of the pour (50)
  double t_max;                  //!< simulated time [s] (1.5)
  double window;                 //!< table row every this much simulated time [s] (0.05)
  int every;                     //!< steps between looks at the approaching pairs (5)
  double fracs[BENCH_DRIFT_MAX]; //!< resolutions for the re-chosen dt (50 40 30 20 15 10)
  int nfrac;
  int adaptive;    //!< 1: step with dt re-chosen after every look, t_c(2 |v|max) / dt_frac (0)
  long phi_points; //!< Sobol points for phi at the end (0: none) (4e6)
  osp_exec exec;   //!< execution settings of the pour's simulation (osp_exec_defaults)
} bench_approach_config;

void bench_approach_defaults(bench_approach_config *c);

/** Run the approach suite: the table to `out`, one CSV line per window to `csv`. */
int bench_approach_run(const bench_approach_config *c, FILE *out, FILE *csv);

#endif
