/** \file lammps_data.c  A system as LAMMPS input: data file and fix rigid/small infile.
 *
 * PREFIX.data (atom_style sphere) holds one atom per sphere, one molecule per body.  A sphere's
 * density is its body's union mass shared equally over the body's spheres and divided by the
 * sphere's own volume, so the sphere masses of a body add up to the union mass.  PREFIX.rigid
 * gives `fix rigid/small` the exact rigid-body values instead of LAMMPS's sum over spheres: the
 * union mass, the centre of mass, the space-frame inertia tensor J = A diag(I1, I2, I3) A^T (A
 * the rotation matrix of the body's quaternion), the velocity and the space-frame angular
 * momentum.  The box is the periodic x-y box and z from 0 to 2 cm above the highest sphere
 * top.  Positions are written unwrapped; read_data wraps them. */
#include "ospack/lammps_data.h"

#include "ospack/error.h"
#include "ospack/fileio.h"
#include "ospack/real.h"
#include "ospack/rigid.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static int write_data(const osp_system *s, const char *path, const char *comment, double ztop)
{
  osp_afile af;
  OSP_TRY(osp_afile_open(&af, path));
  FILE *fp = af.fp;
  fprintf(fp, "LAMMPS data file: %s\n\n%d atoms\n1 atom types\n\n", comment, s->nsph);
  fprintf(fp, "0 %.12e xlo xhi\n0 %.12e ylo yhi\n0 %.12e zlo zhi\n\nAtoms # sphere\n\n", s->lx,
          s->ly, ztop);
  /* id type diameter density x y z; positions unwrapped (read_data wraps them and sets the
   * image flags, so each body's spheres stay consistent with its centre of mass) */
  for (int b = 0; b < s->nbody; b++)
    for (int j = 0; j < s->count[b]; j++) {
      int i = s->first[b] + j;
      double vs = 4.0 / 3.0 * OSP_PI * s->r[i] * s->r[i] * s->r[i];
      double rho = s->mass[b] / s->count[b] / vs;
      fprintf(fp, "%d 1 %.12e %.12e %.15e %.15e %.15e\n", i + 1, 2.0 * s->r[i], rho, s->x[i],
              s->y[i], s->z[i]);
    }
  fprintf(fp, "\nMolecules\n\n");
  for (int b = 0; b < s->nbody; b++)
    for (int j = 0; j < s->count[b]; j++) fprintf(fp, "%d %d\n", s->first[b] + j + 1, b + 1);
  if (ferror(fp)) {
    osp_afile_abort(&af);
    return OSP_ERROR(OSP_EIO, "cannot write '%s'", path);
  }
  return osp_afile_commit(&af);
}

static int write_rigid(const osp_system *s, const char *path)
{
  osp_afile af;
  OSP_TRY(osp_afile_open(&af, path));
  FILE *fp = af.fp;
  fprintf(fp, "# fix rigid/small infile: union mass, centre of mass, space-frame inertia, velocity, angular momentum\n");
  fprintf(fp, "# id mass xcm ycm zcm ixx iyy izz ixy ixz iyz vxcm vycm vzcm lx ly lz ixcm iycm izcm\n");
  fprintf(fp, "%d\n", s->nbody);
  for (int b = 0; b < s->nbody; b++) {
    double A[9], I[3] = {s->I1[b], s->I2[b], s->I3[b]}, J[9];
    osp_quat_to_matrix(s->q0[b], s->q1[b], s->q2[b], s->q3[b], A);
    for (int r = 0; r < 3; r++)
      for (int c = 0; c < 3; c++)
        J[3 * r + c] = A[3 * r + 0] * I[0] * A[3 * c + 0] + A[3 * r + 1] * I[1] * A[3 * c + 1] +
                       A[3 * r + 2] * I[2] * A[3 * c + 2];
    double L[3];
    osp_rigid_angmom_space(s, b, L);
    fprintf(fp, "%d %.15e %.15e %.15e %.15e %.15e %.15e %.15e %.15e %.15e %.15e %.15e %.15e %.15e "
                "%.15e %.15e %.15e 0 0 0\n",
            b + 1, s->mass[b], s->X[b], s->Y[b], s->Z[b], J[0], J[4], J[8], J[1], J[2], J[5],
            s->VX[b], s->VY[b], s->VZ[b], L[0], L[1], L[2]);
  }
  if (ferror(fp)) {
    osp_afile_abort(&af);
    return OSP_ERROR(OSP_EIO, "cannot write '%s'", path);
  }
  return osp_afile_commit(&af);
}

int osp_lammps_data_write(const osp_system *s, const char *prefix, const char *comment)
{
  size_t len = strlen(prefix);
  if (len + 8 > 4096) return OSP_ERROR(OSP_EINVAL, "prefix '%s' is too long", prefix);
  char path[4104];
  double ztop = 0.0;
  for (int i = 0; i < s->nsph; i++) ztop = fmax(ztop, s->z[i] + s->r[i]);
  ztop += 0.02; /* room above the bed (the z boundary is fixed) */
  snprintf(path, sizeof path, "%s.data", prefix);
  OSP_TRY(write_data(s, path, comment, ztop));
  snprintf(path, sizeof path, "%s.rigid", prefix);
  return write_rigid(s, path);
}
