/** \file lammps_mol.c  LAMMPS molecule files with the exact union mass and inertia.
 *
 * Theory.  A shape (shape.h) is stored in its body frame: centre of mass of the union at the
 * origin and the principal axes along x, y, z, with the principal moments per unit mass
 * inertia[k] = (tr S_c - S_c,kk) / V computed from the exact union moments (union.c).  At
 * density rho the body has mass M = rho V, centre of mass 0 and inertia tensor
 * diag(M inertia[0], M inertia[1], M inertia[2]); the products of inertia vanish in this frame.
 * These are the values LAMMPS's molecule header takes (`Mtotal mass`, `Xc Yc Zc com`,
 * `Ixx Iyy Izz Ixy Ixz Iyz inertia`, about the centre of mass, in the molecule file's axes).
 * The per-sphere masses share M in proportion to r_i^3 (an exact sum; for equal spheres an
 * equal share). */
#include "ospack/lammps_mol.h"

#include "ospack/error.h"
#include "ospack/fileio.h"

#include <math.h>
#include <string.h>

int osp_rigid_props_compute(const osp_shape *s, double rho, osp_rigid_props *out)
{
  memset(out, 0, sizeof *out);
  if (!s || s->n < 1 || !(s->volume > 0))
    return OSP_ERROR(OSP_EINVAL, "rigid-body properties: the shape is empty");
  if (!(rho > 0 && isfinite(rho)))
    return OSP_ERROR(OSP_ERANGE, "rigid-body properties: density %g must be positive", rho);
  out->mass = rho * s->volume;
  for (int k = 0; k < 3; k++)
    out->inertia[k] = out->mass * s->inertia[k];
  double sum = 0;
  for (int i = 0; i < s->n; i++)
    sum += s->r[i] * s->r[i] * s->r[i];
  for (int i = 0; i < s->n; i++)
    out->sphere_mass[i] = out->mass * (s->r[i] * s->r[i] * s->r[i]) / sum;
  return OSP_OK;
}

int osp_lammps_mol_write(const osp_shape *s, double rho, int type, const char *path)
{
  if (type < 1) return OSP_ERROR(OSP_ERANGE, "LAMMPS molecule: atom type %d must be >= 1", type);
  osp_rigid_props p;
  OSP_TRY(osp_rigid_props_compute(s, rho, &p));
  osp_afile af;
  OSP_TRY(osp_afile_open(&af, path));
  FILE *fp = af.fp;
  /* the first line is the title, skipped by LAMMPS */
  fprintf(fp,
          "ospack %s: %d spheres, union volume %.10g m^3, density %.6g kg/m^3 (units si; "
          "body frame: principal axes, centre of mass at 0)\n\n",
          s->name, s->n, s->volume, rho);
  fprintf(fp, "%d atoms\n", s->n);
  fprintf(fp, "%.17g mass  # union mass rho V [kg]\n", p.mass);
  fprintf(fp, "%.17g %.17g %.17g com  # centre of mass of the union [m]\n", p.com[0], p.com[1],
          p.com[2]);
  fprintf(fp,
          "%.17g %.17g %.17g %.17g %.17g %.17g inertia  # Ixx Iyy Izz Ixy Ixz Iyz of the union [kg "
          "m^2]\n",
          p.inertia[0], p.inertia[1], p.inertia[2], p.inertia[3], p.inertia[4], p.inertia[5]);
  fprintf(fp, "\nCoords\n\n");
  for (int i = 0; i < s->n; i++)
    fprintf(fp, "%d %.17g %.17g %.17g\n", i + 1, s->c[i][0], s->c[i][1], s->c[i][2]);
  fprintf(fp, "\nTypes\n\n");
  for (int i = 0; i < s->n; i++)
    fprintf(fp, "%d %d\n", i + 1, type);
  fprintf(fp, "\nDiameters\n\n");
  for (int i = 0; i < s->n; i++)
    fprintf(fp, "%d %.17g\n", i + 1, 2.0 * s->r[i]);
  fprintf(fp, "\nMasses\n\n");
  for (int i = 0; i < s->n; i++)
    fprintf(fp, "%d %.17g\n", i + 1, p.sphere_mass[i]);
  return osp_afile_commit(&af);
}
