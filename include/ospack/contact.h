/** \file contact.h  Contact force kernels: sphere-sphere (half neighbour list) and walls.
 *
 * Two flavours of the pair loop: osp_contact_forces (over the "candidate" pairs found from the
 * half list and kept, split by thread, in an osp_pairplan; `omp simd` vectorised, threaded;
 * see contact.c) and osp_contact_forces_ref (plain scalar, the readable reference the tests
 * hold the fast one to).  The fast loop's variant (packed rows or gathers) is an execution
 * setting (exec.h).
 * Both *overwrite* fx, fy, fz with the pair forces; osp_contact_walls then adds the floor (or
 * cylinder) forces. */
#ifndef OSPACK_CONTACT_H
#define OSPACK_CONTACT_H

#include "ospack/cells.h"
#include "ospack/exec.h"
#include "ospack/system.h"

/** The fast pair loop's plan over one neighbour list (contact.c): the threads' ranges of
 *  spheres and their cross pairs (remade after every list build and for every new team size or
 *  change of the threads' speeds), the candidate pairs split by thread (rescanned from the
 *  list), and the packed rows the AVX-512 loop reads.  A simulation owns one beside its list
 *  (sim.h); the contact functions below take both. */
typedef struct osp_pairplan {
  /* the thread plan */
  int nt;             //!< threads planned for (0: none yet)
  long build;         //!< the list build it was made on (osp_neigh.builds)
  int cap_t;          //!< threads allocated for
  int *split;         //!< [cap_t + 1] first sphere of each thread's range (nt + 1 used; ranges begin at body boundaries)
  double *speed;      //!< [cap_t] each thread's relative speed, for the split (1 until measured; osp_pairplan_speed)
  int dirty;          //!< speed changed since the plan: re-plan at the next scan or repartition
  int speed_nt;       //!< the team size the speeds were measured for (kept through plans for other sizes)
  int *xstart;        //!< [cap_t + 1] offsets into xk by thread
  int *xk;            //!< [xcap] cross pairs (list indices): the earlier pairs whose second member a thread owns
  size_t xcap;        //!< allocated entries of xk
  /* the candidates: listed pairs within ri + rj + cskin */
  int **ci, **cj;     //!< [cap_t] a thread's candidates (first, second member; sphere indices): cross, then own
  size_t *ccap;       //!< [cap_t] their capacities (entries)
  int *cx, *cn;       //!< [cap_t] cross candidates, all candidates of each thread
  double cskin;       //!< skin of the candidates [m]
  long cbuild;        //!< the list build they were scanned from (osp_neigh.builds; -1: none valid)
  int cuniform;       //!< every sphere had the same radius and mass at the scan
  long nscan;         //!< candidate scans so far (a simulation checks that the last was its own)
  long nrepart;       //!< new thread splits of the same candidates (osp_contact_repartition)
  /* the packed rows (AVX-512 builds) */
  double *pk;         //!< [8 cap_pk] x y z r [m], vx vy vz [m/s], invm [1/kg] per sphere, one cache line
  int cap_pk;         //!< spheres allocated in pk and pk2
  double *pk2;        //!< [8 cap_pk] a second set of rows for a team of threads: steps alternate between
                      //!< the two, so that no thread overwrites rows another may still read
} osp_pairplan;

/** An empty plan (no threads planned, no candidates): osp_contact_candidates fills it. */
int osp_pairplan_create(osp_pairplan **plan);

void osp_pairplan_destroy(osp_pairplan **plan);

/** Bytes held by the plan: cross pairs, candidates and packed rows. */
size_t osp_pairplan_bytes(const osp_pairplan *plan);

/** The relative speed of thread t of a team of nt that the split uses: the one measured for a
 *  team of this size (speed, kept through plans for other sizes, as when a benchmark
 *  alternates 1 and 2 threads), or 1. */
static inline double osp_pairplan_speed(const osp_pairplan *plan, int nt, int t)
{
  return plan->speed && plan->speed_nt == nt && plan->speed[t] > 0.0 ? plan->speed[t] : 1.0;
}

