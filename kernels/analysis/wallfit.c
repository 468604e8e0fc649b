/** \file wallfit.c  Two-region wall model: CSV input and the GSL nonlinear least-squares fit.
 *
 * Model (see wallfit.h): with x = a/R, u = 1 - l x,
 *     f(x) = phi_wall + (phi - phi_wall) u^2,
 *     df/dphi = u^2,   df/dphi_wall = 1 - u^2,   df/dl = -2 x u (phi - phi_wall).
 * The problem is separable: for fixed l it is linear in (phi, phi_wall).  A scan over 400
 * log-spaced l in [1e-3, 0.999 / x_max] solves the 2x2 weighted normal equations at each and
 * keeps the lowest chi2; GSL's trust-region solver (gsl_multifit_nlinear_trust, LM steps,
 * analytic Jacobian) then polishes all three parameters together.  The covariance comes from
 * gsl_multifit_nlinear_covar on the weighted Jacobian at the solution.
 *
 * GSL's default error handler aborts the program; the fit switches it off for its duration and
 * turns every GSL status into an osp_status with a message. */
#include "ospack/wallfit.h"

#include "ospack/alloc.h"
#include "ospack/error.h"
#include "ospack/fileio.h"

#include <errno.h>
#include <gsl/gsl_blas.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_matrix.h>
#include <gsl/gsl_multifit_nlinear.h>
#include <gsl/gsl_vector.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define WALLFIT_MAX_BYTES ((size_t)1 << 28)
#define WALLFIT_MAX_POINTS 10000000

double osp_wallfit_model(double x, double phi, double phi_wall, double l)
{
  const double u = 1 - l * x;
  return phi_wall + (phi - phi_wall) * u * u;
}

void osp_wallfit_gradient(double x, double phi, double phi_wall, double l, double grad[3])
{
  const double u = 1 - l * x;
  grad[0] = u * u;
  grad[1] = 1 - u * u;
  grad[2] = -2 * x * u * (phi - phi_wall);
}

/* ------------------------------------------------------------------------------ CSV input */

void osp_wallfit_data_free(osp_wallfit_data *d)
{
  if (!d) return;
  osp_free(&d->x);
  osp_free(&d->phi);
  osp_free(&d->err);
  d->n = 0;
}

/* Trim blanks and a CR from both ends of [s, e). */
static void trim(const char **s, const char **e)
{
  while (*s < *e && (**s == ' ' || **s == '\t'))
    (*s)++;
  while (*e > *s && (e[0][-1] == ' ' || e[0][-1] == '\t' || e[0][-1] == '\r'))
    (*e)--;
}

/* A cell: trimmed, and one pair of double quotes (as spreadsheets write them) removed. */
static void trim_cell(const char **s, const char **e)
{
  trim(s, e);
  if (*e - *s >= 2 && **s == '"' && e[0][-1] == '"') {
    (*s)++;
    (*e)--;
    trim(s, e);
  }
}

enum { C_X, C_PHI, C_ERR, C_N };

static int parse_cell(const char *s, const char *e, double *v)
{
  char buf[128];
  size_t n = (size_t)(e - s);
  if (n == 0 || n >= sizeof buf) return 0;
  memcpy(buf, s, n);
  buf[n] = '\0';
  char *end;
  errno = 0;
  double x = strtod(buf, &end);
  if (*end || (errno == ERANGE && fabs(x) > 1) || !isfinite(x)) return 0;
  *v = x;
  return 1;
}

