/** \file cmd_export.c  `ospack export`: a particle for other programs, and pictures.
 *
 *     ospack export [SHAPE.json | --shape NAME [preset flags]] [--stl FILE [--resolution N]
 *                   [--ascii] [--stl-unit mm|m]] [--lammps-mol FILE [--density RHO] [--type T]]
 *                   [--png FILE] [--volume V]
 *     ospack export --dump FILE --cutaway PNG [--cut-y Y] [--frame K]
 *     ospack export --fit POINTS.csv [--curve CURVE.csv] --png FILE
 *     ospack export --history DIR
 *
 * Shape mode: the union surface as a closed STL mesh for 3D printing (include/ospack/stl.h;
 * the written file is read back and checked: every edge in exactly two triangles, consistent
 * orientation, enclosed volume against the exact union volume), a LAMMPS molecule file with
 * the exact union mass, centre of mass and inertia (include/ospack/lammps_mol.h), and a
 * rendered picture.  The other modes only draw: a section through a packing from a dump, the
 * wall-model fit of `ospack fit`, the history of `ospack optimize`.  Pictures need gnuplot on
 * PATH; without it they are skipped with a note and the command still succeeds. */
#include "cli.h"
#include "jsonout.h"
#include "commands.h"
#include "plot.h"
#include "shape_arg.h"

#include "ospack/dump.h"
#include "ospack/error.h"
#include "ospack/lammps_mol.h"
#include "ospack/real.h"
#include "ospack/stl.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static const char *CMD = "export";

static int check_input(const char *flag, const char *path)
{
  if (access(path, R_OK) != 0) {
    cli_error(CMD, "cannot read --%s '%s'", flag, path);
    return 1;
  }
  return 0;
}

static int write_stl(const osp_shape *s, const char *path, int resolution, int ascii, double scale,
                     const char *unit)
{
  osp_mesh m;
  if (osp_mesh_union(&m, s->n, (const double(*)[3])s->c, s->r, resolution)) {
    cli_error(CMD, "%s", osp_error_message());
    return 1;
  }
  int st = osp_stl_write(&m, path, ascii, scale, s->name);
  const double h = m.h;
  const size_t nt = m.nt;
  osp_mesh_free(&m);
  if (st) {
    cli_error(CMD, "%s", osp_error_message());
    return 1;
  }
  /* read the file back and check it as a slicer will see it */
  osp_mesh f;
  osp_mesh_report rep;
  if (osp_stl_read(&f, path) || osp_mesh_check(&f, &rep)) {
    cli_error(CMD, "%s: written but cannot be checked: %s", path, osp_error_message());
    osp_mesh_free(&f);
    return 1;
  }
  osp_mesh_free(&f);
  double rmin = INFINITY;
  for (int i = 0; i < s->n; i++)
    rmin = fmin(rmin, s->r[i]);
  const double V0 = s->volume * scale * scale * scale, rel = (rep.volume - V0) / V0;
  const double tol = 0.3 * (h / rmin) * (h / rmin);
  printf("  STL %s (%s, %s): %zu triangles, %zu vertices, grid h = %.4g mm (resolution %d)\n", path,
         ascii ? "ASCII" : "binary", unit, nt, (size_t)(rep.euler + (long)rep.edges - (long)nt),
         1e3 * h, resolution);
  printf("      closed: %zu edges, %zu open, %zu non-manifold, %zu inconsistently oriented; Euler "
         "characteristic %ld\n",
         rep.edges, rep.open_edges, rep.multi_edges, rep.flipped_edges, rep.euler);
  printf("      enclosed volume %.8g %s^3, union %.8g %s^3: relative difference %+.2e (stated "
         "bound %.2e)\n",
         rep.volume, unit, V0, unit, rel, tol);
  if (!osp_mesh_report_ok(&rep)) {
    cli_error(CMD,
              "%s is not a closed, consistently oriented surface (%zu open, %zu non-manifold, %zu "
              "flipped edges)",
              path, rep.open_edges, rep.multi_edges, rep.flipped_edges);
    return 1;
  }
  return 0;
}

