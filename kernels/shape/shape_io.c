/** \file shape_io.c  Shape files: JSON in, JSON out (jansson), every problem named.
 *
 * Format (SI units, metres):
 *     {"name": "trimer",
 *      "spheres": [{"center": [x, y, z], "radius": r}, ...]}
 * "name" is optional (default: the file's base name); keys a reader does not know are
 * ignored, in the file and in each sphere.  A radius may be zero (the sphere is dropped) but
 * not negative, and at least one must be positive.  JSON has no NaN or Infinity, and a number
 * too large for a double is reported as such, so every value read is finite.
 *
 * Reading checks, in order, and stops at the first problem: the path (missing, unreadable, a
 * directory), the size (at most 16 MiB), emptiness, binary content (control bytes), JSON
 * syntax (line and column from jansson, duplicate keys rejected), then the structure:
 * top-level object, "name" a string of at most 63 bytes, "spheres" a non-empty array of at
 * most OSP_SHAPE_MAX objects, each with "center" an array of exactly three numbers and
 * "radius" a number >= 0, and last the geometry: every derived size (volume, centre of
 * mass, moments, extents) must be finite, which refuses spheres too large or too far apart
 * for a double.  Messages start with the file name: "'x.json': spheres[2].radius is negative
 * (-1)".
 *
 * Writing (osp_shape_write) emits the spheres in the principal frame, one per line, numbers
 * in the shortest form that reads back to the same double, and the derived keys (volume,
 * volume_err, inertia_principal, d_volume, d_bounding, extent, aspect_ratio, symmetry_axis,
 * com_input, axes_input), through an atomic temporary-and-rename (fileio.h).  Reading the file
 * back gives the same spheres, in the same order, and the identity rotation. */
#include "ospack/shape.h"

#include "ospack/error.h"
#include "ospack/fileio.h"

#include <errno.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define SHAPE_FILE_MAX (16u << 20)

/* the file's base name without directories and extension, as a default shape name */
static void base_name(const char *origin, char *out, size_t n)
{
  const char *b = strrchr(origin, '/');
  b = b ? b + 1 : origin;
  snprintf(out, n, "%s", b);
  char *dot = strrchr(out, '.');
  if (dot && dot != out) *dot = '\0';
  if (!out[0]) snprintf(out, n, "shape");
}

/* hints for jansson's messages about values JSON cannot hold */
static const char *syntax_hint(const char *text, size_t len, const json_error_t *e)
{
  if (strstr(e->text, "overflow"))
    return " (a number too large for a double: values must be finite)";
  size_t p = e->position > 0 ? (size_t)e->position : 0; /* just after the bad token */
  size_t lo = p > 12 ? p - 12 : 0;
  for (size_t k = lo; k < len && k < p + 4; k++) {
    if ((len - k >= 3 && (strncmp(text + k, "NaN", 3) == 0 || strncmp(text + k, "nan", 3) == 0)) ||
        (len - k >= 3 && (strncmp(text + k, "Inf", 3) == 0 || strncmp(text + k, "inf", 3) == 0)))
      return " (JSON has no NaN or Infinity: values must be finite numbers)";
  }
  if (strstr(e->text, "decode")) return " (not UTF-8 text)";
  return "";
}

/* 1 when every derived size of s is a finite number (spheres of 1e300 m give an infinite
 * volume, centres 1e308 m apart a NaN centre of mass) */
static int geometry_finite(const osp_shape *s)
{
  double v[] = {s->volume,     s->volume_err,   s->d_volume,     s->d_bounding,  s->aspect_ratio,
                s->inertia[0], s->inertia[1],   s->inertia[2],   s->extent[0],   s->extent[1],
                s->extent[2],  s->com_input[0], s->com_input[1], s->com_input[2]};
  for (size_t k = 0; k < sizeof v / sizeof v[0]; k++)
    if (!isfinite(v[k])) return 0;
  for (int i = 0; i < s->n; i++)
    if (!(isfinite(s->c[i][0]) && isfinite(s->c[i][1]) && isfinite(s->c[i][2]) &&
          isfinite(s->r[i])))
      return 0;
  for (int k = 0; k < 3; k++)
    if (!(isfinite(s->axes[k][0]) && isfinite(s->axes[k][1]) && isfinite(s->axes[k][2]))) return 0;
  return 1;
}

