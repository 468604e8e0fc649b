/** \file bench_steps.c  The per-step microbenchmarks (see bench_steps.h).
 *
 * Kernels that change the state are run so that repeated calls keep the bed where it was: the
 * half kick and the drift alternate +h and -h (the rotation splitting is time-reversible), the
 * Morton sort is followed by a fresh neighbour list before anything else reads it, and the
 * forces are recomputed (osp_sim_refresh) after the floor loop, which adds to fz at each call.  Bytes per
 * item, counted from the kernels (8-byte doubles, 4-byte ints, reads + writes, no
 * write-allocate, b = bodies per sphere):
 *   binning        48 B/sphere  (z min/max pass, x y z, cell_of write and re-read, sorted,
 *                                cell counters)
 *   Morton sort    17 sphere arrays gathered, written and copied back (3 x 8 B each) plus
 *                  23 body doubles and 2 ints likewise: 408 + 600 b B/sphere
 *   kick           17 doubles read, 6 written: 184 B/body
 *   drift          16 read, 10 written: 208 B/body
 *   kick + drift   23 read, 13 written: 288 B/body
 *   sphere update  3 read + 6 written per sphere, 16 doubles + 2 ints per body: 72 + 136 b
 *   floor          r z vz invm fz read, fz written: 48 B/sphere
 *   reduce         x y z fx fy fz per sphere, 4 doubles + 2 ints read and 6 written per body:
 *                  48 + 88 b
 *   reduce + kick  48 per sphere, 14 doubles + 2 ints read and 12 written per body: 48 + 216 b */
#include "bench_steps.h"

#include "ospack/cells.h"
#include "ospack/config.h"
#include "ospack/contact.h"
#include "ospack/error.h"
#include "ospack/morton.h"
#include "ospack/phi.h"
#include "ospack/rigid.h"
#include "ospack/timer.h"

#include <math.h>
#include <string.h>

void bench_steps_defaults(bench_steps_config *c)
{
  c->particles = 10000;
  c->threads = 0;
  c->repeats = 5;
  c->steps = 0;
  c->relax = 200;
  c->phi_points = 200000;
  osp_exec_defaults(&c->exec);
}

int bench_inner_for(bench_fn fn, void *ctx, double target)
{
  double t0 = osp_wtime();
  fn(ctx);
  double t = osp_wtime() - t0;
  if (!(t > 0)) return 1000;
  double k = target / t;
  return k < 1 ? 1 : (k > 1000 ? 1000 : (int)k);
}

typedef struct step_ctx {
  osp_sim *sim;
  const osp_shape *shape;
  double sign;      //!< alternates +1 / -1 for the reversible kernels
  long phi_points;
  long steps;
  int status;       //!< first failure of a kernel that returns one
} step_ctx;

static void keep_status(step_ctx *c, int st)
{
  if (st && !c->status) c->status = st;
}

static void k_bin(void *p)
{
  step_ctx *c = p;
  osp_system *s = c->sim->sys;
  keep_status(c, osp_cells_bin(c->sim->cells, s->x, s->y, s->z, s->nsph));
}

static void k_sort(void *p)
{
  step_ctx *c = p;
  osp_system *s = c->sim->sys;
  keep_status(c, osp_cells_bin(c->sim->cells, s->x, s->y, s->z, s->nsph));
  keep_status(c, osp_morton_sort(s, c->sim->cells));
}

static void k_neigh(void *p)
{
  step_ctx *c = p;
  osp_system *s = c->sim->sys;
  keep_status(c, osp_neigh_build(c->sim->nl, c->sim->cells, s->x, s->y, s->z, s->r, s->body, s->nsph,
                                 c->sim->exec.par_min));
}

static void k_scan(void *p)
{
  step_ctx *c = p;
  keep_status(c, osp_contact_candidates(c->sim->sys, c->sim->nl, c->sim->plan, c->sim->skin2,
                                        &c->sim->exec));
}

static void k_force(void *p)
{
  step_ctx *c = p;
  keep_status(c, osp_contact_forces_cached(c->sim->sys, c->sim->nl, c->sim->plan, &c->sim->exec));
}

