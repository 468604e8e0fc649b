/** \file dump.c  LAMMPS dump text: a validating reader, an atomic writer, body centres.
 *
 * The reader walks the text line by line, one frame at a time, and checks every item (see
 * dump.h for the rules).  It never trusts a count before checking it against the bytes that
 * are left, so a corrupt NUMBER OF ATOMS cannot make it allocate gigabytes.
 *
 * Body centres: the spheres are ordered by (mol, id) with a sort of indices; each run of equal
 * mol > 0 is one body.  Sphere offsets from the body's first sphere are reduced by the minimum
 * image, dx -= L rint(dx / L), along periodic directions, then averaged.  That is correct as long
 * as every sphere lies within L/4 of the first one (any two then lie within L/2), which is
 * checked. */
#include "ospack/dump.h"

#include "ospack/alloc.h"
#include "ospack/error.h"
#include "ospack/fileio.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define DUMP_MAX_BYTES ((size_t)1 << 34) //!< refuse files above 16 GiB
#define DUMP_MAX_COLS 64

/* ---------------------------------------------------------------- line scanner */

typedef struct scan {
  const char *p, *end; //!< next unread byte, end of text
  long line;           //!< number of the line last returned (1-based)
  const char *origin;  //!< file name for messages
  const char *s;       //!< current line start
  size_t len;          //!< current line length without newline / trailing blanks
} scan;

static int is_blank(char c)
{
  return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v';
}

/* Advance to the next line; 0 at end of text. */
static int next_line(scan *sc)
{
  if (sc->p >= sc->end) return 0;
  const char *s = sc->p;
  const char *nl = memchr(s, '\n', (size_t)(sc->end - s));
  const char *e = nl ? nl : sc->end;
  sc->p = nl ? nl + 1 : sc->end;
  while (s < e && is_blank(*s))
    s++;
  while (e > s && is_blank(e[-1]))
    e--;
  sc->s = s;
  sc->len = (size_t)(e - s);
  sc->line++;
  return 1;
}

/* Next non-blank line; 0 at end of text. */
static int next_nonblank(scan *sc)
{
  while (next_line(sc))
    if (sc->len) return 1;
  return 0;
}

/* Split the current line into at most max tokens; returns the count (max + 1 if more). */
static int tokens(const scan *sc, const char **tok, size_t *tlen, int max)
{
  const char *p = sc->s, *e = sc->s + sc->len;
  int n = 0;
  while (p < e) {
    while (p < e && is_blank(*p))
      p++;
    if (p >= e) break;
    const char *t = p;
    while (p < e && !is_blank(*p))
      p++;
    if (n == max) return max + 1;
    tok[n] = t;
    tlen[n] = (size_t)(p - t);
    n++;
  }
  return n;
}

static int line_is(const scan *sc, const char *want)
{
  size_t n = strlen(want);
  return sc->len == n && memcmp(sc->s, want, n) == 0;
}

static int line_starts(const scan *sc, const char *want)
{
  size_t n = strlen(want);
  return sc->len >= n && memcmp(sc->s, want, n) == 0;
}

/* The text is NUL-terminated and tokens end at a blank or the end of the line, so strtoll and
 * strtod stop inside the text; a token is accepted only if they consume all of it. */
static int parse_ll(const char *t, size_t n, long long *v)
{
  char *end;
  errno = 0;
  long long x = strtoll(t, &end, 10);
  if (errno || end != t + n || n == 0) return 0;
  *v = x;
  return 1;
}

static int parse_real(const char *t, size_t n, double *v)
{
  char *end;
  errno = 0;
  double x = strtod(t, &end);
  if (errno == ERANGE && fabs(x) > 1.0) return 0;
  if (end != t + n || n == 0 || !isfinite(x)) return 0;
  *v = x;
  return 1;
}

/* Report a format problem at the current line: "file:line: message". */
__attribute__((format(printf, 2, 3))) static int scan_error(const scan *sc, const char *fmt, ...)
{
  char msg[512];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  return OSP_ERROR(OSP_EFORMAT, "%s:%ld: %s", sc->origin, sc->line, msg);
}

/* ---------------------------------------------------------------- allocation */

