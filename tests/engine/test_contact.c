/** \file test_contact.c  The fast pair kernel against the reference, memory-order invariance
 *  (Morton re-sort, random permutation), Newton's third law, the candidate pairs (exact for
 *  any candidate skin and thread count; no contact missed along a trajectory), and the
 *  neighbour list against a brute-force search. */
#include "testutil.h"

#include "ospack/cells.h"
#include "ospack/contact.h"
#include "ospack/error.h"
#include "ospack/insert.h"
#include "ospack/morton.h"
#include "ospack/rng.h"
#include "ospack/shape.h"
#include "ospack/sim.h"
#include "ospack/system.h"

#include <stdlib.h>
#include <string.h>
#ifdef _OPENMP
#include <omp.h>
#endif

/* A dense random packing of trimers with random velocities: insert dilute, then squeeze the
 * column in z by 3 so that many spheres overlap; simulated with the execution settings ex
 * (NULL: the defaults). */
static osp_sim *dense_system(const char *shape, int n, double lx, double ly, double cyl_R, uint64_t seed,
                             const osp_exec *ex)
{
  osp_shape sh;
  osp_preset_args a;
  osp_preset_defaults(&a);
  assert_int_equal(osp_shape_preset(&sh, shape, &a), OSP_OK);
  osp_params par;
  osp_params_defaults(&par);
  par.cyl_R = cyl_R;
  osp_system *s;
  assert_int_equal(osp_system_create(&s, &sh, n, lx, ly, &par), OSP_OK);
  double top;
  if (osp_insert_column(s, sh.volume, 0.006, cyl_R > 0 ? 0.15 : 0.3, seed, &top))
    fail_msg("%s (%s, %d bodies)", osp_error_message(), shape, n);
  osp_rng g;
  osp_rng_seed(&g, seed + 99);
  for (int b = 0; b < n; b++) {
    s->Z[b] = 0.002 + (s->Z[b] - 0.002) / 2.2;
    s->VX[b] = osp_rng_normal(&g);
    s->VY[b] = osp_rng_normal(&g);
    s->VZ[b] = osp_rng_normal(&g);
    s->Lb1[b] = 1e-7 * osp_rng_normal(&g);
    s->Lb2[b] = 1e-7 * osp_rng_normal(&g);
    s->Lb3[b] = 1e-7 * osp_rng_normal(&g);
  }
  s->dt = 1e-7;
  osp_sim *sim;
  if (osp_sim_create(&sim, s, ex)) fail_msg("%s", osp_error_message());
  return sim;
}

static osp_sim *dense_trimers(int n, uint64_t seed)
{
  return dense_system("trimer", n, 0.02, 0.018, 0.0, seed, NULL);
}

#ifdef _OPENMP
/* The same with every loop threaded (par_min 0), however small the system. */
static osp_sim *dense_trimers_threaded(int n, uint64_t seed)
{
  osp_exec ex;
  osp_exec_defaults(&ex);
  ex.par_min = 0;
  return dense_system("trimer", n, 0.02, 0.018, 0.0, seed, &ex);
}
#endif

static double max_rel_diff(const double *a, const double *b, int n, double scale)
{
  double m = 0;
  for (int i = 0; i < n; i++) m = fmax(m, fabs(a[i] - b[i]) / scale);
  return m;
}

static double force_scale(const osp_system *s)
{
  double m = 0;
  for (int i = 0; i < s->nsph; i++) m = fmax(m, fabs(s->fx[i]) + fabs(s->fy[i]) + fabs(s->fz[i]));
  return m;
}