int osp_wallfit_parse_csv(const char *text, size_t len, const char *origin, osp_wallfit_data *d)
{
  memset(d, 0, sizeof *d);
  if (memchr(text, '\0', len))
    return OSP_ERROR(OSP_EFORMAT, "%s: contains a NUL byte (not a CSV file)", origin);
  /* count lines for the allocation (an upper bound on the rows) */
  size_t cap = 1;
  for (size_t i = 0; i < len; i++)
    cap += text[i] == '\n';
  if (cap > WALLFIT_MAX_POINTS)
    return OSP_ERROR(OSP_ERANGE, "%s: more than %d lines", origin, WALLFIT_MAX_POINTS);
  d->x = osp_alloc(cap, sizeof *d->x);
  d->phi = osp_alloc(cap, sizeof *d->phi);
  double *err = osp_alloc(cap, sizeof *err);
  if (!d->x || !d->phi || !err) {
    osp_free(&err);
    osp_wallfit_data_free(d);
    return OSP_ERROR(OSP_ENOMEM, "%s: out of memory", origin);
  }
  int col[C_N] = {-1, -1, -1}, ncols = 0, have_header = 0, st = OSP_OK;
  const char *names[C_N] = {"a_over_R", "phi", "phi_err"};
  long line = 0;
  const char *p = text, *end = text + len;
  if (len >= 3 && memcmp(p, "\xEF\xBB\xBF", 3) == 0) p += 3; /* UTF-8 byte-order mark */
  while (p < end && !st) {
    const char *nl = memchr(p, '\n', (size_t)(end - p));
    const char *ls = p, *le = nl ? nl : end;
    p = nl ? nl + 1 : end;
    line++;
    trim(&ls, &le);
    if (ls == le || *ls == '#') continue;
    /* split into cells */
    const char *cs[8], *ce[8];
    int nc = 0;
    for (const char *s = ls;;) {
      const char *c = memchr(s, ',', (size_t)(le - s));
      const char *e2 = c ? c : le;
      if (nc == 8) {
        nc = 9;
        break;
      }
      cs[nc] = s;
      ce[nc] = e2;
      trim_cell(&cs[nc], &ce[nc]);
      nc++;
      if (!c) break;
      s = c + 1;
    }
    if (!have_header) {
      if (nc > 3) {
        st = OSP_ERROR(OSP_EFORMAT,
                       "%s:%ld: header has more than 3 columns (expected a_over_R,phi[,phi_err])",
                       origin, line);
        break;
      }
      for (int c = 0; c < nc && !st; c++) {
        int k = -1;
        for (int m = 0; m < C_N; m++)
          if ((size_t)(ce[c] - cs[c]) == strlen(names[m]) &&
              memcmp(cs[c], names[m], strlen(names[m])) == 0)
            k = m;
        if (k < 0)
          st = OSP_ERROR(OSP_EFORMAT,
                         "%s:%ld: unknown column '%.*s' in the header (expected a_over_R,phi and "
                         "optionally phi_err)",
                         origin, line, (int)(ce[c] - cs[c]), cs[c]);
        else if (col[k] >= 0)
          st = OSP_ERROR(OSP_EFORMAT, "%s:%ld: column '%s' appears twice in the header", origin,
                         line, names[k]);
        else
          col[k] = c;
      }
      if (!st && (col[C_X] < 0 || col[C_PHI] < 0))
        st = OSP_ERROR(
            OSP_EFORMAT,
            "%s:%ld: the header must name a_over_R and phi (and optionally phi_err), got '%.*s'",
            origin, line, (int)(le - ls), ls);
      ncols = nc;
      have_header = 1;
      continue;
    }
    if (nc != ncols) {
      st = OSP_ERROR(OSP_EFORMAT, "%s:%ld: %s%d cells, the header has %d", origin, line,
                     nc > 8 ? "more than " : "", nc > 8 ? 8 : nc, ncols);
      break;
    }
    double v[C_N] = {0, 0, 0};
    for (int k = 0; k < C_N && !st; k++) {
      if (col[k] < 0) continue;
      if (!parse_cell(cs[col[k]], ce[col[k]], &v[k]))
        st = OSP_ERROR(OSP_EFORMAT, "%s:%ld: %s '%.*s' is not a finite number", origin, line,
                       names[k], (int)(ce[col[k]] - cs[col[k]]), cs[col[k]]);
    }
    if (st) break;
    if (!(v[C_X] > 0 && v[C_X] < 1))
      st = OSP_ERROR(OSP_ERANGE, "%s:%ld: a_over_R = %g is not in (0, 1)", origin, line, v[C_X]);
    else if (!(v[C_PHI] > 0 && v[C_PHI] <= 1))
      st = OSP_ERROR(OSP_ERANGE, "%s:%ld: phi = %g is not a packing fraction in (0, 1]", origin,
                     line, v[C_PHI]);
    else if (col[C_ERR] >= 0 && !(v[C_ERR] > 0))
      st = OSP_ERROR(OSP_ERANGE, "%s:%ld: phi_err = %g is not positive", origin, line, v[C_ERR]);
    if (st) break;
    d->x[d->n] = v[C_X];
    d->phi[d->n] = v[C_PHI];
    err[d->n] = v[C_ERR];
    d->n++;
  }
  if (!st && !have_header)
    st = OSP_ERROR(OSP_EFORMAT, "%s: no header line (expected a_over_R,phi[,phi_err])", origin);
  if (!st && d->n < 4)
    st = OSP_ERROR(OSP_EINVAL, "%s: %d data point(s); the fit of 3 parameters needs at least 4",
                   origin, d->n);
  if (st) {
    osp_free(&err);
    osp_wallfit_data_free(d);
    return st;
  }
  if (col[C_ERR] >= 0)
    d->err = err;
  else
    osp_free(&err);
  return OSP_OK;
}

