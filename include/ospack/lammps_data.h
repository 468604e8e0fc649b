/** \file lammps_data.h  A system as LAMMPS input (data file + fix rigid/small infile). */
#ifndef OSPACK_LAMMPS_DATA_H
#define OSPACK_LAMMPS_DATA_H

#include "ospack/system.h"

/** Write the system as LAMMPS input: PREFIX.data (atom_style sphere, one molecule per body, the
 *  sphere densities chosen so that a body's sphere masses add up to its union mass) and
 *  PREFIX.rigid (a fix rigid/small infile with the exact union mass, centre of mass, the
 *  space-frame inertia tensor A diag(I) A^T, velocity and space-frame angular momentum of every
 *  body).  Atomic writes; `comment` goes on the data file's first line. */
int osp_lammps_data_write(const osp_system *s, const char *prefix, const char *comment);

#endif
