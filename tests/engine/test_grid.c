/** \file test_grid.c  The cell grid (grid.h): cell counts and their limits, the cell of a point
 *  (wrap and clamp), the distinct neighbour offsets, binning and linked cells against brute
 *  force, and a neighbour search through the grid that meets every close pair exactly once. */
#include "testutil.h"

#include "ospack/error.h"
#include "ospack/grid.h"
#include "ospack/rng.h"

#include <limits.h>
#include <stdlib.h>
#include <string.h>

static void test_cell_counts(void **state)
{
  (void)state;
  assert_int_equal(osp_grid_ncells(1.0, 0.3, INT_MAX), 3);
  assert_int_equal(osp_grid_ncells(0.2, 0.3, INT_MAX), 1); /* shorter than one edge */
  assert_int_equal(osp_grid_ncells(0.0, 0.3, INT_MAX), 1);
  assert_int_equal(osp_grid_ncells(1e6, 1e-3, 4096), 4096);
  osp_grid g;
  assert_int_equal(osp_grid_plan(&g, "test grid", 1.0, 2.0, 1, 0.3, INT_MAX, OSP_GRID_XFAST, 1e8),
                   OSP_OK);
  assert_int_equal(g.nx, 3);
  assert_int_equal(g.ny, 6);
  assert_true(g.cx >= 0.3 && g.cy >= 0.3);
  assert_rel(g.cx * g.nx, 1.0, 1e-15, "x cells tile the box");
  assert_rel(g.cy * g.ny, 2.0, 1e-15, "y cells tile the box");
  assert_int_equal(g.ncell, 18);
  /* cover: edge-sized layers from zlo, the top point inside the top layer */
  assert_int_equal(osp_grid_cover_z(&g, "test grid", -0.1, 0.8, 0.3, 1e8), OSP_OK);
  assert_int_equal(g.nz, 4);
  assert_true(g.cz == 0.3 && g.z0 == -0.1);
  assert_int_equal(g.ncell, 72);
  assert_int_equal(osp_grid_cover_z(&g, "test grid", 0.5, 0.5, 0.3, 1e8), OSP_OK);
  assert_int_equal(g.nz, 1);
  /* fit: layers filling the range exactly */
  assert_int_equal(osp_grid_fit_z(&g, "test grid", 0.0, 1.0, 0.3, 4096, 1e8), OSP_OK);
  assert_int_equal(g.nz, 3);
  assert_rel(g.cz * 3, 1.0, 1e-15, "fitted layers fill the range");
  assert_int_equal(osp_grid_fit_z(&g, "test grid", 2.0, 2.0, 0.3, 4096, 1e8), OSP_OK);
  assert_true(g.nz == 1 && g.cz == 0.3);
}

static void test_too_many_cells(void **state)
{
  (void)state;
  osp_grid g;
  osp_error_clear();
  assert_int_equal(osp_grid_plan(&g, "test grid", 1e5, 1e5, 1, 1.0, INT_MAX, OSP_GRID_XFAST, 1e8),
                   OSP_ERANGE);
  assert_non_null(strstr(osp_error_message(), "test grid of 100000 x 100000 x 1 cells"));
  /* within an int whatever the caller allows */
  assert_int_equal(osp_grid_plan(&g, "test grid", 1e5, 1e5, 1, 1.0, INT_MAX, OSP_GRID_XFAST, 1e30),
                   OSP_ERANGE);
  assert_int_equal(osp_grid_plan(&g, "test grid", 1.0, 1.0, 1, 0.01, INT_MAX, OSP_GRID_XFAST, 1e8),
                   OSP_OK);
  assert_int_equal(osp_grid_cover_z(&g, "test grid", 0.0, 1e6, 0.01, 2e8), OSP_ERANGE);
  assert_int_equal(osp_grid_cover_z(&g, "test grid", 0.0, 1e2, 0.01, 2e8), OSP_OK);
  assert_int_equal(g.nz, 10001);
  assert_int_equal(osp_grid_fit_z(&g, "test grid", 0.0, 1e6, 0.01, 4096, 4e7), OSP_ERANGE);
  assert_int_equal(osp_grid_fit_z(&g, "test grid", 0.0, 1e6, 0.01, 4096, 5e7), OSP_OK);
  assert_int_equal(g.nz, 4096);
  assert_int_equal(osp_grid_plan(&g, "test grid", 0.0, 1.0, 1, 0.1, INT_MAX, OSP_GRID_XFAST, 1e8),
                   OSP_EINVAL);
  assert_int_equal(osp_grid_plan(&g, "test grid", 1.0, 1.0, 1, NAN, INT_MAX, OSP_GRID_XFAST, 1e8),
                   OSP_EINVAL);
  assert_int_equal(osp_grid_cover_z(&g, "test grid", 1.0, 0.0, 0.1, 1e8), OSP_EINVAL);
}