static void test_fast_vs_reference(void **state)
{
  (void)state;
  osp_sim *sim = dense_trimers(300, 5);
  osp_system *s = sim->sys;
  long contacts = osp_contact_count(s, sim->nl);
  assert_true(contacts > 100); /* the test must exercise real contacts */
  int n = s->nsph;
  double *f[3];
  for (int k = 0; k < 3; k++) f[k] = malloc(n * sizeof(double));
  osp_contact_forces_ref(s, sim->nl);
  memcpy(f[0], s->fx, n * sizeof(double));
  memcpy(f[1], s->fy, n * sizeof(double));
  memcpy(f[2], s->fz, n * sizeof(double));
  double sc = force_scale(s);
  osp_exec ex = sim->exec;
  ex.par_min = 0; /* the threaded path of the fast kernel, however small the test */
  assert_int_equal(osp_contact_forces(s, sim->nl, sim->plan, &ex), OSP_OK);
  double d = fmax(max_rel_diff(f[0], s->fx, n, sc),
                  fmax(max_rel_diff(f[1], s->fy, n, sc), max_rel_diff(f[2], s->fz, n, sc)));
  if (d > 1e-12) fail_msg("fast kernel differs from the reference by %.3g (relative)", d);
  /* Newton's third law: the pair forces sum to zero */
  double sx = 0, sy = 0, sz = 0;
  for (int i = 0; i < n; i++) {
    sx += s->fx[i];
    sy += s->fy[i];
    sz += s->fz[i];
  }
  assert_true(fabs(sx) + fabs(sy) + fabs(sz) < 1e-10 * sc * n);
  for (int k = 0; k < 3; k++) free(f[k]);
  osp_sim_destroy(&sim);
}

/* Candidates within any skin2 give the forces of the overlapping pairs alone, bit for bit, on
 * one thread and on several (the thread plan's cross pairs), with uneven teams too, from the
 * packed rows (AVX-512) as from the gathers. */
