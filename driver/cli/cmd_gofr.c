/** \file cmd_gofr.c  `ospack gofr`: g(r) and S(q) (two ways) of the particle centres of a bed.
 *
 *     ospack gofr --dump FILE --out DIR [--rmax R] [--bins N] [--grid N] [--zlo Z --zhi Z] ...
 *
 *     ospack gofr --shape NAME|FILE [preset flags] --particles N [pour flags] --out DIR [...]
 *
 * parse (the options into gofr_args) and check_args; then, over one gofr_run: load_packing
 * (read the packing from a LAMMPS dump, or pour it here), bed_check (group spheres into bodies,
 * choose the unit a), bed_slab (the bulk slab and rmax), measure (g(r) of the body centres,
 * include/ospack/structure.h; S(q) by FFT of the density field of cubic sub-boxes of the slab,
 * and S(q) from the transform of g(r)), write_results (DIR/gofr.csv, DIR/sq.csv, atomic) and
 * report (a summary of how the two S(q) agree, and PNG plots when gnuplot is on PATH, plot.h).
 *
 * --phi: phi of the bulk slab measured by the code `ospack pour` uses (osp_phi_measure, phi.h),
 * so a bed from LAMMPS and one from ospack are measured by one analysis; without --out only phi
 * is computed. */
#include "cli.h"
#include "jsonout.h"
#include "commands.h"
#include "plot.h"
#include "pour_arg.h"
#include "shape_arg.h"

#include "ospack/dump.h"
#include "ospack/error.h"
#include "ospack/fileio.h"
#include "ospack/pour.h"
#include "ospack/real.h"
#include "ospack/shape.h"
#include "ospack/structure.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#ifdef _OPENMP
#include <omp.h>
#endif

static const char *CMD = "gofr";

typedef struct gofr_args {
  const char *dump; //!< LAMMPS dump to read
  long frame;       //!< frame of the dump (-1 = last)
  const char *out;  //!< output directory
  double rmax;      //!< largest r in units of a (0 = min(10, L/2a))
  long bins;        //!< g(r) bins
  long grid;        //!< FFT grid points per edge
  double zlo, zhi;  //!< slab in the dump's length unit (NAN = automatic)
  double radius;    //!< the length unit a in the dump's unit (0 = mean sphere radius)
  double floor;     //!< floor height (NAN = box lower z bound)
  long threads;     //!< OpenMP threads (0 = OMP_NUM_THREADS)
  int no_window;    //!< S from g without the Lorch window
  int no_plots;     //!< skip gnuplot even if present
  int pour;         //!< 1: pour the packing (--shape given) instead of reading --dump
  shape_arg sa;     //!< the shape to pour
  pour_arg pa;      //!< the pour's physics and protocol
  const char *save_dump; //!< write the poured packing here (LAMMPS dump)
  char src[256];    //!< the packing's name in messages (the dump file, or "poured ...")
  int phi;          //!< 1: print phi of the bulk slab (osp_phi_measure)
  int pour_flags;   //!< shape and pour flags given, --phi-points aside
  int frame_seen;   //!< --frame given
} gofr_args;

/* ------------------------------------------------------------------ the packing */

/* Where the spheres come from: --dump FILE (a LAMMPS dump written by `ospack pour --dump`, by
 * LAMMPS itself, or by hand), or a pour here (`--shape NAME|FILE --particles N --seed S` and the
 * pour flags of `ospack pour`, via shape_arg.h, pour_arg.h and osp_pour_run): `d` is then filled
 * from the settled system (sphere centres wrapped into the box, radii, body ids as mol, box
 * [0, L) x [0, L) x [0, highest sphere top] with flags pp pp ff), as its dump would read.  A bed
 * too thin for phi is still analysed (phi is only reported); a failed pour is an error. */
