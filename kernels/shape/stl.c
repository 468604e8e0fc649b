/** \file stl.c  Closed triangle mesh of a union of spheres (marching tetrahedra); STL I/O.
 *
 * Theory.  The union U of spheres (c_s, r_s) is the set where some |x - c_s| < r_s.  On the
 * grid x_ijk = o + h (i, j, k) every point gets one bit, inside U or not, computed once with
 * the same floating-point expression everywhere (so the classification is a function of the
 * point alone).  The grid is padded by two cells and shifted by irrational fractions of h, so
 * its boundary is outside U and grid points rarely sit on a sphere.
 *
 * Each cube is cut into the six Freudenthal tetrahedra (0, e_a, e_a + e_b, e_0 + e_1 + e_2) for
 * the permutations (a, b, c) of the axes.  All cubes are cut the same way and every edge of a
 * tetrahedron joins corners p <= q (bitwise), so an edge is named by its lower corner and the
 * bit pattern q ^ p (7 directions), the same name in every cube that shares it.  A tetrahedron
 * with corner signs not all equal holds a piece of the surface: one triangle (one corner apart)
 * or a quad cut into two triangles along its shorter diagonal (two and two).  Each triangle edge
 * lies in a face of the tetrahedron (or inside it, the quad's diagonal); a face is shared by
 * exactly two tetrahedra, which cut it along the same segment because the segment's end points
 * are named by grid edges.  So every mesh edge is used by exactly two triangles, and the mesh
 * is closed.  Orientation: for a positively oriented tetrahedron (i, j, k, l) (an even
 * permutation of a positive one) the triangle (v_ij, v_ik, v_il) on the edges at corner i has
 * its normal pointing away from corner i, and the quad (v_ik, v_il, v_jl, v_jk) separating
 * {i, j} from {k, l} has its normal pointing towards {k, l} (both follow from the triangle's
 * points being positive multiples of the corner's edge vectors).  Choosing i, j inside (or i
 * outside, with the triangle reversed) gives every triangle an outward normal; the two
 * triangles at a shared edge then traverse it in opposite directions.
 *
 * Vertices.  The vertex on an edge from an inside corner a to an outside corner b is the point
 * where the segment first leaves U: with x(t) = a + t (b - a) each sphere contains the open
 * interval (t0, t1) of the roots of |x(t) - c|^2 = r^2, and starting from t = 0 the exit is
 * found by walking through the intervals that contain the current t.  The point lies on the
 * true surface (to rounding).  t is kept in [1e-3, 1 - 1e-3] so that two vertices on edges that
 * share a grid point stay at least 1e-3 h apart (distinct after rounding to float32).
 *
 * Accuracy.  The vertices lie on the surface, so the enclosed volume differs from the union's
 * by the chord error of the facets, O(h^2) per unit area over the spheres and O(h^2) per unit
 * length along the circles where spheres meet: the relative volume error is C (h / a)^2 with C
 * of order 1 (measured in tests/shape/test_export.c).
 *
 * Cost.  O(grid points) memory-light classification (two planes at a time; each sphere marks
 * only the points of its own disc in a plane), O(surface cells) tetrahedra, and O(spheres) per
 * vertex for the exit point.  Vertices are found again through a hash table keyed by the edge
 * name. */
#include "ospack/stl.h"

#include "ospack/error.h"
#include "ospack/fileio.h"

#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define T_CLAMP 1e-3

/* ------------------------------------------------------------------ growing arrays */

static int grow(void **p, size_t *cap, size_t need, size_t elem)
{
  if (need <= *cap) return 0;
  size_t nc = *cap ? *cap : 1024;
  while (nc < need)
    nc *= 2;
  void *q = realloc(*p, nc * elem);
  if (!q) return 1;
  *p = q;
  *cap = nc;
  return 0;
}

void osp_mesh_free(osp_mesh *m)
{
  if (!m) return;
  free(m->v);
  free(m->t);
  memset(m, 0, sizeof *m);
}

/* ------------------------------------------------------------------ the union mesh */

typedef struct builder {
  int n; /* spheres */
  const double (*c)[3];
  const double *r;
  double o[3], h; /* grid origin and spacing */
  int nx, ny, nz; /* grid points per axis */
  uint64_t *hkey; /* hash: key + 1 (0 = empty) */
  int *hval;
  size_t hcap, hcount;
  osp_mesh *m;
  size_t vcap, tcap;
} builder;