static void k_force_ref(void *p)
{
  step_ctx *c = p;
  osp_contact_forces_ref(c->sim->sys, c->sim->nl);
}

static void k_kick(void *p)
{
  step_ctx *c = p;
  c->sign = -c->sign;
  osp_rigid_kick(c->sim->sys, &c->sim->exec, c->sign * 0.5 * c->sim->sys->dt);
}

static void k_drift(void *p)
{
  step_ctx *c = p;
  c->sign = -c->sign;
  osp_rigid_drift(c->sim->sys, &c->sim->exec, c->sign * c->sim->sys->dt);
}

static void k_kick_drift(void *p)
{
  step_ctx *c = p;
  c->sign = -c->sign;
  osp_rigid_kick_drift(c->sim->sys, &c->sim->exec, c->sign * 0.5 * c->sim->sys->dt,
                       c->sign * c->sim->sys->dt);
}

static void k_reduce_kick(void *p)
{
  step_ctx *c = p;
  c->sign = -c->sign;
  osp_rigid_reduce_kick(c->sim->sys, &c->sim->exec, c->sign * 0.5 * c->sim->sys->dt);
}

static void k_update(void *p)
{
  step_ctx *c = p;
  osp_system_update_spheres(c->sim->sys, &c->sim->exec);
}

static void k_walls(void *p)
{
  step_ctx *c = p;
  osp_contact_walls(c->sim->sys, &c->sim->exec);
}

static void k_reduce(void *p)
{
  step_ctx *c = p;
  osp_rigid_reduce(c->sim->sys, &c->sim->exec);
}

static void k_phi(void *p)
{
  step_ctx *c = p;
  osp_phi_result r;
  keep_status(c, osp_phi_measure(c->sim->sys, c->shape->volume, c->shape->d_bounding,
                                 c->phi_points, &r));
}

static void k_step(void *p)
{
  step_ctx *c = p;
  keep_status(c, osp_sim_run(c->sim, c->steps));
}

/* Fill a row from a timing; bytes/flops per item of 0 leave the rates unset. */
static void make_row(bench_row *r, const char *name, const char *item, double items, int thr,
                     const bench_stat *st, double bytes_per_item, double flops_per_item)
{
  memset(r, 0, sizeof *r);
  snprintf(r->name, sizeof r->name, "%s", name);
  snprintf(r->item, sizeof r->item, "%s", item);
  r->items = items;
  r->threads = thr;
  r->median = st->median;
  r->min = st->min;
  r->cpu = st->cpu;
  if (bytes_per_item > 0) r->gbytes = 1e-9 * bytes_per_item * items / st->min;
  if (flops_per_item > 0) r->gflops = 1e-9 * flops_per_item * items / st->min;
}

/* The triad bandwidth available to `thr` threads. */
static double triad_for(const bench_peak *pk, int thr)
{
  return thr >= 2 ? pk->triad2 : pk->triad1;
}

/* Throughput factor of the core shared by `thr` threads, from the FMA two-copy measurement. */
static double core_factor(const bench_peak *pk, int thr)
{
  return thr >= 2 && pk->fma1 > 0 ? pk->fma2x1 / pk->fma1 : 1.0;
}

static void limit_bw(bench_row *r, const bench_peak *pk, double bytes_per_item)
{
  double bw = triad_for(pk, r->threads);
  snprintf(r->limit, sizeof r->limit, "%3.0f%% of triad (%.0f B/%s)", 100.0 * r->gbytes / bw,
           bytes_per_item, r->item);
}

/* Seconds per sample: each sample repeats the call until it lasts about this long. */
static const double sample_seconds = 0.02;

/* What the steps of one run share: the configuration, the bed (in ctx.sim) and the counts and
 * times that later rows and the summary use. */