int osp_wallfit_read_csv(const char *path, osp_wallfit_data *d)
{
  memset(d, 0, sizeof *d);
  char *text = NULL;
  size_t len = 0;
  OSP_TRY(osp_read_file(path, WALLFIT_MAX_BYTES, &text, &len));
  int st = osp_wallfit_parse_csv(text, len, path, d);
  free(text);
  return st;
}

/* ------------------------------------------------------------------------------ fit */

typedef struct fit_data {
  size_t n;
  const double *x, *y;
} fit_data;

static int model_f(const gsl_vector *p, void *params, gsl_vector *f)
{
  const fit_data *d = params;
  const double a = gsl_vector_get(p, 0), b = gsl_vector_get(p, 1), l = gsl_vector_get(p, 2);
  for (size_t i = 0; i < d->n; i++)
    gsl_vector_set(f, i, osp_wallfit_model(d->x[i], a, b, l) - d->y[i]);
  return GSL_SUCCESS;
}

static int model_df(const gsl_vector *p, void *params, gsl_matrix *J)
{
  const fit_data *d = params;
  const double a = gsl_vector_get(p, 0), b = gsl_vector_get(p, 1), l = gsl_vector_get(p, 2);
  for (size_t i = 0; i < d->n; i++) {
    double g[3];
    osp_wallfit_gradient(d->x[i], a, b, l, g);
    for (size_t k = 0; k < 3; k++)
      gsl_matrix_set(J, i, k, g[k]);
  }
  return GSL_SUCCESS;
}

/* For fixed l: weighted linear least squares for (phi, phi_wall); returns chi2 (inf if singular).
 */
static double linear_at(int n, const double *x, const double *y, const double *w, double l,
                        double *phi, double *phi_wall)
{
  double s11 = 0, s12 = 0, s22 = 0, t1 = 0, t2 = 0;
  for (int i = 0; i < n; i++) {
    double u = 1 - l * x[i], b1 = u * u, b2 = 1 - u * u, wi = w ? w[i] : 1;
    s11 += wi * b1 * b1;
    s12 += wi * b1 * b2;
    s22 += wi * b2 * b2;
    t1 += wi * b1 * y[i];
    t2 += wi * b2 * y[i];
  }
  double det = s11 * s22 - s12 * s12;
  if (!(fabs(det) > 1e-14 * s11 * s22)) return INFINITY;
  *phi = (s22 * t1 - s12 * t2) / det;
  *phi_wall = (s11 * t2 - s12 * t1) / det;
  double chi2 = 0;
  for (int i = 0; i < n; i++) {
    double r = osp_wallfit_model(x[i], *phi, *phi_wall, l) - y[i];
    chi2 += (w ? w[i] : 1) * r * r;
  }
  return chi2;
}

static int cmp_double(const void *a, const void *b)
{
  double p = *(const double *)a, q = *(const double *)b;
  return (p > q) - (p < q);
}

