/** \file test_dump.c  LAMMPS dump reader: columns in any order, frames, every validation rule,
 *  write/read round trip, and body centres across the periodic boundary. */
#include "testutil.h"

#include "ospack/dump.h"
#include "ospack/error.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static int parse(const char *text, osp_dump *d, int frame)
{
  return osp_dump_parse(d, text, strlen(text), "t.dump", frame);
}

#define HEAD(n)                                                                                    \
  "ITEM: TIMESTEP\n100\nITEM: NUMBER OF ATOMS\n" #n                                                \
  "\nITEM: BOX BOUNDS pp pp ff\n0 10\n0 10\n0 20\n"

static void test_good_any_order(void **state)
{
  (void)state;
  const char *t = HEAD(3) "ITEM: ATOMS radius z type mol y id x\n"
                          "0.5 1.5 1 7 2.0 11 3.0\n"
                          "  0.5\t2.5 1 7 2.5 12 3.5  \r\n"
                          "0.25 19.75 2 0 9.9 5 -0.1\n";
  osp_dump d;
  assert_int_equal(parse(t, &d, 0), OSP_OK);
  assert_int_equal(d.n, 3);
  assert_true(d.timestep == 100);
  assert_int_equal(d.has_mol, 1);
  assert_true(d.id[1] == 12 && d.mol[1] == 7 && d.mol[2] == 0);
  assert_abs(d.x[0], 3.0, 0, "x from its column");
  assert_abs(d.y[1], 2.5, 0, "y from its column");
  assert_abs(d.z[2], 19.75, 0, "z from its column");
  assert_abs(d.r[2], 0.25, 0, "radius from its column");
  assert_abs(d.x[2], -0.1, 0, "periodic x may lie just outside the box");
  assert_true(d.periodic[0] && d.periodic[1] && !d.periodic[2]);
  assert_string_equal(d.flags[2], "ff");
  assert_abs(d.hi[2], 20, 0, "z bound");
  osp_dump_free(&d);
  assert_null(d.x);
  /* no mol column, unwrapped coordinates */
  const char *u = HEAD(1) "ITEM: ATOMS id xu yu zu radius\n1 1 2 3 0.5\n";
  assert_int_equal(parse(u, &d, -1), OSP_OK);
  assert_int_equal(d.has_mol, 0);
  assert_null(d.mol);
  assert_abs(d.z[0], 3, 0, "zu accepted for z");
  osp_dump_free(&d);
}

static void test_frames(void **state)
{
  (void)state;
  char text[2048];
  snprintf(
      text, sizeof text,
      "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pp ff\n0 1\n0 1\n0 1\n"
      "ITEM: ATOMS id x y z radius\n1 0.1 0.1 0.1 0.05\n\n"
      "ITEM: TIMESTEP\n50\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS pp pp ff\n0 1\n0 1\n0 1\n"
      "ITEM: ATOMS id x y z radius\n1 0.2 0.1 0.1 0.05\n2 0.3 0.1 0.1 0.05\n"
      "ITEM: TIMESTEP\n90\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pp ff\n0 1\n0 1\n0 1\n"
      "ITEM: ATOMS id x y z radius\n1 0.4 0.1 0.1 0.05\n");
  osp_dump d;
  assert_int_equal(parse(text, &d, 0), OSP_OK);
  assert_true(d.timestep == 0 && d.n == 1);
  osp_dump_free(&d);
  assert_int_equal(parse(text, &d, 1), OSP_OK);
  assert_true(d.timestep == 50 && d.n == 2);
  assert_abs(d.x[1], 0.3, 0, "second frame");
  osp_dump_free(&d);
  assert_int_equal(parse(text, &d, -1), OSP_OK);
  assert_true(d.timestep == 90);
  assert_abs(d.x[0], 0.4, 0, "last frame");
  osp_dump_free(&d);
  assert_int_equal(parse(text, &d, 3), OSP_ERANGE);
  assert_non_null(strstr(osp_error_message(), "3 frame(s)"));
  assert_int_equal(parse(text, &d, -2), OSP_EINVAL);
}

static void expect_bad(const char *text, const char *fragment)
{
  osp_dump d;
  int st = parse(text, &d, -1);
  if (st == OSP_OK) fail_msg("accepted:\n%s", text);
  if (!strstr(osp_error_message(), fragment))
    fail_msg("message '%s' lacks '%s'", osp_error_message(), fragment);
  assert_null(d.x);
  assert_int_equal(d.n, 0);
}