static inline int point_inside(double px, double py, double pz, const double *c, double r)
{
  double dx = px - c[0], dy = py - c[1], dz = pz - c[2];
  return dx * dx + dy * dy + dz * dz < r * r;
}

/* Inside bits of grid plane k. */
static void classify_plane(const builder *b, int k, unsigned char *in)
{
  memset(in, 0, (size_t)b->nx * b->ny);
  const double pz = b->o[2] + b->h * k;
  for (int s = 0; s < b->n; s++) {
    double r = b->r[s], dz = pz - b->c[s][2];
    if (!(r > 0) || fabs(dz) >= r) continue;
    double rho = sqrt(r * r - dz * dz);
    int i0 = (int)ceil((b->c[s][0] - rho - b->o[0]) / b->h) - 1,
        i1 = (int)floor((b->c[s][0] + rho - b->o[0]) / b->h) + 1;
    int j0 = (int)ceil((b->c[s][1] - rho - b->o[1]) / b->h) - 1,
        j1 = (int)floor((b->c[s][1] + rho - b->o[1]) / b->h) + 1;
    if (i0 < 0) i0 = 0;
    if (j0 < 0) j0 = 0;
    if (i1 > b->nx - 1) i1 = b->nx - 1;
    if (j1 > b->ny - 1) j1 = b->ny - 1;
    for (int j = j0; j <= j1; j++) {
      double py = b->o[1] + b->h * j;
      unsigned char *row = in + (size_t)j * b->nx;
      for (int i = i0; i <= i1; i++)
        if (!row[i] && point_inside(b->o[0] + b->h * i, py, pz, b->c[s], r)) row[i] = 1;
    }
  }
}

/* Parameter t in (0, 1] where the segment a + t (q - a) first leaves the union (a inside). */
static double exit_parameter(const builder *b, const double a[3], const double q[3])
{
  double d[3] = {q[0] - a[0], q[1] - a[1], q[2] - a[2]};
  double A = d[0] * d[0] + d[1] * d[1] + d[2] * d[2], len = sqrt(A);
  enum { MAXI = 64 };
  double t0[MAXI], t1[MAXI];
  int ni = 0;
  double t = 0.0;
  /* candidate spheres: those that can reach the segment; a first pass collects up to MAXI
   * intervals, the walk below repeats over all spheres if there are more */
  for (int s = 0; s < b->n; s++) {
    double r = b->r[s];
    if (!(r > 0)) continue;
    double w[3] = {a[0] - b->c[s][0], a[1] - b->c[s][1], a[2] - b->c[s][2]};
    double C = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
    if (C >= (r + len) * (r + len)) continue;
    C -= r * r;
    double B = 2.0 * (d[0] * w[0] + d[1] * w[1] + d[2] * w[2]);
    double disc = B * B - 4.0 * A * C;
    if (!(disc > 0)) continue;
    double sq = sqrt(disc), qq = -0.5 * (B + (B >= 0 ? sq : -sq));
    double ra = qq / A, rb = qq != 0 ? C / qq : ra;
    double lo = ra < rb ? ra : rb, hi = ra < rb ? rb : ra;
    if (hi <= 0 || lo >= 1) continue;
    if (ni < MAXI) {
      t0[ni] = lo;
      t1[ni] = hi;
      ni++;
    } else { /* rare: many spheres meet at one edge; fold this one in directly */
      if (lo <= t && t < hi) t = hi;
    }
  }
  for (int changed = 1; changed;) {
    changed = 0;
    for (int k = 0; k < ni; k++)
      if (t0[k] <= t && t < t1[k]) {
        t = t1[k];
        changed = 1;
      }
  }
  if (t < T_CLAMP) t = T_CLAMP;
  if (t > 1.0 - T_CLAMP) t = 1.0 - T_CLAMP;
  return t;
}

static int hash_grow(builder *b)
{
  size_t nc = b->hcap ? 2 * b->hcap : ((size_t)1 << 16);
  uint64_t *nk = calloc(nc, sizeof *nk);
  int *nv = malloc(nc * sizeof *nv);
  if (!nk || !nv) {
    free(nk);
    free(nv);
    return 1;
  }
  for (size_t e = 0; e < b->hcap; e++) {
    if (!b->hkey[e]) continue;
    size_t p = (size_t)((b->hkey[e] * 0x9E3779B97F4A7C15ULL) >> 20) & (nc - 1);
    while (nk[p])
      p = (p + 1) & (nc - 1);
    nk[p] = b->hkey[e];
    nv[p] = b->hval[e];
  }
  free(b->hkey);
  free(b->hval);
  b->hkey = nk;
  b->hval = nv;
  b->hcap = nc;
  return 0;
}

