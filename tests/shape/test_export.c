/** \file test_export.c  Union surface meshes and STL files, LAMMPS molecule files, and the
 *  engine's cylindrical container.
 *
 * Mesh: closed (every edge in exactly two triangles), consistently oriented (the two
 * triangles at an edge run it in opposite directions), outward (positive volume), Euler
 * characteristic 2 for a ball-like union and 0 for a ring with a hole; enclosed volume and
 * centroid (divergence theorem over the triangles) against the exact union moments
 * (osp_union_moments) within the stated 2 / N^2 (N = resolution), converging as N^-2, for a
 * sphere (closed form too), the trimer and an asymmetric three-sphere shape.  STL: binary and
 * ASCII files read back as closed meshes of the same size and volume; malformed files refused.
 * LAMMPS molecule: the header's mass, centre of mass and inertia against the union moments of
 * the written coordinates; per-sphere masses sum to the union mass.
 * Cylinder (validation of the engine's cylinder branch): the wall force is the Hertz force of
 * the overlap, radial and inward, never outward even when the sphere leaves the wall fast;
 * phi in a container narrower than three cells sees every sphere (stack of touching spheres,
 * closed form); the bed surface is the median over the container's columns only. */
#include "testutil.h"

#include "ospack/contact.h"
#include "ospack/error.h"
#include "ospack/lammps_mol.h"
#include "ospack/phi.h"
#include "ospack/real.h"
#include "ospack/shape.h"
#include "ospack/stl.h"
#include "ospack/system.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* ---- helpers ----------------------------------------------------------------------- */

static void tmp_path(char *buf, size_t n, const char *tag)
{
  snprintf(buf, n, "/tmp/ospack_test_export_%ld_%s", (long)getpid(), tag);
}

/* Mesh the spheres at resolution N and check closedness, orientation, volume and centroid
 * against the exact union; returns the relative volume error. */
static double check_union_mesh(int n, const double (*c)[3], const double *r, int N, long euler,
                               const char *what)
{
  osp_mesh m;
  assert_int_equal(osp_mesh_union(&m, n, c, r, N), OSP_OK);
  osp_mesh_report rep;
  assert_int_equal(osp_mesh_check(&m, &rep), OSP_OK);
  if (rep.open_edges || rep.multi_edges || rep.flipped_edges || rep.degenerate)
    fail_msg("%s N=%d: %zu open, %zu multi, %zu flipped edges, %zu degenerate triangles", what, N,
             rep.open_edges, rep.multi_edges, rep.flipped_edges, rep.degenerate);
  assert_true(osp_mesh_report_ok(&rep));
  if (rep.euler != euler)
    fail_msg("%s N=%d: Euler characteristic %ld, want %ld", what, N, rep.euler, euler);
  osp_moments mo;
  assert_int_equal(osp_union_moments(n, c, r, 1e-12, &mo), OSP_OK);
  /* the stated accuracy: |dV / V| < 0.3 (h / r_min)^2, r_min the smallest positive radius */
  double rmin = INFINITY;
  for (int i = 0; i < n; i++)
    if (r[i] > 0) rmin = fmin(rmin, r[i]);
  double tol = 0.3 * (m.h / rmin) * (m.h / rmin);
  char desc[128];
  snprintf(desc, sizeof desc, "%s N=%d: enclosed volume", what, N);
  assert_rel(rep.volume, mo.volume, tol, desc);
  /* centroid within tol x the size of the shape */
  double size = 0;
  for (int i = 0; i < n; i++)
    size = fmax(size, r[i]);
  for (int d = 0; d < 3; d++) {
    snprintf(desc, sizeof desc, "%s N=%d: centroid %d", what, N, d);
    assert_abs(rep.centroid[d], mo.first[d] / mo.volume, tol * size, desc);
  }
  osp_mesh_free(&m);
  return (rep.volume - mo.volume) / mo.volume;
}

/* ---- meshes ------------------------------------------------------------------------ */

