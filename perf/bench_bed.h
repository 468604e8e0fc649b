/** \file bench_bed.h  Benchmark beds: realistic settled packings of any size, built quickly and
 *  deterministically from a seed.
 *
 * 1. Template: one soft, short pour (osp_pour_run) of a few hundred particles in a small
 *    periodic box (defaults: 300 trimers, box 4.2 d_volume = 21 mm, E x 0.01, dt = t_c / 20,
 *    0.4 s simulated, column at phi 0.3), then a stiffness ramp: 0.03 s at E x 0.1 and 0.02 s
 *    at the real E (dt = t_c(1 m/s) / 20 in each stage).  Without the ramp the soft pour's
 *    overlaps (21x the real ones) spring apart when E jumps 100-fold and the bed's top flies
 *    off at ~0.5 m/s.  It runs on one thread, so the template depends on the seed alone (and
 *    takes a few seconds whatever the load on the machine).
 * 2. Tiling: the template's bodies (centres of mass wrapped into the box) are replicated
 *    nx x ny times in x and y (nx * ny the smallest tile count that holds N bodies, as square
 *    as possible) and the N bodies with the lowest centre of mass are kept, in a box of
 *    nx L x ny L.  The seams match because the template is periodic.
 * 3. The bed is rebuilt at the *real* stiffness (osp_params_defaults: E = 1.3 GPa), at rest,
 *    with the time step of the reference LAMMPS benchmark: dt = t_c / 50 with t_c the Hertz
 *    contact time of two bodies (m* = m/2, R* = rmax/2) at 1 m/s.  osp_sim_create Morton-sorts
 *    it and builds the neighbour list; `relax` steps then let the overlaps of the soft pour
 *    relax to the real stiffness (a health check follows).
 *
 * Nothing is cached on disk: a caller that needs several beds keeps one template in memory. */
#ifndef OSPACK_PERF_BENCH_BED_H
#define OSPACK_PERF_BENCH_BED_H

#include "ospack/shape.h"
#include "ospack/sim.h"
#include "ospack/system.h"

#include <stdint.h>

#define BENCH_RAMP_STAGES 2

/** How the template is poured. */
typedef struct bench_template_config {
  int particles;       //!< bodies in the template (300)
  uint64_t seed;       //!< insertion seed (1)
  double box_d;        //!< box side in volume-equivalent diameters (4.2)
  double stiffness;    //!< E scale of the soft pour (0.01)
  double dt_frac;      //!< t_c / dt of the soft pour (20)
  double t_max;        //!< simulated time of the soft pour [s] (0.4)
  double column_phi;   //!< packing fraction of the insertion column (0.3)
  double ramp_E[BENCH_RAMP_STAGES];    //!< E scale of each relaxation stage after the pour (0.1, 1)
  double ramp_time[BENCH_RAMP_STAGES]; //!< simulated time of each stage [s] (0.03, 0.02; 0 skips)
  osp_exec exec;       //!< execution settings of the pour (osp_exec_defaults)
} bench_template_config;

void bench_template_defaults(bench_template_config *c);

/** A settled periodic bed: body poses only. */
typedef struct bench_template {
  osp_shape shape;     //!< the particle
  int nbody;           //!< bodies
  double L;            //!< periodic box side [m]
  double *X, *Y, *Z;   //!< centres of mass, X and Y in [0, L) [m]
  double *q;           //!< [4 nbody] orientation quaternions
  double seconds;      //!< wall time of the pour [s]
  long steps;          //!< steps of the pour
  double ke_mgd;       //!< final kinetic energy per particle / (m g d_bounding)
  double phi;          //!< its packing fraction (0 if the bed was too thin to measure)
  uint64_t seed;       //!< the seed it was poured with
} bench_template;

/** Pour a template.  shape NULL: the default trimer (osp_shape_preset "trimer"). */
int bench_template_pour(bench_template *t, const osp_shape *shape, const bench_template_config *c);

void bench_template_free(bench_template *t);

/** What bench_bed_create built. */
typedef struct bench_bed_info {
  int nx, ny;          //!< tiles
  int particles;       //!< bodies kept
  int spheres;         //!< spheres
  double lx, ly;       //!< box [m]
  double dt;           //!< time step [s]
  double seconds;      //!< wall time of tiling + simulation set-up + relaxation [s]
  long pairs;          //!< pairs in the (half) neighbour list, each once
  long contacts;       //!< overlapping sphere pairs (each once) after relaxation
} bench_bed_info;

/** Build an N-body bed from a template at the parameters `par` (NULL: osp_params_defaults,
 *  real stiffness), simulated with the execution settings ex (NULL: osp_exec_defaults), and
 *  run `relax` steps.  par->dt > 0 overrides the time step. */
int bench_bed_create(osp_sim **sim, const bench_template *t, int particles, const osp_params *par,
                     const osp_exec *ex, long relax, bench_bed_info *info);

/** Bytes per sphere of the whole simulation: system arrays (osp_system_bytes_per_sphere), the
 *  neighbour list (allocated entries and offsets) and the cell grid (per-sphere arrays and the
 *  cell offsets), each returned separately when the pointer is not NULL. */
double bench_bytes_per_sphere(const osp_sim *sim, double *system, double *neigh, double *cells);

#endif