int osp_dump_alloc(osp_dump *d, size_t n, int has_mol)
{
  memset(d, 0, sizeof *d);
  d->n = n;
  d->has_mol = has_mol ? 1 : 0;
  d->id = osp_alloc(n, sizeof *d->id);
  d->x = osp_alloc(n, sizeof *d->x);
  d->y = osp_alloc(n, sizeof *d->y);
  d->z = osp_alloc(n, sizeof *d->z);
  d->r = osp_alloc(n, sizeof *d->r);
  if (has_mol) d->mol = osp_alloc(n, sizeof *d->mol);
  if (!d->id || !d->x || !d->y || !d->z || !d->r || (has_mol && !d->mol)) {
    osp_dump_free(d);
    return OSP_ERROR(OSP_ENOMEM, "out of memory for a dump of %zu spheres", n);
  }
  for (int k = 0; k < 3; k++) {
    d->hi[k] = 1.0;
    d->periodic[k] = 1;
    memcpy(d->flags[k], "pp", 3);
  }
  return OSP_OK;
}

void osp_dump_free(osp_dump *d)
{
  if (!d) return;
  osp_free(&d->id);
  osp_free(&d->mol);
  osp_free(&d->x);
  osp_free(&d->y);
  osp_free(&d->z);
  osp_free(&d->r);
  d->n = 0;
  d->has_mol = 0;
}

/* ---------------------------------------------------------------- reader */

enum { COL_ID, COL_MOL, COL_X, COL_Y, COL_Z, COL_XU, COL_YU, COL_ZU, COL_RADIUS, COL_OTHER };

static int column_kind(const char *t, size_t n)
{
  static const char *names[] = {"id", "mol", "x", "y", "z", "xu", "yu", "zu", "radius"};
  for (int k = 0; k < COL_OTHER; k++)
    if (strlen(names[k]) == n && memcmp(names[k], t, n) == 0) return k;
  return COL_OTHER;
}

static int cmp_ll(const void *a, const void *b)
{
  long long x = *(const long long *)a, y = *(const long long *)b;
  return (x > y) - (x < y);
}

/* What the item lines of a frame say, before the rows are read. */
typedef struct frame_header {
  long long timestep, natoms;
  double lo[3], hi[3];
  int periodic[3];
  char flags[3][3];
  int ncols;
  int col[COL_OTHER]; //!< cell index of each known column, -1 if absent (x,y,z fall back to
                      //!< xu,yu,zu)
} frame_header;