static void test_candidates_exact(void **state)
{
  (void)state;
  osp_sim *sim = dense_trimers(300, 23);
  osp_system *s = sim->sys;
  osp_neigh *nl = sim->nl;
  osp_pairplan *plan = sim->plan;
  const int n = s->nsph;
  size_t bytes = 3 * (size_t)n * sizeof(double);
  double *f0 = malloc(bytes), *f1 = malloc(bytes);
  osp_exec ex = sim->exec;
  ex.contact_packed = 0; /* the reference: gathers from the system's arrays */
  assert_int_equal(osp_contact_forces(s, nl, plan, &ex), OSP_OK); /* skin2 = 0: the overlapping pairs */
  long overlapping = 0;
  for (int t = 0; t < plan->nt; t++) overlapping += plan->cn[t] - plan->cx[t]; /* cross pairs are also their owner's */
  assert_int_equal(overlapping, osp_contact_count(s, nl));
  assert_true(overlapping > 100);
  memcpy(f0, s->fx, n * sizeof(double));
  memcpy(f0 + n, s->fy, n * sizeof(double));
  memcpy(f0 + 2 * n, s->fz, n * sizeof(double));
  const double skins[] = {0.0, 0.1 * nl->skin, 0.5 * nl->skin, nl->skin};
  const int teams[] = {1, 2, 3, 5};
  const int saved = ex.par_min;
#ifdef _OPENMP
  const int threads0 = omp_get_max_threads();
#else
  osp_skip_part("built without OpenMP: the candidates on 2, 3 and 5 threads are not checked");
#endif
#ifndef __AVX512F__
  osp_skip_part("built without AVX-512: no packed rows, both passes use the gathers");
#endif
  for (int packed = 0; packed < 2; packed++)
    for (unsigned a = 0; a < sizeof skins / sizeof skins[0]; a++)
      for (unsigned b = 0; b < sizeof teams / sizeof teams[0]; b++) {
        ex.contact_packed = packed;
#ifdef _OPENMP
        omp_set_num_threads(teams[b]);
        ex.par_min = 0;
#else
        if (teams[b] > 1) continue;
#endif
        assert_int_equal(osp_contact_candidates(s, nl, plan, skins[a], &ex), OSP_OK);
        long cand = 0;
        for (int t = 0; t < plan->nt; t++) cand += plan->cn[t] - plan->cx[t];
        if (skins[a] == nl->skin) assert_int_equal(cand, (long)nl->npairs); /* every listed pair */
        assert_true(cand >= overlapping);
        for (int i = 0; i < n; i++) s->fx[i] = s->fy[i] = s->fz[i] = NAN; /* every entry rewritten */
        assert_int_equal(osp_contact_forces_cached(s, nl, plan, &ex), OSP_OK);
        memcpy(f1, s->fx, n * sizeof(double));
        memcpy(f1 + n, s->fy, n * sizeof(double));
        memcpy(f1 + 2 * n, s->fz, n * sizeof(double));
        if (memcmp(f0, f1, bytes))
          fail_msg("skin2 = %g skin, %d threads, packed %d: forces differ from the overlapping "
                   "pairs' alone", skins[a] / nl->skin, teams[b], packed);
        if (teams[b] > 1 && plan->nt == teams[b]) {
          /* unequal thread speeds (the simulation measures them): the split follows them, the
           * forces do not change */
          for (int t = 0; t < plan->nt; t++) plan->speed[t] = t == 0 ? 3.0 : 1.0;
          plan->speed_nt = plan->nt;
          plan->dirty = 1;
          assert_int_equal(osp_contact_candidates(s, nl, plan, skins[a], &ex), OSP_OK);
          const int n0 = plan->split[1], n1 = plan->split[2] - plan->split[1];
          if (!(n0 > 2 * n1 && n0 < 4 * n1))
            fail_msg("%d threads, speeds 3:1:..: %d and %d spheres on the first two", teams[b], n0, n1);
          for (int i = 0; i < n; i++) s->fx[i] = s->fy[i] = s->fz[i] = NAN;
          assert_int_equal(osp_contact_forces_cached(s, nl, plan, &ex), OSP_OK);
          memcpy(f1, s->fx, n * sizeof(double));
          memcpy(f1 + n, s->fy, n * sizeof(double));
          memcpy(f1 + 2 * n, s->fz, n * sizeof(double));
          if (memcmp(f0, f1, bytes)) fail_msg("%d threads, unequal split: the forces changed", teams[b]);
          /* the same candidates dealt out again (no rescan) for the last thread fast now */
          const int nt = plan->nt;
          long before = 0, after = 0;
          for (int t = 0; t < nt; t++) before += plan->cn[t] - plan->cx[t];
          const long repart0 = plan->nrepart;
          for (int t = 0; t < nt; t++) plan->speed[t] = t == nt - 1 ? 3.0 : 1.0;
          plan->dirty = 1;
          assert_int_equal(osp_contact_repartition(s, nl, plan), OSP_OK);
          assert_true(plan->nrepart == repart0 + 1);
          const int m0 = plan->split[1], ml = plan->split[nt] - plan->split[nt - 1];
          if (!(ml > 2 * m0)) fail_msg("%d threads, speeds ..:1:3: %d and %d spheres on the first and last", nt, m0, ml);
          for (int t = 0; t < nt; t++) {
            after += plan->cn[t] - plan->cx[t];
            const int s0 = plan->split[t], s1 = plan->split[t + 1];
            for (int q = 0; q < plan->cn[t]; q++) {
              const int ci = plan->ci[t][q], cj = plan->cj[t][q];
              const int ok = q < plan->cx[t] ? ci < s0 && cj >= s0 && cj < s1 : ci >= s0 && ci < s1;
              if (!ok) fail_msg("thread %d of %d, candidate %d (%d, %d) outside its range [%d, %d)", t, nt, q, ci, cj, s0, s1);
              if (q > 0 && q != plan->cx[t] && ci < plan->ci[t][q - 1]) fail_msg("thread %d: candidates out of pair order", t);
            }
          }
          assert_true(after == before); /* the same pairs */
          for (int i = 0; i < n; i++) s->fx[i] = s->fy[i] = s->fz[i] = NAN;
          assert_int_equal(osp_contact_forces_cached(s, nl, plan, &ex), OSP_OK);
          memcpy(f1, s->fx, n * sizeof(double));
          memcpy(f1 + n, s->fy, n * sizeof(double));
          memcpy(f1 + 2 * n, s->fz, n * sizeof(double));
          if (memcmp(f0, f1, bytes)) fail_msg("%d threads, candidates dealt out again: the forces changed", nt);
          for (int t = 0; t < plan->nt; t++) plan->speed[t] = 1.0;
          plan->dirty = 1;
        }
        ex.par_min = saved;
      }
#ifdef _OPENMP
  omp_set_num_threads(threads0);
#endif
  /* a rebuilt list: the old candidates are refused, not used */
  assert_int_equal(osp_neigh_build(nl, sim->cells, s->x, s->y, s->z, s->r, s->body, n, ex.par_min),
                   OSP_OK);
  assert_int_equal(osp_contact_forces_cached(s, nl, plan, &ex), OSP_EINVAL);
  assert_int_equal(osp_contact_repartition(s, nl, plan), OSP_EINVAL);
  assert_int_equal(osp_contact_candidates(s, nl, plan, -1.0, &ex), OSP_EINVAL);
  assert_int_equal(osp_contact_candidates(s, nl, plan, 2.0 * nl->skin, &ex), OSP_EINVAL);
  free(f0);
  free(f1);
  osp_sim_destroy(&sim);
}