static int load_packing(const gofr_args *a, osp_dump *d)
{
  memset(d, 0, sizeof *d);
  if (!a->pour) {
    if (osp_dump_read(d, a->dump, (int)a->frame)) {
      cli_error(CMD, "%s", osp_error_message());
      return 1;
    }
    return 0;
  }
  shape_arg sa = a->sa;
  osp_shape shape;
  if (shape_arg_build(CMD, &sa, &shape)) return 1;
  osp_pour_result res;
  osp_sim *sim = NULL;
  int st = osp_pour_run(&shape, &a->pa.par, &a->pa.cfg, &res, &sim);
  if (!sim) {
    cli_error(CMD, "pour of %d x %s (seed %lld) failed: %s", a->pa.cfg.particles, shape.name,
              (long long)a->pa.cfg.seed, osp_error_message());
    return 1;
  }
  const osp_system *s = sim->sys;
  fprintf(stderr, "ospack gofr: poured %d x %s (%d spheres each, seed %lld): %ld steps, t = %.3f s, %s, %.1f s",
          s->nbody, shape.name, shape.n, (long long)a->pa.cfg.seed, res.steps, res.sim_time,
          res.settled ? "settled" : "t_max", res.wall_seconds);
  if (st)
    fprintf(stderr, "; phi not measured (%s)\n", osp_error_message());
  else
    fprintf(stderr, "; phi = %.4f, phi_com = %.4f\n", res.phi.phi, res.phi.phi_com);
  int rc = 0;
  if (a->save_dump && osp_pour_write_dump(sim, a->save_dump)) {
    cli_error(CMD, "%s", osp_error_message());
    rc = 1;
  }
  if (!rc && osp_dump_alloc(d, (size_t)s->nsph, 1)) {
    cli_error(CMD, "%s", osp_error_message());
    rc = 1;
  }
  if (!rc) {
    double top = 0.0;
    for (int i = 0; i < s->nsph; i++) top = fmax(top, s->z[i] + s->r[i]);
    d->timestep = (long long)s->step;
    d->lo[0] = d->lo[1] = d->lo[2] = 0.0;
    d->hi[0] = s->lx;
    d->hi[1] = s->ly;
    d->hi[2] = top;
    for (int k = 0; k < 3; k++) {
      d->periodic[k] = k < 2 && s->periodic;
      snprintf(d->flags[k], sizeof d->flags[k], "%s", d->periodic[k] ? "pp" : "ff");
    }
    for (int b = 0, i = 0; b < s->nbody; b++)
      for (int k = 0; k < s->count[b]; k++, i++) {
        const int j = s->first[b] + k;
        double x = s->x[j], y = s->y[j];
        if (s->periodic) {
          x -= s->lx * floor(x / s->lx);
          y -= s->ly * floor(y / s->ly);
          if (x >= s->lx) x = 0.0; /* rounding of values just below 0 */
          if (y >= s->ly) y = 0.0;
        }
        d->id[i] = i + 1;
        d->mol[i] = (long long)s->id[b] + 1;
        d->x[i] = x;
        d->y[i] = y;
        d->z[i] = s->z[j];
        d->r[i] = s->r[j];
      }
  }
  osp_sim_destroy(&sim);
  if (rc) osp_dump_free(d);
  return rc;
}

/* ------------------------------------------------------------------ phi of the packing */

/* Union volume of the first body of the dump (the spheres sharing the first sphere's mol, by
 * the minimum image about it), the particle volume for phi_com. */
static int first_body_volume(const osp_dump *d, double *volume)
{
  double c[OSP_SHAPE_MAX][3], r[OSP_SHAPE_MAX];
  int n = 0;
  for (size_t i = 0; i < d->n && (i == 0 || d->has_mol); i++) {
    if (i > 0 && (d->mol[0] == 0 || d->mol[i] != d->mol[0])) continue;
    if (n == OSP_SHAPE_MAX) return OSP_ERROR(OSP_ERANGE, "the first body has more than %d spheres", OSP_SHAPE_MAX);
    const double p[3] = {d->x[i], d->y[i], d->z[i]}, p0[3] = {d->x[0], d->y[0], d->z[0]};
    for (int k = 0; k < 3; k++) {
      const double L = d->hi[k] - d->lo[k], e = p[k] - p0[k];
      c[n][k] = d->periodic[k] ? e - L * rint(e / L) : e;
    }
    r[n++] = d->r[i];
  }
  osp_moments m;
  OSP_TRY(osp_union_moments(n, (const double(*)[3])c, r, 0.0, &m));
  *volume = m.volume;
  return OSP_OK;
}