/* The cell coordinates of points inside, on the edges of and outside a grid. */
static void test_coords(void **state)
{
  (void)state;
  osp_grid g;
  assert_int_equal(osp_grid_plan(&g, "test grid", 1.0, 2.0, 1, 0.3, INT_MAX, OSP_GRID_XFAST, 1e8),
                   OSP_OK);
  assert_int_equal(osp_grid_cover_z(&g, "test grid", 0.0, 0.9, 0.3, 1e8), OSP_OK);
  int ix, iy, iz;
  osp_grid_coords(&g, 0.5, 1.1, 0.45, &ix, &iy, &iz);
  assert_true(ix == 1 && iy == 3 && iz == 1);
  osp_grid_coords(&g, -0.01, -0.01, -5.0, &ix, &iy, &iz); /* wrap in x, y; clamp in z */
  assert_true(ix == 2 && iy == 5 && iz == 0);
  osp_grid_coords(&g, 1.01, 2.01, 50.0, &ix, &iy, &iz);
  assert_true(ix == 0 && iy == 0 && iz == g.nz - 1);
  osp_grid_coords(&g, 3.5, -3.9, 0.0, &ix, &iy, &iz); /* several periods away */
  assert_true(ix == 1 && iy == 0 && iz == 0);
  g.periodic = 0; /* clamped instead */
  osp_grid_coords(&g, -0.01, 2.01, 0.0, &ix, &iy, &iz);
  assert_true(ix == 0 && iy == g.ny - 1);
  osp_grid_coords(&g, 1.01, -7.0, 0.0, &ix, &iy, &iz);
  assert_true(ix == g.nx - 1 && iy == 0);
  assert_int_equal(osp_grid_step(0, -1, 3, 1), 2);
  assert_int_equal(osp_grid_step(2, 1, 3, 1), 0);
  assert_int_equal(osp_grid_step(0, -1, 3, 0), -1);
  assert_int_equal(osp_grid_step(2, 1, 3, 0), -1);
  assert_int_equal(osp_grid_step(1, 1, 3, 0), 2);
  /* random points: the wrapped coordinate lies in its cell */
  g.periodic = 1;
  osp_rng rng;
  osp_rng_seed(&rng, 11);
  for (int t = 0; t < 10000; t++) {
    const double x = 6 * osp_rng_uniform(&rng) - 3, y = 8 * osp_rng_uniform(&rng) - 4,
                 z = 0.9 * osp_rng_uniform(&rng);
    osp_grid_coords(&g, x, y, z, &ix, &iy, &iz);
    const double xw = x - floor(x), yw = y - 2.0 * floor(y / 2.0);
    if (!(xw >= ix * g.cx - 1e-12 && xw <= (ix + 1) * g.cx + 1e-12))
      fail_msg("x %.17g (wrapped %.17g) in cell %d of edge %g", x, xw, ix, g.cx);
    if (!(yw >= iy * g.cy - 1e-12 && yw <= (iy + 1) * g.cy + 1e-12))
      fail_msg("y %.17g (wrapped %.17g) in cell %d of edge %g", y, yw, iy, g.cy);
    if (!(z >= iz * g.cz - 1e-12 && z <= (iz + 1) * g.cz + 1e-12))
      fail_msg("z %.17g in layer %d of edge %g", z, iz, g.cz);
  }
}

/* Both cell orders number the cells 0 .. ncell - 1 once, with the fast direction consecutive. */
static void test_index(void **state)
{
  (void)state;
  for (int ord = 0; ord < 2; ord++) {
    osp_grid g;
    assert_int_equal(osp_grid_plan(&g, "test grid", 1.0, 2.0, 1, 0.3, INT_MAX, ord, 1e8), OSP_OK);
    assert_int_equal(osp_grid_cover_z(&g, "test grid", 0.0, 1.0, 0.3, 1e8), OSP_OK);
    char *seen = calloc((size_t)g.ncell, 1);
    for (int k = 0; k < g.nz; k++)
      for (int j = 0; j < g.ny; j++)
        for (int i = 0; i < g.nx; i++) {
          const int c = osp_grid_index(&g, i, j, k);
          assert_true(c >= 0 && c < g.ncell);
          assert_false(seen[c]);
          seen[c] = 1;
          if (ord == OSP_GRID_XFAST && i > 0)
            assert_int_equal(c, osp_grid_index(&g, i - 1, j, k) + 1);
          if (ord == OSP_GRID_ZFAST && k > 0)
            assert_int_equal(c, osp_grid_index(&g, i, j, k - 1) + 1);
        }
    free(seen);
  }
}