/* Everything the command line says. */
typedef struct export_args {
  shape_arg sa;
  const char *stl, *mol, *png, *dump, *cutaway, *fit, *curve, *history, *sweep, *unit;
  long resolution, type, frame;
  double rho, volume, cut_y;
  int ascii;
  const char *pos[2]; //!< the shape file, if given so
  int npos;
  int shape_flags;    //!< shape flags given (--shape, preset flags)
} export_args;

/* ---- the modes: which flags choose each, and what each does (one table, export_modes) */

static int chosen_shape(const export_args *a)
{
  return a->stl || a->mol || (a->png && !a->fit && !a->sweep) || a->npos > 0 || a->shape_flags;
}
static int chosen_cutaway(const export_args *a) { return a->dump || a->cutaway; }
static int chosen_fit(const export_args *a) { return a->fit || a->curve; }
static int chosen_history(const export_args *a) { return a->history != NULL; }
static int chosen_sweep(const export_args *a) { return a->sweep != NULL; }

/* --history DIR: DIR/history.csv into DIR/history.png */
static int run_history(const export_args *a)
{
  int st = plot_history(a->history);
  if (st == 1) printf("ospack export: wrote %s/history.png\n", a->history);
  return 0;
}

/* --sweep CSV --png FILE; the swept parameter's name is the first column of the first data line */
static int run_sweep(const export_args *a)
{
  char label[128] = "";
  FILE *fp = fopen(a->sweep, "r");
  char line[1024];
  if (fp && fgets(line, sizeof line, fp) && strncmp(line, "param,value,phi", 15) == 0 &&
      fgets(line, sizeof line, fp)) {
    size_t n = strcspn(line, ",\r\n");
    if (n >= sizeof label) n = sizeof label - 1;
    memcpy(label, line, n);
    label[n] = '\0';
    for (char *c = label; *c; c++)
      if (*c == '_') *c = ' '; /* gnuplot would read '_' as a subscript */
  }
  if (fp) fclose(fp);
  if (!label[0]) {
    cli_error(CMD, "'%s' is not a sweep.csv with points (header param,value,phi,...)", a->sweep);
    return 1;
  }
  int st = plot_sweep(CMD, a->sweep, a->png, label);
  if (st == 1) printf("ospack export: wrote %s\n", a->png);
  return 0;
}

/* --fit POINTS [--curve CURVE] --png FILE */
static int run_fit(const export_args *a)
{
  int st = plot_fit(CMD, a->fit, a->curve, a->png);
  if (st == 1) printf("ospack export: wrote %s\n", a->png);
  return 0;
}

/* --dump FILE --cutaway PNG [--cut-y Y] [--frame K] */
static int run_cutaway(const export_args *a)
{
  osp_dump d;
  if (osp_dump_read(&d, a->dump, (int)a->frame)) {
    cli_error(CMD, "%s", osp_error_message());
    return 1;
  }
  if (!isnan(a->cut_y) && !(a->cut_y >= d.lo[1] && a->cut_y <= d.hi[1])) {
    cli_error(CMD, "--cut-y %g is outside the box [%g, %g]", a->cut_y, d.lo[1], d.hi[1]);
    osp_dump_free(&d);
    return 1;
  }
  const char *base = strrchr(a->dump, '/');
  int st = plot_cutaway(CMD, &d, a->cut_y, a->cutaway, base ? base + 1 : a->dump);
  if (st == 1) printf("ospack export: %s: %zu spheres; wrote %s\n", a->dump, d.n, a->cutaway);
  osp_dump_free(&d);
  return 0;
}