/* Read the item lines of the next frame.  At end of text: *eof = 1 and OSP_EFAILED. */
static int parse_header(scan *sc, frame_header *h, int *eof)
{
  const char *tok[DUMP_MAX_COLS + 1];
  size_t tlen[DUMP_MAX_COLS + 1];
  *eof = 0;
  memset(h, 0, sizeof *h);

  if (!next_nonblank(sc)) {
    *eof = 1;
    return OSP_EFAILED;
  }
  if (!line_is(sc, "ITEM: TIMESTEP")) return scan_error(sc, "expected 'ITEM: TIMESTEP'");
  if (!next_line(sc) || tokens(sc, tok, tlen, 1) != 1 || !parse_ll(tok[0], tlen[0], &h->timestep))
    return scan_error(sc, "expected one integer timestep after 'ITEM: TIMESTEP'");

  if (!next_line(sc) || !line_is(sc, "ITEM: NUMBER OF ATOMS"))
    return scan_error(sc, "expected 'ITEM: NUMBER OF ATOMS'");
  if (!next_line(sc) || tokens(sc, tok, tlen, 1) != 1 || !parse_ll(tok[0], tlen[0], &h->natoms))
    return scan_error(sc, "expected one integer atom count after 'ITEM: NUMBER OF ATOMS'");
  if (h->natoms < 1)
    return scan_error(sc, "the number of atoms must be at least 1, got %lld", h->natoms);
  /* a row has at least five cells and five separators: a cheap bound before allocating */
  if ((unsigned long long)h->natoms > (unsigned long long)(sc->end - sc->p) / 10 + 1)
    return scan_error(sc, "%lld atoms announced, more than the rest of the file can hold",
                      h->natoms);

  if (!next_line(sc) || !line_starts(sc, "ITEM: BOX BOUNDS"))
    return scan_error(sc, "expected 'ITEM: BOX BOUNDS'");
  scan tmp = *sc;
  tmp.s += strlen("ITEM: BOX BOUNDS");
  tmp.len -= strlen("ITEM: BOX BOUNDS");
  int nt = tokens(&tmp, tok, tlen, 8);
  if (nt >= 1 && tlen[0] == 2 && memcmp(tok[0], "xy", 2) == 0)
    return scan_error(sc, "triclinic boxes (BOX BOUNDS xy xz yz ...) are not supported");
  if (nt != 3)
    return scan_error(sc, "expected three boundary flags after 'ITEM: BOX BOUNDS' (e.g. pp pp ff)");
  for (int k = 0; k < 3; k++) {
    int ok = tlen[k] == 2;
    for (size_t c = 0; ok && c < 2; c++)
      ok = strchr("pfsm", tok[k][c]) != NULL;
    if (ok && (tok[k][0] == 'p') != (tok[k][1] == 'p')) ok = 0;
    if (!ok)
      return scan_error(sc, "boundary flag '%.*s' is not pp or a pair of f, s, m (e.g. ff, fs)",
                        (int)tlen[k], tok[k]);
    memcpy(h->flags[k], tok[k], 2);
    h->flags[k][2] = '\0';
    h->periodic[k] = tok[k][0] == 'p';
  }
  for (int k = 0; k < 3; k++) {
    if (!next_line(sc) || tokens(sc, tok, tlen, 3) != 2 ||
        !parse_real(tok[0], tlen[0], &h->lo[k]) || !parse_real(tok[1], tlen[1], &h->hi[k]))
      return scan_error(sc, "expected two finite numbers 'lo hi' for the %c bounds", "xyz"[k]);
    if (!(h->lo[k] < h->hi[k]))
      return scan_error(sc, "%c bounds: lo %g is not below hi %g", "xyz"[k], h -> lo[k],
                        h -> hi[k]);
  }

  if (!next_line(sc) || !line_starts(sc, "ITEM: ATOMS"))
    return scan_error(sc, "expected 'ITEM: ATOMS id ... x y z radius'");
  tmp = *sc;
  tmp.s += strlen("ITEM: ATOMS");
  tmp.len -= strlen("ITEM: ATOMS");
  h->ncols = tokens(&tmp, tok, tlen, DUMP_MAX_COLS);
  if (h->ncols > DUMP_MAX_COLS) return scan_error(sc, "more than %d ATOMS columns", DUMP_MAX_COLS);
  for (int k = 0; k < COL_OTHER; k++)
    h->col[k] = -1;
  for (int c = 0; c < h->ncols; c++) {
    for (int c2 = 0; c2 < c; c2++)
      if (tlen[c2] == tlen[c] && memcmp(tok[c2], tok[c], tlen[c]) == 0)
        return scan_error(sc, "column '%.*s' appears twice", (int)tlen[c], tok[c]);
    int k = column_kind(tok[c], tlen[c]);
    if (k != COL_OTHER) h->col[k] = c;
  }
  for (int k = 0; k < 3; k++)
    if (h->col[COL_X + k] < 0) h->col[COL_X + k] = h->col[COL_XU + k];
  char list[64] = "";
  const char *req[5] = {"id", "x", "y", "z", "radius"};
  const int reqk[5] = {COL_ID, COL_X, COL_Y, COL_Z, COL_RADIUS};
  for (int i = 0; i < 5; i++)
    if (h->col[reqk[i]] < 0) {
      if (list[0]) strcat(list, ", ");
      strcat(list, req[i]);
    }
  if (list[0])
    return scan_error(
        sc, "the ATOMS line lacks the column(s) %s (need id, x, y, z, radius; mol optional)", list);
  return OSP_OK;
}