/* Are spheres i and j (minimum image) closer than ri + rj + extra? */
static int within(const osp_system *s, int i, int j, double extra)
{
  double dx = s->x[i] - s->x[j], dy = s->y[i] - s->y[j], dz = s->z[i] - s->z[j];
  dx -= s->lx * rint(dx / s->lx);
  dy -= s->ly * rint(dy / s->ly);
  double rc = s->r[i] + s->r[j] + extra;
  return dx * dx + dy * dy + dz * dz < rc * rc;
}

/* Every overlapping pair (brute force) is a candidate now. */
static void check_candidates(const osp_sim *sim, int step)
{
  const osp_system *s = sim->sys;
  const osp_pairplan *plan = sim->plan;
  long brute = 0, cand = 0;
  for (int i = 0; i < s->nsph; i++)
    for (int j = i + 1; j < s->nsph; j++)
      if (s->body[i] != s->body[j]) brute += within(s, i, j, 0.0);
  for (int t = 0; t < plan->nt; t++)
    for (int q = plan->cx[t]; q < plan->cn[t]; q++) cand += within(s, plan->ci[t][q], plan->cj[t][q], 0.0);
  if (cand != brute) fail_msg("step %d: %ld overlapping pairs, %ld of them candidates", step, brute, cand);
}

/* Along a trajectory with rescans and rebuilds, every overlapping pair is a candidate at every
 * step, also after a foreign scan of the simulation's list; a quiet system then narrows its
 * candidate skin and still misses none. */
static void test_candidates_trajectory(void **state)
{
  (void)state;
  osp_sim *sim = dense_trimers(200, 29);
  osp_system *s = sim->sys;
  s->dt = 2e-7; /* ~1 m/s: a sphere moves skin2/2 in ~ 100 steps */
  long scans0 = sim->scans, builds0 = sim->nl->builds;
  const double skin2_0 = sim->skin2;
  for (int step = 0; step < 600; step++) {
    if (step == 300) { /* a scan behind the simulation's back (skin2 = 0): it must notice */
      assert_int_equal(osp_contact_forces(s, sim->nl, sim->plan, &sim->exec), OSP_OK);
      builds0--; /* the rebuild it causes is not one of the two kinds counted below */
    }
    if (osp_sim_run(sim, 1)) fail_msg("%s", osp_error_message());
    check_candidates(sim, step);
  }
  /* both kinds of refresh happened */
  assert_true(sim->scans - (sim->nl->builds - builds0) > scans0);
  assert_true(sim->nl->builds > builds0);
  /* quiet: the bodies stopped, a small step */
  for (int b = 0; b < s->nbody; b++) s->VX[b] = s->VY[b] = s->VZ[b] = s->Lb1[b] = s->Lb2[b] = s->Lb3[b] = 0.0;
  s->dt = 2e-9;
  for (int step = 0; step < 8 * OSP_SCAN_STEPS; step++) {
    if (osp_sim_run(sim, 1)) fail_msg("%s", osp_error_message());
    check_candidates(sim, 600 + step);
  }
  if (!(sim->skin2 < 0.5 * skin2_0)) fail_msg("candidate skin %g m, was %g m: not narrowed", sim->skin2, skin2_0);
  osp_sim_destroy(&sim);
}

