/** \file contact.h  Contact force kernels: sphere-sphere (half neighbour list) and walls.
 *
 * Two flavours of the pair loop: osp_contact_forces (over the "candidate" pairs found from the
 * half list, `omp simd` vectorised, threaded; see contact.c) and
 * osp_contact_forces_ref (plain scalar, the readable reference the tests hold the fast one to).
 * Both *overwrite* fx, fy, fz with the pair forces; osp_contact_walls then adds the floor (or
 * cylinder) forces. */
#ifndef OSPACK_CONTACT_H
#define OSPACK_CONTACT_H

#include "ospack/cells.h"
#include "ospack/system.h"

/** Threads the pair loop plans for a system of n spheres: the OpenMP team size above
 *  OSP_PAR_MIN spheres, else 1. */
int osp_contact_team_size(int n);

/** Candidates of the fast pair loop: the listed pairs with |xi - xj| < ri + rj + skin2
 *  (0 <= skin2 <= the list's skin), split by thread.  Valid until a sphere moves skin2/2, the
 *  radii or masses change or the list is rebuilt; the caller keeps count (sim.c).  OSP_ENOMEM or OSP_EINVAL on failure. */
int osp_contact_candidates(osp_system *sys, osp_neigh *nl, double skin2);

/** Fast pair forces over the current candidates (vectorised, threaded, the same result on any
 *  number of threads).  OSP_EINVAL when the list was rebuilt since they were scanned. */
int osp_contact_forces_cached(osp_system *sys, const osp_neigh *nl);

/** The share of thread t of a team of `team` threads that runs this together (sim.c): the
 *  forces of the spheres [nl->xsplit[t], nl->xsplit[t+1]) (the thread plan's ranges begin at
 *  body boundaries), or all of them on thread 0 when the team is not the one planned for.
 *  rows: the packed rows the sphere update of this step wrote (nl->pk or nl->pk2), or NULL:
 *  then the loop packs nl->pk itself from the arrays. */
void osp_contact_forces_team(osp_system *sys, const osp_neigh *nl, int t, int team, double *rows);

/** 1 (default): on AVX-512 the fast loop reads one packed cache line per sphere instead of
 *  gathering from eight arrays; 0: the `omp simd` gathers (the tests compare the two). */
extern int osp_contact_packed;

/** Deal the current candidates out to the threads again for the speeds in nl->xw, when they
 *  changed (nl->xdirty): the same pairs in the same pair order, so the forces stay the same to
 *  the bit, without the rescan that would move the displacement reference.  OSP_EINVAL for
 *  candidates older than the list. */
int osp_contact_repartition(osp_system *sys, osp_neigh *nl);

/** Fast pair forces from the list alone: the candidates with skin2 = 0, then their forces. */
int osp_contact_forces(osp_system *sys, osp_neigh *nl);

/** Reference pair forces (same physics, scalar, with branches). */
void osp_contact_forces_ref(osp_system *sys, const osp_neigh *nl);

/** Add floor (z = 0) or cylindrical-wall forces. */
void osp_contact_walls(osp_system *sys);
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