/* Offsets: the cells they name are the cells within +-range, each once. */
static void test_offsets(void **state)
{
  (void)state;
  int off[9];
  assert_int_equal(osp_grid_offsets(2, 1, 1, off), 2); /* -1 and +1 are one neighbour */
  assert_true(off[0] == 0 && off[1] == 1);
  assert_int_equal(osp_grid_offsets(5, 1, 1, off), 3);
  assert_true(off[0] == -1 && off[1] == 0 && off[2] == 1);
  assert_int_equal(osp_grid_offsets(2, 1, 0, off), 3); /* open: the caller drops the outside */
  for (int n = 1; n <= 12; n++)
    for (int range = 1; range <= 4; range++)
      for (int i = 0; i < n; i++) {
        const int m = osp_grid_offsets(n, range, 1, off);
        assert_int_equal(m, 2 * range + 1 < n ? 2 * range + 1 : n);
        int want[16] = {0}, got[16] = {0};
        for (int d = -range; d <= range; d++) want[osp_grid_wrap(i + d, n)] = 1;
        for (int a = 0; a < m; a++) got[osp_grid_step(i, off[a], n, 1)]++;
        for (int c = 0; c < n; c++)
          if (got[c] != want[c])
            fail_msg("n %d, range %d, cell %d: cell %d named %d times, want %d", n, range, i, c,
                     got[c], want[c]);
      }
}

/* n random points over and around an lx x ly x lz box. */
static void random_points(osp_rng *rng, int n, double lx, double ly, double lz, double *x,
                          double *y, double *z)
{
  for (int i = 0; i < n; i++) {
    x[i] = lx * (1.2 * osp_rng_uniform(rng) - 0.1);
    y[i] = ly * (1.2 * osp_rng_uniform(rng) - 0.1);
    z[i] = lz * osp_rng_uniform(rng);
  }
}

/* Binning against brute force: each cell's points are exactly those whose cell it is, in
 * increasing index; sorting given cells gives the same; linked cells hold the same sets. */
static void test_binning(void **state)
{
  (void)state;
  enum { N = 2000 };
  double *x = malloc(N * sizeof *x), *y = malloc(N * sizeof *y), *z = malloc(N * sizeof *z);
  int *cell = malloc(N * sizeof *cell), *order = malloc(N * sizeof *order);
  int *order2 = malloc(N * sizeof *order2), *next = malloc(N * sizeof *next);
  osp_rng rng;
  osp_rng_seed(&rng, 5);
  random_points(&rng, N, 1.0, 0.7, 0.5, x, y, z);
  for (int ord = 0; ord < 2; ord++)
    for (int periodic = 0; periodic < 2; periodic++) {
      osp_grid g;
      assert_int_equal(osp_grid_plan(&g, "test grid", 1.0, 0.7, periodic, 0.09, INT_MAX, ord, 1e8),
                       OSP_OK);
      assert_int_equal(osp_grid_cover_z(&g, "test grid", 0.05, 0.4, 0.09, 1e8), OSP_OK);
      int *start = malloc((size_t)(g.ncell + 1) * sizeof *start);
      int *start2 = malloc((size_t)(g.ncell + 1) * sizeof *start2);
      int *head = malloc((size_t)g.ncell * sizeof *head);
      osp_grid_bin(&g, x, y, z, N, cell, start, order);
      assert_int_equal(start[0], 0);
      assert_int_equal(start[g.ncell], N);
      for (int c = 0; c < g.ncell; c++) {
        assert_true(start[c] <= start[c + 1]);
        int p = start[c];
        for (int i = 0; i < N; i++) /* brute force: the points of c, in increasing index */
          if (osp_grid_cell(&g, x[i], y[i], z[i]) == c) {
            if (p >= start[c + 1] || order[p] != i)
              fail_msg("cell %d: point %d missing or out of order", c, i);
            p++;
          }
        assert_int_equal(p, start[c + 1]);
      }
      for (int i = 0; i < N; i++) assert_int_equal(cell[i], osp_grid_cell(&g, x[i], y[i], z[i]));
      osp_grid_sort(&g, cell, N, start2, order2);
      assert_memory_equal(start, start2, (size_t)(g.ncell + 1) * sizeof *start);
      assert_memory_equal(order, order2, N * sizeof *order);
      osp_grid_link_clear(&g, head);
      for (int i = 0; i < N; i++) osp_grid_link(&g, head, next, i, x[i], y[i], z[i]);
      for (int c = 0; c < g.ncell; c++) { /* a list holds its cell's points, last added first */
        int p = start[c + 1];
        for (int i = head[c]; i >= 0; i = next[i]) {
          if (p <= start[c] || order[p - 1] != i) fail_msg("linked cell %d: point %d", c, i);
          p--;
        }
        assert_int_equal(p, start[c]);
      }
      free(start);
      free(start2);
      free(head);
    }
  free(x);
  free(y);
  free(z);
  free(cell);
  free(order);
  free(order2);
  free(next);
}