static void test_bad(void **state)
{
  (void)state;
  const char *atoms = "ITEM: ATOMS id x y z radius\n";
  char b[1024];
  expect_bad("", "no frame");
  expect_bad("\n\n  \n", "no frame");
  expect_bad("ITEM: TIMESTEPS\n1\n", "t.dump:1: expected 'ITEM: TIMESTEP'");
  expect_bad("ITEM: TIMESTEP\n1.5\n", "t.dump:2: expected one integer timestep");
  expect_bad("ITEM: TIMESTEP\n1\nITEM: NUMBER OF ATOM\n", "t.dump:3");
  expect_bad("ITEM: TIMESTEP\n1\nITEM: NUMBER OF ATOMS\n0\n", "at least 1");
  expect_bad("ITEM: TIMESTEP\n1\nITEM: NUMBER OF ATOMS\n-4\n", "at least 1");
  expect_bad("ITEM: TIMESTEP\n1\nITEM: NUMBER OF ATOMS\nten\n", "integer atom count");
  expect_bad("ITEM: TIMESTEP\n1\nITEM: NUMBER OF ATOMS\n99999999999\nITEM: BOX BOUNDS pp pp ff\n",
             "more than the rest");
  expect_bad("ITEM: TIMESTEP\n1\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS\n0 1\n0 1\n0 1\n",
             "three boundary flags");
  expect_bad("ITEM: TIMESTEP\n1\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS xy xz yz pp pp ff\n",
             "triclinic");
  expect_bad("ITEM: TIMESTEP\n1\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pf ff\n",
             "boundary flag 'pf'");
  expect_bad("ITEM: TIMESTEP\n1\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pp qq\n",
             "boundary flag 'qq'");
  expect_bad(
      "ITEM: TIMESTEP\n1\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pp ff\n0 1\n1 1\n0 1\n",
      "y bounds: lo 1");
  expect_bad(
      "ITEM: TIMESTEP\n1\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pp ff\n0 1\n0 1\n0 x\n",
      "t.dump:8");
  expect_bad(
      "ITEM: TIMESTEP\n1\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pp ff\n0 1\n0 1\n0 1 2\n",
      "z bounds");
  snprintf(b, sizeof b, HEAD(1) "ITEM: ATOM id x y z radius\n1 1 1 1 1\n");
  expect_bad(b, "t.dump:9: expected 'ITEM: ATOMS");
  snprintf(b, sizeof b, HEAD(1) "ITEM: ATOMS id x y z\n1 1 1 1\n");
  expect_bad(b, "lacks the column(s) radius");
  snprintf(b, sizeof b, HEAD(1) "ITEM: ATOMS mol x z radius\n1 1 1 1\n");
  expect_bad(b, "lacks the column(s) id, y");
  snprintf(b, sizeof b, HEAD(1) "ITEM: ATOMS id x y z x radius\n1 1 1 1 1 1\n");
  expect_bad(b, "column 'x' appears twice");
  snprintf(b, sizeof b, HEAD(2) "%s1 1 1 1 0.5\n2 1 1 0.5\n", atoms);
  expect_bad(b, "t.dump:11: atom row has 4 cells, the ATOMS line names 5");
  snprintf(b, sizeof b, HEAD(2) "%s1 1 1 1 0.5\n2 1 1 1 0.5 7\n", atoms);
  expect_bad(b, "more than 5 cells");
  snprintf(b, sizeof b, HEAD(2) "%s1 1 1 1 0.5\n", atoms);
  expect_bad(b, "ends after 1 of 2 atoms");
  snprintf(b, sizeof b, HEAD(1) "%s1 1 1e 1 0.5\n", atoms);
  expect_bad(b, "y '1e' is not a finite number");
  snprintf(b, sizeof b, HEAD(1) "%s1 nan 1 1 0.5\n", atoms);
  expect_bad(b, "x 'nan'");
  snprintf(b, sizeof b, HEAD(1) "%s1 1 1 1 inf\n", atoms);
  expect_bad(b, "radius 'inf'");
  snprintf(b, sizeof b, HEAD(1) "%s1 1 1 1 1e999\n", atoms);
  expect_bad(b, "radius '1e999'");
  snprintf(b, sizeof b, HEAD(1) "%s1 1 1 1 0\n", atoms);
  expect_bad(b, "radius 0 is not positive");
  snprintf(b, sizeof b, HEAD(1) "%s1.5 1 1 1 0.5\n", atoms);
  expect_bad(b, "id '1.5' is not an integer");
  snprintf(b, sizeof b, HEAD(2) "%s3 1 1 1 0.5\n3 2 2 2 0.5\n", atoms);
  expect_bad(b, "atom id 3 appears more than once");
  snprintf(b, sizeof b, HEAD(1) "ITEM: ATOMS id mol x y z radius\n1 -2 1 1 1 0.5\n");
  expect_bad(b, "mol '-2' is not an integer >= 0");
  snprintf(b, sizeof b, HEAD(1) "%s1 1 1 20.5 0.5\n", atoms);
  expect_bad(b, "z = 20.5 lies outside the non-periodic box [0, 20]");
  snprintf(b, sizeof b, HEAD(1) "%s1 1 1 -0.01 0.5\n", atoms);
  expect_bad(b, "outside the non-periodic box");
  snprintf(b, sizeof b, HEAD(1) "%s1 1 1 1 0.5\ngarbage\n", atoms);
  expect_bad(b, "t.dump:11: expected 'ITEM: TIMESTEP'");
  /* a NUL byte inside the text */
  const char nul[] = "ITEM: TIMESTEP\n1\0\n";
  osp_dump d;
  assert_int_equal(osp_dump_parse(&d, nul, sizeof nul - 1, "t.dump", 0), OSP_EFORMAT);
  assert_non_null(strstr(osp_error_message(), "NUL"));
  assert_int_equal(osp_dump_read(&d, "/nonexistent/dir/x.dump", -1), OSP_EIO);
  assert_non_null(strstr(osp_error_message(), "/nonexistent/dir/x.dump"));
}

