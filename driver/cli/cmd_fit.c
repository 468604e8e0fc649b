/** \file cmd_fit.c  `ospack fit`: the two-region wall model fitted to phi against a/R.
 *
 *     ospack fit POINTS.csv [--json FILE] [--out CURVE.csv]
 *
 * POINTS.csv has the header a_over_R,phi[,phi_err] (any column order).  The fit and its
 * conventions are described in include/ospack/wallfit.h. */
#include "cli.h"
#include "commands.h"
#include "jsonout.h"

#include "ospack/error.h"
#include "ospack/fileio.h"
#include "ospack/wallfit.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static const char *CMD = "fit";

static int write_curve(const osp_wallfit *f, const char *path)
{
  /* from a/R = 0 to a little beyond the data, but not past l a/R = 1 where the model ends */
  double xend = 1.1 * f->x_max;
  if (f->l > 0 && xend > 1 / f->l) xend = 1 / f->l;
  if (xend >= 1) xend = 0.999;
  osp_afile af;
  if (osp_afile_open(&af, path)) {
    cli_error(CMD, "%s", osp_error_message());
    return 1;
  }
  fprintf(af.fp, "a_over_R,phi_fit\n");
  const int np = 201;
  for (int i = 0; i < np; i++) {
    double x = xend * i / (np - 1);
    fprintf(af.fp, "%.6g,%.8f\n", x, osp_wallfit_model(x, f->phi, f->phi_wall, f->l));
  }
  if (osp_afile_commit(&af)) {
    cli_error(CMD, "%s", osp_error_message());
    return 1;
  }
  return 0;
}

static json_t *fit_json(const osp_wallfit *f, const char *input)
{
  json_t *cov = json_array();
  for (int a = 0; a < 3; a++) {
    json_t *row = json_array();
    for (int b = 0; b < 3; b++)
      json_array_append_new(row, json_real(f->cov[a][b]));
    json_array_append_new(cov, row);
  }
  return json_pack(
      "{s:s, s:s, s:f, s:f, s:f, s:f, s:f, s:f, s:f, s:i, s:i, s:f, s:b, s:s, s:i, s:b, s:o}",
      "input", input, "model",
      "phi_exp = phi_wall (1 - (1 - l a/R)^2) + phi (1 - l a/R)^2, l = lambda l / a", "phi", f->phi,
      "phi_err", f->phi_err, "phi_wall", f->phi_wall, "phi_wall_err", f->phi_wall_err, "l", f->l,
      "l_err", f->l_err, "chi2", f->chi2, "dof", f->dof, "points", f->points, "chi2_per_dof",
      f->chi2 / f->dof, "weighted", f->weighted, "errors",
      f->weighted ? "covariance of the weighted fit (not scaled)"
                  : "covariance scaled by chi2/dof (no phi_err given)",
      "iterations", f->iterations, "layer_exceeds_smallest_container", f->layer_exceeds,
      "covariance_phi_phiwall_l", cov);
}