static void corner_pos(const builder *b, int i, int j, int k, double p[3])
{
  p[0] = b->o[0] + b->h * i;
  p[1] = b->o[1] + b->h * j;
  p[2] = b->o[2] + b->h * k;
}

/* Vertex on the edge between cube corners ca (inside) and cb (outside) of cube (i, j, k);
 * -1 on allocation failure. */
static int edge_vertex(builder *b, int i, int j, int k, int ca, int cb)
{
  int lo = ca & cb, hi = ca | cb, dir = hi ^ lo;
  int bi = i + (lo & 1), bj = j + ((lo >> 1) & 1), bk = k + ((lo >> 2) & 1);
  uint64_t key =
      ((((uint64_t)bk * (uint64_t)b->ny + (uint64_t)bj) * (uint64_t)b->nx + (uint64_t)bi) << 3 |
       (uint64_t)dir) +
      1;
  if (2 * (b->hcount + 1) > b->hcap && hash_grow(b)) return -1;
  size_t p = (size_t)((key * 0x9E3779B97F4A7C15ULL) >> 20) & (b->hcap - 1);
  while (b->hkey[p]) {
    if (b->hkey[p] == key) return b->hval[p];
    p = (p + 1) & (b->hcap - 1);
  }
  osp_mesh *m = b->m;
  if (m->nv >= (size_t)INT32_MAX - 1 ||
      grow((void **)&m->v, &b->vcap, 3 * (m->nv + 1), sizeof(double)))
    return -1;
  double a[3], q[3];
  corner_pos(b, i + (ca & 1), j + ((ca >> 1) & 1), k + ((ca >> 2) & 1), a);
  corner_pos(b, i + (cb & 1), j + ((cb >> 1) & 1), k + ((cb >> 2) & 1), q);
  double t = exit_parameter(b, a, q);
  for (int d = 0; d < 3; d++)
    m->v[3 * m->nv + d] = a[d] + t * (q[d] - a[d]);
  b->hkey[p] = key;
  b->hval[p] = (int)m->nv;
  b->hcount++;
  return (int)m->nv++;
}

static int add_tri(builder *b, int p, int q, int r)
{
  osp_mesh *m = b->m;
  if (p < 0 || q < 0 || r < 0) return 1;
  if (grow((void **)&m->t, &b->tcap, 3 * (m->nt + 1), sizeof(int))) return 1;
  m->t[3 * m->nt] = p;
  m->t[3 * m->nt + 1] = q;
  m->t[3 * m->nt + 2] = r;
  m->nt++;
  return 0;
}

static double dist2(const double *a, const double *b)
{
  double x = a[0] - b[0], y = a[1] - b[1], z = a[2] - b[2];
  return x * x + y * y + z * z;
}

static int parity4(const int *p)
{
  int inv = 0;
  for (int a = 0; a < 4; a++)
    for (int c = a + 1; c < 4; c++)
      inv += p[a] > p[c];
  return inv & 1;
}

