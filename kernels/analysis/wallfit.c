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

/* One line of the CSV text: its trimmed extent and cells (nc = 9 when it has more than 8). */
typedef struct csv_line {
  long no; /* line number, from 1 */
  const char *ls, *le;
  const char *cs[8], *ce[8];
  int nc;
} csv_line;

/* The header's column of each quantity (-1: absent) and its cell count. */
typedef struct csv_header {
  int col[C_N];
  int ncols;
} csv_header;

static const char *const csv_names[C_N] = {"a_over_R", "phi", "phi_err"};

/* Split l->ls..le at commas into trimmed cells. */
static void split_cells(csv_line *l)
{
  l->nc = 0;
  for (const char *s = l->ls;;) {
    const char *c = memchr(s, ',', (size_t)(l->le - s));
    const char *e2 = c ? c : l->le;
    if (l->nc == 8) {
      l->nc = 9;
      break;
    }
    l->cs[l->nc] = s;
    l->ce[l->nc] = e2;
    trim_cell(&l->cs[l->nc], &l->ce[l->nc]);
    l->nc++;
    if (!c) break;
    s = c + 1;
  }
}

/* The header line: at most 3 known column names, each once, a_over_R and phi required. */
static int parse_header(const csv_line *l, const char *origin, csv_header *h)
{
  int st = OSP_OK;
  if (l->nc > 3)
    return OSP_ERROR(OSP_EFORMAT,
                     "%s:%ld: header has more than 3 columns (expected a_over_R,phi[,phi_err])",
                     origin, l->no);
  for (int c = 0; c < l->nc && !st; c++) {
    int k = -1;
    for (int m = 0; m < C_N; m++)
      if ((size_t)(l->ce[c] - l->cs[c]) == strlen(csv_names[m]) &&
          memcmp(l->cs[c], csv_names[m], strlen(csv_names[m])) == 0)
        k = m;
    if (k < 0)
      st = OSP_ERROR(OSP_EFORMAT,
                     "%s:%ld: unknown column '%.*s' in the header (expected a_over_R,phi and "
                     "optionally phi_err)",
                     origin, l->no, (int)(l->ce[c] - l->cs[c]), l->cs[c]);
    else if (h->col[k] >= 0)
      st = OSP_ERROR(OSP_EFORMAT, "%s:%ld: column '%s' appears twice in the header", origin, l->no,
                     csv_names[k]);
    else
      h->col[k] = c;
  }
  if (!st && (h->col[C_X] < 0 || h->col[C_PHI] < 0))
    st = OSP_ERROR(
        OSP_EFORMAT,
        "%s:%ld: the header must name a_over_R and phi (and optionally phi_err), got '%.*s'",
        origin, l->no, (int)(l->le - l->ls), l->ls);
  h->ncols = l->nc;
  return st;
}

/* A data line: as many cells as the header, each a finite number in its range, into v
 * (v[C_ERR] stays 0 without a phi_err column). */
static int parse_row(const csv_line *l, const csv_header *h, const char *origin, double v[C_N])
{
  if (l->nc != h->ncols)
    return OSP_ERROR(OSP_EFORMAT, "%s:%ld: %s%d cells, the header has %d", origin, l->no,
                     l->nc > 8 ? "more than " : "", l->nc > 8 ? 8 : l->nc, h->ncols);
  for (int k = 0; k < C_N; k++) {
    int c = h->col[k];
    if (c < 0) continue;
    if (!parse_cell(l->cs[c], l->ce[c], &v[k]))
      return OSP_ERROR(OSP_EFORMAT, "%s:%ld: %s '%.*s' is not a finite number", origin, l->no,
                       csv_names[k], (int)(l->ce[c] - l->cs[c]), l->cs[c]);
  }
  if (!(v[C_X] > 0 && v[C_X] < 1))
    return OSP_ERROR(OSP_ERANGE, "%s:%ld: a_over_R = %g is not in (0, 1)", origin, l->no, v[C_X]);
  if (!(v[C_PHI] > 0 && v[C_PHI] <= 1))
    return OSP_ERROR(OSP_ERANGE, "%s:%ld: phi = %g is not a packing fraction in (0, 1]", origin,
                     l->no, v[C_PHI]);
  if (h->col[C_ERR] >= 0 && !(v[C_ERR] > 0))
    return OSP_ERROR(OSP_ERANGE, "%s:%ld: phi_err = %g is not positive", origin, l->no, v[C_ERR]);
  return OSP_OK;
}