/* --lammps-mol FILE: the molecule file, and how far LAMMPS's own sum over spheres would be off */
static int write_mol(const osp_shape *s, const osp_rigid_props *rp, double rho, int type, const char *path)
{
  if (osp_lammps_mol_write(s, rho, type, path)) {
    cli_error(CMD, "%s", osp_error_message());
    return 1;
  }
  printf("  LAMMPS molecule %s (units si): mass %.10g kg (density %g), com 0 0 0, inertia "
         "%.10g %.10g %.10g "
         "0 0 0 kg m^2\n",
         path, rp->mass, rho, rp->inertia[0], rp->inertia[1], rp->inertia[2]);
  double sum = 0;
  for (int i = 0; i < s->n; i++) {
    double r3 = s->r[i] * s->r[i] * s->r[i];
    sum += rho * 4.0 / 3.0 * OSP_PI * r3;
  }
  printf("      (the spheres summed, as LAMMPS would without these lines: mass %.10g kg, "
         "%+.2f%%)\n",
         sum, 100.0 * (sum - rp->mass) / rp->mass);
  return 0;
}

/* the shape: --stl, --lammps-mol, --png, each if given */
static int run_shape(const export_args *a)
{
  shape_arg sa = a->sa;
  if (a->npos == 1) sa.shape = a->pos[0];
  osp_shape s;
  if (shape_arg_build(CMD, &sa, &s)) return 1;
  if (a->volume > 0 && osp_shape_scale_to_volume(&s, a->volume)) {
    cli_error(CMD, "%s", osp_error_message());
    return 1;
  }
  osp_rigid_props rp;
  if (osp_rigid_props_compute(&s, a->rho, &rp)) {
    cli_error(CMD, "%s", osp_error_message());
    return 1;
  }
  printf("ospack export: %s, %d sphere%s, union volume %.10g m^3, bounding diameter %.6g mm\n",
         s.name, s.n, s.n > 1 ? "s" : "", s.volume, 1e3 * s.d_bounding);
  int rc = 0;
  if (a->stl) {
    const double scale = strcmp(a->unit, "mm") == 0 ? 1000.0 : 1.0;
    rc |= write_stl(&s, a->stl, (int)a->resolution, a->ascii, scale, a->unit);
  }
  if (a->mol && write_mol(&s, &rp, a->rho, (int)a->type, a->mol)) rc = 1;
  if (a->png) {
    int st = plot_shape(CMD, &s, a->png);
    if (st == 1) printf("  picture %s\n", a->png);
  }
  return rc;
}

typedef struct export_mode {
  int (*chosen)(const export_args *a); //!< the command line asks for this mode
  int (*run)(const export_args *a);    //!< do it; the exit status
} export_mode;

static const export_mode export_modes[] = {
    {chosen_shape, run_shape},     {chosen_cutaway, run_cutaway}, {chosen_fit, run_fit},
    {chosen_history, run_history}, {chosen_sweep, run_sweep},
};
static const int export_nmodes = (int)(sizeof export_modes / sizeof export_modes[0]);

/* ---- the command line */