/* The surface piece of one positively oriented tetrahedron T (cube corners) of cube (i,j,k). */
static int do_tet(builder *b, int i, int j, int k, const int T[4], const int s[4])
{
  static const int EVEN[4][4] = {{0, 1, 2, 3}, {1, 0, 3, 2}, {2, 0, 1, 3}, {3, 0, 2, 1}};
  int nin = s[0] + s[1] + s[2] + s[3];
  if (nin == 0 || nin == 4) return 0;
  if (nin == 1 || nin == 3) {
    int lone = 0;
    for (int q = 0; q < 4; q++)
      if (s[q] == (nin == 1)) lone = q;
    const int *e = EVEN[lone];
    int v[3];
    for (int q = 0; q < 3; q++) {
      int other = e[q + 1];
      v[q] = nin == 1 ? edge_vertex(b, i, j, k, T[lone], T[other])
                      : edge_vertex(b, i, j, k, T[other], T[lone]);
    }
    return nin == 1 ? add_tri(b, v[0], v[1], v[2]) : add_tri(b, v[0], v[2], v[1]);
  }
  int P[4], np = 0, nq = 2; /* P = (i, j, k, l): i < j inside, k < l outside */
  for (int q = 0; q < 4; q++) {
    if (s[q])
      P[np++] = q;
    else
      P[nq++] = q;
  }
  if (parity4(P)) {
    int t = P[2];
    P[2] = P[3];
    P[3] = t;
  }
  int A = edge_vertex(b, i, j, k, T[P[0]], T[P[2]]), B = edge_vertex(b, i, j, k, T[P[0]], T[P[3]]),
      C = edge_vertex(b, i, j, k, T[P[1]], T[P[3]]), D = edge_vertex(b, i, j, k, T[P[1]], T[P[2]]);
  if (A < 0 || B < 0 || C < 0 || D < 0) return 1;
  const double *v = b->m->v;
  if (dist2(v + 3 * A, v + 3 * C) <= dist2(v + 3 * B, v + 3 * D))
    return add_tri(b, A, B, C) || add_tri(b, A, C, D);
  return add_tri(b, A, B, D) || add_tri(b, B, C, D);
}

