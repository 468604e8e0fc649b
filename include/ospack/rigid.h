/** \file rigid.h  Rigid-body integration: velocity Verlet for the centre of mass and a
 *  symplectic splitting of the free rotation (NO_SQUISH family).
 *
 * The sphere update and the body sums have two forms, chosen by ex->rigid_simd (exec.h): on
 * AVX-512 8 spheres or bodies per instruction (each lane the scalar loop's operations in its
 * order), or the scalar loops; they agree bit for bit (the tests compare the two). */
#ifndef OSPACK_RIGID_H
#define OSPACK_RIGID_H

#include "ospack/exec.h"
#include "ospack/system.h"

/** Half kick: V += h F / m and, in the body frame, Lb += h A^T T. */
void osp_rigid_kick(osp_system *sys, const osp_exec *ex, double h);

/** Drift by dt: X += dt V (wrapped into a periodic box) and the free rotation by dt. */
void osp_rigid_drift(osp_system *sys, const osp_exec *ex, double dt);

/** Sum sphere forces into body forces and torques and add gravity. */
void osp_rigid_reduce(osp_system *sys, const osp_exec *ex);

/** Fused first half of a step: kick by h, then drift by dt (one pass over the bodies). */
void osp_rigid_kick_drift(osp_system *sys, const osp_exec *ex, double h, double dt);

/** Fused second half: body force and torque from the spheres, then kick by h. */
void osp_rigid_reduce_kick(osp_system *sys, const osp_exec *ex, double h);

/** The fused halves and the sphere update on bodies [b0, b1) only, for a team that shares
 *  the bodies out itself (sim.c); the functions above run these over all bodies, on the
 *  OpenMP team when the system is threaded (more than ex->par_min spheres).  rows, when not NULL, gets each sphere's packed
 *  row for the AVX-512 pair loop (x y z r vx vy vz invm).  The sphere update returns the
 *  largest squared displacement of its spheres from x0 y0 z0 (minimum image; NaN if any).
 *  The sphere velocities are the bodies' predicted h ahead with their last force and torque
 *  (V + h F/m, Lb + h A^T T): the step passes h = dt/2, so the damping sees the end of the step
 *  instead of its middle; h = 0 gives the body velocities as they are. */
void osp_rigid_kick_drift_range(osp_system *sys, double h, double dt, int b0, int b1);
void osp_rigid_reduce_kick_range(osp_system *sys, const osp_exec *ex, double h, int b0, int b1);
double osp_system_update_spheres_range(osp_system *sys, const osp_exec *ex, int b0, int b1,
                                       double *rows, double h);
/** osp_rigid_kick_drift_range(h, dt) and then osp_system_update_spheres_range(rows, hp) over
 *  chunks of 512 bodies of [b0, b1), so that a chunk's body arrays are still in L2 for the
 *  sphere update: the same results, bit for bit; returns the update's largest squared
 *  displacement (NaN if any). */
double osp_rigid_kick_drift_update_range(osp_system *sys, const osp_exec *ex, double h, double dt,
                                         int b0, int b1, double *rows, double hp);

/** Rotation matrix (body -> space, row-major) of a unit quaternion. */
void osp_quat_to_matrix(double q0, double q1, double q2, double q3, double A[9]);

/** Angular momentum in the space frame of body b. */
void osp_rigid_angmom_space(const osp_system *sys, int b, double L[3]);

#endif