/** Threads the pair loop plans for a system of n spheres: the OpenMP team size above par_min
 *  spheres (osp_exec.par_min), else 1. */
int osp_contact_team_size(int n, int par_min);

/** Candidates of the fast pair loop: the pairs of the list nl with |xi - xj| < ri + rj + skin2
 *  (0 <= skin2 <= the list's skin), split by thread, into plan (re-planned first when the list
 *  was rebuilt, the team size changed or the speeds moved; the team:
 *  osp_contact_team_size(sys->nsph, ex->par_min)).  Valid until a sphere moves skin2/2, the
 *  radii or masses change or the list is rebuilt; the caller keeps count (sim.c).  OSP_ENOMEM
 *  or OSP_EINVAL on failure. */
int osp_contact_candidates(osp_system *sys, const osp_neigh *nl, osp_pairplan *plan, double skin2,
                           const osp_exec *ex);

/** Fast pair forces over the plan's candidates (vectorised, threaded, the same result on any
 *  number of threads; ex->contact_packed chooses the packed rows or the gathers on AVX-512).
 *  OSP_EINVAL when nl was rebuilt since they were scanned. */
int osp_contact_forces_cached(osp_system *sys, const osp_neigh *nl, const osp_pairplan *plan,
                              const osp_exec *ex);

/** The share of thread t of a team of `team` threads that runs this together (sim.c): the
 *  forces of the spheres [plan->split[t], plan->split[t+1]) (the ranges begin at body
 *  boundaries), or all of them on thread 0 when the team is not the one planned for.
 *  rows: the packed rows the sphere update of this step wrote (plan->pk or plan->pk2), or
 *  NULL: then the loop packs plan->pk itself from the arrays (both only with
 *  ex->contact_packed on AVX-512; else the loop gathers from the arrays). */
void osp_contact_forces_team(osp_system *sys, const osp_pairplan *plan, const osp_exec *ex, int t,
                             int team, double *rows);

/** Deal the plan's candidates out to the threads again for the speeds in plan->speed, when
 *  they changed (plan->dirty): the same pairs in the same pair order, so the forces stay the
 *  same to the bit, without the rescan that would move the displacement reference.
 *  OSP_EINVAL for candidates older than the list nl. */
int osp_contact_repartition(osp_system *sys, const osp_neigh *nl, osp_pairplan *plan);

/** Fast pair forces from the list alone: the candidates with skin2 = 0, then their forces. */
int osp_contact_forces(osp_system *sys, const osp_neigh *nl, osp_pairplan *plan, const osp_exec *ex);

/** Reference pair forces (same physics, scalar, with branches). */
void osp_contact_forces_ref(osp_system *sys, const osp_neigh *nl);

/** Add floor (z = 0) or cylindrical-wall forces (on the OpenMP team above ex->par_min spheres). */
void osp_contact_walls(osp_system *sys, const osp_exec *ex);
/** The same on spheres [i0, i1) only. */
void osp_contact_walls_range(osp_system *sys, int i0, int i1);

/** Spheres smaller than OSP_BUMP_FRAC x the largest radius are bumps on their body: their
 *  overlaps count against that length, not their own radius (a bump pressed into a floor by
 *  its body is cut short by the body's larger spheres; in its own radius it would demand a
 *  stiffness beyond the real E for the optimizer's random 25-sphere shapes). */
#define OSP_BUMP_FRAC 0.25

/** Largest overlap as a fraction of the smaller radius (at least OSP_BUMP_FRAC x the largest),
 *  over listed pairs and the walls; *where gets the sphere concerned.  Used by the health
 *  checks, not in the hot loop. */
double osp_contact_max_overlap(const osp_system *sys, const osp_neigh *nl, int *where);

/** Number of sphere-sphere pairs currently overlapping. */
long osp_contact_count(const osp_system *sys, const osp_neigh *nl);

#endif