/* The text before JSON parsing: not blank, and no control bytes other than tab, LF, CR. */
static int check_text(const char *text, size_t len, const char *origin)
{
  size_t k = 0;
  while (k < len && (text[k] == ' ' || text[k] == '\t' || text[k] == '\n' || text[k] == '\r'))
    k++;
  if (k == len)
    return OSP_ERROR(OSP_EFORMAT,
                     "'%s': the file is empty (expected a JSON shape: {\"spheres\": [...]})",
                     origin);
  int line = 1, col = 1;
  for (k = 0; k < len; k++) {
    unsigned char ch = (unsigned char)text[k];
    if (ch < 0x20 && ch != '\t' && ch != '\n' && ch != '\r')
      return OSP_ERROR(
          OSP_EFORMAT,
          "'%s': not a text file (byte 0x%02x at line %d, column %d): expected a JSON shape",
          origin, ch, line, col);
    if (ch == '\n') {
      line++;
      col = 1;
    } else
      col++;
  }
  return OSP_OK;
}

/* The optional "name" of the root object into name (left as it is when absent or ""). */
static int parse_name(const json_t *root, const char *origin, char name[OSP_SHAPE_NAME])
{
  json_t *jn = json_object_get(root, "name");
  if (!jn) return OSP_OK;
  if (!json_is_string(jn)) return OSP_ERROR(OSP_EFORMAT, "'%s': \"name\" must be a string", origin);
  if (json_string_length(jn) >= OSP_SHAPE_NAME)
    return OSP_ERROR(OSP_EFORMAT, "'%s': \"name\" is longer than %d bytes", origin,
                     OSP_SHAPE_NAME - 1);
  if (json_string_length(jn) > 0) snprintf(name, OSP_SHAPE_NAME, "%s", json_string_value(jn));
  return OSP_OK;
}

/* spheres[i] = e: "center" an array of three finite numbers into c, "radius" a finite
 * number >= 0 into r. */
static int parse_sphere(const json_t *e, size_t i, const char *origin, double c[3], double *r)
{
  if (!json_is_object(e))
    return OSP_ERROR(OSP_EFORMAT,
                     "'%s': spheres[%zu] must be an object {\"center\": [x, y, z], \"radius\": r}",
                     origin, i);
  json_t *jc = json_object_get(e, "center"), *jr = json_object_get(e, "radius");
  if (!jc) return OSP_ERROR(OSP_EFORMAT, "'%s': spheres[%zu]: missing key \"center\"", origin, i);
  if (!jr) return OSP_ERROR(OSP_EFORMAT, "'%s': spheres[%zu]: missing key \"radius\"", origin, i);
  if (!json_is_array(jc))
    return OSP_ERROR(OSP_EFORMAT, "'%s': spheres[%zu].center must be an array of 3 numbers", origin,
                     i);
  if (json_array_size(jc) != 3)
    return OSP_ERROR(OSP_EFORMAT, "'%s': spheres[%zu].center has %zu coordinates (need exactly 3)",
                     origin, i, json_array_size(jc));
  for (size_t a = 0; a < 3; a++) {
    json_t *x = json_array_get(jc, a);
    if (!json_is_number(x))
      return OSP_ERROR(OSP_EFORMAT, "'%s': spheres[%zu].center[%zu] is not a number", origin, i, a);
    c[a] = json_number_value(x);
    if (!isfinite(c[a]))
      return OSP_ERROR(OSP_EFORMAT, "'%s': spheres[%zu].center[%zu] is not finite", origin, i, a);
  }
  if (!json_is_number(jr))
    return OSP_ERROR(OSP_EFORMAT, "'%s': spheres[%zu].radius is not a number", origin, i);
  *r = json_number_value(jr);
  if (!isfinite(*r))
    return OSP_ERROR(OSP_EFORMAT, "'%s': spheres[%zu].radius is not finite", origin, i);
  if (*r < 0)
    return OSP_ERROR(OSP_EFORMAT, "'%s': spheres[%zu].radius is negative (%g)", origin, i, *r);
  return OSP_OK;
}