/* The rows of a frame whose header has been read into h; d is allocated. */
static int parse_rows(scan *sc, osp_dump *d, const frame_header *h)
{
  const char *tok[DUMP_MAX_COLS + 1];
  size_t tlen[DUMP_MAX_COLS + 1];
  const int *col = h->col;
  const int ncols = h->ncols;
  for (size_t i = 0; i < d->n; i++) {
    if (!next_line(sc)) return scan_error(sc, "the file ends after %zu of %zu atoms", i, d->n);
    int nt = tokens(sc, tok, tlen, ncols);
    if (nt != ncols)
      return scan_error(sc, "atom row has %s%d cells, the ATOMS line names %d",
                        nt > ncols ? "more than " : "", nt > ncols ? ncols : nt, ncols);
    long long v;
    if (!parse_ll(tok[col[COL_ID]], tlen[col[COL_ID]], &v))
      return scan_error(sc, "id '%.*s' is not an integer", (int)tlen[col[COL_ID]],
                        tok[col[COL_ID]]);
    d->id[i] = v;
    if (d->has_mol) {
      if (!parse_ll(tok[col[COL_MOL]], tlen[col[COL_MOL]], &v) || v < 0)
        return scan_error(sc, "mol '%.*s' is not an integer >= 0", (int)tlen[col[COL_MOL]],
                          tok[col[COL_MOL]]);
      d->mol[i] = v;
    }
    double *dst[4] = {&d->x[i], &d->y[i], &d->z[i], &d->r[i]};
    const int kinds[4] = {COL_X, COL_Y, COL_Z, COL_RADIUS};
    const char *names[4] = {"x", "y", "z", "radius"};
    for (int k = 0; k < 4; k++) {
      int c = col[kinds[k]];
      if (!parse_real(tok[c], tlen[c], dst[k]))
        return scan_error(sc, "%s '%.*s' is not a finite number", names[k], (int)tlen[c], tok[c]);
    }
    if (!(d->r[i] > 0)) return scan_error(sc, "radius %g is not positive", d->r[i]);
    const double pos[3] = {d->x[i], d->y[i], d->z[i]};
    for (int k = 0; k < 3; k++) {
      if (d->periodic[k]) continue;
      double tol = 1e-9 * (d->hi[k] - d->lo[k]);
      if (pos[k] < d->lo[k] - tol || pos[k] > d->hi[k] + tol)
        return scan_error(sc, "%c = %g lies outside the non-periodic box [%g, %g]", "xyz"[k],
                          pos[k], d -> lo[k], d -> hi[k]);
    }
  }
  return OSP_OK;
}

static int check_unique_ids(const osp_dump *d, const char *origin)
{
  long long *ids = malloc(d->n * sizeof *ids);
  if (!ids) return OSP_ERROR(OSP_ENOMEM, "out of memory checking ids of '%s'", origin);
  memcpy(ids, d->id, d->n * sizeof *ids);
  qsort(ids, d->n, sizeof *ids, cmp_ll);
  for (size_t i = 1; i < d->n; i++)
    if (ids[i] == ids[i - 1]) {
      long long dup = ids[i];
      free(ids);
      return OSP_ERROR(OSP_EFORMAT, "%s: atom id %lld appears more than once in a frame", origin,
                       dup);
    }
  free(ids);
  return OSP_OK;
}

/* One complete frame into d (allocated on success only). */
static int read_frame(scan *sc, osp_dump *d, int *eof)
{
  frame_header h;
  memset(d, 0, sizeof *d);
  int st = parse_header(sc, &h, eof);
  if (st) return st;
  osp_dump f;
  OSP_TRY(osp_dump_alloc(&f, (size_t)h.natoms, h.col[COL_MOL] >= 0));
  f.timestep = h.timestep;
  for (int k = 0; k < 3; k++) {
    f.lo[k] = h.lo[k];
    f.hi[k] = h.hi[k];
    f.periodic[k] = h.periodic[k];
    memcpy(f.flags[k], h.flags[k], 3);
  }
  st = parse_rows(sc, &f, &h);
  if (!st) st = check_unique_ids(&f, sc->origin);
  if (st) {
    osp_dump_free(&f);
    return st;
  }
  *d = f;
  return OSP_OK;
}

static int parse_text(osp_dump *d, const char *text, size_t len, const char *origin, int frame)
{
  memset(d, 0, sizeof *d);
  if (frame < -1)
    return OSP_ERROR(OSP_EINVAL, "%s: frame %d is not >= 0 or -1 (last)", origin, frame);
  if (memchr(text, '\0', len))
    return OSP_ERROR(OSP_EFORMAT, "%s: contains a NUL byte (not a text dump)", origin);
  scan sc = {.p = text, .end = text + len, .line = 0, .origin = origin};
  osp_dump cur = {0};
  int have = 0, count = 0;
  for (;;) {
    osp_dump next;
    int eof = 0;
    int st = read_frame(&sc, &next, &eof);
    if (eof) break;
    if (st) {
      osp_dump_free(&cur);
      return st;
    }
    if (have) osp_dump_free(&cur);
    cur = next;
    have = 1;
    if (count++ == frame) break;
  }
  if (!have) return OSP_ERROR(OSP_EFORMAT, "%s: no frame found (empty file?)", origin);
  if (frame >= 0 && count <= frame) {
    osp_dump_free(&cur);
    return OSP_ERROR(OSP_ERANGE, "%s: frame %d asked for, the file has %d frame(s)", origin, frame,
                     count);
  }
  *d = cur;
  return OSP_OK;
}

