/** \file system.h  The simulated system: spheres and rigid bodies in structure-of-arrays.
 *
 * Hot per-step data are separate 64-byte aligned arrays (one osp_alloc each): sphere
 * positions, velocities, forces; body centre of mass, velocity, quaternion, angular momentum,
 * force and torque.  Cold data (masses, principal moments, body-frame offsets) live in their
 * own arrays.  The spheres of one body are contiguous (body b owns spheres
 * [first[b], first[b] + count[b])), and bodies are kept in Morton order of their cell
 * (osp_system_sort), so the spheres are Morton ordered too.
 *
 * Box: periodic in x on [0, lx) and in y on [0, ly); a frictionless floor at z = 0 (or a
 * cylindrical wall); open above.  Body centres of mass are wrapped into the periodic box;
 * sphere centres sit at their body's centre plus the rotated offset and so may lie up to one
 * bounding radius outside [0, lx): every distance uses the minimum image. */
#ifndef OSPACK_SYSTEM_H
#define OSPACK_SYSTEM_H

#include "ospack/exec.h"
#include "ospack/hertz.h"
#include "ospack/shape.h"

#include <stdint.h>

/** Physical parameters (SI units).  Defaults: osp_params_defaults(). */
typedef struct osp_params {
  double E;        //!< Young's modulus [Pa] (1.3e9, hard 3D-printing resin)
  double nu;       //!< Poisson ratio (0.35)
  double rho;      //!< density [kg/m^3] (1180)
  double e;        //!< coefficient of restitution, sphere-sphere and sphere-floor (0.5)
  double g;        //!< gravity along -z [m/s^2] (9.81)
  double skin;     //!< neighbour-list skin [m]; 0 = 0.2 x the largest radius
  double dt;       //!< time step [s]; 0 = t_c / dt_frac at the largest expected impact speed
  double dt_frac;  //!< t_c / dt (20)
  double v_impact; //!< impact speed used for t_c [m/s]; 0 = free fall from the column top
  int sort_every;  //!< Morton re-sort every this many neighbour rebuilds (0 = never)
  double cyl_R;    //!< > 0: cylindrical container of this inner radius [m], no periodicity
} osp_params;

void osp_params_defaults(osp_params *p);

typedef struct osp_system {
  /* box */
  double lx, ly;       //!< periodic box lengths [m] (for a cylinder: 2 R, not periodic)
  int periodic;        //!< 1: periodic in x, y; 0: cylinder of radius cyl_R centred at (R, R)
  double cyl_R;        //!< cylinder inner radius [m]
  /* spheres */
  int nsph;            //!< number of spheres
  double *x, *y, *z;   //!< sphere centres [m]
  double *vx, *vy, *vz;//!< sphere centre velocities [m/s] (rigid-body field)
  double *fx, *fy, *fz;//!< contact force on each sphere [N]
  double *r;           //!< radius [m]
  double *invm;        //!< 1 / mass of the owning body [1/kg]
  int *body;           //!< owning body
  double *ox, *oy, *oz;//!< offset from the body's centre of mass, body frame [m]
  double *x0, *y0, *z0;//!< position at the last neighbour build [m]
  /* bodies */
  int nbody;           //!< number of bodies
  double *X, *Y, *Z;   //!< centre of mass [m]
  double *VX, *VY, *VZ;//!< centre-of-mass velocity [m/s]
  double *q0, *q1, *q2, *q3; //!< orientation quaternion (body -> space), unit
  double *Lb1, *Lb2, *Lb3;   //!< angular momentum in the body (principal) frame [kg m^2/s]
  double *FX, *FY, *FZ;//!< total force [N]
  double *TX, *TY, *TZ;//!< torque about the centre of mass, space frame [N m]
  double *mass;        //!< mass [kg]
  double *I1, *I2, *I3;//!< principal moments of inertia [kg m^2]
  double *iI1, *iI2, *iI3; //!< their inverses (the step multiplies by them) [1/(kg m^2)]
  int *first, *count;  //!< sphere range of each body
  int nmax;            //!< largest sphere count of a body
  int *id;             //!< original body index (stable through Morton sorting)
  int *flag;           //!< per-body scratch of the integrator
  /* constants */
  osp_params par;      //!< the parameters the system was made with
  osp_hertz hertz;     //!< contact constants
  double rmax;         //!< largest sphere radius [m]
  double bound_r;      //!< largest bounding radius of a body about its centre of mass [m]
  double dt;           //!< time step in use [s]
  int64_t step;        //!< steps taken
} osp_system;

/** Allocate a system of nbody copies of one shape (spheres of each body contiguous).  Poses
 *  are zero (identity orientation at the origin); the caller places the bodies. */
int osp_system_create(osp_system **sys, const osp_shape *shape, int nbody, double lx, double ly,
                      const osp_params *par);

void osp_system_destroy(osp_system **sys);

/** Recompute sphere positions and velocities from the body poses (see rigid.h). */
void osp_system_update_spheres(osp_system *sys, const osp_exec *ex);

/** Total kinetic energy (translation + rotation) [J], summed in body order. */
double osp_system_kinetic_energy(const osp_system *sys);

/** Permute bodies (and their spheres) to the order perm[new] = old. */
int osp_system_permute(osp_system *sys, const int *perm);

/** Bytes allocated per sphere (all arrays, bodies included, neighbour list excluded). */
double osp_system_bytes_per_sphere(const osp_system *sys);

#endif