int cmd_fit(int argc, char **argv, const cli_context *cx)
{
  const char *json = NULL, *out = NULL;
  cli_opt opts[] = {
      {"json", 0, CLI_STRING, &json, 1, 0, "FILE", "write the fitted parameters as JSON", 0},
      {"out", 'o', CLI_STRING, &out, 1, 0, "CSV", "write the fitted curve (a_over_R,phi_fit)", 0},
  };
  const int nopts = (int)(sizeof opts / sizeof opts[0]);
  const char *usage =
      "POINTS.csv [options]\n\n"
      "Fit phi(a/R) = phi_wall (1 - (1 - l a/R)^2) + phi (1 - l a/R)^2 to packing fractions "
      "measured\n"
      "in containers of radius R (a = sphere radius; l = lambda l / a, the wall-layer width in "
      "sphere\n"
      "radii).  POINTS.csv: header a_over_R,phi and optionally phi_err (any order), one point a "
      "row,\n"
      "at least 4 points with 0 < a_over_R < 1.  With phi_err the fit is weighted by 1/phi_err^2 "
      "and\n"
      "the errors are those of the covariance; without, the covariance is scaled by chi2/dof.";
  const char *pos[2];
  int npos = 0;
  int bad = cli_parse(CMD, argc, argv, 1, opts, nopts, pos, 2, &npos, usage);
  if (bad < 0) return 0;
  if (npos == 0) {
    cli_error(CMD, "no input file given (usage: ospack fit POINTS.csv [--json FILE] [--out CSV])");
    bad++;
  } else if (npos > 1) {
    cli_error(CMD, "one input file expected, got '%s' and '%s'", pos[0], pos[1]);
    bad++;
  }
  if (json) bad += output_check(CMD, "json", json);
  if (out) bad += output_check(CMD, "out", out);
  if (json && out && strcmp(json, out) == 0) {
    cli_error(CMD, "--json and --out name the same file '%s'", json);
    bad++;
  }
  if (bad) return 1;
  if (cx->check_only) return 0; /* the CLI fuzz target: arguments checked, nothing run */

  osp_wallfit_data d;
  if (osp_wallfit_read_csv(pos[0], &d)) {
    cli_error(CMD, "%s", osp_error_message());
    return 1;
  }
  osp_wallfit f;
  if (osp_wallfit_run(d.n, d.x, d.phi, d.err, &f)) {
    cli_error(CMD, "%s: %s", pos[0], osp_error_message());
    osp_wallfit_data_free(&d);
    return 1;
  }

  printf("ospack fit: %d points from %s, %s\n\n", f.points, pos[0],
         f.weighted ? "weighted by 1/phi_err^2 (errors from the covariance)"
                    : "unweighted (errors from the covariance scaled by chi2/dof)");
  printf("  %-10s %12s %12s\n", "parameter", "value", "std.error");
  printf("  %-10s %12.6f %12.6f   packing fraction for a/R -> 0\n", "phi", f.phi, f.phi_err);
  printf("  %-10s %12.6f %12.6f   packing fraction of the wall layer\n", "phi_wall", f.phi_wall,
         f.phi_wall_err);
  printf("  %-10s %12.6f %12.6f   layer width lambda*l in sphere radii a\n", "l", f.l, f.l_err);
  printf("\n  chi2 = %.4g   dof = %d   chi2/dof = %.4g   iterations = %d\n\n", f.chi2, f.dof,
         f.chi2 / f.dof, f.iterations);
  printf("  %10s %10s %10s %10s %10s\n", "a_over_R", "phi", d.err ? "phi_err" : "", "fit",
         d.err ? "pull" : "residual");
  for (int i = 0; i < d.n; i++) {
    double m = osp_wallfit_model(d.x[i], f.phi, f.phi_wall, f.l);
    if (d.err)
      printf("  %10.5f %10.5f %10.5f %10.5f %10.2f\n", d.x[i], d.phi[i], d.err[i], m,
             (d.phi[i] - m) / d.err[i]);
    else
      printf("  %10.5f %10.5f %10s %10.5f %10.5f\n", d.x[i], d.phi[i], "", m, d.phi[i] - m);
  }
  if (f.layer_exceeds)
    fprintf(stderr,
            "ospack fit: warning: l a/R = %.3g >= 1 at the smallest container: the wall layer "
            "would fill it "
            "and the model does not apply there\n",
            f.l * f.x_max);

  int rc = 0;
  if (json) {
    json_t *o = fit_json(&f, pos[0]);
    if (!o) {
      cli_error(CMD, "cannot build the JSON result");
      rc = 1;
    } else {
      rc |= json_write_atomic(CMD, o, json);
      json_decref(o);
    }
  }
  if (out) rc |= write_curve(&f, out);
  osp_wallfit_data_free(&d);
  return rc;
}