typedef struct steps_run {
  const bench_steps_config *c;
  const bench_template *t;
  const bench_peak *pk;
  bench_table *tab;
  FILE *out;
  int thr;            //!< OpenMP threads
  step_ctx ctx;       //!< what the kernels get; ctx.sim is the bed
  bench_bed_info bi;  //!< the bed as built
  double ns, nb, bps; //!< spheres, bodies, bodies per sphere
  double pairs;       //!< listed pairs
  long cands;         //!< candidate pairs of the scan
  double cfrac;       //!< fraction of the listed pairs that overlap
  double cper;        //!< candidates per listed pair
  double pflops;      //!< pair-loop add/mul per listed pair
  double pbytes;      //!< pair-loop bytes per listed pair
  double speedup;     //!< fast pair loop over reference, median of the side-by-side ratios
  double t_fast;      //!< median of the fast pair loop [s]
  double t_sum;       //!< the kernels of one step without a rebuild (as sim.c runs them) [s]
  long steps;         //!< whole steps per sample
  long builds0;       //!< neighbour-list builds before the whole steps
} steps_run;

/* `repeats` samples of fn after a warm-up, each about sample_seconds long. */
static void time_kernel(steps_run *R, bench_fn fn, bench_stat *st)
{
  bench_time(fn, &R->ctx, 1, R->c->repeats, bench_inner_for(fn, &R->ctx, sample_seconds), st);
}

/* A row of a memory-bound kernel: its rate against the triad, from the bytes per item. */
static void add_bw_row(steps_run *R, const char *name, const char *item, double items,
                       const bench_stat *st, double bytes_per_item)
{
  bench_row r;
  make_row(&r, name, item, items, R->thr, st, bytes_per_item, 0);
  limit_bw(&r, R->pk, bytes_per_item);
  bench_table_add(R->tab, &r);
}

/* Memory locality of the list: how far (in spheres) a pair's second member lies from its
 * first, the reach of the pair loop's row loads and -f scatter (Morton order). */
static void print_reach(const osp_neigh *nl, FILE *out)
{
  long far[5] = {0, 0, 0, 0, 0};
  const int lim[5] = {64, 1024, 16384, 65536, 262144};
  for (int i = 0; i < nl->n; i++)
    for (long k = nl->start[i]; k < nl->start[i + 1]; k++)
      for (int u = 0; u < 5; u++) far[u] += nl->list[k] - i > lim[u];
  const double np = (double)(nl->start[nl->n] > 0 ? nl->start[nl->n] : 1);
  fprintf(out, "  reach    j - i > 64: %.1f%%, > 1024: %.2f%%, > 16384: %.3f%%, > 65536: %.3f%%, > 262144: %.3f%% of the pairs\n",
          100.0 * far[0] / np, 100.0 * far[1] / np, 100.0 * far[2] / np, 100.0 * far[3] / np, 100.0 * far[4] / np);
}

static void print_bed(const steps_run *R)
{
  const osp_system *s = R->ctx.sim->sys;
  const bench_bed_info *bi = &R->bi;
  const bench_template *t = R->t;
  FILE *out = R->out;
  const double ns = R->ns;
  char what[160];
  snprintf(what, sizeof what, "bench steps: %d %s particles, %d spheres", s->nbody, t->shape.name,
           s->nsph);
  bench_print_config(out, what, R->thr);
  fprintf(out, "  bed      %d x %d tiles of a %d-particle pour (seed %llu, %.1f s, phi %.4f), box "
               "%.1f x %.1f mm, dt %.3e s, E %.3g Pa, %ld relaxation steps (%.2f s)\n",
          bi->nx, bi->ny, t->nbody, (unsigned long long)t->seed, t->seconds, t->phi, 1e3 * bi->lx,
          1e3 * bi->ly, bi->dt, s->par.E, R->c->relax, bi->seconds);
  fprintf(out, "  list     %ld pairs (%.2f per sphere, skin %.3g mm), %ld contacts (%.1f%% of "
               "the listed pairs overlap)\n",
          bi->pairs, bi->pairs / ns, 1e3 * s->par.skin, bi->contacts,
          bi->pairs > 0 ? 100.0 * bi->contacts / bi->pairs : 0.0);
  print_reach(R->ctx.sim->nl, out);
  fprintf(out, "  repeats  %d (median and minimum of the samples)\n\n", R->c->repeats);
}