int osp_mesh_union(osp_mesh *m, int n, const double (*c)[3], const double *r, int resolution)
{
  memset(m, 0, sizeof *m);
  if (n < 1 || !c || !r) return OSP_ERROR(OSP_EINVAL, "mesh: no spheres");
  if (resolution < 4 || resolution > 4000)
    return OSP_ERROR(OSP_ERANGE, "mesh: resolution %d is outside [4, 4000]", resolution);
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  int npos = 0;
  for (int s = 0; s < n; s++) {
    if (!(r[s] >= 0) || !isfinite(r[s]) || !isfinite(c[s][0]) || !isfinite(c[s][1]) ||
        !isfinite(c[s][2]))
      return OSP_ERROR(OSP_EINVAL, "mesh: sphere %d has a bad centre or radius", s);
    if (r[s] == 0) continue;
    npos++;
    for (int d = 0; d < 3; d++) {
      lo[d] = fmin(lo[d], c[s][d] - r[s]);
      hi[d] = fmax(hi[d], c[s][d] + r[s]);
    }
  }
  if (!npos) return OSP_ERROR(OSP_EINVAL, "mesh: every radius is zero");
  double ext = fmax(hi[0] - lo[0], fmax(hi[1] - lo[1], hi[2] - lo[2]));
  builder b = {.n = n, .c = c, .r = r, .m = m};
  b.h = ext / resolution;
  static const double shift[3] = {0.31830988618, 0.27182818285, 0.14142135624};
  int np[3];
  for (int d = 0; d < 3; d++) {
    b.o[d] = lo[d] - (2.0 + shift[d]) * b.h;
    np[d] = (int)ceil((hi[d] - b.o[d]) / b.h) + 3;
  }
  b.nx = np[0];
  b.ny = np[1];
  b.nz = np[2];
  m->h = b.h;
  unsigned char *in0 = malloc((size_t)b.nx * b.ny), *in1 = malloc((size_t)b.nx * b.ny);
  int bad = !in0 || !in1;
  if (!bad) classify_plane(&b, 0, in0);
  static const int perm[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  static const int sign[6] = {1, -1, -1, 1, 1, -1};
  for (int k = 0; k + 1 < b.nz && !bad; k++) {
    classify_plane(&b, k + 1, in1);
    for (int j = 0; j + 1 < b.ny && !bad; j++)
      for (int i = 0; i + 1 < b.nx && !bad; i++) {
        int cs[8], sum = 0;
        for (int q = 0; q < 8; q++) {
          const unsigned char *pl = (q & 4) ? in1 : in0;
          cs[q] = pl[(size_t)(j + ((q >> 1) & 1)) * b.nx + i + (q & 1)];
          sum += cs[q];
        }
        if (sum == 0 || sum == 8) continue;
        for (int t = 0; t < 6 && !bad; t++) {
          int T[4] = {0, 1 << perm[t][0], (1 << perm[t][0]) | (1 << perm[t][1]), 7};
          if (sign[t] < 0) {
            int x = T[2];
            T[2] = T[3];
            T[3] = x;
          }
          int s4[4] = {cs[T[0]], cs[T[1]], cs[T[2]], cs[T[3]]};
          bad = do_tet(&b, i, j, k, T, s4);
        }
      }
    unsigned char *x = in0;
    in0 = in1;
    in1 = x;
  }
  free(in0);
  free(in1);
  free(b.hkey);
  free(b.hval);
  if (bad) {
    osp_mesh_free(m);
    return OSP_ERROR(OSP_ENOMEM, "mesh: out of memory at resolution %d", resolution);
  }
  return OSP_OK;
}

/* ------------------------------------------------------------------ checks */

typedef struct dedge {
  int u, v; /* u < v */
  int fwd;  /* 1 if the triangle runs u -> v */
} dedge;

static int cmp_dedge(const void *pa, const void *pb)
{
  const dedge *a = pa, *b = pb;
  if (a->u != b->u) return a->u < b->u ? -1 : 1;
  if (a->v != b->v) return a->v < b->v ? -1 : 1;
  return 0;
}

int osp_mesh_check(const osp_mesh *m, osp_mesh_report *out)
{
  memset(out, 0, sizeof *out);
  if (m->nt == 0) return OSP_ERROR(OSP_EINVAL, "mesh check: the mesh has no triangles");
  dedge *e = malloc(3 * m->nt * sizeof *e);
  if (!e) return OSP_ERROR(OSP_ENOMEM, "mesh check: out of memory");
  size_t ne = 0;
  double vol = 0, area = 0, mom[3] = {0, 0, 0};
  for (size_t t = 0; t < m->nt; t++) {
    const int *p = m->t + 3 * t;
    if (p[0] == p[1] || p[1] == p[2] || p[2] == p[0]) out->degenerate++;
    for (int q = 0; q < 3; q++) {
      int a = p[q], b = p[(q + 1) % 3];
      if (a < 0 || b < 0 || (size_t)a >= m->nv || (size_t)b >= m->nv) {
        free(e);
        return OSP_ERROR(OSP_EINVAL, "mesh check: triangle %zu has a vertex index out of range", t);
      }
      e[ne++] = (dedge){a < b ? a : b, a < b ? b : a, a < b};
    }
    const double *A = m->v + 3 * p[0], *B = m->v + 3 * p[1], *C = m->v + 3 * p[2];
    double u[3] = {B[0] - A[0], B[1] - A[1], B[2] - A[2]},
           w[3] = {C[0] - A[0], C[1] - A[1], C[2] - A[2]};
    double n[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]};
    area += 0.5 * sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    double bc[3] = {B[1] * C[2] - B[2] * C[1], B[2] * C[0] - B[0] * C[2],
                    B[0] * C[1] - B[1] * C[0]};
    double v6 = A[0] * bc[0] + A[1] * bc[1] + A[2] * bc[2]; /* 6 x signed tetrahedron (0,A,B,C) */
    vol += v6;
    for (int d = 0; d < 3; d++)
      mom[d] += v6 * (A[d] + B[d] + C[d]);
  }
  qsort(e, ne, sizeof *e, cmp_dedge);
  for (size_t a = 0; a < ne;) {
    size_t z = a;
    int fwd = 0;
    while (z < ne && e[z].u == e[a].u && e[z].v == e[a].v)
      fwd += e[z++].fwd;
    size_t cnt = z - a;
    out->edges++;
    if (cnt == 1)
      out->open_edges++;
    else if (cnt > 2)
      out->multi_edges++;
    else if (fwd != 1)
      out->flipped_edges++;
    a = z;
  }
  free(e);
  /* vertices that some triangle uses */
  char *used = calloc(m->nv ? m->nv : 1, 1);
  if (!used) return OSP_ERROR(OSP_ENOMEM, "mesh check: out of memory");
  long nvu = 0;
  for (size_t q = 0; q < 3 * m->nt; q++)
    if (!used[m->t[q]]) {
      used[m->t[q]] = 1;
      nvu++;
    }
  free(used);
  out->euler = nvu - (long)out->edges + (long)m->nt;
  out->volume = vol / 6.0;
  out->area = area;
  for (int d = 0; d < 3; d++)
    out->centroid[d] = vol != 0 ? mom[d] / (4.0 * vol) : NAN;
  return OSP_OK;
}

int osp_mesh_report_ok(const osp_mesh_report *r)
{
  return r->edges > 0 && r->open_edges == 0 && r->multi_edges == 0 && r->flipped_edges == 0 &&
         r->degenerate == 0 && r->volume > 0;
}