/* phi of the dump's bed by osp_phi_measure, through a read-only view of it as an osp_system
 * (the fields phi.c reads: box, sphere centres and radii, body centres), with z measured from
 * the floor.  phi_com takes every particle to have the volume of the first (a pour). */
static int dump_phi(const osp_dump *d, const osp_dump_bodies *b, double floor_z, double size,
                    long points, osp_phi_result *out)
{
  double vol = 0.0;
  OSP_TRY(first_body_volume(d, &vol));
  double *x = malloc(d->n * sizeof *x), *y = malloc(d->n * sizeof *y);
  double *z = malloc(d->n * sizeof *z), *Z = malloc((b->n ? b->n : 1) * sizeof *Z);
  int st = OSP_OK;
  if (!x || !y || !z || !Z) st = OSP_ERROR(OSP_ENOMEM, "out of memory measuring phi");
  if (!st) {
    osp_system v;
    memset(&v, 0, sizeof v);
    v.lx = d->hi[0] - d->lo[0];
    v.ly = d->hi[1] - d->lo[1];
    v.periodic = 1;
    v.nsph = (int)d->n;
    v.nbody = (int)b->n;
    for (size_t i = 0; i < d->n; i++) {
      x[i] = d->x[i] - d->lo[0];
      y[i] = d->y[i] - d->lo[1];
      z[i] = d->z[i] - floor_z;
      v.rmax = fmax(v.rmax, d->r[i]);
    }
    for (size_t k = 0; k < b->n; k++) Z[k] = b->z[k] - floor_z;
    v.x = x;
    v.y = y;
    v.z = z;
    v.r = d->r;
    v.Z = Z;
    st = osp_phi_measure(&v, vol, size, points, out);
    if (!st) { /* back to the dump's frame */
      out->z_surface += floor_z;
      out->z_lo += floor_z;
      out->z_hi += floor_z;
    }
  }
  free(x);
  free(y);
  free(z);
  free(Z);
  return st;
}

/* ------------------------------------------------------------------ output helpers */

static int is_dir(const char *p)
{
  struct stat sb;
  return stat(p, &sb) == 0 && S_ISDIR(sb.st_mode);
}

/* The output directory exists or can be created (its nearest existing ancestor is a writable
 * directory).  0 or 1 (problem printed). */
static int check_outdir(const char *dir)
{
  struct stat sb;
  if (stat(dir, &sb) == 0) {
    if (!S_ISDIR(sb.st_mode)) {
      cli_error(CMD, "--out '%s' exists and is not a directory", dir);
      return 1;
    }
    if (access(dir, W_OK | X_OK) != 0) {
      cli_error(CMD, "--out '%s' is not writable", dir);
      return 1;
    }
    return 0;
  }
  char anc[4096];
  snprintf(anc, sizeof anc, "%s", dir);
  for (;;) {
    char *slash = strrchr(anc, '/');
    while (slash && slash > anc && slash[1] == '\0') { /* trailing slashes */
      *slash = '\0';
      slash = strrchr(anc, '/');
    }
    if (!slash) {
      snprintf(anc, sizeof anc, ".");
    } else if (slash == anc) {
      anc[1] = '\0';
    } else {
      *slash = '\0';
    }
    if (stat(anc, &sb) == 0) break;
    if (strcmp(anc, ".") == 0 || strcmp(anc, "/") == 0) break;
  }
  if (!is_dir(anc)) {
    cli_error(CMD, "--out '%s': '%s' is not a directory", dir, anc);
    return 1;
  }
  if (access(anc, W_OK | X_OK) != 0) {
    cli_error(CMD, "--out '%s': cannot create it inside '%s' (not writable)", dir, anc);
    return 1;
  }
  return 0;
}