/* Cell binning and the Morton sort (then a fresh list: the sort permutes the spheres). */
static void time_cells(steps_run *R)
{
  bench_stat st;
  time_kernel(R, k_bin, &st);
  add_bw_row(R, "cell binning", "sphere", R->ns, &st, 48);
  time_kernel(R, k_sort, &st);
  add_bw_row(R, "Morton sort", "sphere", R->ns, &st, 408 + 600 * R->bps);
  if (!R->ctx.status) R->ctx.status = osp_sim_refresh(R->ctx.sim);
}

/* The neighbour list, then the candidate scan at the simulation's skin2. */
static void time_list(steps_run *R)
{
  osp_sim *sim = R->ctx.sim;
  osp_system *s = sim->sys;
  const double ns = R->ns;
  bench_stat st;
  bench_row r;
  time_kernel(R, k_neigh, &st);
  double pairs = (double)sim->nl->npairs;
  double cfrac = pairs > 0 ? osp_contact_count(s, sim->nl) / pairs : 0.0; /* overlapping */
  make_row(&r, "neighbour list (+binning)", "sphere", ns, R->thr, &st, 0, 0);
  snprintf(r.limit, sizeof r.limit, "%.2f ns per listed pair (%.2f per sphere)",
           1e9 * st.median / fmax(pairs, 1), pairs / ns);
  bench_table_add(R->tab, &r);

  time_kernel(R, k_scan, &st);
  long cands = 0;
  for (int u = 0; u < sim->plan->nt; u++) cands += sim->plan->cn[u] - sim->plan->cx[u];
  make_row(&r, "candidate scan", "pair", pairs, R->thr, &st, 0, 0);
  snprintf(r.limit, sizeof r.limit, "%.2f candidates per sphere (skin2 = %.2f skin), %.0f%% overlapping",
           cands / ns, OSP_SKIN2_FRAC, 100.0 * cfrac * pairs / fmax(cands, 1));
  bench_table_add(R->tab, &r);
  R->pairs = pairs;
  R->cfrac = cfrac;
  R->cands = cands;
}

/* The fast and the reference pair loop alternated sample by sample, so that their ratio is
 * measured side by side: median and minimum of each, and the median ratio in R->speedup. */
static void time_pair_loops(steps_run *R, bench_stat *sf, bench_stat *sr)
{
  step_ctx *ctx = &R->ctx;
  const int reps = R->c->repeats;
  int in_fast = bench_inner_for(k_force, ctx, sample_seconds);
  int in_ref = bench_inner_for(k_force_ref, ctx, sample_seconds);
  double tf[BENCH_REPEATS_CAP], tr[BENCH_REPEATS_CAP], ratio[BENCH_REPEATS_CAP];
  double cpf[BENCH_REPEATS_CAP], cpr[BENCH_REPEATS_CAP];
  for (int k = 0; k < reps; k++) {
    if (k == 0) k_force(ctx); /* the warm-up, outside the counted region */
    bench_perf_region("pair", 1);
    bench_time(k_force, ctx, 0, 1, in_fast, sf);
    bench_perf_region("pair", 0);
    bench_time(k_force_ref, ctx, k == 0, 1, in_ref, sr);
    tf[k] = sf->median;
    tr[k] = sr->median;
    cpf[k] = sf->cpu;
    cpr[k] = sr->cpu;
    ratio[k] = tr[k] / tf[k];
  }
  sf->repeats = sr->repeats = reps;
  sf->cpu = bench_median(cpf, reps);
  sr->cpu = bench_median(cpr, reps);
  sf->min = bench_min(tf, reps);
  sf->median = bench_median(tf, reps);
  sr->min = bench_min(tr, reps);
  sr->median = bench_median(tr, reps);
  R->speedup = bench_median(ratio, reps);
}

/* The pair-force rows, against the sqrt/division unit (shared by the two vCPUs of one core)
 * and the FMA peak. */
