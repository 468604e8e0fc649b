/** \file insert.h  Random sequential insertion of bodies into a dilute column. */
#ifndef OSPACK_INSERT_H
#define OSPACK_INSERT_H

#include "ospack/rng.h"
#include "ospack/system.h"

#include <stdint.h>

/** Place every body of `sys` at a uniformly random centre of mass in the column
 *  [0, lx) x [0, ly) x [z_bottom, z_bottom + H] (for a cylinder: the disc of radius
 *  R - bounding radius), H = N V / (phi_column lx ly), with a uniformly random orientation,
 *  rejecting any placement where a sphere overlaps a sphere of another body (exact test,
 *  minimum image) or the wall.  Bodies start at rest.  *z_top gets the highest sphere top. */
int osp_insert_column(osp_system *sys, double volume, double z_bottom, double phi_column,
                      uint64_t seed, double *z_top);

/** Place bodies [b0, b1) of `sys` at uniformly random centres of mass in the layer
 *  [z_bottom, z_bottom + H] (periodic box or cylinder as above) with uniformly random
 *  orientations drawn from rng, at rest, rejecting any placement that overlaps a sphere of
 *  bodies [0, b1) placed before or the floor.  osp_insert_column is this layer for all bodies,
 *  H = osp_insert_height(), rng seeded with seed. */
int osp_insert_layer(osp_system *sys, int b0, int b1, double z_bottom, double H, osp_rng *rng,
                     double *z_top);

/** Height of a column of nbody bodies of this volume at packing fraction phi_column [m]. */
double osp_insert_height(const osp_system *sys, int nbody, double volume, double phi_column);

#endif