static void test_sphere_mesh(void **state)
{
  (void)state;
  const double c[1][3] = {{1e-3, -2e-3, 3e-3}}, r[1] = {2e-3};
  double e1 = check_union_mesh(1, c, r, 24, 2, "sphere");
  double e2 = check_union_mesh(1, c, r, 48, 2, "sphere");
  /* inscribed facets: the volume is below the ball's, and the error falls as N^-2 */
  assert_true(e1 < 0 && e2 < 0);
  assert_true(fabs(e1) / fabs(e2) > 3.0 && fabs(e1) / fabs(e2) < 5.5);
  /* area against 4 pi r^2 */
  osp_mesh m;
  assert_int_equal(osp_mesh_union(&m, 1, c, r, 48), OSP_OK);
  osp_mesh_report rep;
  assert_int_equal(osp_mesh_check(&m, &rep), OSP_OK);
  assert_rel(rep.area, 4 * OSP_PI * r[0] * r[0], 2.0 / (48.0 * 48.0), "sphere area");
  assert_rel(rep.volume, 4.0 / 3.0 * OSP_PI * r[0] * r[0] * r[0], 2.0 / (48.0 * 48.0),
             "sphere volume, closed form");
  /* every vertex on the sphere (the exit points are exact) */
  double worst = 0;
  for (size_t v = 0; v < m.nv; v++) {
    double dx = m.v[3 * v] - c[0][0], dy = m.v[3 * v + 1] - c[0][1], dz = m.v[3 * v + 2] - c[0][2];
    worst = fmax(worst, fabs(sqrt(dx * dx + dy * dy + dz * dz) - r[0]));
  }
  assert_true(worst <= 2e-3 * m.h); /* only the clamp near grid points moves a vertex */
  osp_mesh_free(&m);
}

static void test_trimer_mesh(void **state)
{
  (void)state;
  osp_shape s;
  osp_preset_args a;
  osp_preset_defaults(&a);
  assert_int_equal(osp_shape_preset(&s, "trimer", &a), OSP_OK);
  double e1 = check_union_mesh(s.n, (const double(*)[3])s.c, s.r, 30, 2, "trimer");
  double e2 = check_union_mesh(s.n, (const double(*)[3])s.c, s.r, 60, 2, "trimer");
  assert_true(fabs(e1) / fabs(e2) > 3.0 && fabs(e1) / fabs(e2) < 5.5);
}

static void test_asymmetric_mesh(void **state)
{
  (void)state;
  /* three unequal overlapping spheres, not in a plane through the origin, no symmetry */
  const double c[3][3] = {{0, 0, 0}, {1.1e-3, 0.3e-3, 0}, {0.2e-3, 0.9e-3, 0.5e-3}};
  const double r[3] = {1.0e-3, 0.6e-3, 0.35e-3};
  check_union_mesh(3, c, r, 40, 2, "asymmetric");
  check_union_mesh(3, c, r, 80, 2, "asymmetric");
  /* a sphere of zero radius is ignored; a sphere buried inside another changes nothing */
  const double c4[5][3] = {
      {0, 0, 0}, {1.1e-3, 0.3e-3, 0}, {0.2e-3, 0.9e-3, 0.5e-3}, {5, 5, 5}, {0.1e-3, 0, 0}};
  const double r4[5] = {1.0e-3, 0.6e-3, 0.35e-3, 0.0, 0.3e-3};
  check_union_mesh(5, c4, r4, 40, 2, "asymmetric + zero + buried");
}

static void test_ring_topology(void **state)
{
  (void)state;
  /* six spheres on a ring with a hole: a torus-like surface, Euler characteristic 0 */
  osp_shape s;
  osp_preset_args a;
  osp_preset_defaults(&a);
  a.n = 6;
  a.delta = 1.0;
  assert_int_equal(osp_shape_preset(&s, "ring", &a), OSP_OK);
  check_union_mesh(s.n, (const double(*)[3])s.c, s.r, 60, 0, "ring with a hole");
  /* two disjoint spheres: two components */
  const double c[2][3] = {{0, 0, 0}, {3, 0.2, 0.1}}, r[2] = {1, 0.8};
  check_union_mesh(2, c, r, 40, 4, "two disjoint spheres");
}