static void time_pair_forces(steps_run *R)
{
  const bench_peak *pk = R->pk;
  const int thr = R->thr;
  const double pairs = R->pairs;
  const long cands = R->cands;
  bench_stat sf, sr;
  bench_row r;
  time_pair_loops(R, &sf, &sr);
  double cf = core_factor(pk, thr);
  const double cper = cands / fmax(pairs, 1); /* candidates per listed pair */
  double t_sd = cands * (BENCH_PAIR_SQRT / (1e9 * pk->sqrt1) + BENCH_PAIR_DIV / (1e9 * pk->div1)) / cf;
  double fma_peak = thr >= 2 ? pk->fma2x1 : pk->fma1;
  const double pflops = BENCH_PAIR_FLOPS * cper, pbytes = BENCH_PAIR_BYTES * cper;
  make_row(&r, "pair forces (fast)", "pair", pairs, thr, &sf, pbytes, pflops);
  snprintf(r.limit, sizeof r.limit, "%3.0f%% of sqrt/div bound, %4.1f%% of FMA peak, %.1f GB/s",
           100.0 * t_sd / sf.min, 100.0 * r.gflops / fma_peak, r.gbytes);
  bench_table_add(R->tab, &r);
  make_row(&r, "pair forces (reference)", "pair", pairs, thr, &sr, pbytes, pflops);
  snprintf(r.limit, sizeof r.limit, "%3.0f%% of sqrt/div bound, fast is %.2fx faster",
           100.0 * t_sd / sr.min, R->speedup);
  bench_table_add(R->tab, &r);
  R->cper = cper;
  R->pflops = pflops;
  R->pbytes = pbytes;
  R->t_fast = sf.median;
}

/* The rigid-body integration: half kick, drift + rotate, the fused kick + drift and the sphere
 * update. */
static void time_integration(steps_run *R)
{
  bench_stat st;
  time_kernel(R, k_kick, &st);
  add_bw_row(R, "half kick", "body", R->nb, &st, 184);
  time_kernel(R, k_drift, &st);
  add_bw_row(R, "drift + rotate", "body", R->nb, &st, 208);
  time_kernel(R, k_kick_drift, &st);
  R->t_sum += st.median;
  add_bw_row(R, "kick + drift (fused)", "body", R->nb, &st, 288);
  time_kernel(R, k_update, &st);
  R->t_sum += st.median;
  add_bw_row(R, "sphere update", "sphere", R->ns, &st, 72 + 136 * R->bps);
}

/* The floor (3 sqrt + 1 division per sphere), the body reduction and the fused reduce + kick;
 * then the forces recomputed, since the floor loop added to fz on every call. */
static void time_body_forces(steps_run *R)
{
  const bench_peak *pk = R->pk;
  const double ns = R->ns;
  bench_stat st;
  bench_row r;
  time_kernel(R, k_walls, &st);
  R->t_sum += st.median;
  make_row(&r, "floor contacts", "sphere", ns, R->thr, &st, 48, 0);
  double t_wsd = ns * (3 / (1e9 * pk->sqrt1) + 1 / (1e9 * pk->div1)) / core_factor(pk, R->thr);
  snprintf(r.limit, sizeof r.limit, "%3.0f%% of sqrt/div bound, %3.0f%% of triad",
           100.0 * t_wsd / st.min, 100.0 * r.gbytes / triad_for(pk, R->thr));
  bench_table_add(R->tab, &r);

  time_kernel(R, k_reduce, &st);
  add_bw_row(R, "body reduce", "sphere", ns, &st, 48 + 88 * R->bps);
  time_kernel(R, k_reduce_kick, &st);
  R->t_sum += st.median + R->t_fast;
  add_bw_row(R, "reduce + kick (fused)", "sphere", ns, &st, 48 + 216 * R->bps);
  if (!R->ctx.status) R->ctx.status = osp_sim_refresh(R->ctx.sim);
}

/* phi integration; a bed too thin for the slab gives no row and is not a failure of the
 * benchmark. */
static void time_phi(steps_run *R)
{
  bench_stat st;
  bench_row r;
  int saved = R->ctx.status;
  bench_time(k_phi, &R->ctx, 1, R->c->repeats, 1, &st);
  if (R->ctx.status && !saved) {
    R->ctx.status = OSP_OK;
    osp_error_clear();
    return;
  }
  make_row(&r, "phi integration", "point", (double)R->c->phi_points, R->thr, &st, 0, 0);
  bench_table_add(R->tab, &r);
}

