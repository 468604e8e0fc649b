/** \file sim.h  One DEM simulation: the system, its cell grid, neighbour list and pair plan,
 *  the step loop and its timer table.
 *
 * A step (velocity Verlet), five passes:
 *     kick(dt/2)+drift(dt) -> spheres from bodies -> [rescan the candidate pairs if a sphere
 *     moved more than skin2/2 since the last scan; rebuild the list when the displacements
 *     since its build may exceed (skin - skin2)/2; Morton re-sort every sort_every rebuilds]
 *     -> pair forces -> wall forces -> body force/torque (+ gravity)+kick(dt/2)
 *
 * Two lists (contact.c): the neighbour list within ri + rj + skin (osp_neigh), rebuilt from the
 * cells, and its candidates within ri + rj + skin2 (skin2 at most OSP_SKIN2_FRAC x skin; in the
 * pair plan, osp_pairplan, with the threads' shares), rescanned from it.  A
 * candidate scan is valid while no sphere has moved skin2/2 since it.  The list is valid for a
 * scan as long as every sphere has moved less than (skin - skin2)/2 since the build: then
 * every pair within ri + rj + skin2 at the scan is in the list.  The displacement since the
 * build is bounded by the sum of the largest displacements of the scans' epochs (each sphere's
 * displacement is the sum of its displacements in each epoch), so one displacement pass per
 * step serves both.
 */
#ifndef OSPACK_SIM_H
#define OSPACK_SIM_H

#include "ospack/cells.h"
#include "ospack/contact.h"
#include "ospack/exec.h"
#include "ospack/system.h"

#include <stdio.h>

/** Candidate skin: at most OSP_SKIN2_FRAC, at least OSP_SKIN2_MIN_FRAC of the list skin, chosen
 *  at each scan so that the next scan comes after about OSP_SCAN_STEPS steps at the speed of
 *  the fastest sphere (measured: perf/README.md). */
#ifndef OSP_SKIN2_FRAC
#define OSP_SKIN2_FRAC 0.25
#endif
#ifndef OSP_SKIN2_MIN_FRAC
#define OSP_SKIN2_MIN_FRAC 0.02
#endif
#ifndef OSP_SCAN_STEPS
#define OSP_SCAN_STEPS 40
#endif

/** Timer table (CoMD style): enum plus names, indentation shows nesting. */
enum osp_timer {
  OSP_T_STEP,     //!< whole steps
  OSP_T_DRIFT,    //!< first half kick + drift + free rotation + sphere positions/velocities and skin check, fused by chunks of bodies
  OSP_T_SPHERES,  //!< the step's barrier (threads) and the team's largest displacement
  OSP_T_NEIGH,    //!< binning + neighbour list (+ the candidate scan after it)
  OSP_T_SCAN,     //!< candidate scans between builds
  OSP_T_SORT,     //!< Morton re-sort
  OSP_T_FORCE,    //!< pair forces
  OSP_T_WALL,     //!< floor/wall forces
  OSP_T_REDUCE,   //!< body force and torque + second half kick
  OSP_T_COUNT
};

typedef struct osp_sim {
  osp_system *sys;       //!< owned
  osp_cells *cells;      //!< owned
  osp_neigh *nl;         //!< owned
  osp_pairplan *plan;    //!< owned: the pair loop's thread plan, candidates and packed rows over nl
  osp_exec exec;         //!< execution settings, as given at creation (kernel variants, balance looks)
  int builds_since_sort; //!< neighbour builds since the last Morton sort
  double skin2;          //!< skin of the candidate pairs [m] (of the current scan)
  long scan_step;        //!< the step of the last scan
  double moved;          //!< bound on any sphere's displacement from the list build to the last scan [m]
  long scans;            //!< candidate scans so far (each build makes one)
  long scan_id;          //!< plan->nscan after the last of them (another scan into the plan: rebuild)
  double *slot;          //!< [2 cap_slot] the step team's per-thread largest displacements, then its busy times, by parity
  int cap_slot;          //!< entries of each half of slot (twice the threads)
  double *busy;          //!< [cap_slot] each team thread's time at work (barrier waits excluded) since the last rebalance [s]
  long busy_steps;       //!< team steps those times cover
  long reparts;          //!< runs that stopped to deal the candidates out again (exec.repart_every, repart_tol)
  double timer[OSP_T_COUNT];  //!< accumulated seconds
  long calls[OSP_T_COUNT];    //!< timer calls
} osp_sim;

/** Take ownership of sys, plan the grid, build the list and compute the first forces, with the
 *  execution settings ex (copied; NULL: osp_exec_defaults).  OSP_EINVAL for settings out of
 *  range (then the caller keeps sys, as on every failure). */
int osp_sim_create(osp_sim **sim, osp_system *sys, const osp_exec *ex);

void osp_sim_destroy(osp_sim **sim);

/** Destroy the simulation but not its system, which is returned (NULL for no simulation): the
 *  pour adds bodies to a system between simulations. */
osp_system *osp_sim_release(osp_sim **sim);

/** Advance n steps. */
int osp_sim_run(osp_sim *sim, long n);

/** Rebuild the list (and forces) now, e.g. after moving bodies by hand. */
int osp_sim_refresh(osp_sim *sim);

/** Health check: NaN/Inf in the body state, or an overlap beyond max_overlap (fraction of a
 *  radius).  Returns OSP_EUNSTABLE with a message naming the step and the body. */
int osp_sim_check(const osp_sim *sim, double max_overlap);

/** Print the timer table (calls, total, % of step, ns per sphere-step). */
void osp_sim_print_timers(const osp_sim *sim, FILE *fp);

/** osp_sim_check that also returns the deepest overlap found (fraction of a radius). */
int osp_sim_check_overlap(const osp_sim *sim, double max_overlap, double *deepest);

extern const char *const osp_timer_names[OSP_T_COUNT];

#endif