/* A run after the thread count changed uses the new count (its plan is remade), with the same
 * forces as a run that never changed. */
static void test_thread_count_change(void **state)
{
  (void)state;
#ifdef _OPENMP
  const int threads0 = omp_get_max_threads();
  omp_set_num_threads(2);
  osp_sim *a = dense_trimers_threaded(150, 31), *b = dense_trimers_threaded(150, 31);
  assert_int_equal(a->plan->nt, 2);
  omp_set_num_threads(1);
  osp_sim *c = dense_trimers_threaded(150, 31);
  assert_int_equal(osp_sim_run(a, 20), OSP_OK); /* planned for 2, run on 1 */
  assert_int_equal(a->plan->nt, 1);
  assert_int_equal(osp_sim_run(c, 20), OSP_OK); /* 1 throughout */
  omp_set_num_threads(2);
  assert_int_equal(osp_sim_run(b, 20), OSP_OK); /* 2 throughout */
  assert_int_equal(b->plan->nt, 2);
  /* the same physics: 1 and 2 threads agree to the bit; the rebuild at the change may reorder
   * the spheres, so compare the bodies, which keep their order between Morton sorts */
  assert_int_equal(memcmp(b->sys->X, c->sys->X, (size_t)b->sys->nbody * sizeof(double)), 0);
  double dmax = 0.0;
  for (int k = 0; k < a->sys->nbody; k++) {
    int ka = -1;
    for (int m = 0; m < a->sys->nbody; m++)
      if (a->sys->id[m] == c->sys->id[k]) ka = m;
    assert_true(ka >= 0);
    dmax = fmax(dmax, fabs(a->sys->X[ka] - c->sys->X[k]));
  }
  assert_true(dmax < 1e-12);
  osp_sim_destroy(&a);
  osp_sim_destroy(&b);
  osp_sim_destroy(&c);
  omp_set_num_threads(threads0);
#else
  osp_skip("built without OpenMP: no thread count to change");
#endif
}

/* Execution settings out of range are refused at creation, and the caller keeps its system. */
static void test_exec_out_of_range(void **state)
{
  (void)state;
  osp_sim *sim = dense_trimers(50, 3);
  osp_system *s = osp_sim_release(&sim);
  osp_exec ex;
  osp_exec_defaults(&ex);
  ex.repart_every = 0;
  assert_int_equal(osp_sim_create(&sim, s, &ex), OSP_EINVAL);
  assert_null(sim);
  osp_exec_defaults(&ex);
  ex.repart_tol = NAN;
  assert_int_equal(osp_sim_create(&sim, s, &ex), OSP_EINVAL);
  osp_exec_defaults(&ex);
  ex.par_min = -1;
  assert_int_equal(osp_sim_create(&sim, s, &ex), OSP_EINVAL);
  osp_exec_defaults(&ex);
  ex.contact_packed = 0;
  assert_int_equal(osp_sim_create(&sim, s, &ex), OSP_OK);
  assert_true(sim->exec.contact_packed == 0 && sim->exec.repart_every == 100); /* a copy */
  assert_int_equal(osp_sim_run(sim, 10), OSP_OK);
  osp_sim_destroy(&sim);
}

/* Forces per original (body id, sphere-in-body) after an arbitrary reordering. */
static void forces_by_id(const osp_system *s, double *out)
{
  for (int b = 0; b < s->nbody; b++)
    for (int k = 0; k < s->count[b]; k++) {
      int i = s->first[b] + k, o = 3 * (s->id[b] * s->count[b] + k);
      out[o] = s->fx[i];
      out[o + 1] = s->fy[i];
      out[o + 2] = s->fz[i];
    }
}