int osp_dump_parse(osp_dump *d, const char *text, size_t len, const char *origin, int frame)
{
  memset(d, 0, sizeof *d);
  char *copy = malloc(len + 1);
  if (!copy) return OSP_ERROR(OSP_ENOMEM, "out of memory parsing '%s'", origin);
  memcpy(copy, text, len);
  copy[len] = '\0';
  int st = parse_text(d, copy, len, origin, frame);
  free(copy);
  return st;
}

int osp_dump_read(osp_dump *d, const char *path, int frame)
{
  memset(d, 0, sizeof *d);
  char *text = NULL;
  size_t len = 0;
  int st = osp_read_file(path, DUMP_MAX_BYTES, &text, &len);
  if (st) return st;
  st = parse_text(d, text, len, path, frame);
  free(text);
  return st;
}

/* ---------------------------------------------------------------- writer */

int osp_dump_write(const osp_dump *d, const char *path)
{
  if (!d || d->n == 0 || !d->id || !d->x || !d->y || !d->z || !d->r || (d->has_mol && !d->mol))
    return OSP_ERROR(OSP_EINVAL, "dump for '%s' is empty or incomplete", path);
  osp_afile af;
  OSP_TRY(osp_afile_open(&af, path));
  FILE *fp = af.fp;
  fprintf(fp, "ITEM: TIMESTEP\n%lld\nITEM: NUMBER OF ATOMS\n%zu\nITEM: BOX BOUNDS %s %s %s\n",
          d->timestep, d->n, d->flags[0], d->flags[1], d->flags[2]);
  for (int k = 0; k < 3; k++)
    fprintf(fp, "%.15g %.15g\n", d->lo[k], d->hi[k]);
  fprintf(fp, "ITEM: ATOMS id%s x y z radius\n", d->has_mol ? " mol" : "");
  for (size_t i = 0; i < d->n; i++) {
    if (d->has_mol)
      fprintf(fp, "%lld %lld ", d->id[i], d->mol[i]);
    else
      fprintf(fp, "%lld ", d->id[i]);
    fprintf(fp, "%.15g %.15g %.15g %.15g\n", d->x[i], d->y[i], d->z[i], d->r[i]);
  }
  return osp_afile_commit(&af);
}

/* ---------------------------------------------------------------- bodies */

/* Sort key of a sphere: its body (mol 0 spheres are bodies of their own, after all others),
 * then its id. */
typedef struct body_key {
  long long mol, id;
  size_t index;
} body_key;

static int cmp_key(const void *a, const void *b)
{
  const body_key *p = a, *q = b;
  if (p->mol != q->mol) {
    if (p->mol == 0) return 1;
    if (q->mol == 0) return -1;
    return (p->mol > q->mol) - (p->mol < q->mol);
  }
  return (p->id > q->id) - (p->id < q->id);
}

/* End of the body that starts at sorted position s. */
static size_t body_end(const body_key *key, size_t n, size_t s)
{
  size_t e = s + 1;
  if (key[s].mol != 0)
    while (e < n && key[e].mol == key[s].mol)
      e++;
  return e;
}

void osp_dump_bodies_free(osp_dump_bodies *b)
{
  if (!b) return;
  osp_free(&b->x);
  osp_free(&b->y);
  osp_free(&b->z);
  osp_free(&b->size);
  b->n = 0;
}

static int alloc_bodies(osp_dump_bodies *b, size_t n)
{
  memset(b, 0, sizeof *b);
  b->x = osp_alloc(n, sizeof *b->x);
  b->y = osp_alloc(n, sizeof *b->y);
  b->z = osp_alloc(n, sizeof *b->z);
  b->size = osp_alloc(n, sizeof *b->size);
  if (!b->x || !b->y || !b->z || !b->size) {
    osp_dump_bodies_free(b);
    return OSP_ERROR(OSP_ENOMEM, "out of memory for %zu bodies", n);
  }
  return OSP_OK;
}

