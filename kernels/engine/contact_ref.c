/** \file contact_ref.c  Reference (scalar, readable) Hertz pair forces, walls, health checks.
 *
 * The same physics as contact.c, written the obvious way (serial, with branches, Newton's
 * third law over the half list) with the shared evaluator osp_hertz_force(): the fast kernel
 * is tested against this one.  Also the wall
 * forces (floor at z = 0: a sphere of infinite radius and mass; cylinder of radius R about
 * the vertical axis through (R, R)) and the overlap diagnostics. */
#include "ospack/contact.h"

#include "team.h"

#include <math.h>

static inline void min_image(const osp_system *s, double *dx, double *dy)
{
  if (!s->periodic) return;
  *dx -= s->lx * rint(*dx / s->lx);
  *dy -= s->ly * rint(*dy / s->ly);
}

void osp_contact_forces_ref(osp_system *s, const osp_neigh *nl)
{
  const double Es = s->hertz.E_star, alpha = s->hertz.alpha;
  for (int i = 0; i < s->nsph; i++) s->fx[i] = s->fy[i] = s->fz[i] = 0.0;
  for (int i = 0; i < s->nsph; i++) {
    for (int k = nl->start[i]; k < nl->start[i + 1]; k++) {
      int j = nl->list[k];
      double dx = s->x[i] - s->x[j], dy = s->y[i] - s->y[j], dz = s->z[i] - s->z[j];
      min_image(s, &dx, &dy);
      double d = sqrt(dx * dx + dy * dy + dz * dz);
      double delta = s->r[i] + s->r[j] - d;
      if (delta <= 0.0 || d == 0.0) continue;
      double nx = dx / d, ny = dy / d, nz = dz / d; /* from j to i */
      double vn = (s->vx[j] - s->vx[i]) * nx + (s->vy[j] - s->vy[i]) * ny +
                  (s->vz[j] - s->vz[i]) * nz; /* closing speed */
      double Rs = s->r[i] * s->r[j] / (s->r[i] + s->r[j]);
      double ms = 1.0 / (s->invm[i] + s->invm[j]);
      double f = osp_hertz_force(delta, vn, Rs, ms, Es, alpha);
      s->fx[i] += f * nx; /* Newton's third law: each pair once */
      s->fy[i] += f * ny;
      s->fz[i] += f * nz;
      s->fx[j] -= f * nx;
      s->fy[j] -= f * ny;
      s->fz[j] -= f * nz;
    }
  }
}

void osp_contact_walls_range(osp_system *s, int i0, int i1)
{
  const double Es = s->hertz.E_star, alpha = s->hertz.alpha;
  double *restrict fx = s->fx, *restrict fy = s->fy, *restrict fz = s->fz;
  if (s->periodic) {
    /* only bodies within their bounding radius of the floor can touch it (z_i - r_i >=
     * Z - bound_r); the others' spheres would add an exact 0 to a force that is never -0 */
    const double br = s->bound_r;
    for (int b = i0 < i1 ? s->body[i0] : 0, bend = i0 < i1 ? s->body[i1 - 1] + 1 : 0; b < bend; b++) {
      if (s->Z[b] - br > 0.0) continue; /* NaN goes on, and shows in the force */
      const int j0 = s->first[b] > i0 ? s->first[b] : i0;
      const int j1 = s->first[b] + s->count[b] < i1 ? s->first[b] + s->count[b] : i1;
#pragma omp simd
      for (int i = j0; i < j1; i++) {
        double delta = s->r[i] - s->z[i];
        double dp = delta > 0.0 ? delta : 0.0;
        fz[i] += osp_hertz_force(dp, -s->vz[i], s->r[i], 1.0 / s->invm[i], Es, alpha);
      }
    }
    return;
  }
  const double R = s->cyl_R;
  for (int i = i0; i < i1; i++) {
    double delta = s->r[i] - s->z[i];
    if (delta > 0.0) fz[i] += osp_hertz_force(delta, -s->vz[i], s->r[i], 1.0 / s->invm[i], Es, alpha);
    double ex = s->x[i] - R, ey = s->y[i] - R, rho = sqrt(ex * ex + ey * ey);
    double dw = s->r[i] + rho - R;
    if (dw > 0.0 && rho > 0.0) {
      double ux = ex / rho, uy = ey / rho;         /* outward normal */
      double vn = s->vx[i] * ux + s->vy[i] * uy; /* speed towards the wall */
      double f = osp_hertz_force(dw, vn, s->r[i], 1.0 / s->invm[i], Es, alpha);
      fx[i] -= f * ux;
      fy[i] -= f * uy;
    }
  }
}

void osp_contact_walls(osp_system *s, const osp_exec *ex)
{
  OVER_RANGES(s, ex->par_min, s->nsph, osp_contact_walls_range(s, lo, hi));
}

double osp_contact_max_overlap(const osp_system *s, const osp_neigh *nl, int *where)
{
  const double bump = OSP_BUMP_FRAC * s->rmax;
  double worst = 0.0;
  int at = -1;
  for (int i = 0; i < s->nsph; i++) {
    const double ri = fmax(s->r[i], bump); /* a bump's overlap counts against rmax / 4 */
    double fl = (s->r[i] - s->z[i]) / ri;
    if (fl > worst) {
      worst = fl;
      at = i;
    }
    if (!s->periodic) {
      double ex = s->x[i] - s->cyl_R, ey = s->y[i] - s->cyl_R;
      double w = (s->r[i] + sqrt(ex * ex + ey * ey) - s->cyl_R) / ri;
      if (w > worst) {
        worst = w;
        at = i;
      }
    }
    for (int k = nl->start[i]; k < nl->start[i + 1]; k++) {
      int j = nl->list[k];
      double dx = s->x[i] - s->x[j], dy = s->y[i] - s->y[j], dz = s->z[i] - s->z[j];
      min_image(s, &dx, &dy);
      double d = sqrt(dx * dx + dy * dy + dz * dz);
      double rmin = fmax(fmin(s->r[i], s->r[j]), bump);
      double frac = (s->r[i] + s->r[j] - d) / rmin;
      if (frac > worst || isnan(frac)) {
        worst = isnan(frac) ? INFINITY : frac;
        at = i;
      }
    }
  }
  if (where) *where = at;
  return worst;
}

long osp_contact_count(const osp_system *s, const osp_neigh *nl)
{
  long n = 0;
  for (int i = 0; i < s->nsph; i++)
    for (int k = nl->start[i]; k < nl->start[i + 1]; k++) {
      int j = nl->list[k];
      double dx = s->x[i] - s->x[j], dy = s->y[i] - s->y[j], dz = s->z[i] - s->z[j];
      min_image(s, &dx, &dy);
      double rc = s->r[i] + s->r[j];
      if (dx * dx + dy * dy + dz * dz < rc * rc) n++;
    }
  return n;
}
