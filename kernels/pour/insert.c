/** \file insert.c  Random sequential insertion (RSA) into a column, exact overlap test.
 *
 * Orientations are uniform on SO(3): a quaternion of four independent normal deviates,
 * normalised (Shoemake).  Candidates are tested against the spheres already placed through a
 * cell grid of edge >= 2 rmax (grid.h; each cell a linked list, grown as bodies are placed),
 * so a test costs O(spheres per body x 27 cells).  Up to 1000 N candidates are tried before
 * giving up with an error (the column is too dense: lower phi_column; the pour then retries
 * in a taller column).  In a cylinder every sphere is tested against the wall, not the body's
 * bounding sphere. */
#include "ospack/insert.h"

#include "ospack/error.h"
#include "ospack/grid.h"
#include "ospack/rigid.h"
#include "ospack/real.h"
#include "ospack/rng.h"

#include <limits.h>
#include <math.h>
#include <stdlib.h>

/* The spheres placed so far, in linked cells of edge >= 2 rmax (grid.h). */
typedef struct placed {
  osp_grid g;
  int ox[3], oy[3], nox, noy; /* the distinct neighbour-cell offsets in x and y */
  int *head;                  /* [ncell] the last sphere added to each cell, -1 for none */
  int *next;                  /* [nsph] the sphere added to the same cell before it */
} placed;

/* Linked cells for the layer [z_bottom, z_bottom + H] of a column that will hold nsph
 * spheres, holding the spheres placed below it that reach into it (a new sphere's lowest
 * point is at least z_bottom - bound_r). */
static int placed_init(placed *pl, const osp_system *s, int nsph, int first, double z_bottom,
                       double H)
{
  const double edge = 2.0 * s->rmax, z0 = z_bottom - s->bound_r - edge;
  pl->head = pl->next = NULL;
  OSP_TRY(osp_grid_plan(&pl->g, "insertion grid", s->lx, s->ly, s->periodic, edge, INT_MAX,
                        OSP_GRID_XFAST, 5e8));
  OSP_TRY(osp_grid_cover_z(&pl->g, "insertion grid", z0, z0 + H + 2.0 * s->bound_r + 2.0 * edge,
                           edge, 5e8));
  pl->nox = osp_grid_offsets(pl->g.nx, 1, s->periodic, pl->ox);
  pl->noy = osp_grid_offsets(pl->g.ny, 1, s->periodic, pl->oy);
  pl->head = malloc((size_t)pl->g.ncell * sizeof *pl->head);
  pl->next = malloc((size_t)nsph * sizeof *pl->next);
  if (!pl->head || !pl->next) {
    free(pl->head);
    free(pl->next);
    return OSP_ERROR(OSP_ENOMEM, "out of memory for the insertion grid");
  }
  osp_grid_link_clear(&pl->g, pl->head);
  for (int i = 0; i < first; i++)
    if (s->z[i] + s->r[i] > z_bottom - s->bound_r)
      osp_grid_link(&pl->g, pl->head, pl->next, i, s->x[i], s->y[i], s->z[i]);
  return OSP_OK;
}

/* Does a sphere at (x, y, z) of radius r overlap any placed sphere? */
static int overlaps(const placed *pl, const osp_system *s, double x, double y, double z, double r)
{
  const osp_grid *g = &pl->g;
  int ix, iy, iz;
  osp_grid_coords(g, x, y, z, &ix, &iy, &iz);
  for (int dk = -1; dk <= 1; dk++) {
    const int k = osp_grid_step(iz, dk, g->nz, 0);
    if (k < 0) continue;
    for (int b = 0; b < pl->noy; b++) {
      const int j = osp_grid_step(iy, pl->oy[b], g->ny, g->periodic);
      if (j < 0) continue;
      for (int a = 0; a < pl->nox; a++) {
        const int i = osp_grid_step(ix, pl->ox[a], g->nx, g->periodic);
        if (i < 0) continue;
        for (int p = pl->head[osp_grid_index(g, i, j, k)]; p >= 0; p = pl->next[p]) {
          double dx = x - s->x[p], dy = y - s->y[p], dz = z - s->z[p];
          if (s->periodic) {
            dx -= s->lx * rint(dx / s->lx);
            dy -= s->ly * rint(dy / s->ly);
          }
          double rc = r + s->r[p];
          if (dx * dx + dy * dy + dz * dz < rc * rc) return 1;
        }
      }
    }
  }
  return 0;
}