/* A fresh bed from the same template for the whole step: the kernel rows kicked and drifted
 * this one without forces, so it no longer is the settled bed. */
static int fresh_bed(steps_run *R)
{
  osp_sim_destroy(&R->ctx.sim);
  return bench_bed_create(&R->ctx.sim, R->t, R->c->particles, NULL, &R->c->exec, R->c->relax,
                          &R->bi);
}

static void time_whole_step(steps_run *R)
{
  osp_sim *sim = R->ctx.sim;
  const double ns = R->ns;
  long steps = R->c->steps > 0 ? R->c->steps : (long)fmax(5.0, 3e6 / ns);
  bench_stat st;
  bench_row r;
  R->ctx.steps = R->steps = steps;
  memset(sim->timer, 0, sizeof sim->timer);
  memset(sim->calls, 0, sizeof sim->calls);
  R->builds0 = sim->nl->builds;
  bench_perf_region("step", 1);
  bench_time(k_step, &R->ctx, 0, R->c->repeats, 1, &st);
  bench_perf_region("step", 0);
  make_row(&r, "whole step", "sphere-step", ns * steps, R->thr, &st, 0, 0);
  r.sphere_steps_per_second = ns * steps / st.median;
  snprintf(r.limit, sizeof r.limit, "%.3g sphere-steps/s; kernels above sum to %.0f%% of it",
           r.sphere_steps_per_second, 100.0 * R->t_sum * steps / st.median);
  bench_table_add(R->tab, &r);
}

/* The table, the pair-loop speed-up and work, and the step timer table. */
static void print_summary(const steps_run *R)
{
  FILE *out = R->out;
  const double cper = R->cper;
  bench_table_print(R->tab, out);
  fprintf(out, "\nfast pair loop over reference: %.2fx (median of %d side-by-side ratios)\n",
          R->speedup, R->c->repeats);
  fprintf(out, "pair loop work counted (kernels/contact.c), %.1f%% of the listed pairs overlapping, "
               "%.1f%% candidates: per listed pair %.1f add/mul, %.2f sqrt, %.2f div, %.0f bytes\n",
          100.0 * R->cfrac, 100.0 * cper, R->pflops, BENCH_PAIR_SQRT * cper, BENCH_PAIR_DIV * cper,
          R->pbytes);
  fprintf(out, "whole step: %ld samples x %ld steps, %ld neighbour rebuilds; step timer table:\n",
          (long)R->c->repeats, R->steps, R->ctx.sim->nl->builds - R->builds0);
  osp_sim_print_timers(R->ctx.sim, out);
}

int bench_steps_run(const bench_steps_config *c, const bench_template *t, const bench_peak *pk,
                    bench_table *tab, FILE *out)
{
  if (c->threads > 0) bench_set_threads(c->threads);
  steps_run R = {.c = c, .t = t, .pk = pk, .tab = tab, .out = out, .thr = bench_threads()};
  osp_sim *sim = NULL;
  OSP_TRY(bench_bed_create(&sim, t, c->particles, NULL, &c->exec, c->relax, &R.bi));
  R.ctx = (step_ctx){sim, &t->shape, 1.0, c->phi_points, 1, OSP_OK};
  R.ns = sim->sys->nsph;
  R.nb = sim->sys->nbody;
  R.bps = R.nb / R.ns; /* bodies per sphere */
  print_bed(&R);
  time_cells(&R);
  time_list(&R);
  time_pair_forces(&R);
  time_integration(&R);
  time_body_forces(&R);
  time_phi(&R);
  int status = R.ctx.status ? R.ctx.status : fresh_bed(&R);
  if (!status) {
    time_whole_step(&R);
    print_summary(&R);
    status = R.ctx.status;
    if (!status) status = osp_sim_check(R.ctx.sim, 0.1);
  }
  osp_sim_destroy(&R.ctx.sim);
  return status;
}