static int write_gofr_csv(const char *path, const osp_gofr *g)
{
  osp_afile af;
  if (osp_afile_open(&af, path)) {
    cli_error(CMD, "%s", osp_error_message());
    return 1;
  }
  fprintf(af.fp, "r_over_a,g\n");
  for (int k = 0; k < g->nbins; k++)
    fprintf(af.fp, "%.6g,%.6g\n", g->r[k], g->g[k]);
  if (osp_afile_commit(&af)) {
    cli_error(CMD, "%s", osp_error_message());
    return 1;
  }
  return 0;
}

static int write_sq_csv(const char *path, const osp_sq *sq, const double *sg)
{
  osp_afile af;
  if (osp_afile_open(&af, path)) {
    cli_error(CMD, "%s", osp_error_message());
    return 1;
  }
  fprintf(af.fp, "q_times_a,S_fft,S_from_g\n");
  for (int k = 0; k < sq->nshell; k++)
    fprintf(af.fp, "%.6g,%.6g,%.6g\n", sq->q[k], sq->s[k], sg[k]);
  if (osp_afile_commit(&af)) {
    cli_error(CMD, "%s", osp_error_message());
    return 1;
  }
  return 0;
}

/* The flags that belong together or exclude each other, the output directory and the dump; the
 * number of problems (each printed).  Completes the pour settings (pour_arg_finish). */
static int check_args(gofr_args *a)
{
  int bad = 0;
  if (!a->dump && !a->pour) {
    cli_error(CMD, "--dump FILE is required (a packing to read), or --shape NAME|FILE to pour one");
    bad++;
  } else if (a->dump && a->pour_flags) {
    cli_error(CMD, "--dump reads a packing; --shape and the pour flags make one: give one or the other");
    bad++;
  }
  if (a->save_dump && !a->pour) {
    cli_error(CMD, "--save-dump needs --shape (it writes the poured packing)");
    bad++;
  }
  if (a->pour && a->pa.par.cyl_R > 0) {
    cli_error(CMD, "--cylinder does not apply: g(r) needs a bed periodic in x and y");
    bad++;
  }
  if (a->pour) {
    bad += pour_arg_finish(CMD, &a->pa);
    if (a->frame_seen) {
      cli_error(CMD, "--frame applies to --dump only");
      bad++;
    }
  }
  if (!a->out && !a->phi) {
    cli_error(CMD, "--out DIR is required (or --phi for phi alone)");
    bad++;
  } else if (a->out) {
    bad += check_outdir(a->out);
  }
  if (a->grid % 2) {
    cli_error(CMD, "--grid %ld must be even", a->grid);
    bad++;
  }
  if (!isnan(a->zlo) && !isnan(a->zhi) && !(a->zlo < a->zhi)) {
    cli_error(CMD, "--zlo %g must be below --zhi %g", a->zlo, a->zhi);
    bad++;
  }
  if (a->dump && access(a->dump, R_OK) != 0) {
    cli_error(CMD, "cannot read --dump '%s': %s", a->dump, strerror(errno));
    bad++;
  }
  return bad;
}

/* ------------------------------------------------------------------ the command line */

/* Parse the command line into *a (a pour with the execution settings ex) and check it: 0, -1
 * after --help, else the number of problems (each printed). */