static void test_memory_order(void **state)
{
  (void)state;
  osp_sim *sim = dense_trimers(250, 11);
  osp_system *s = sim->sys;
  int n = s->nsph;
  double *f0 = malloc(3 * n * sizeof(double)), *f1 = malloc(3 * n * sizeof(double));
  assert_int_equal(osp_contact_forces(s, sim->nl, sim->plan, &sim->exec), OSP_OK);
  forces_by_id(s, f0);
  double sc = force_scale(s);
  /* a random permutation of the bodies */
  int *perm = malloc(s->nbody * sizeof(int));
  for (int b = 0; b < s->nbody; b++) perm[b] = b;
  osp_rng g;
  osp_rng_seed(&g, 3);
  for (int b = s->nbody - 1; b > 0; b--) {
    int j = (int)(osp_rng_uniform(&g) * (b + 1)), t = perm[b];
    perm[b] = perm[j];
    perm[j] = t;
  }
  assert_int_equal(osp_system_permute(s, perm), OSP_OK);
  assert_int_equal(osp_neigh_build(sim->nl, sim->cells, s->x, s->y, s->z, s->r, s->body, n,
                                   sim->exec.par_min), OSP_OK);
  assert_int_equal(osp_contact_forces(s, sim->nl, sim->plan, &sim->exec), OSP_OK);
  forces_by_id(s, f1);
  double d = max_rel_diff(f0, f1, 3 * n, sc);
  if (d > 1e-12) fail_msg("forces changed by %.3g after a permutation", d);
  /* a Morton re-sort */
  assert_int_equal(osp_morton_sort(s, sim->cells), OSP_OK);
  assert_int_equal(osp_neigh_build(sim->nl, sim->cells, s->x, s->y, s->z, s->r, s->body, n,
                                   sim->exec.par_min), OSP_OK);
  assert_int_equal(osp_contact_forces(s, sim->nl, sim->plan, &sim->exec), OSP_OK);
  forces_by_id(s, f1);
  d = max_rel_diff(f0, f1, 3 * n, sc);
  if (d > 1e-12) fail_msg("forces changed by %.3g after a Morton sort", d);
  /* after the sort, Morton keys of consecutive bodies never decrease */
  uint64_t prev = 0;
  for (int b = 0; b < s->nbody; b++) {
    int ix, iy, iz;
    osp_grid_coords(&sim->cells->grid, s->X[b], s->Y[b], s->Z[b], &ix, &iy, &iz);
    uint64_t key = osp_morton_key(ix, iy, iz);
    assert_true(key >= prev);
    prev = key;
  }
  free(perm);
  free(f0);
  free(f1);
  osp_sim_destroy(&sim);
}

/* Every listed pair against a brute-force search, in one system. */
static void check_list_brute_force(osp_sim *sim)
{
  const osp_system *s = sim->sys;
  const osp_neigh *nl = sim->nl;
  long listed = 0, wanted = 0;
  /* every pair i < j of different bodies within range is listed once, under i */
  for (int i = 0; i < s->nsph; i++)
    for (int j = i + 1; j < s->nsph; j++) {
      if (s->body[i] == s->body[j]) continue;
      int near = within(s, i, j, nl->skin), found = 0;
      for (int k = nl->start[i]; k < nl->start[i + 1]; k++) found |= nl->list[k] == j;
      if (near != found) fail_msg("pair %d-%d: within range %d, listed %d", i, j, near, found);
      wanted += near;
    }
  listed = nl->start[s->nsph];
  assert_int_equal(listed, wanted);
  assert_int_equal((long)nl->npairs, listed);
  /* the pair index agrees with the list */
  for (int i = 0; i < s->nsph; i++)
    for (int k = nl->start[i]; k < nl->start[i + 1]; k++) assert_int_equal(nl->pi[k], i);
  assert_true(listed > 0);
}