int osp_insert_layer(osp_system *s, int b0, int b1, double z_bottom, double H, osp_rng *rng,
                     double *z_top)
{
  if (!(b0 >= 0 && b1 > b0 && b1 <= s->nbody))
    return OSP_ERROR(OSP_EINVAL, "bodies [%d, %d) are not in the system of %d", b0, b1, s->nbody);
  if (!(H > 0.0) || !isfinite(H) || !isfinite(z_bottom))
    return OSP_ERROR(OSP_ERANGE, "insertion layer of height %g m at %g m", H, z_bottom);
  /* in a cylinder: a body whose bounding sphere does not fit is refused; centres of mass are
   * drawn from the disc where the sphere nearest the centre of mass could still be inside the
   * wall, and every sphere is tested against the wall */
  double rin = s->cyl_R - s->bound_r, rcom = s->cyl_R;
  if (!s->periodic && !(rin > 0))
    return OSP_ERROR(OSP_ERANGE, "cylinder radius %g m is smaller than the particle", s->cyl_R);
  if (!s->periodic) {
    int i0 = s->first[b0];
    double best = INFINITY; /* the smallest (distance from the centre of mass - radius) */
    for (int i = i0; i < i0 + s->count[b0]; i++)
      best = fmin(best, sqrt(s->ox[i] * s->ox[i] + s->oy[i] * s->oy[i] + s->oz[i] * s->oz[i]) -
                            s->r[i]);
    rcom = s->cyl_R + (best < 0 ? best : 0.0);
    if (rcom < rin) rcom = rin;
  }
  placed pl;
  OSP_TRY(placed_init(&pl, s, s->first[b1 - 1] + s->count[b1 - 1], s->first[b0], z_bottom, H));
  long tries = 0, max_tries = 1000L * (b1 - b0) + 10000;
  double top = -INFINITY;
  int status = OSP_OK;
  for (int b = b0; b < b1 && status == OSP_OK; b++) {
    for (;;) {
      if (++tries > max_tries) {
        status = OSP_ERROR(OSP_EFAILED,
                           "could not insert body %d of %d after %ld tries: the column is "
                           "too dense (lower the column packing fraction)",
                           b - b0 + 1, b1 - b0, max_tries);
        break;
      }
      double X, Y, Z = z_bottom + H * osp_rng_uniform(rng);
      if (s->periodic) {
        X = s->lx * osp_rng_uniform(rng);
        Y = s->ly * osp_rng_uniform(rng);
      } else { /* anywhere a sphere of the body might stay inside the wall; each is tested */
        double rr = rcom * sqrt(osp_rng_uniform(rng)), ph = 2.0 * OSP_PI * osp_rng_uniform(rng);
        X = s->cyl_R + rr * cos(ph);
        Y = s->cyl_R + rr * sin(ph);
      }
      double q[4], nq = 0.0;
      for (int k = 0; k < 4; k++) {
        q[k] = osp_rng_normal(rng);
        nq += q[k] * q[k];
      }
      nq = 1.0 / sqrt(nq);
      double A[9];
      osp_quat_to_matrix(q[0] * nq, q[1] * nq, q[2] * nq, q[3] * nq, A);
      int i0 = s->first[b], ok = 1;
      for (int i = i0; i < i0 + s->count[b] && ok; i++) {
        double px = X + A[0] * s->ox[i] + A[1] * s->oy[i] + A[2] * s->oz[i];
        double py = Y + A[3] * s->ox[i] + A[4] * s->oy[i] + A[5] * s->oz[i];
        double pz = Z + A[6] * s->ox[i] + A[7] * s->oy[i] + A[8] * s->oz[i];
        if (pz < s->r[i] || overlaps(&pl, s, px, py, pz, s->r[i])) ok = 0;
        if (!s->periodic) {
          double ex = px - s->cyl_R, ey = py - s->cyl_R, rw = s->cyl_R - s->r[i];
          if (ex * ex + ey * ey > rw * rw) ok = 0;
        }
        s->x[i] = px;
        s->y[i] = py;
        s->z[i] = pz;
      }
      if (!ok) continue;
      s->X[b] = X;
      s->Y[b] = Y;
      s->Z[b] = Z;
      s->q0[b] = q[0] * nq;
      s->q1[b] = q[1] * nq;
      s->q2[b] = q[2] * nq;
      s->q3[b] = q[3] * nq;
      s->VX[b] = s->VY[b] = s->VZ[b] = 0.0;
      s->Lb1[b] = s->Lb2[b] = s->Lb3[b] = 0.0;
      for (int i = i0; i < i0 + s->count[b]; i++) {
        osp_grid_link(&pl.g, pl.head, pl.next, i, s->x[i], s->y[i], s->z[i]);
        top = fmax(top, s->z[i] + s->r[i]);
      }
      break;
    }
  }
  free(pl.head);
  free(pl.next);
  if (status == OSP_OK && z_top) *z_top = top;
  return status;
}

double osp_insert_height(const osp_system *s, int nbody, double volume, double phi_column)
{
  double area = s->periodic ? s->lx * s->ly : OSP_PI * s->cyl_R * s->cyl_R;
  return nbody * volume / (phi_column * area);
}

int osp_insert_column(osp_system *s, double volume, double z_bottom, double phi_column,
                      uint64_t seed, double *z_top)
{
  if (!(phi_column > 0.0 && phi_column < 0.5))
    return OSP_ERROR(OSP_ERANGE, "column packing fraction %g must be in (0, 0.5)", phi_column);
  osp_rng rng;
  osp_rng_seed(&rng, seed);
  return osp_insert_layer(s, 0, s->nbody, z_bottom, osp_insert_height(s, s->nbody, volume, phi_column),
                          &rng, z_top);
}