static void test_mesh_bad_input(void **state)
{
  (void)state;
  osp_mesh m;
  const double c[1][3] = {{0, 0, 0}};
  double r0[1] = {0}, r1[1] = {1}, rn[1] = {NAN};
  assert_int_not_equal(osp_mesh_union(&m, 1, c, r0, 20), OSP_OK);
  assert_int_not_equal(osp_mesh_union(&m, 1, c, rn, 20), OSP_OK);
  assert_int_not_equal(osp_mesh_union(&m, 1, c, r1, 3), OSP_OK);
  assert_int_not_equal(osp_mesh_union(&m, 0, c, r1, 20), OSP_OK);
  assert_null(m.v);
}

/* ---- STL files --------------------------------------------------------------------- */

static void roundtrip(int ascii)
{
  osp_shape s;
  osp_preset_args a;
  osp_preset_defaults(&a);
  assert_int_equal(osp_shape_preset(&s, "trimer", &a), OSP_OK);
  osp_mesh m;
  assert_int_equal(osp_mesh_union(&m, s.n, (const double(*)[3])s.c, s.r, 40), OSP_OK);
  osp_mesh_report r0, r1;
  assert_int_equal(osp_mesh_check(&m, &r0), OSP_OK);
  char path[256];
  tmp_path(path, sizeof path, ascii ? "a.stl" : "b.stl");
  assert_int_equal(osp_stl_write(&m, path, ascii, 1000.0, "trimer test"), OSP_OK);
  osp_mesh f;
  assert_int_equal(osp_stl_read(&f, path), OSP_OK);
  assert_int_equal(osp_mesh_check(&f, &r1), OSP_OK);
  assert_true(osp_mesh_report_ok(&r1));
  assert_int_equal(f.nt, m.nt);
  assert_int_equal(f.nv, m.nv); /* no two vertices merged, none split */
  assert_int_equal(r1.euler, 2);
  /* millimetres: volume x 1e9; float32 coordinates in the binary file */
  assert_rel(r1.volume, r0.volume * 1e9, ascii ? 1e-12 : 1e-6, "STL volume");
  if (!ascii) {
    FILE *fp = fopen(path, "rb");
    assert_non_null(fp);
    fseek(fp, 0, SEEK_END);
    long size = ftell(fp);
    fclose(fp);
    assert_int_equal(size, 84 + 50 * (long)m.nt);
  }
  unlink(path);
  osp_mesh_free(&f);
  osp_mesh_free(&m);
}

static void test_stl_binary(void **state)
{
  (void)state;
  roundtrip(0);
}

static void test_stl_ascii(void **state)
{
  (void)state;
  roundtrip(1);
}

static void write_text(const char *path, const char *text, size_t len)
{
  FILE *fp = fopen(path, "wb");
  assert_non_null(fp);
  assert_int_equal(fwrite(text, 1, len, fp), len);
  fclose(fp);
}

static void test_stl_bad_files(void **state)
{
  (void)state;
  char path[256];
  tmp_path(path, sizeof path, "bad.stl");
  osp_mesh f;
  const char *cases[] = {
      "hello world, this is not an STL file at all",
      "solid x\n facet normal 0 0 1\n outer loop\n vertex 0 0 0\n vertex 1 0 0\n endloop\n "
      "endfacet\nendsolid x\n",
      "solid x\n facet normal 0 0 1\n outer loop\n vertex 0 0 0\n vertex 1 0 0\n vertex 0 1 0\n "
      "endloop\n endfacet\n",
      "solid x\n facet normal 0 0 1\n outer loop\n vertex 0 0 zero\n vertex 1 0 0\n vertex 0 1 0\n "
      "endloop\n endfacet\nendsolid\n",
  };
  for (unsigned k = 0; k < sizeof cases / sizeof cases[0]; k++) {
    write_text(path, cases[k], strlen(cases[k]));
    assert_int_not_equal(osp_stl_read(&f, path), OSP_OK);
    assert_true(strstr(osp_error_message(), path) != NULL);
  }
  /* a binary file whose header announces more triangles than it holds */
  unsigned char bin[84 + 50];
  memset(bin, 0, sizeof bin);
  bin[80] = 2; /* two triangles announced, one present */
  write_text(path, (const char *)bin, sizeof bin);
  assert_int_not_equal(osp_stl_read(&f, path), OSP_OK);
  assert_int_not_equal(osp_stl_read(&f, "/nonexistent/x.stl"), OSP_OK);
  unlink(path);
}