/* The list in boxes of 2, 3, 4 and many cells across (the stencil rows wrap differently), for
 * trimers and spheres, and in a cylinder (no periodicity). */
static void test_neighbour_list_brute_force(void **state)
{
  (void)state;
  struct {
    const char *shape;
    int n;
    double lx, ly, R;
  } cases[] = {
      {"trimer", 200, 0.02, 0.018, 0},   {"sphere", 150, 0.0105, 0.0095, 0},
      {"sphere", 150, 0.0140, 0.0100, 0}, {"sphere", 150, 0.0190, 0.0290, 0},
      {"sphere", 300, 0.0400, 0.0095, 0}, {"trimer", 150, 0.02, 0.02, 0.01},
  };
  for (unsigned c = 0; c < sizeof cases / sizeof cases[0]; c++) {
    osp_sim *sim =
        dense_system(cases[c].shape, cases[c].n, cases[c].lx, cases[c].ly, cases[c].R, 17 + c, NULL);
    check_list_brute_force(sim);
    osp_sim_destroy(&sim);
  }
}

static void test_morton_key(void **state)
{
  (void)state;
  for (uint32_t t = 0; t < 2000; t++) {
    uint32_t ix = (t * 2654435761u) & 0x1fffff, iy = (t * 40503u) & 0x1fffff, iz = (t * 7919u) & 0x1fffff;
    uint64_t k = 0;
    for (int b = 0; b < 21; b++)
      k |= (uint64_t)((ix >> b) & 1) << (3 * b) | (uint64_t)((iy >> b) & 1) << (3 * b + 1) |
           (uint64_t)((iz >> b) & 1) << (3 * b + 2);
    assert_true(k == osp_morton_key(ix, iy, iz));
  }
}

/* The forces a simulation holds after creation and after steps are those of the pair loop its
 * execution settings name: the scalar reference with use_ref, the fast loop without, bit for
 * bit against a direct call of that loop on the same positions (walls added). */
static void check_sim_forces(osp_sim *sim, int use_ref)
{
  osp_system *s = sim->sys;
  const size_t n = (size_t)s->nsph;
  double *f = malloc(3 * n * sizeof(double));
  memcpy(f, s->fx, n * sizeof(double));
  memcpy(f + n, s->fy, n * sizeof(double));
  memcpy(f + 2 * n, s->fz, n * sizeof(double));
  if (use_ref) osp_contact_forces_ref(s, sim->nl);
  else assert_int_equal(osp_contact_forces_cached(s, sim->nl, sim->plan, &sim->exec), OSP_OK);
  osp_contact_walls(s, &sim->exec);
  assert_memory_equal(f, s->fx, n * sizeof(double));
  assert_memory_equal(f + n, s->fy, n * sizeof(double));
  assert_memory_equal(f + 2 * n, s->fz, n * sizeof(double));
  free(f);
}

static void test_sim_reference_kernel(void **state)
{
  (void)state;
  for (int use_ref = 0; use_ref <= 1; use_ref++) {
    osp_sim *sim = dense_trimers(200, 31);
    osp_system *s = osp_sim_release(&sim);
    osp_exec ex;
    osp_exec_defaults(&ex);
    ex.use_ref = use_ref;
    assert_int_equal(osp_sim_create(&sim, s, &ex), OSP_OK);
    check_sim_forces(sim, use_ref);
    assert_int_equal(osp_sim_run(sim, 3), OSP_OK);
    check_sim_forces(sim, use_ref);
    osp_sim_destroy(&sim);
  }
}

int main(void)
{
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_fast_vs_reference),
      cmocka_unit_test(test_memory_order),
      cmocka_unit_test(test_candidates_exact),
      cmocka_unit_test(test_candidates_trajectory),
      cmocka_unit_test(test_thread_count_change),
      cmocka_unit_test(test_exec_out_of_range),
      cmocka_unit_test(test_neighbour_list_brute_force),
      cmocka_unit_test(test_morton_key),
      cmocka_unit_test(test_sim_reference_kernel),
  };
  return osp_run_tests(tests);
}