static int parse(int argc, char **argv, const osp_exec *ex, gofr_args *a)
{
  *a = (gofr_args){.frame = -1, .bins = 200, .grid = 64, .zlo = NAN, .zhi = NAN, .floor = NAN};
  shape_arg_defaults(&a->sa);
  pour_arg_defaults(&a->pa, ex);
  const cli_opt base[] = {
      {"dump", 'd', CLI_STRING, &a->dump, 1, 0, "FILE",
       "packing to analyse (LAMMPS dump text: id [mol] x y z radius)", 0},
      {"frame", 0, CLI_INT, &a->frame, -1, 2e9, "K", "frame of the dump, 0 = first, -1 = last [-1]",
       0},
      {"out", 'o', CLI_STRING, &a->out, 1, 0, "DIR",
       "write DIR/gofr.csv, DIR/sq.csv (and PNGs with gnuplot)", 0},
      {"rmax", 0, CLI_REAL, &a->rmax, 0.1, 1e6, "R", "largest r in sphere radii a [min(10, L/2a)]",
       0},
      {"bins", 0, CLI_INT, &a->bins, 10, 100000, "N", "g(r) bins over [0, rmax) [200]", 0},
      {"grid", 0, CLI_INT, &a->grid, 8, 512, "N", "FFT grid points per cube edge, even [64]", 0},
      {"zlo", 0, CLI_REAL, &a->zlo, -1e30, 1e30, "Z",
       "bottom of the bulk slab, dump units [floor + 3 d]", 0},
      {"zhi", 0, CLI_REAL, &a->zhi, -1e30, 1e30, "Z",
       "top of the bulk slab, dump units [surface - 2 d]", 0},
      {"floor", 0, CLI_REAL, &a->floor, -1e30, 1e30, "Z",
       "height of the floor, dump units [box lower z bound]", 0},
      {"radius", 'a', CLI_REAL, &a->radius, 1e-300, 1e300, "A",
       "length unit a, dump units [mean sphere radius]", 0},
      {"threads", 't', CLI_INT, &a->threads, 0, 1024, "T",
       "OpenMP threads (0 = OMP_NUM_THREADS) [0]", 0},
      {"no-window", 0, CLI_FLAG, &a->no_window, 0, 0, NULL,
       "transform g(r) without the Lorch window", 0},
      {"no-plots", 0, CLI_FLAG, &a->no_plots, 0, 0, NULL, "do not run gnuplot even if it is on PATH",
       0},
      {"save-dump", 0, CLI_STRING, &a->save_dump, 1, 0, "FILE",
       "with --shape: also write the poured packing (LAMMPS dump text)", 0},
      {"phi", 0, CLI_FLAG, &a->phi, 0, 0, NULL,
       "print phi of the bulk slab as `ospack pour` measures it (--phi-points; without --out: "
       "phi only)", 0},
  };
  const int nbase = (int)(sizeof base / sizeof base[0]);
  cli_opt opts[sizeof base / sizeof base[0] + SHAPE_ARG_NOPTS + POUR_ARG_NOPTS];
  memcpy(opts, base, sizeof base);
  /* the shape flags, less --radius: here it is the length unit (g(r) is in units of a, so the
   * presets are poured at their default size) */
  cli_opt shp[SHAPE_ARG_NOPTS];
  shape_arg_options(&a->sa, shp);
  int nopts = nbase;
  for (int k = 0; k < SHAPE_ARG_NOPTS; k++)
    if (strcmp(shp[k].name, "radius") != 0) opts[nopts++] = shp[k];
  pour_arg_options(&a->pa, opts + nopts);
  nopts += POUR_ARG_NOPTS;
  const char *usage =
      "--dump FILE --out DIR [options]\n"
      "       ospack gofr --shape NAME|FILE [--particles N] [pour flags] --out DIR [options]\n"
      "       ospack gofr --dump FILE --phi [--phi-points P]   (phi of the bulk slab only)\n\n"
      "g(r) of the particle centres (the centre of each mol body, or each sphere without mol) of a "
      "bed\n"
      "periodic in x and y, using the centres in the bulk slab and all particles as neighbours, "
      "and\n"
      "S(q) from the FFT of the density field and from the transform of g(r).  r in units of a.";
  int bad = cli_parse(CMD, argc, argv, 1, opts, nopts, NULL, 0, NULL, usage);
  if (bad < 0) return -1;
  for (int k = nbase; k < nopts; k++) /* --phi-points also sets the points of --phi */
    a->pour_flags += opts[k].seen && strcmp(opts[k].name, "phi-points") != 0;
  a->pour = opts[nbase].seen; /* --shape */
  for (int k = 0; k < nbase; k++)
    a->frame_seen += opts[k].seen && strcmp(opts[k].name, "frame") == 0;
  return bad + check_args(a);
}

/* ------------------------------------------------------------------ the analysis */