/* The root's "spheres": a non-empty array of at most OSP_SHAPE_MAX spheres, at least one
 * with a positive radius, into c, r and *n. */
static int parse_spheres(const json_t *root, const char *origin, double (*c)[3], double *r,
                         size_t *n)
{
  json_t *js = json_object_get(root, "spheres");
  if (!js)
    return OSP_ERROR(
        OSP_EFORMAT,
        "'%s': missing key \"spheres\" (an array of {\"center\": [x, y, z], \"radius\": r})",
        origin);
  if (!json_is_array(js))
    return OSP_ERROR(OSP_EFORMAT,
                     "'%s': \"spheres\" must be an array of {\"center\": [x, y, z], \"radius\": r}",
                     origin);
  *n = json_array_size(js);
  if (*n == 0) return OSP_ERROR(OSP_EFORMAT, "'%s': \"spheres\" is empty", origin);
  if (*n > OSP_SHAPE_MAX)
    return OSP_ERROR(OSP_ERANGE, "'%s': %zu spheres; at most %d are allowed in one shape", origin,
                     *n, OSP_SHAPE_MAX);
  int npos = 0;
  for (size_t i = 0; i < *n; i++) {
    OSP_TRY(parse_sphere(json_array_get(js, i), i, origin, c[i], &r[i]));
    if (r[i] > 0) npos++;
  }
  if (npos == 0)
    return OSP_ERROR(OSP_EFORMAT, "'%s': every radius is zero: the shape is empty", origin);
  return OSP_OK;
}

/* The shape of the parsed root object into s, every problem named after origin. */
static int shape_from_json(osp_shape *s, const json_t *root, const char *origin)
{
  double c[OSP_SHAPE_MAX][3], r[OSP_SHAPE_MAX];
  char name[OSP_SHAPE_NAME];
  base_name(origin, name, sizeof name);
  if (!json_is_object(root))
    return OSP_ERROR(OSP_EFORMAT, "'%s': the top level must be an object {\"spheres\": [...]}",
                     origin);
  OSP_TRY(parse_name(root, origin, name));
  size_t n = 0;
  OSP_TRY(parse_spheres(root, origin, c, r, &n));
  int st = osp_shape_from_spheres(s, name, (int)n, (const double(*)[3])c, r);
  if (st) {
    char msg[900];
    snprintf(msg, sizeof msg, "%s", osp_error_message());
    return OSP_ERROR(st, "'%s': %s", origin, msg);
  }
  if (!geometry_finite(s))
    return OSP_ERROR(OSP_ERANGE,
                     "'%s': the spheres are too large or too far apart for double precision "
                     "(volume %g m^3; lengths are in metres)",
                     origin, s->volume);
  return OSP_OK;
}

int osp_shape_parse(osp_shape *s, const char *text, size_t len, const char *origin)
{
  if (!origin) origin = "<text>";
  if (!s || (!text && len)) return OSP_ERROR(OSP_EINVAL, "'%s': no shape or no text", origin);
  OSP_TRY(check_text(text, len, origin));
  json_error_t je;
  json_t *root = json_loadb(text, len, JSON_REJECT_DUPLICATES, &je);
  if (!root)
    return OSP_ERROR(OSP_EFORMAT, "'%s': line %d, column %d: %s%s", origin, je.line, je.column,
                     je.text, syntax_hint(text, len, &je));
  int st = shape_from_json(s, root, origin);
  json_decref(root);
  return st;
}

int osp_shape_read(osp_shape *s, const char *path)
{
  if (!path || !path[0]) return OSP_ERROR(OSP_EINVAL, "shape file: empty path");
  struct stat sb;
  if (stat(path, &sb) != 0)
    return OSP_ERROR(OSP_EIO, "cannot open shape file '%s': %s", path, strerror(errno));
  if (S_ISDIR(sb.st_mode)) return OSP_ERROR(OSP_EIO, "'%s' is a directory, not a shape file", path);
  char *buf = NULL;
  size_t len = 0;
  int st = osp_read_file(path, SHAPE_FILE_MAX, &buf, &len);
  if (st) return st; /* the message names the file */
  st = osp_shape_parse(s, buf, len, path);
  free(buf);
  return st;
}