/* ---- LAMMPS molecule ------------------------------------------------------------------ */

static void test_lammps_mol(void **state)
{
  (void)state;
  const double c[3][3] = {{0, 0, 0}, {1.1e-3, 0.3e-3, 0}, {0.2e-3, 0.9e-3, 0.5e-3}};
  const double r[3] = {1.0e-3, 0.6e-3, 0.35e-3};
  osp_shape s;
  assert_int_equal(osp_shape_from_spheres(&s, "asym", 3, c, r), OSP_OK);
  const double rho = 1180.0;
  char path[256];
  tmp_path(path, sizeof path, "asym.mol");
  assert_int_equal(osp_lammps_mol_write(&s, rho, 2, path), OSP_OK);
  FILE *fp = fopen(path, "r");
  assert_non_null(fp);
  char line[1024];
  assert_non_null(fgets(line, sizeof line, fp)); /* title */
  int natoms = -1;
  double mass = NAN, com[3] = {NAN, NAN, NAN}, I[6];
  int nI = 0;
  double xyz[3][3], diam[3], m[3];
  int types[3], got_c = 0, got_t = 0, got_d = 0, got_m = 0;
  char section[64] = "";
  while (fgets(line, sizeof line, fp)) {
    char *hash = strchr(line, '#');
    if (hash) *hash = '\0';
    char w[64];
    if (sscanf(line, "%63s", w) != 1) continue;
    if (strstr(line, " atoms")) {
      assert_int_equal(sscanf(line, "%d", &natoms), 1);
    } else if (strstr(line, " mass")) {
      assert_int_equal(sscanf(line, "%lf", &mass), 1);
    } else if (strstr(line, " com")) {
      assert_int_equal(sscanf(line, "%lf %lf %lf", &com[0], &com[1], &com[2]), 3);
    } else if (strstr(line, " inertia")) {
      nI = sscanf(line, "%lf %lf %lf %lf %lf %lf", &I[0], &I[1], &I[2], &I[3], &I[4], &I[5]);
    } else if (!strcmp(w, "Coords") || !strcmp(w, "Types") || !strcmp(w, "Diameters") ||
               !strcmp(w, "Masses")) {
      snprintf(section, sizeof section, "%s", w);
    } else {
      int id;
      double a0, a1, a2;
      int k = sscanf(line, "%d %lf %lf %lf", &id, &a0, &a1, &a2);
      assert_true(k >= 2 && id >= 1 && id <= 3);
      if (!strcmp(section, "Coords")) {
        assert_int_equal(k, 4);
        xyz[id - 1][0] = a0;
        xyz[id - 1][1] = a1;
        xyz[id - 1][2] = a2;
        got_c++;
      } else if (!strcmp(section, "Types")) {
        types[id - 1] = (int)a0;
        got_t++;
      } else if (!strcmp(section, "Diameters")) {
        diam[id - 1] = a0;
        got_d++;
      } else if (!strcmp(section, "Masses")) {
        m[id - 1] = a0;
        got_m++;
      } else {
        fail_msg("unexpected line '%s'", line);
      }
    }
  }
  fclose(fp);
  unlink(path);
  assert_int_equal(natoms, 3);
  assert_int_equal(nI, 6);
  assert_true(got_c == 3 && got_t == 3 && got_d == 3 && got_m == 3);
  /* exact union of the written spheres, about the written origin */
  double rr[3];
  for (int i = 0; i < 3; i++) {
    assert_int_equal(types[i], 2);
    rr[i] = 0.5 * diam[i];
  }
  osp_moments mo;
  assert_int_equal(osp_union_moments(3, (const double(*)[3])xyz, rr, 1e-13, &mo), OSP_OK);
  osp_moments mi;
  assert_int_equal(osp_union_moments(3, c, r, 1e-13, &mi), OSP_OK);
  assert_rel(mo.volume, mi.volume, 1e-10, "written spheres keep the union volume");
  assert_rel(mass, rho * mo.volume, 1e-10, "header mass = rho V of the union");
  assert_rel(m[0] + m[1] + m[2], mass, 1e-14, "per-sphere masses sum to the union mass");
  assert_true(mass < rho * 4.0 / 3.0 * OSP_PI *
                         (r[0] * r[0] * r[0] + r[1] * r[1] * r[1] + r[2] * r[2] * r[2]));
  const double size = 2e-3;
  for (int d = 0; d < 3; d++) {
    assert_abs(com[d], 0.0, 1e-15, "header com");
    assert_abs(mo.first[d] / mo.volume, com[d], 1e-12 * size,
               "centre of mass of the written spheres");
  }
  /* inertia about the centre of mass: rho (tr S 1 - S) */
  double S[3][3], tr = 0;
  for (int p = 0; p < 3; p++)
    for (int q = 0; q < 3; q++)
      S[p][q] = mo.second[p][q] - mo.first[p] * mo.first[q] / mo.volume;
  for (int p = 0; p < 3; p++)
    tr += S[p][p];
  const double Iw[6] = {rho * (tr - S[0][0]), rho * (tr - S[1][1]), rho * (tr - S[2][2]),
                        -rho * S[0][1],       -rho * S[0][2],       -rho * S[1][2]};
  const double scale = rho * tr;
  for (int k = 0; k < 6; k++) {
    char desc[64];
    snprintf(desc, sizeof desc, "inertia component %d", k);
    assert_abs(I[k], Iw[k], 1e-10 * scale, desc);
  }
  /* the union has less inertia than the sum of the spheres about the same centre */
  double Isum = 0;
  for (int i = 0; i < 3; i++) {
    double mi_ = rho * 4.0 / 3.0 * OSP_PI * rr[i] * rr[i] * rr[i];
    Isum += 0.4 * mi_ * rr[i] * rr[i] + mi_ * (xyz[i][1] * xyz[i][1] + xyz[i][2] * xyz[i][2]);
  }
  assert_true(I[0] < Isum);
  /* bad input */
  assert_int_not_equal(osp_lammps_mol_write(&s, -1.0, 1, path), OSP_OK);
  assert_int_not_equal(osp_lammps_mol_write(&s, rho, 0, path), OSP_OK);
  assert_int_not_equal(osp_lammps_mol_write(&s, rho, 1, "/nonexistent/dir/x.mol"), OSP_OK);
  assert_int_not_equal(access(path, F_OK), 0);
}