/* Pairs closer than rc (minimum image) found through the 27 cells around each point, against
 * all pairs; n points in boxes of 1 to 6 cells across, so that the offsets wrap. */
static void test_neighbour_search(void **state)
{
  (void)state;
  enum { N = 400 };
  double x[N], y[N], z[N];
  int cell[N], order[N];
  osp_rng rng;
  osp_rng_seed(&rng, 9);
  const double rc = 0.1;
  for (int na = 1; na <= 6; na++)
    for (int periodic = 0; periodic < 2; periodic++) {
      const double lx = rc * (na + 0.5), ly = rc * (na + 0.9), lz = 0.35;
      random_points(&rng, N, lx, ly, lz, x, y, z);
      if (periodic)
        for (int i = 0; i < N; i++) { /* periodic points inside the box */
          x[i] -= lx * floor(x[i] / lx);
          y[i] -= ly * floor(y[i] / ly);
        }
      osp_grid g;
      assert_int_equal(osp_grid_plan(&g, "test grid", lx, ly, periodic, rc, INT_MAX,
                                     OSP_GRID_XFAST, 1e8),
                       OSP_OK);
      assert_int_equal(osp_grid_cover_z(&g, "test grid", 0.0, lz, rc, 1e8), OSP_OK);
      int start[256], ox[3], oy[3];
      assert_true(g.ncell < 256);
      osp_grid_bin(&g, x, y, z, N, cell, start, order);
      const int nox = osp_grid_offsets(g.nx, 1, periodic, ox);
      const int noy = osp_grid_offsets(g.ny, 1, periodic, oy);
      const double px = periodic && g.nx > 1 ? lx : 0.0, py = periodic && g.ny > 1 ? ly : 0.0;
      for (int i = 0; i < N; i++) {
        static int met[N];
        memset(met, 0, sizeof met);
        int ix, iy, iz;
        osp_grid_coords(&g, x[i], y[i], z[i], &ix, &iy, &iz);
        for (int dz = -1; dz <= 1; dz++)
          for (int b = 0; b < noy; b++)
            for (int a = 0; a < nox; a++) {
              const int kx = osp_grid_step(ix, ox[a], g.nx, periodic),
                        ky = osp_grid_step(iy, oy[b], g.ny, periodic),
                        kz = osp_grid_step(iz, dz, g.nz, 0);
              if (kx < 0 || ky < 0 || kz < 0) continue;
              const int c = osp_grid_index(&g, kx, ky, kz);
              for (int p = start[c]; p < start[c + 1]; p++) met[order[p]]++;
            }
        for (int j = 0; j < N; j++) {
          double dx = x[i] - x[j], dy = y[i] - y[j], dz = z[i] - z[j];
          if (px > 0) dx -= px * rint(dx / px);
          if (py > 0) dy -= py * rint(dy / py);
          /* a box of one cell across is narrower than 2 rc: its points are all met, once */
          const int close = dx * dx + dy * dy + dz * dz < rc * rc;
          if (met[j] > 1 || (close && met[j] != 1))
            fail_msg("%d cells across, periodic %d: points %d, %d (%s) met %d times", na,
                     periodic, i, j, close ? "close" : "apart", met[j]);
        }
      }
    }
}

int main(void)
{
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_cell_counts),   cmocka_unit_test(test_too_many_cells),
      cmocka_unit_test(test_coords),        cmocka_unit_test(test_index),
      cmocka_unit_test(test_offsets),       cmocka_unit_test(test_binning),
      cmocka_unit_test(test_neighbour_search),
  };
  return osp_run_tests(tests);
}