/* ---------------------------------------------------------------------------------------- */

/* shortest %g form that reads back to the same double */
static void fmt_num(char *out, size_t n, double v)
{
  for (int prec = 15; prec <= 17; prec++) {
    snprintf(out, n, "%.*g", prec, v);
    if (strtod(out, NULL) == v) return;
  }
}

static void put_vec(FILE *fp, const double *v, int n)
{
  char b[40];
  fputc('[', fp);
  for (int k = 0; k < n; k++) {
    fmt_num(b, sizeof b, v[k]);
    fprintf(fp, "%s%s", k ? ", " : "", b);
  }
  fputc(']', fp);
}

int osp_shape_write(const osp_shape *s, const char *path)
{
  if (!s || s->n < 1 || s->n > OSP_SHAPE_MAX)
    return OSP_ERROR(OSP_EINVAL, "write shape '%s': the shape has no spheres", path ? path : "");
  if (!path || !path[0]) return OSP_ERROR(OSP_EINVAL, "write shape: empty path");
  for (int i = 0; i < s->n; i++)
    if (!(isfinite(s->c[i][0]) && isfinite(s->c[i][1]) && isfinite(s->c[i][2]) && s->r[i] > 0 &&
          isfinite(s->r[i])))
      return OSP_ERROR(OSP_EINVAL, "write shape '%s': sphere %d is not finite", path, i);
  json_t *jn = json_string(s->name);
  char *name = jn ? json_dumps(jn, JSON_ENCODE_ANY) : NULL;
  json_decref(jn);
  osp_afile af;
  int st = osp_afile_open(&af, path);
  if (st) {
    free(name);
    return st;
  }
  FILE *fp = af.fp;
  char b[40];
  fprintf(fp, "{\n  \"name\": %s,\n", name ? name : "\"shape\"");
  free(name);
  fprintf(fp, "  \"units\": \"SI: lengths in m, volume in m^3, inertia per unit mass in m^2\",\n");
  fprintf(fp, "  \"frame\": \"principal: centre of mass at the origin, inertia ascending along x, "
              "y, z\",\n");
  fprintf(fp, "  \"spheres\": [\n");
  for (int i = 0; i < s->n; i++) {
    fprintf(fp, "    {\"center\": ");
    put_vec(fp, s->c[i], 3);
    fmt_num(b, sizeof b, s->r[i]);
    fprintf(fp, ", \"radius\": %s}%s\n", b, i + 1 < s->n ? "," : "");
  }
  fprintf(fp, "  ],\n");
  fmt_num(b, sizeof b, s->volume);
  fprintf(fp, "  \"volume\": %s,\n", b);
  fmt_num(b, sizeof b, s->volume_err);
  fprintf(fp, "  \"volume_err\": %s,\n", b);
  fprintf(fp, "  \"inertia_principal\": ");
  put_vec(fp, s->inertia, 3);
  fmt_num(b, sizeof b, s->d_volume);
  fprintf(fp, ",\n  \"d_volume\": %s,\n", b);
  fmt_num(b, sizeof b, s->d_bounding);
  fprintf(fp, "  \"d_bounding\": %s,\n  \"extent\": ", b);
  put_vec(fp, s->extent, 3);
  fmt_num(b, sizeof b, s->aspect_ratio);
  fprintf(fp, ",\n  \"aspect_ratio\": %s,\n  \"symmetry_axis\": %d,\n  \"com_input\": ", b,
          s->symmetry_axis);
  put_vec(fp, s->com_input, 3);
  fprintf(fp, ",\n  \"axes_input\": [");
  for (int k = 0; k < 3; k++) {
    put_vec(fp, s->axes[k], 3);
    if (k < 2) fprintf(fp, ", ");
  }
  fprintf(fp, "]\n}\n");
  return osp_afile_commit(&af);
}