/* The flags that belong together or exclude each other; the number of problems (each printed). */
static int check_combinations(const export_args *a, const cli_opt *opts, int nopts)
{
  int bad = 0, modes = 0;
  for (int m = 0; m < export_nmodes; m++)
    modes += export_modes[m].chosen(a) != 0;
  if (a->npos > 1) {
    cli_error(CMD, "one shape file expected, got '%s' and '%s'", a->pos[0], a->pos[1]);
    bad++;
  }
  if (a->npos == 1 && opts[0].seen) {
    cli_error(CMD, "give the shape either as a file ('%s') or with --shape, not both", a->pos[0]);
    bad++;
  }
  if (modes == 0) {
    cli_error(
        CMD, "nothing to do: give --stl, --lammps-mol or --png for a shape, --dump with --cutaway, "
             "--fit with --png, --history, or --sweep with --png");
    bad++;
  } else if (modes > 1) {
    cli_error(CMD, "a shape export, --dump/--cutaway, --fit/--curve, --history and --sweep are "
                   "separate uses; give one");
    bad++;
  }
  if (chosen_shape(a) && !a->stl && !a->mol && !a->png) {
    cli_error(CMD, "no output for the shape: give --stl, --lammps-mol and/or --png");
    bad++;
  }
  if ((a->dump != NULL) != (a->cutaway != NULL)) {
    cli_error(CMD, "--dump and --cutaway go together");
    bad++;
  }
  if (a->curve && !a->fit) {
    cli_error(CMD, "--curve needs --fit");
    bad++;
  }
  if (a->fit && !a->png) {
    cli_error(CMD, "--fit needs --png FILE");
    bad++;
  }
  if (a->sweep && !a->png) {
    cli_error(CMD, "--sweep needs --png FILE");
    bad++;
  }
  if (strcmp(a->unit, "mm") != 0 && strcmp(a->unit, "m") != 0) {
    cli_error(CMD, "--stl-unit must be mm or m, got '%s'", a->unit);
    bad++;
  }
  for (int k = 0; k < nopts; k++) { /* STL and molecule flags without their output */
    const char *f = opts[k].name;
    if (!opts[k].seen) continue;
    if (!a->stl && (!strcmp(f, "resolution") || !strcmp(f, "ascii") || !strcmp(f, "stl-unit"))) {
      cli_error(CMD, "--%s applies to --stl only", f);
      bad++;
    }
    if (!a->mol && (!strcmp(f, "density") || !strcmp(f, "type"))) {
      cli_error(CMD, "--%s applies to --lammps-mol only", f);
      bad++;
    }
    if (!a->cutaway && (!strcmp(f, "cut-y") || !strcmp(f, "frame"))) {
      cli_error(CMD, "--%s applies to --cutaway only", f);
      bad++;
    }
  }
  return bad;
}

/* The outputs can be written (and are distinct), the inputs read; the number of problems. */
static int check_files(const export_args *a)
{
  int bad = 0;
  const char *outs[4] = {a->stl, a->mol, a->png, a->cutaway},
             *names[4] = {"stl", "lammps-mol", "png", "cutaway"};
  for (int i = 0; i < 4; i++) {
    if (!outs[i]) continue;
    bad += output_check(CMD, names[i], outs[i]);
    for (int j = i + 1; j < 4; j++)
      if (outs[j] && strcmp(outs[i], outs[j]) == 0) {
        cli_error(CMD, "--%s and --%s name the same file '%s'", names[i], names[j], outs[i]);
        bad++;
      }
  }
  if (a->dump) bad += check_input("dump", a->dump);
  if (a->fit) bad += check_input("fit", a->fit);
  if (a->curve) bad += check_input("curve", a->curve);
  if (a->sweep) bad += check_input("sweep", a->sweep);
  if (a->history) {
    char h[4096];
    snprintf(h, sizeof h, "%s/history.csv", a->history);
    if (access(h, R_OK) != 0) {
      cli_error(CMD, "cannot read '%s' (--history DIR names an optimization directory)", h);
      bad++;
    }
  }
  return bad;
}