/* ---- the cylindrical container ------------------------------------------------------- */

static osp_system *sphere_system(int nbody, double a, double R)
{
  osp_shape s;
  osp_preset_args pa;
  osp_preset_defaults(&pa);
  pa.a = a;
  assert_int_equal(osp_shape_preset(&s, "sphere", &pa), OSP_OK);
  osp_params par;
  osp_params_defaults(&par);
  par.cyl_R = R;
  osp_system *sys = NULL;
  assert_int_equal(osp_system_create(&sys, &s, nbody, 2 * R, 2 * R, &par), OSP_OK);
  assert_int_equal(sys->periodic, 0);
  return sys;
}

static void place(osp_system *s, int i, double x, double y, double z)
{
  s->x[i] = s->X[i] = x;
  s->y[i] = s->Y[i] = y;
  s->z[i] = s->Z[i] = z;
  s->vx[i] = s->vy[i] = s->vz[i] = 0;
  s->fx[i] = s->fy[i] = s->fz[i] = 0;
}

static void test_cylinder_wall_force(void **state)
{
  (void)state;
  const double a = 1e-3, R = 5e-3, delta = 2e-6, ang = 0.65;
  osp_system *s = sphere_system(4, a, R);
  const double ux = cos(ang), uy = sin(ang), rho = R - a + delta;
  place(s, 0, R + rho * ux, R + rho * uy, 0.01); /* overlapping the wall, at rest */
  place(s, 1, R + rho * ux, R - rho * uy, 0.02); /* same overlap, leaving fast */
  s->vx[1] = -2.0 * ux;
  s->vy[1] = 2.0 * uy;
  place(s, 2, R - rho, R, 0.03); /* same overlap, moving into the wall */
  s->vx[2] = -0.5;
  place(s, 3, R + 0.5 * (R - a), R, 0.04); /* clear of the wall and the floor */
  osp_exec ex;
  osp_exec_defaults(&ex);
  osp_contact_walls(s, &ex);
  const double kn = 4.0 / 3.0 * s->hertz.E_star * sqrt(a), f0 = kn * delta * sqrt(delta);
  assert_rel(-(s->fx[0] * ux + s->fy[0] * uy), f0, 1e-12,
             "wall force = Hertz force of the overlap");
  assert_abs(s->fx[0] * uy - s->fy[0] * ux, 0.0, 1e-12 * f0, "wall force is radial");
  assert_abs(s->fz[0], 0.0, 0.0, "no floor force above the floor");
  /* leaving the wall: the damping would pull outwards; the force is clamped at zero */
  double out1 = s->fx[1] * ux - s->fy[1] * uy;
  assert_true(out1 <= 0.0);
  assert_abs(out1, 0.0, 0.0, "never attractive");
  /* moving in: damping adds to the elastic force, still inward */
  assert_true(s->fx[2] > f0);
  assert_abs(s->fy[2], 0.0, 1e-12 * f0, "radial");
  assert_true(s->fx[3] == 0 && s->fy[3] == 0 && s->fz[3] == 0);
  osp_system_destroy(&s);
}