/* ------------------------------------------------------------------ STL files */

static void put_f32(unsigned char *p, float f)
{
  uint32_t u;
  memcpy(&u, &f, 4);
  for (int k = 0; k < 4; k++)
    p[k] = (unsigned char)(u >> (8 * k));
}

static float get_f32(const unsigned char *p)
{
  uint32_t u = 0;
  for (int k = 0; k < 4; k++)
    u |= (uint32_t)p[k] << (8 * k);
  float f;
  memcpy(&f, &u, 4);
  return f;
}

typedef struct vkey {
  double x[3];
  size_t idx;
} vkey;

static int cmp_vkey(const void *pa, const void *pb)
{
  const vkey *a = pa, *b = pb;
  for (int d = 0; d < 3; d++)
    if (a->x[d] != b->x[d]) return a->x[d] < b->x[d] ? -1 : 1;
  return 0;
}

/* Sort keys; map[idx] = merged index; returns the number of distinct points. */
static size_t merge_points(vkey *k, size_t n, int *map)
{
  qsort(k, n, sizeof *k, cmp_vkey);
  size_t nd = 0;
  for (size_t a = 0; a < n; a++) {
    if (a > 0 && cmp_vkey(&k[a], &k[a - 1]) == 0) {
      map[k[a].idx] = (int)(nd - 1);
    } else {
      map[k[a].idx] = (int)nd;
      k[nd].x[0] = k[a].x[0]; /* compact in place: k[nd] <= k[a] */
      k[nd].x[1] = k[a].x[1];
      k[nd].x[2] = k[a].x[2];
      nd++;
    }
  }
  return nd;
}

static void tri_normal(const double *A, const double *B, const double *C, float nrm[3])
{
  double u[3] = {B[0] - A[0], B[1] - A[1], B[2] - A[2]},
         w[3] = {C[0] - A[0], C[1] - A[1], C[2] - A[2]};
  double n[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]};
  double l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  for (int d = 0; d < 3; d++)
    nrm[d] = l > 0 ? (float)(n[d] / l) : 0.0f;
}