static void test_roundtrip(void **state)
{
  (void)state;
  osp_dump d;
  assert_int_equal(osp_dump_alloc(&d, 5, 1), OSP_OK);
  d.timestep = 123456789012LL;
  d.lo[2] = -1;
  d.hi[0] = 0.036;
  d.hi[1] = 0.03;
  d.hi[2] = 0.1;
  memcpy(d.flags[2], "fs", 3);
  d.periodic[2] = 0;
  for (size_t i = 0; i < d.n; i++) {
    d.id[i] = (long long)(10 - i);
    d.mol[i] = (long long)(i / 2 + 1);
    d.x[i] = 0.001 * (double)i + 1.0 / 3.0 * 1e-3;
    d.y[i] = 0.002 * (double)i;
    d.z[i] = 0.01 * (double)i;
    d.r[i] = 0.002;
  }
  char path[] = "/tmp/osp_dump_testXXXXXX";
  int fd = mkstemp(path);
  assert_true(fd >= 0);
  close(fd);
  assert_int_equal(osp_dump_write(&d, path), OSP_OK);
  osp_dump e;
  assert_int_equal(osp_dump_read(&e, path, -1), OSP_OK);
  unlink(path);
  assert_true(e.n == d.n && e.has_mol && e.timestep == d.timestep);
  assert_string_equal(e.flags[2], "fs");
  assert_int_equal(e.periodic[2], 0);
  for (int k = 0; k < 3; k++) {
    assert_abs(e.lo[k], d.lo[k], 1e-15, "lo round trip");
    assert_abs(e.hi[k], d.hi[k], 1e-15, "hi round trip");
  }
  for (size_t i = 0; i < d.n; i++) {
    assert_true(e.id[i] == d.id[i] && e.mol[i] == d.mol[i]);
    assert_rel(e.x[i], d.x[i], 1e-14, "x round trip");
    assert_rel(e.r[i], d.r[i], 1e-14, "radius round trip");
  }
  osp_dump_free(&d);
  osp_dump_free(&e);
  assert_int_not_equal(osp_dump_write(&d, "/tmp/never"), OSP_OK); /* empty dump */
}