/* Parse and check the command line into *a: 0, -1 after --help, else the number of problems. */
static int parse(int argc, char **argv, export_args *a)
{
  *a = (export_args){.unit = "mm", .resolution = 100, .type = 1, .frame = -1, .rho = 1180.0, .cut_y = NAN};
  shape_arg_defaults(&a->sa);
  cli_opt opts[SHAPE_ARG_NOPTS + 24];
  shape_arg_options(&a->sa, opts);
  int nopts = SHAPE_ARG_NOPTS;
  const cli_opt more[] = {
      {"stl", 0, CLI_STRING, &a->stl, 1, 0, "FILE",
       "write the union surface as STL (closed, outward normals)", 0},
      {"resolution", 'r', CLI_INT, &a->resolution, 8, 2000, "N",
       "STL grid cells across the largest extent [100]", 0},
      {"ascii", 0, CLI_FLAG, &a->ascii, 0, 0, NULL, "ASCII STL instead of binary", 0},
      {"stl-unit", 0, CLI_STRING, &a->unit, 1, 0, "mm|m", "length unit of the STL coordinates [mm]",
       0},
      {"lammps-mol", 0, CLI_STRING, &a->mol, 1, 0, "FILE",
       "write a LAMMPS molecule file (SI) with the exact union mass, centre of mass, inertia", 0},
      {"density", 0, CLI_REAL, &a->rho, 1e-3, 1e6, "RHO",
       "density for the molecule file [kg/m^3] [1180]", 0},
      {"type", 0, CLI_INT, &a->type, 1, 1000000, "T", "LAMMPS atom type of the spheres [1]", 0},
      {"volume", 0, CLI_REAL, &a->volume, 1e-18, 1.0, "V",
       "scale the shape to this volume first [m^3]", 0},
      {"png", 0, CLI_STRING, &a->png, 1, 0, "FILE",
       "render the shape (or, with --fit, the fit) as PNG", 0},
      {"dump", 'd', CLI_STRING, &a->dump, 1, 0, "FILE", "a packing (LAMMPS dump text) for --cutaway",
       0},
      {"frame", 0, CLI_INT, &a->frame, -1, 2e9, "K", "frame of the dump, 0 = first, -1 = last [-1]",
       0},
      {"cutaway", 0, CLI_STRING, &a->cutaway, 1, 0, "PNG",
       "draw the section of the packing by a plane y = const", 0},
      {"cut-y", 0, CLI_REAL, &a->cut_y, -1e30, 1e30, "Y",
       "height of the cutting plane, dump units [box middle]", 0},
      {"fit", 0, CLI_STRING, &a->fit, 1, 0, "CSV",
       "draw these points (a_over_R,phi[,phi_err]) into --png", 0},
      {"curve", 0, CLI_STRING, &a->curve, 1, 0, "CSV", "with --fit: the curve of `ospack fit --out`",
       0},
      {"history", 0, CLI_STRING, &a->history, 1, 0, "DIR",
       "draw DIR/history.csv of an optimization into DIR/history.png", 0},
      {"sweep", 0, CLI_STRING, &a->sweep, 1, 0, "CSV",
       "draw a sweep.csv of `ospack sweep` (e.g. of an interrupted sweep) into --png", 0},
  };
  for (unsigned k = 0; k < sizeof more / sizeof more[0]; k++)
    opts[nopts++] = more[k];
  const char *usage =
      "[SHAPE.json | --shape NAME] [--stl FILE] [--lammps-mol FILE] [--png FILE] [options]\n"
      "       ospack export --dump FILE --cutaway PNG [--cut-y Y]\n"
      "       ospack export --fit POINTS.csv [--curve CURVE.csv] --png FILE\n"
      "       ospack export --history DIR\n"
      "       ospack export --sweep SWEEP.csv --png FILE\n\n"
      "A particle for other programs (STL for 3D printing, LAMMPS molecule file with the exact "
      "union\n"
      "mass and inertia) and pictures (shape render, section of a packing, wall-model fit,\n"
      "optimization history; PNG through gnuplot when it is on PATH).";
  int bad = cli_parse(CMD, argc, argv, 1, opts, nopts, a->pos, 2, &a->npos, usage);
  if (bad < 0) return -1;
  for (int k = 0; k < SHAPE_ARG_NOPTS; k++)
    a->shape_flags += opts[k].seen;
  bad += check_combinations(a, opts, nopts);
  bad += check_files(a);
  return bad;
}

int cmd_export(int argc, char **argv, const cli_context *cx)
{
  export_args a;
  int bad = parse(argc, argv, &a);
  if (bad < 0) return 0;
  if (bad) return 1;
  if (cx->check_only) return 0; /* the CLI fuzz target: arguments checked, nothing run */
  for (int m = 0; m < export_nmodes; m++)
    if (export_modes[m].chosen(&a)) return export_modes[m].run(&a);
  return 1; /* not reached: parse() accepts exactly one mode */
}