/* The header and the rows of text into d->x, d->phi and err (room for every line). */
static int parse_lines(const char *text, size_t len, const char *origin, osp_wallfit_data *d,
                       double *err, csv_header *h)
{
  int have_header = 0;
  csv_line l = {.no = 0};
  const char *p = text, *end = text + len;
  if (len >= 3 && memcmp(p, "\xEF\xBB\xBF", 3) == 0) p += 3; /* UTF-8 byte-order mark */
  while (p < end) {
    const char *nl = memchr(p, '\n', (size_t)(end - p));
    l.ls = p;
    l.le = nl ? nl : end;
    p = nl ? nl + 1 : end;
    l.no++;
    trim(&l.ls, &l.le);
    if (l.ls == l.le || *l.ls == '#') continue;
    split_cells(&l);
    if (!have_header) {
      OSP_TRY(parse_header(&l, origin, h));
      have_header = 1;
      continue;
    }
    double v[C_N] = {0, 0, 0};
    OSP_TRY(parse_row(&l, h, origin, v));
    d->x[d->n] = v[C_X];
    d->phi[d->n] = v[C_PHI];
    err[d->n] = v[C_ERR];
    d->n++;
  }
  if (!have_header)
    return OSP_ERROR(OSP_EFORMAT, "%s: no header line (expected a_over_R,phi[,phi_err])", origin);
  return OSP_OK;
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
  csv_header h = {.col = {-1, -1, -1}, .ncols = 0};
  int st = parse_lines(text, len, origin, d, err, &h);
  if (!st && d->n < 4)
    st = OSP_ERROR(OSP_EINVAL, "%s: %d data point(s); the fit of 3 parameters needs at least 4",
                   origin, d->n);
  if (st) {
    osp_free(&err);
    osp_wallfit_data_free(d);
    return st;
  }
  if (h.col[C_ERR] >= 0)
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

/* The points of one fit: a/R, phi, the weights 1/err^2 (NULL: unweighted) and the largest a/R. */
typedef struct fit_points {
  int n;
  const double *x, *phi;
  double *w; /* owned by osp_wallfit_run */
  double xmax;
} fit_points;

/* Every point in range (a/R in (0, 1), phi in (0, 1], err > 0); the largest a/R into *xmax. */
static int check_points(int n, const double *x, const double *phi, const double *err, double *xmax)
{
  *xmax = 0;
  for (int i = 0; i < n; i++) {
    if (!(isfinite(x[i]) && x[i] > 0 && x[i] < 1))
      return OSP_ERROR(OSP_ERANGE, "fit: point %d: a/R = %g is not in (0, 1)", i + 1, x[i]);
    if (!(isfinite(phi[i]) && phi[i] > 0 && phi[i] <= 1))
      return OSP_ERROR(OSP_ERANGE, "fit: point %d: phi = %g is not in (0, 1]", i + 1, phi[i]);
    if (err && !(isfinite(err[i]) && err[i] > 0))
      return OSP_ERROR(OSP_ERANGE, "fit: point %d: phi_err = %g is not positive", i + 1, err[i]);
    if (x[i] > *xmax) *xmax = x[i];
  }
  return OSP_OK;
}

/* At least 3 distinct a/R values (3 parameters). */
static int check_distinct(int n, const double *x)
{
  double *xs = malloc((size_t)n * sizeof *xs);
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
  return OSP_OK;
}

/* Start: scan l over 400 log-spaced values, solving the linear problem at each; the lowest
 * chi2 gives p0 = (phi, phi_wall, l). */
static void fit_start(const fit_points *fp, double p0[3])
{
  double best = INFINITY;
  p0[0] = fp->phi[0];
  p0[1] = fp->phi[0];
  p0[2] = 1;
  const int nscan = 400;
  const double lmin = 1e-3, lmax = 0.999 / fp->xmax;
  for (int j = 0; j < nscan; j++) {
    double l = lmin * pow(lmax / lmin, (double)j / (nscan - 1)), a = 0, b = 0;
    double c = linear_at(fp->n, fp->x, fp->phi, fp->w, l, &a, &b);
    if (c < best) {
      best = c;
      p0[0] = a;
      p0[1] = b;
      p0[2] = l;
    }
  }
}

/* The trust-region iteration from p0 on workspace ws; names the usual ways to fail. */
static int fit_iterate(const fit_points *fp, gsl_multifit_nlinear_fdf *fdf,
                       gsl_multifit_nlinear_workspace *ws, double p0[3])
{
  gsl_vector_view pv = gsl_vector_view_array(p0, 3);
  int gs;
  if (fp->w) {
    gsl_vector_view wv = gsl_vector_view_array(fp->w, (size_t)fp->n);
    gs = gsl_multifit_nlinear_winit(&pv.vector, &wv.vector, fdf, ws);
  } else {
    gs = gsl_multifit_nlinear_init(&pv.vector, fdf, ws);
  }
  if (gs) return OSP_ERROR(OSP_EFAILED, "fit: GSL could not start: %s", gsl_strerror(gs));
  int info = 0;
  gs = gsl_multifit_nlinear_driver(500, 1e-10, 1e-12, 0.0, NULL, NULL, &info, ws);
  const gsl_vector *sol = gsl_multifit_nlinear_position(ws);
  if (!(gsl_vector_get(sol, 2) > 1e-3 && fabs(gsl_vector_get(sol, 1)) < 10))
    /* the usual way to fail: points without visible curvature let l -> 0 and phi_wall -> -inf
     * with their product (the initial slope) fixed */
    return OSP_ERROR(
        OSP_EFAILED,
        "fit: did not converge: the points show no curvature in a/R, so the layer width and "
        "phi_wall run off together (l -> %.3g, phi_wall -> %.3g) and only the initial slope is "
        "determined; add points at larger a/R or reduce their errors",
        gsl_vector_get(sol, 2), gsl_vector_get(sol, 1));
  if (gs)
    return OSP_ERROR(OSP_EFAILED,
                     "fit: the least-squares iteration did not converge (%s after %zu iterations)",
                     gsl_strerror(gs), gsl_multifit_nlinear_niter(ws));
  return OSP_OK;
}

/* The solution on ws, its chi2 and covariance (cov: 3 x 3 workspace) into out, checked:
 * finite, determined, l > 0. */
static int fit_result(const fit_points *fp, gsl_multifit_nlinear_workspace *ws, gsl_matrix *cov,
                      osp_wallfit *out)
{
  const gsl_vector *sol = gsl_multifit_nlinear_position(ws);
  const gsl_vector *res = gsl_multifit_nlinear_residual(ws);
  double chi2;
  gsl_blas_ddot(res, res, &chi2);
  int gs = gsl_multifit_nlinear_covar(gsl_multifit_nlinear_jac(ws), 1e-12, cov);
  if (gs) return OSP_ERROR(OSP_EFAILED, "fit: covariance failed: %s", gsl_strerror(gs));
  out->phi = gsl_vector_get(sol, 0);
  out->phi_wall = gsl_vector_get(sol, 1);
  out->l = gsl_vector_get(sol, 2);
  out->chi2 = chi2;
  out->dof = fp->n - 3;
  out->points = fp->n;
  out->weighted = fp->w != NULL;
  out->iterations = (int)gsl_multifit_nlinear_niter(ws);
  out->x_max = fp->xmax;
  const double scale = fp->w ? 1.0 : chi2 / out->dof;
  for (int a = 0; a < 3; a++)
    for (int b = 0; b < 3; b++)
      out->cov[a][b] = gsl_matrix_get(cov, (size_t)a, (size_t)b) * scale;
  int undetermined = 0;
  for (int a = 0; a < 3; a++)
    if (!(isfinite(out->cov[a][a]) && gsl_matrix_get(cov, (size_t)a, (size_t)a) > 0))
      undetermined = 1;
  if (!isfinite(out->phi) || !isfinite(out->phi_wall) || !isfinite(out->l))
    return OSP_ERROR(OSP_EFAILED, "fit: the iteration ended on non-finite parameters");
  if (undetermined)
    return OSP_ERROR(OSP_EFAILED,
                     "fit: the parameters are not determined by these points (singular covariance; "
                     "phi_wall = %g and phi = %g are too close for the layer width to matter?)",
                     out->phi_wall, out->phi);
  if (!(out->l > 0))
    return OSP_ERROR(OSP_EFAILED,
                     "fit: the layer width came out %g (not positive): these points show no "
                     "wall layer the model can describe",
                     out->l);
  out->phi_err = sqrt(out->cov[0][0]);
  out->phi_wall_err = sqrt(out->cov[1][1]);
  out->l_err = sqrt(out->cov[2][2]);
  out->layer_exceeds = out->l * fp->xmax >= 1;
  return OSP_OK;
}

/* Polish p0 with GSL's trust-region solver (analytic Jacobian) into out. */
static int fit_polish(const fit_points *fp, double p0[3], osp_wallfit *out)
{
  fit_data fd = {(size_t)fp->n, fp->x, fp->phi};
  gsl_multifit_nlinear_fdf fdf = {0};
  fdf.f = model_f;
  fdf.df = model_df;
  fdf.fvv = NULL;
  fdf.n = (size_t)fp->n;
  fdf.p = 3;
  fdf.params = &fd;
  gsl_multifit_nlinear_parameters prm = gsl_multifit_nlinear_default_parameters();
  gsl_multifit_nlinear_workspace *ws =
      gsl_multifit_nlinear_alloc(gsl_multifit_nlinear_trust, &prm, (size_t)fp->n, 3);
  gsl_matrix *cov = gsl_matrix_alloc(3, 3);
  int st;
  if (!ws || !cov)
    st = OSP_ERROR(OSP_ENOMEM, "fit: out of memory for the GSL workspace");
  else {
    st = fit_iterate(fp, &fdf, ws, p0);
    if (!st) st = fit_result(fp, ws, cov, out);
  }
  if (ws) gsl_multifit_nlinear_free(ws);
  if (cov) gsl_matrix_free(cov);
  return st;
}

int osp_wallfit_run(int n, const double *x, const double *phi, const double *err, osp_wallfit *out)
{
  if (!out) return OSP_ERROR(OSP_EINVAL, "fit: NULL output");
  memset(out, 0, sizeof *out);
  if (!x || !phi) return OSP_ERROR(OSP_EINVAL, "fit: NULL data");
  if (n < 4) return OSP_ERROR(OSP_EINVAL, "fit: %d point(s); 3 parameters need at least 4", n);
  fit_points fp = {.n = n, .x = x, .phi = phi, .w = NULL};
  OSP_TRY(check_points(n, x, phi, err, &fp.xmax));
  OSP_TRY(check_distinct(n, x));
  double *w = NULL;
  if (err) {
    w = malloc((size_t)n * sizeof *w);
    if (!w) return OSP_ERROR(OSP_ENOMEM, "fit: out of memory");
    for (int i = 0; i < n; i++)
      w[i] = 1 / (err[i] * err[i]);
  }
  fp.w = w;
  double p0[3];
  fit_start(&fp, p0);
  gsl_error_handler_t *old = gsl_set_error_handler_off();
  int st = fit_polish(&fp, p0, out);
  free(w);
  gsl_set_error_handler(old);
  if (st) {
    memset(out, 0, sizeof *out);
    return st;
  }
  return OSP_OK;
}