int osp_wallfit_run(int n, const double *x, const double *phi, const double *err, osp_wallfit *out)
{
  if (!out) return OSP_ERROR(OSP_EINVAL, "fit: NULL output");
  memset(out, 0, sizeof *out);
  if (!x || !phi) return OSP_ERROR(OSP_EINVAL, "fit: NULL data");
  if (n < 4) return OSP_ERROR(OSP_EINVAL, "fit: %d point(s); 3 parameters need at least 4", n);
  double xmax = 0;
  for (int i = 0; i < n; i++) {
    if (!(isfinite(x[i]) && x[i] > 0 && x[i] < 1))
      return OSP_ERROR(OSP_ERANGE, "fit: point %d: a/R = %g is not in (0, 1)", i + 1, x[i]);
    if (!(isfinite(phi[i]) && phi[i] > 0 && phi[i] <= 1))
      return OSP_ERROR(OSP_ERANGE, "fit: point %d: phi = %g is not in (0, 1]", i + 1, phi[i]);
    if (err && !(isfinite(err[i]) && err[i] > 0))
      return OSP_ERROR(OSP_ERANGE, "fit: point %d: phi_err = %g is not positive", i + 1, err[i]);
    if (x[i] > xmax) xmax = x[i];
  }
  double *w = NULL, *xs = malloc((size_t)n * sizeof *xs);
  if (!xs) return OSP_ERROR(OSP_ENOMEM, "fit: out of memory");
  memcpy(xs, x, (size_t)n * sizeof *xs);
  qsort(xs, (size_t)n, sizeof *xs, cmp_double);
  int distinct = 1;
  for (int i = 1; i < n; i++)
    distinct += xs[i] > xs[i - 1];
  free(xs);
  if (distinct < 3)
    return OSP_ERROR(OSP_EINVAL, "fit: only %d distinct a/R value(s); 3 parameters need at least 3",
                     distinct);
  if (err) {
    w = malloc((size_t)n * sizeof *w);
    if (!w) return OSP_ERROR(OSP_ENOMEM, "fit: out of memory");
    for (int i = 0; i < n; i++)
      w[i] = 1 / (err[i] * err[i]);
  }

  /* ---- start: scan l, solving the linear problem at each */
  double best = INFINITY, p0[3] = {phi[0], phi[0], 1};
  const int nscan = 400;
  const double lmin = 1e-3, lmax = 0.999 / xmax;
  for (int j = 0; j < nscan; j++) {
    double l = lmin * pow(lmax / lmin, (double)j / (nscan - 1)), a = 0, b = 0;
    double c = linear_at(n, x, phi, w, l, &a, &b);
    if (c < best) {
      best = c;
      p0[0] = a;
      p0[1] = b;
      p0[2] = l;
    }
  }

  /* ---- polish with the trust-region solver */
  gsl_error_handler_t *old = gsl_set_error_handler_off();
  fit_data fd = {(size_t)n, x, phi};
  gsl_multifit_nlinear_fdf fdf = {0};
  fdf.f = model_f;
  fdf.df = model_df;
  fdf.fvv = NULL;
  fdf.n = (size_t)n;
  fdf.p = 3;
  fdf.params = &fd;
  gsl_multifit_nlinear_parameters prm = gsl_multifit_nlinear_default_parameters();
  gsl_multifit_nlinear_workspace *ws =
      gsl_multifit_nlinear_alloc(gsl_multifit_nlinear_trust, &prm, (size_t)n, 3);
  gsl_matrix *cov = gsl_matrix_alloc(3, 3);
  int st = OSP_OK;
  if (!ws || !cov) {
    st = OSP_ERROR(OSP_ENOMEM, "fit: out of memory for the GSL workspace");
    goto done;
  }
  gsl_vector_view pv = gsl_vector_view_array(p0, 3);
  int gs;
  if (w) {
    gsl_vector_view wv = gsl_vector_view_array(w, (size_t)n);
    gs = gsl_multifit_nlinear_winit(&pv.vector, &wv.vector, &fdf, ws);
  } else {
    gs = gsl_multifit_nlinear_init(&pv.vector, &fdf, ws);
  }
  if (gs) {
    st = OSP_ERROR(OSP_EFAILED, "fit: GSL could not start: %s", gsl_strerror(gs));
    goto done;
  }
  int info = 0;
  gs = gsl_multifit_nlinear_driver(500, 1e-10, 1e-12, 0.0, NULL, NULL, &info, ws);
  const gsl_vector *sol = gsl_multifit_nlinear_position(ws);
  if (gs || !(gsl_vector_get(sol, 2) > 1e-3 && fabs(gsl_vector_get(sol, 1)) < 10)) {
    /* the usual way to fail: points without visible curvature let l -> 0 and phi_wall -> -inf
     * with their product (the initial slope) fixed */
    if (!(gsl_vector_get(sol, 2) > 1e-3 && fabs(gsl_vector_get(sol, 1)) < 10))
      st = OSP_ERROR(
          OSP_EFAILED,
          "fit: did not converge: the points show no curvature in a/R, so the layer width and "
          "phi_wall run off together (l -> %.3g, phi_wall -> %.3g) and only the initial slope is "
          "determined; add points at larger a/R or reduce their errors",
          gsl_vector_get(sol, 2), gsl_vector_get(sol, 1));
    else
      st = OSP_ERROR(OSP_EFAILED,
                     "fit: the least-squares iteration did not converge (%s after %zu iterations)",
                     gsl_strerror(gs), gsl_multifit_nlinear_niter(ws));
    goto done;
  }
  const gsl_vector *res = gsl_multifit_nlinear_residual(ws);
  double chi2;
  gsl_blas_ddot(res, res, &chi2);
  gs = gsl_multifit_nlinear_covar(gsl_multifit_nlinear_jac(ws), 1e-12, cov);
  if (gs) {
    st = OSP_ERROR(OSP_EFAILED, "fit: covariance failed: %s", gsl_strerror(gs));
    goto done;
  }
  out->phi = gsl_vector_get(sol, 0);
  out->phi_wall = gsl_vector_get(sol, 1);
  out->l = gsl_vector_get(sol, 2);
  out->chi2 = chi2;
  out->dof = n - 3;
  out->points = n;
  out->weighted = w != NULL;
  out->iterations = (int)gsl_multifit_nlinear_niter(ws);
  out->x_max = xmax;
  const double scale = w ? 1.0 : chi2 / out->dof;
  for (int a = 0; a < 3; a++)
    for (int b = 0; b < 3; b++)
      out->cov[a][b] = gsl_matrix_get(cov, (size_t)a, (size_t)b) * scale;
  int undetermined = 0;
  for (int a = 0; a < 3; a++)
    if (!(isfinite(out->cov[a][a]) && gsl_matrix_get(cov, (size_t)a, (size_t)a) > 0))
      undetermined = 1;
  if (!isfinite(out->phi) || !isfinite(out->phi_wall) || !isfinite(out->l)) {
    st = OSP_ERROR(OSP_EFAILED, "fit: the iteration ended on non-finite parameters");
    goto done;
  }
  if (undetermined) {
    st = OSP_ERROR(OSP_EFAILED,
                   "fit: the parameters are not determined by these points (singular covariance; "
                   "phi_wall = %g and phi = %g are too close for the layer width to matter?)",
                   out->phi_wall, out->phi);
    goto done;
  }
  if (!(out->l > 0)) {
    st = OSP_ERROR(OSP_EFAILED,
                   "fit: the layer width came out %g (not positive): these points show no "
                   "wall layer the model can describe",
                   out->l);
    goto done;
  }
  out->phi_err = sqrt(out->cov[0][0]);
  out->phi_wall_err = sqrt(out->cov[1][1]);
  out->l_err = sqrt(out->cov[2][2]);
  out->layer_exceeds = out->l * xmax >= 1;

done:
  if (ws) gsl_multifit_nlinear_free(ws);
  if (cov) gsl_matrix_free(cov);
  free(w);
  gsl_set_error_handler(old);
  if (st) {
    int keep = st;
    memset(out, 0, sizeof *out);
    return keep;
  }
  return OSP_OK;
}