int osp_stl_write(const osp_mesh *m, const char *path, int ascii, double scale, const char *name)
{
  if (!m || m->nt == 0) return OSP_ERROR(OSP_EINVAL, "STL '%s': the mesh has no triangles", path);
  if (m->nt > UINT32_MAX) return OSP_ERROR(OSP_ERANGE, "STL '%s': too many triangles", path);
  if (!(scale > 0 && isfinite(scale)))
    return OSP_ERROR(OSP_EINVAL, "STL '%s': bad scale %g", path, scale);
  if (!ascii) { /* distinct vertices must stay distinct in float32, or the file is not closed */
    vkey *k = malloc(m->nv * sizeof *k);
    int *map = malloc(m->nv * sizeof *map);
    if (!k || !map) {
      free(k);
      free(map);
      return OSP_ERROR(OSP_ENOMEM, "STL '%s': out of memory", path);
    }
    for (size_t v = 0; v < m->nv; v++) {
      for (int d = 0; d < 3; d++)
        k[v].x[d] = (double)(float)(m->v[3 * v + d] * scale);
      k[v].idx = v;
    }
    size_t nd = merge_points(k, m->nv, map);
    free(k);
    free(map);
    if (nd != m->nv)
      return OSP_ERROR(OSP_EFAILED,
                       "STL '%s': %zu vertices coincide in single precision at this resolution "
                       "(binary STL stores float32): use ASCII STL or a lower resolution",
                       path, m->nv - nd);
  }
  char nm[80];
  snprintf(nm, sizeof nm, "%s", name && *name ? name : "ospack");
  for (char *p = nm; *p; p++)
    if (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r') *p = '_';
  osp_afile af;
  OSP_TRY(osp_afile_open(&af, path));
  FILE *fp = af.fp;
  if (ascii) {
    fprintf(fp, "solid %s\n", nm);
    for (size_t t = 0; t < m->nt; t++) {
      const double *P[3] = {m->v + 3 * m->t[3 * t], m->v + 3 * m->t[3 * t + 1],
                            m->v + 3 * m->t[3 * t + 2]};
      float nrm[3];
      tri_normal(P[0], P[1], P[2], nrm);
      fprintf(fp, "  facet normal %.9g %.9g %.9g\n    outer loop\n", nrm[0], nrm[1], nrm[2]);
      for (int q = 0; q < 3; q++)
        fprintf(fp, "      vertex %.17g %.17g %.17g\n", P[q][0] * scale, P[q][1] * scale,
                P[q][2] * scale);
      fprintf(fp, "    endloop\n  endfacet\n");
    }
    fprintf(fp, "endsolid %s\n", nm);
  } else {
    unsigned char hdr[84];
    memset(hdr, 0, sizeof hdr);
    char text[160]; /* "ospack NAME: ...", cut to the 80 header bytes */
    snprintf(text, sizeof text, "ospack %s: union of spheres, closed, outward normals", nm);
    size_t tl = strlen(text);
    memcpy(hdr, text, tl < 80 ? tl : 80);
    uint32_t nt = (uint32_t)m->nt;
    for (int q = 0; q < 4; q++)
      hdr[80 + q] = (unsigned char)(nt >> (8 * q));
    fwrite(hdr, 1, sizeof hdr, fp);
    unsigned char rec[50];
    for (size_t t = 0; t < m->nt; t++) {
      const double *P[3] = {m->v + 3 * m->t[3 * t], m->v + 3 * m->t[3 * t + 1],
                            m->v + 3 * m->t[3 * t + 2]};
      float nrm[3];
      tri_normal(P[0], P[1], P[2], nrm);
      for (int d = 0; d < 3; d++)
        put_f32(rec + 4 * d, nrm[d]);
      for (int q = 0; q < 3; q++)
        for (int d = 0; d < 3; d++)
          put_f32(rec + 12 + 12 * q + 4 * d, (float)(P[q][d] * scale));
      rec[48] = rec[49] = 0;
      fwrite(rec, 1, sizeof rec, fp);
    }
  }
  return osp_afile_commit(&af);
}

/* Build an indexed mesh from 3 nt corner positions (merging identical points). */
static int mesh_from_corners(osp_mesh *m, double *pts, size_t nt, const char *path)
{
  size_t nc = 3 * nt;
  vkey *k = malloc(nc * sizeof *k);
  m->t = malloc(nc * sizeof *m->t);
  if (!k || !m->t) {
    free(k);
    osp_mesh_free(m);
    return OSP_ERROR(OSP_ENOMEM, "STL '%s': out of memory", path);
  }
  for (size_t q = 0; q < nc; q++) {
    memcpy(k[q].x, pts + 3 * q, sizeof k[q].x);
    k[q].idx = q;
  }
  size_t nd = merge_points(k, nc, m->t);
  m->v = malloc((nd ? nd : 1) * 3 * sizeof *m->v);
  if (!m->v) {
    free(k);
    osp_mesh_free(m);
    return OSP_ERROR(OSP_ENOMEM, "STL '%s': out of memory", path);
  }
  for (size_t v = 0; v < nd; v++)
    memcpy(m->v + 3 * v, k[v].x, sizeof k[v].x);
  free(k);
  m->nv = nd;
  m->nt = nt;
  return OSP_OK;
}

/* Next whitespace-separated token of s (advances *s); its length in *len, NULL at the end. */
static const char *token(const char **s, size_t *len, long *line)
{
  const char *p = *s;
  while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n') {
    if (*p == '\n') (*line)++;
    p++;
  }
  if (!*p) {
    *s = p;
    return NULL;
  }
  const char *q = p;
  while (*q && *q != ' ' && *q != '\t' && *q != '\r' && *q != '\n')
    q++;
  *len = (size_t)(q - p);
  *s = q;
  return p;
}

static int tok_is(const char *t, size_t len, const char *word)
{
  return t && len == strlen(word) && strncmp(t, word, len) == 0;
}