static double wrap(double v, double lo, double len)
{
  double t = fmod(v - lo, len);
  if (t < 0) t += len;
  if (t >= len) t = 0; /* fmod rounding of a tiny negative value */
  return lo + t;
}

int osp_dump_bodies_compute(const osp_dump *d, osp_dump_bodies *b)
{
  memset(b, 0, sizeof *b);
  if (!d || d->n == 0) return OSP_ERROR(OSP_EINVAL, "no spheres to group into bodies");
  double len[3];
  for (int k = 0; k < 3; k++)
    len[k] = d->hi[k] - d->lo[k];
  const double *pos[3] = {d->x, d->y, d->z};

  if (!d->has_mol) {
    OSP_TRY(alloc_bodies(b, d->n));
    b->n = d->n;
    b->max_spheres = 1;
    for (size_t i = 0; i < d->n; i++) {
      double *out[3] = {&b->x[i], &b->y[i], &b->z[i]};
      for (int k = 0; k < 3; k++)
        *out[k] = d->periodic[k] ? wrap(pos[k][i], d->lo[k], len[k]) : pos[k][i];
      b->size[i] = 2 * d->r[i];
      if (b->size[i] > b->size_max) b->size_max = b->size[i];
    }
    return OSP_OK;
  }

  body_key *key = malloc(d->n * sizeof *key);
  if (!key) return OSP_ERROR(OSP_ENOMEM, "out of memory grouping %zu spheres", d->n);
  for (size_t i = 0; i < d->n; i++)
    key[i] = (body_key){d->mol[i], d->id[i], i};
  qsort(key, d->n, sizeof *key, cmp_key);
  size_t nb = 0;
  for (size_t s = 0; s < d->n; s = body_end(key, d->n, s))
    nb++;
  int st = alloc_bodies(b, nb);
  if (st) {
    free(key);
    return st;
  }
  size_t ib = 0;
  for (size_t s = 0; s < d->n; ib++) {
    size_t e = body_end(key, d->n, s);
    size_t i0 = key[s].index;
    /* offsets from the first sphere, minimum image along periodic directions */
    double sum[3] = {0, 0, 0}, span = 0;
    for (size_t q = s; q < e; q++) {
      size_t i = key[q].index;
      double r2 = 0;
      for (int k = 0; k < 3; k++) {
        double dx = pos[k][i] - pos[k][i0];
        if (d->periodic[k]) dx -= len[k] * rint(dx / len[k]);
        sum[k] += dx;
        r2 += dx * dx;
      }
      if (r2 > span * span) span = sqrt(r2);
    }
    /* the image is unambiguous if every sphere is within L/4 of the first (so any two are
     * within L/2): a generous bound for particles, which are a few sphere radii wide */
    for (int k = 0; k < 3; k++)
      if (d->periodic[k] && span >= 0.25 * len[k]) {
        long long mol = key[s].mol;
        free(key);
        osp_dump_bodies_free(b);
        return OSP_ERROR(
            OSP_ERANGE,
            "body mol %lld: a sphere lies %g from the body's first sphere, more than a quarter "
            "of the periodic %c length %g; the minimum image cannot join it",
            mol, span, "xyz"[k], len[k]);
      }
    double c[3];
    for (int k = 0; k < 3; k++)
      c[k] = pos[k][i0] + sum[k] / (double)(e - s);
    double rb = 0;
    for (size_t q = s; q < e; q++) {
      size_t i = key[q].index;
      double r2 = 0;
      for (int k = 0; k < 3; k++) {
        double dx = pos[k][i] - c[k];
        if (d->periodic[k]) dx -= len[k] * rint(dx / len[k]);
        r2 += dx * dx;
      }
      double rr = sqrt(r2) + d->r[i];
      if (rr > rb) rb = rr;
    }
    b->x[ib] = d->periodic[0] ? wrap(c[0], d->lo[0], len[0]) : c[0];
    b->y[ib] = d->periodic[1] ? wrap(c[1], d->lo[1], len[1]) : c[1];
    b->z[ib] = d->periodic[2] ? wrap(c[2], d->lo[2], len[2]) : c[2];
    b->size[ib] = 2 * rb;
    if (b->size[ib] > b->size_max) b->size_max = b->size[ib];
    if (e - s > b->max_spheres) b->max_spheres = e - s;
    s = e;
  }
  b->n = nb;
  free(key);
  return OSP_OK;
}