static void test_bodies(void **state)
{
  (void)state;
  /* A trimer (equilateral, centre distance 0.45 from its centre) straddling the x boundary of a
   * box of 10, a dimer straddling y, a lone mol 0 sphere and a second mol 0 sphere. */
  const double L = 10, dd = 0.45;
  osp_dump d;
  assert_int_equal(osp_dump_alloc(&d, 7, 1), OSP_OK);
  d.hi[0] = d.hi[1] = L;
  d.hi[2] = 20;
  d.periodic[2] = 0;
  const double cx = 9.9, cy = 5, cz = 3;
  for (int s = 0; s < 3; s++) {
    double ang = 2 * 3.14159265358979 * s / 3;
    double x = cx + dd * cos(ang);
    d.x[s] = x >= L ? x - L : x; /* wrapped as LAMMPS writes it */
    d.y[s] = cy + dd * sin(ang);
    d.z[s] = cz;
    d.r[s] = 1;
    d.mol[s] = 4;
    d.id[s] = 20 - s;
  }
  /* dimer across y: spheres at y = 0.2 and 9.6 (unwrapped -0.4), centre y = -0.1 -> 9.9 */
  d.x[3] = 2;
  d.y[3] = 0.2;
  d.z[3] = 7;
  d.r[3] = 0.5;
  d.mol[3] = 2;
  d.id[3] = 1;
  d.x[4] = 2;
  d.y[4] = 9.6;
  d.z[4] = 7;
  d.r[4] = 0.5;
  d.mol[4] = 2;
  d.id[4] = 2;
  for (int s = 5; s < 7; s++) {
    d.x[s] = 1 + s;
    d.y[s] = 1;
    d.z[s] = 1;
    d.r[s] = 0.7;
    d.mol[s] = 0;
    d.id[s] = 100 + s;
  }
  osp_dump_bodies b;
  assert_int_equal(osp_dump_bodies_compute(&d, &b), OSP_OK);
  assert_int_equal(b.n, 4); /* sorted by mol: 2, 4, then the two mol-0 spheres */
  assert_int_equal(b.max_spheres, 3);
  assert_abs(b.x[0], 2, 1e-12, "dimer x");
  assert_abs(b.y[0], 9.9, 1e-12, "dimer centre joined across the y boundary and wrapped");
  assert_abs(b.size[0], 2 * (0.3 + 0.5), 1e-12, "dimer bounding diameter");
  assert_abs(b.x[1], cx, 1e-12, "trimer centre joined across the x boundary");
  assert_abs(b.y[1], cy, 1e-12, "trimer centre y");
  assert_abs(b.z[1], cz, 1e-12, "trimer centre z");
  assert_abs(b.size[1], 2 * (dd + 1), 1e-12, "trimer bounding diameter 2 (0.45 + 1) a");
  assert_abs(b.size_max, 2 * (dd + 1), 1e-12, "largest body");
  assert_abs(b.x[2], 6, 0, "mol 0 sphere is its own body");
  assert_abs(b.size[3], 1.4, 0, "lone sphere size = diameter");
  osp_dump_bodies_free(&b);
  assert_null(b.x);

  /* without a mol column every sphere is a body, wrapped into the box */
  osp_dump e;
  assert_int_equal(osp_dump_alloc(&e, 2, 0), OSP_OK);
  e.hi[0] = e.hi[1] = e.hi[2] = 10;
  e.x[0] = -0.5;
  e.y[0] = 12;
  e.z[0] = 1;
  e.r[0] = 1;
  e.id[0] = 1;
  e.x[1] = 5;
  e.y[1] = 5;
  e.z[1] = 5;
  e.r[1] = 1;
  e.id[1] = 2;
  assert_int_equal(osp_dump_bodies_compute(&e, &b), OSP_OK);
  assert_int_equal(b.n, 2);
  assert_abs(b.x[0], 9.5, 1e-12, "wrapped x");
  assert_abs(b.y[0], 2, 1e-12, "wrapped y");
  osp_dump_bodies_free(&b);
  osp_dump_free(&e);

  /* a body whose spheres are half a box apart cannot be joined */
  d.y[4] = 5.2;
  assert_int_equal(osp_dump_bodies_compute(&d, &b), OSP_ERANGE);
  assert_non_null(strstr(osp_error_message(), "body mol 2"));
  assert_null(b.x);
  osp_dump_free(&d);
}

int main(void)
{
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_good_any_order),
      cmocka_unit_test(test_frames),
      cmocka_unit_test(test_bad),
      cmocka_unit_test(test_roundtrip),
      cmocka_unit_test(test_bodies),
  };
  return osp_run_tests(tests);
}