/* One analysis: the packing and what is computed from it. */
typedef struct gofr_run {
  osp_dump d;              //!< the packing
  osp_dump_bodies b;       //!< its particles (centres in units of a once measure() ran)
  double unit;             //!< the length unit a, dump units
  double lx, ly;           //!< periodic lengths of the box, dump units
  double floor_z;          //!< floor height, dump units
  double size;             //!< particle size d: largest bounding diameter about the centre
  double zsurf;            //!< height of the bed's surface, dump units
  double slab_lo, slab_hi; //!< the bulk slab, dump units
  double rmax;             //!< largest r, units of a
  osp_gofr_opts go;        //!< g(r) settings (slab in units of a)
  osp_gofr g;              //!< g(r)
  osp_sq_layout lay;       //!< the cubic sub-boxes of the slab
  osp_sq_plan *plan;       //!< the S(q) FFT plan
  int ncubes;              //!< cubes added to S(q)
  osp_sq sq;               //!< S(q) by FFT
  double *sg;              //!< S(q) from the transform of g(r), one per shell of sq
  osp_sq_agreement ag;     //!< how the two S(q) agree
} gofr_run;

static void run_free(gofr_run *r)
{
  free(r->sg);
  osp_sq_free(&r->sq);
  osp_sq_plan_destroy(&r->plan);
  osp_gofr_free(&r->g);
  osp_dump_bodies_free(&r->b);
  osp_dump_free(&r->d);
}

/* The bed is periodic in x and y and holds at least two particles; the unit a, the box and the
 * floor.  0 or 1 (problem printed). */
static int bed_check(const gofr_args *a, gofr_run *r)
{
  const osp_dump *d = &r->d;
  if (!d->periodic[0] || !d->periodic[1]) {
    cli_error(CMD, "%s: the bed must be periodic in x and y (boundary flags '%s %s %s')", a->src,
              d->flags[0], d->flags[1], d->flags[2]);
    return 1;
  }
  if (osp_dump_bodies_compute(d, &r->b)) {
    cli_error(CMD, "%s: %s", a->src, osp_error_message());
    return 1;
  }
  if (r->b.n < 2) {
    cli_error(CMD, "%s: %zu particle(s); g(r) needs at least 2", a->src, r->b.n);
    return 1;
  }
  r->unit = a->radius;
  if (!(r->unit > 0)) {
    double s = 0;
    for (size_t i = 0; i < d->n; i++)
      s += d->r[i];
    r->unit = s / (double)d->n;
  }
  r->lx = d->hi[0] - d->lo[0];
  r->ly = d->hi[1] - d->lo[1];
  r->floor_z = isnan(a->floor) ? d->lo[2] : a->floor;
  r->size = r->b.size_max;
  return 0;
}

/* --phi: phi of the bulk slab, printed.  0 or 1 (problem printed). */
static int report_phi(const gofr_args *a, const gofr_run *r)
{
  osp_phi_result ph;
  if (dump_phi(&r->d, &r->b, r->floor_z, r->size, a->pa.points, &ph)) {
    cli_error(CMD, "%s: phi: %s", a->src, osp_error_message());
    return 1;
  }
  printf("ospack gofr: %s (timestep %lld): phi = %.6f +- %.6f  phi_com = %.6f  thirds %.4f %.4f "
         "%.4f  slab %.6g-%.6g, surface %.6g, d = %.6g, floor %.6g (dump units), %ld points\n",
         a->src, r->d.timestep, ph.phi, ph.phi_err, ph.phi_com, ph.third[0], ph.third[1],
         ph.third[2], ph.z_lo, ph.z_hi, ph.z_surface, ph.d, r->floor_z, ph.points);
  return 0;
}

/* The surface, the bulk slab (floor + 3 d to surface - 2 d unless given) and rmax.  0 or 1
 * (problem printed). */
