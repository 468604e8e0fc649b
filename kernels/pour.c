/** \file pour.c  The pour protocol (see pour.h). */
#include "ospack/pour.h"

#include "ospack/error.h"
#include "ospack/fileio.h"
#include "ospack/insert.h"
#include "ospack/timer.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

void osp_pour_defaults(osp_pour_config *c)
{
  memset(c, 0, sizeof *c);
  c->particles = 900;
  c->seed = 1;
  c->box = 0.0;
  c->box_d = 7.2;
  c->phi_column = 0.25;
  c->ke_threshold = 1e-6;
  c->t_max = 1.5;
  c->check_every = 500;
  c->max_overlap = 0.1;
  c->stiffness = 0.01;
  c->phi_points = 4000000;
}

static double bed_height(const osp_system *s)
{
  double top = 0.0;
  for (int i = 0; i < s->nsph; i++) top = fmax(top, s->z[i] + s->r[i]);
  return top;
}

static double potential_energy(const osp_system *s)
{
  double pe = 0.0;
  for (int b = 0; b < s->nbody; b++) pe += s->mass[b] * s->par.g * s->Z[b];
  return pe;
}

int osp_pour_run(const osp_shape *shape, const osp_params *par_in, const osp_pour_config *cfg,
                 osp_pour_result *res, osp_sim **keep)
{
  double wall0 = osp_wtime();
  memset(res, 0, sizeof *res);
  if (keep) *keep = NULL;
  if (cfg->particles < 1) return OSP_ERROR(OSP_ERANGE, "need at least one particle");
  if (!(cfg->stiffness > 0 && cfg->stiffness <= 1))
    return OSP_ERROR(OSP_ERANGE, "stiffness scale %g must be in (0, 1]", cfg->stiffness);
  osp_params par = *par_in;
  par.E *= cfg->stiffness;
  double d = shape->d_bounding;
  double box = cfg->box > 0 ? cfg->box : cfg->box_d * shape->d_volume;
  if (par.cyl_R > 0) box = 2.0 * par.cyl_R;
  osp_system *s = NULL;
  OSP_TRY(osp_system_create(&s, shape, cfg->particles, box, box, &par));
  double ztop;
  double z_bottom = s->bound_r + 2.0 * s->rmax;
  int st = osp_insert_column(s, shape->volume, z_bottom, cfg->phi_column, cfg->seed, &ztop);
  if (st) {
    osp_system_destroy(&s);
    return st;
  }
  /* time step from the contact time at the largest impact speed */
  double m = s->mass[0];
  double v = par.v_impact > 0 ? par.v_impact : sqrt(2.0 * par.g * ztop);
  if (!(v > 0)) v = 1.0;
  res->t_contact = osp_hertz_contact_time(0.5 * m, 0.5 * s->rmax, s->hertz.E_star, v);
  s->dt = par.dt > 0 ? par.dt : res->t_contact / par.dt_frac;
  double pe0 = potential_energy(s);
  if (cfg->on_start && (st = cfg->on_start(cfg->on_start_ctx, s)) != 0) {
    osp_system_destroy(&s);
    return st;
  }
  osp_sim *sim = NULL;
  st = osp_sim_create(&sim, s);
  if (st) {
    osp_system_destroy(&s);
    return st;
  }
  double t_fall = par.g > 0 ? sqrt(2.0 * ztop / par.g) : 0.0;
  double ke_thr = cfg->ke_threshold * m * par.g * d;
  double t0 = osp_wtime();
  int settled = 0;
  long last_steps = 0;
  double last_wall = t0;
  for (;;) {
    st = osp_sim_run(sim, cfg->check_every);
    if (!st) st = osp_sim_check(sim, cfg->max_overlap);
    double t = s->step * s->dt;
    double ke = osp_system_kinetic_energy(s);
    if (!st && ke > 1.5 * (pe0 - potential_energy(s)) + 1e-3 * pe0)
      st = OSP_ERROR(OSP_EUNSTABLE,
                     "kinetic energy %.3g J exceeds the energy released by falling at step "
                     "%lld: the simulation is unstable",
                     ke, (long long)s->step);
    if (st) break;
    double kep = ke / s->nbody;
    if (cfg->progress) {
      double now = osp_wtime();
      cfg->progress(cfg->progress_ctx, t, kep, bed_height(s),
                    (s->step - last_steps) / fmax(now - last_wall, 1e-9));
      last_steps = s->step;
      last_wall = now;
    }
    if (t > t_fall && kep < ke_thr) {
      settled = 1;
      break;
    }
    if (t >= cfg->t_max) break;
  }
  double t1 = osp_wtime();
  if (st) {
    osp_sim_destroy(&sim);
    return st;
  }
  res->particles = s->nbody;
  res->spheres = s->nsph;
  res->box = box;
  res->dt = s->dt;
  res->t_fall = t_fall;
  res->alpha = s->hertz.alpha;
  res->ke_threshold = ke_thr;
  res->steps = s->step;
  res->sim_time = s->step * s->dt;
  res->settled = settled;
  res->ke_per_particle = osp_system_kinetic_energy(s) / s->nbody;
  res->step_seconds = t1 - t0;
  res->sphere_steps_per_second = (double)s->nsph * s->step / fmax(t1 - t0, 1e-9);
  res->neighbour_builds = sim->nl->builds;
  memcpy(res->timers, sim->timer, sizeof res->timers);
  st = osp_phi_measure(s, shape->volume, d, cfg->phi_points, &res->phi);
  res->wall_seconds = osp_wtime() - wall0;
  if (keep) *keep = sim; /* handed over even when the bed was too thin to measure */
  else osp_sim_destroy(&sim);
  return st;
}

int osp_pour_write_dump(const osp_sim *sim, const char *path)
{
  const osp_system *s = sim->sys;
  osp_afile af;
  OSP_TRY(osp_afile_open(&af, path));
  FILE *fp = af.fp;
  double ztop = 0.0;
  for (int i = 0; i < s->nsph; i++) ztop = fmax(ztop, s->z[i] + s->r[i]);
  fprintf(fp, "ITEM: TIMESTEP\n%lld\nITEM: NUMBER OF ATOMS\n%d\n", (long long)s->step, s->nsph);
  fprintf(fp, "ITEM: BOX BOUNDS %s %s fm\n", s->periodic ? "pp" : "ff", s->periodic ? "pp" : "ff");
  fprintf(fp, "0 %.12g\n0 %.12g\n0 %.12g\n", s->lx, s->ly, ztop);
  fprintf(fp, "ITEM: ATOMS id mol type x y z radius\n");
  /* spheres in original body order, so dumps of the same pour compare line by line */
  int *where = malloc((size_t)s->nbody * sizeof *where);
  if (!where) {
    osp_afile_abort(&af);
    return OSP_ERROR(OSP_ENOMEM, "out of memory writing the dump");
  }
  for (int b = 0; b < s->nbody; b++) where[s->id[b]] = b;
  int sid = 0;
  for (int ob = 0; ob < s->nbody; ob++) {
    int b = where[ob];
    for (int k = 0; k < s->count[b]; k++) {
      int i = s->first[b] + k;
      double x = s->x[i], y = s->y[i];
      if (s->periodic) {
        x -= s->lx * floor(x / s->lx);
        y -= s->ly * floor(y / s->ly);
      }
      fprintf(fp, "%d %d 1 %.12g %.12g %.12g %.12g\n", ++sid, ob + 1, x, y,
              s->z[i], s->r[i]);
    }
  }
  free(where);
  return osp_afile_commit(&af);
}