static void test_cylinder_phi_narrow(void **state)
{
  (void)state;
  /* a stack of touching spheres on the axis of a cylinder only 2.4 a wide: the phi grid has
   * two cells across, and every point must still see the spheres in the other cell.
   * Slab [3 d, top - 2 d] with d = 2 a holds 15 spheres over 30 a: phi = (4/3) / (2 1.2^2) */
  const double a = 1e-3, R = 1.2e-3;
  const int n = 20;
  osp_system *s = sphere_system(n, a, R);
  for (int i = 0; i < n; i++)
    place(s, i, R, R, a + 2 * a * i);
  osp_phi_result res;
  assert_int_equal(osp_phi_measure(s, 4.0 / 3.0 * OSP_PI * a * a * a, 2 * a, 200000, &res), OSP_OK);
  assert_rel(res.z_surface, 2 * a * n, 1e-12, "surface = top of the stack");
  const double want = (4.0 / 3.0) / (2.0 * 1.44);
  assert_abs(res.phi, want, 4 * res.phi_err + 1e-3, "phi of the stack");
  assert_rel(res.phi_com, want, 1e-12, "phi_com of the stack");
  osp_system_destroy(&s);
}

static void test_cylinder_surface(void **state)
{
  (void)state;
  /* one sphere (a = 1) per d-wide column of the 8 x 8 grid over [0, 16)^2 whose centre lies
   * inside the disc of radius R - a = 7 about (8, 8); the left half of the columns tops at 10,
   * the right half at 12 (mirror images).  The container's columns split evenly, so the median
   * is 11; the columns that no sphere can reach (half of the grid) must not count. */
  const double a = 1.0, R = 8.0;
  double xs[64], ys[64];
  int n = 0;
  for (int j = 0; j < 8; j++)
    for (int i = 0; i < 8; i++) {
      double x = 2 * i + 1, y = 2 * j + 1;
      if ((x - R) * (x - R) + (y - R) * (y - R) < (R - a) * (R - a)) {
        xs[n] = x;
        ys[n] = y;
        n++;
      }
    }
  assert_true(n > 0 && n <= 32); /* at most half of the 64 columns hold a sphere */
  osp_system *s = sphere_system(n, a, R);
  for (int k = 0; k < n; k++)
    place(s, k, xs[k], ys[k], (xs[k] < R ? 10.0 : 12.0) - a);
  assert_rel(osp_phi_surface(s, 2 * a), 11.0, 1e-12,
             "surface: median over the container's columns");
  osp_system_destroy(&s);
}

int main(void)
{
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_sphere_mesh),         cmocka_unit_test(test_trimer_mesh),
      cmocka_unit_test(test_asymmetric_mesh),     cmocka_unit_test(test_ring_topology),
      cmocka_unit_test(test_mesh_bad_input),      cmocka_unit_test(test_stl_binary),
      cmocka_unit_test(test_stl_ascii),           cmocka_unit_test(test_stl_bad_files),
      cmocka_unit_test(test_lammps_mol),          cmocka_unit_test(test_cylinder_wall_force),
      cmocka_unit_test(test_cylinder_phi_narrow), cmocka_unit_test(test_cylinder_surface),
  };
  return osp_run_tests(tests);
}