static int bed_slab(const gofr_args *a, gofr_run *r)
{
  const osp_dump *d = &r->d;
  double *top = malloc(d->n * sizeof *top);
  if (!top) {
    cli_error(CMD, "out of memory");
    return 1;
  }
  for (size_t i = 0; i < d->n; i++)
    top[i] = d->z[i] + d->r[i];
  int st = osp_gofr_surface(d->n, d->x, d->y, top, d->lo[0], d->lo[1], r->lx, r->ly, r->size,
                            &r->zsurf);
  free(top);
  if (st) {
    cli_error(CMD, "%s", osp_error_message());
    return 1;
  }
  r->slab_lo = isnan(a->zlo) ? r->floor_z + 3 * r->size : a->zlo;
  r->slab_hi = isnan(a->zhi) ? r->zsurf - 2 * r->size : a->zhi;
  if (!(r->slab_hi > r->slab_lo)) {
    cli_error(CMD,
              "%s: the bulk slab [%g, %g] is empty (floor %g, surface %g, particle size d = %g: "
              "the bed is "
              "thinner than 5 d); give --zlo and --zhi",
              a->src, r->slab_lo, r->slab_hi, r->floor_z, r->zsurf, r->size);
    return 1;
  }
  const double half = 0.5 * (r->lx < r->ly ? r->lx : r->ly) / r->unit;
  r->rmax = a->rmax > 0 ? a->rmax : (half < 10 ? half : 10);
  if (r->rmax > half * (1 + 1e-12)) {
    cli_error(CMD, "--rmax %g exceeds half the smaller periodic length, %g a", r->rmax, half);
    return 1;
  }
  return 0;
}

/* g(r), S(q) by FFT and S(q) from g(r), everything in units of a with x and y measured from the
 * box corner.  0 or 1 (problem printed). */
static int measure(const gofr_args *a, gofr_run *r)
{
  osp_dump_bodies *b = &r->b;
  const double unit = r->unit;
  for (size_t i = 0; i < b->n; i++) {
    b->x[i] = (b->x[i] - r->d.lo[0]) / unit;
    b->y[i] = (b->y[i] - r->d.lo[1]) / unit;
    b->z[i] /= unit;
  }
  r->go = (osp_gofr_opts){
      .rmax = r->rmax, .nbins = (int)a->bins, .zlo = r->slab_lo / unit, .zhi = r->slab_hi / unit};
  if (osp_gofr_compute(b->n, b->x, b->y, b->z, r->lx / unit, r->ly / unit, &r->go, &r->g)) {
    cli_error(CMD, "%s", osp_error_message());
    return 1;
  }
  if (osp_sq_bed_layout(r->lx / unit, r->ly / unit, r->go.zlo, r->go.zhi, &r->lay) ||
      osp_sq_plan_create(&r->plan, (int)a->grid, r->lay.edge, OSP_SQ_MEASURE)) {
    cli_error(CMD, "%s", osp_error_message());
    return 1;
  }
  if (osp_sq_add_bed(r->plan, &r->lay, b->n, b->x, b->y, b->z, &r->ncubes) ||
      osp_sq_result(r->plan, &r->sq)) {
    cli_error(CMD, "S(q): %s", osp_error_message());
    return 1;
  }
  r->sg = malloc((size_t)r->sq.nshell * sizeof *r->sg);
  if (!r->sg) {
    cli_error(CMD, "out of memory");
    return 1;
  }
  double q_lo = 2 * OSP_PI / r->rmax;
  if (r->sq.nshell > 1 && r->sq.q[1] > q_lo) q_lo = r->sq.q[1];
  const double q_hi = r->sq.q[r->sq.nshell - 1];
  if (q_lo >= q_hi) {
    cli_error(CMD, "S(q): no q range to compare (cube %g a, rmax %g a); use a larger --grid",
              r->lay.edge, r->rmax);
    return 1;
  }
  if (osp_sq_compare(&r->sq, &r->g, r->g.n_bulk, !a->no_window, q_lo, q_hi, r->sg, &r->ag)) {
    cli_error(CMD, "S(q): %s", osp_error_message());
    return 1;
  }
  return 0;
}

/* DIR/gofr.csv and DIR/sq.csv.  0 or 1 (problem printed). */
static int write_results(const gofr_args *a, const gofr_run *r)
{
  if (output_mkdir(CMD, a->out)) return 1;
  char path[4096];
  snprintf(path, sizeof path, "%s/gofr.csv", a->out);
  if (write_gofr_csv(path, &r->g)) return 1;
  snprintf(path, sizeof path, "%s/sq.csv", a->out);
  return write_sq_csv(path, &r->sq, r->sg);
}