static int read_ascii(osp_mesh *m, const char *text, const char *path)
{
  const char *s = text;
  size_t len;
  long line = 1;
  const char *t = token(&s, &len, &line);
  if (!tok_is(t, len, "solid")) return OSP_ERROR(OSP_EFORMAT, "STL '%s': not an STL file", path);
  while (*s && *s != '\n')
    s++; /* the rest of the solid line is the name */
  double *pts = NULL;
  size_t cap = 0, nt = 0;
  for (;;) {
    t = token(&s, &len, &line);
    if (!t) {
      free(pts);
      return OSP_ERROR(OSP_EFORMAT, "STL '%s': ends without 'endsolid'", path);
    }
    if (tok_is(t, len, "endsolid")) break;
    if (!tok_is(t, len, "facet")) {
      free(pts);
      return OSP_ERROR(OSP_EFORMAT, "STL '%s' line %ld: expected 'facet' or 'endsolid', got '%.*s'",
                       path, line, (int)(len > 40 ? 40 : len), t);
    }
    static const char *const head[] = {"normal", NULL, NULL, NULL, "outer", "loop"};
    int ok = 1;
    for (int q = 0; q < 6 && ok; q++) {
      t = token(&s, &len, &line);
      if (head[q])
        ok = tok_is(t, len, head[q]);
      else
        ok = t != NULL;
    }
    if (ok && grow((void **)&pts, &cap, 9 * (nt + 1), sizeof(double))) {
      free(pts);
      return OSP_ERROR(OSP_ENOMEM, "STL '%s': out of memory", path);
    }
    for (int q = 0; q < 3 && ok; q++) {
      t = token(&s, &len, &line);
      ok = tok_is(t, len, "vertex");
      for (int d = 0; d < 3 && ok; d++) {
        t = token(&s, &len, &line);
        char buf[64], *end;
        if (!t || len >= sizeof buf) {
          ok = 0;
          break;
        }
        memcpy(buf, t, len);
        buf[len] = '\0';
        double x = strtod(buf, &end);
        ok = *end == '\0' && isfinite(x);
        pts[9 * nt + 3 * q + d] = x;
      }
    }
    static const char *const tail[] = {"endloop", "endfacet"};
    for (int q = 0; q < 2 && ok; q++) {
      t = token(&s, &len, &line);
      ok = tok_is(t, len, tail[q]);
    }
    if (!ok) {
      free(pts);
      return OSP_ERROR(OSP_EFORMAT, "STL '%s' line %ld: malformed facet %zu", path, line, nt + 1);
    }
    nt++;
  }
  if (nt == 0) {
    free(pts);
    return OSP_ERROR(OSP_EFORMAT, "STL '%s': no facets", path);
  }
  int st = mesh_from_corners(m, pts, nt, path);
  free(pts);
  return st;
}

int osp_stl_read(osp_mesh *m, const char *path)
{
  memset(m, 0, sizeof *m);
  char *buf = NULL;
  size_t len = 0;
  OSP_TRY(osp_read_file(path, (size_t)2 << 30, &buf, &len));
  int st;
  const unsigned char *u = (const unsigned char *)buf;
  uint32_t nt = 0;
  if (len >= 84)
    nt = (uint32_t)u[80] | (uint32_t)u[81] << 8 | (uint32_t)u[82] << 16 | (uint32_t)u[83] << 24;
  if (len >= 84 && (uint64_t)len == 84 + 50 * (uint64_t)nt && nt > 0) {
    double *pts = malloc((size_t)nt * 9 * sizeof *pts);
    if (!pts) {
      free(buf);
      return OSP_ERROR(OSP_ENOMEM, "STL '%s': out of memory", path);
    }
    int finite = 1;
    for (size_t t = 0; t < nt; t++)
      for (int q = 0; q < 9; q++) {
        pts[9 * t + q] = get_f32(u + 84 + 50 * t + 12 + 4 * q);
        finite &= isfinite(pts[9 * t + q]);
      }
    st = finite ? mesh_from_corners(m, pts, nt, path)
                : OSP_ERROR(OSP_EFORMAT, "STL '%s': a vertex is not a finite number", path);
    free(pts);
  } else {
    size_t z = 0;
    while (z < len && (buf[z] == ' ' || buf[z] == '\t' || buf[z] == '\r' || buf[z] == '\n'))
      z++;
    if (len - z >= 5 && strncmp(buf + z, "solid", 5) == 0 && strlen(buf) == len)
      st = read_ascii(m, buf, path);
    else if (len >= 84)
      st = OSP_ERROR(
          OSP_EFORMAT,
          "STL '%s': %zu bytes do not match the %u triangles of its binary header, and it "
          "is not ASCII STL",
          path, len, nt);
    else
      st = OSP_ERROR(OSP_EFORMAT, "STL '%s': too short (%zu bytes) for an STL file", path, len);
  }
  free(buf);
  return st;
}