/* The summary on stdout, then the plots. */
static void report(const gofr_args *a, const gofr_run *r, int nthr)
{
  const double unit = r->unit;
  printf("ospack gofr: %s (timestep %lld): %zu spheres, %zu particles, a = %.6g, box %.4g x %.4g "
         "a, %d thread%s\n",
         a->src, r->d.timestep, r->d.n, r->b.n, unit, r->lx / unit, r->ly / unit, nthr,
         nthr > 1 ? "s" : "");
  printf("  bulk slab z = [%.4g, %.4g] a (%s; particle size d = %.4g a, surface at %.4g a): %zu "
         "centres, "
         "n = %.5g / a^3\n",
         r->go.zlo, r->go.zhi,
         isnan(a->zlo) && isnan(a->zhi) ? "floor + 3 d to surface - 2 d" : "as given",
         r->size / unit, r->zsurf / unit, r->g.ncentres, r->g.n_bulk);
  printf(
      "  g(r): %d bins to r = %.4g a;  S(q): %d cube%s of edge %.4g a on %ld^3 (%.0f points each), "
      "shells dq = %.4g / a to q_Nyquist = %.4g / a\n",
      r->g.nbins, r->g.rmax, r->ncubes, r->ncubes > 1 ? "s" : "", r->lay.edge, a->grid,
      r->sq.mean_points, 2 * OSP_PI / r->lay.edge, r->sq.q_nyquist);
  const osp_sq_agreement *ag = &r->ag;
  printf("  agreement: first peak q a = %.3f (FFT) / %.3f (from g), S = %.3f / %.3f; rms "
         "difference %.3g "
         "(max %.3g) over q a in [%.3g, %.3g] (%d shells)%s\n",
         ag->q_peak_fft, ag->q_peak_g, ag->s_peak_fft, ag->s_peak_g, ag->rms, ag->max_abs,
         ag->q_lo, ag->q_hi, ag->nshells, a->no_window ? ", no window" : "");
  printf("  wrote %s/gofr.csv, %s/sq.csv", a->out, a->out);
  char gp[4096];
  if (a->no_plots || !plot_wanted()) {
    printf("\n");
  } else if (plot_available(gp, sizeof gp)) {
    fflush(stdout);
    char csv[4096], png[4096];
    snprintf(csv, sizeof csv, "%s/gofr.csv", a->out);
    snprintf(png, sizeof png, "%s/gofr.png", a->out);
    int np = plot_gofr(CMD, csv, png) == 1;
    snprintf(csv, sizeof csv, "%s/sq.csv", a->out);
    snprintf(png, sizeof png, "%s/sq.png", a->out);
    np += plot_sq(CMD, csv, png) == 1;
    printf(np == 2 ? ", gofr.png, sq.png\n" : " (plots failed)\n");
  } else {
    printf(" (gnuplot not on PATH: no plots)\n");
  }
}

/* ------------------------------------------------------------------ the command */

int cmd_gofr(int argc, char **argv, const cli_context *cx)
{
  gofr_args a;
  int bad = parse(argc, argv, &cx->exec, &a);
  if (bad < 0) return 0;
  if (bad) return 1;
  if (cx->check_only) return 0; /* the CLI fuzz target: arguments checked, nothing run */
#ifdef _OPENMP
  if (a.threads > 0) omp_set_num_threads((int)a.threads);
  const int nthr = omp_get_max_threads();
#else
  const int nthr = 1;
#endif
  if (a.pour)
    snprintf(a.src, sizeof a.src, "poured %ld x %s (seed %ld)", a.pa.particles, a.sa.shape,
             a.pa.seed);
  else
    snprintf(a.src, sizeof a.src, "%s", a.dump);
  gofr_run r = {0};
  if (load_packing(&a, &r.d)) return 1;
  int rc = 1;
  if (bed_check(&a, &r)) goto done;
  if (a.phi && report_phi(&a, &r)) goto done;
  if (!a.out) { /* --phi alone */
    rc = 0;
    goto done;
  }
  if (bed_slab(&a, &r) || measure(&a, &r) || write_results(&a, &r)) goto done;
  report(&a, &r, nthr);
  rc = 0;
done:
  run_free(&r);
  return rc;
}
