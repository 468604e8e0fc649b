/** \file sim.c  The step loop (see sim.h) with its timers. */
#include "ospack/sim.h"

#include "ospack/contact.h"
#include "ospack/error.h"
#include "ospack/morton.h"
#include "ospack/rigid.h"
#include "ospack/timer.h"

#include <math.h>
#include <sched.h>
#include <stdatomic.h>
#include <stdlib.h>
#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define OSP_PAUSE() _mm_pause()
#else
#define OSP_PAUSE() ((void)0)
#endif
#ifdef _OPENMP
#include <omp.h>
#endif

const char *const osp_timer_names[OSP_T_COUNT] = {
    "step", "  kick+drift+spheres", "  step barrier", "  neighbour list", "  candidate scan",
    "  morton sort", "  pair forces", "  wall forces", "  reduce+kick"};

#ifdef OSP_NTIMING
#define TIMER_START(sim, t)
#define TIMER_STOP(sim, t) ((void)0)
#else
#define TIMER_START(sim, t) double t0_##t = osp_wtime()
#define TIMER_STOP(sim, t)                                                                     \
  do {                                                                                         \
    (sim)->timer[t] += osp_wtime() - t0_##t;                                                   \
    (sim)->calls[t]++;                                                                         \
  } while (0)
#endif

/* The positions displacements are measured from (the last candidate scan). */
static void mark_positions(osp_system *s)
{
  for (int i = 0; i < s->nsph; i++) {
    s->x0[i] = s->x[i];
    s->y0[i] = s->y[i];
    s->z0[i] = s->z[i];
  }
}

static int rebuild(osp_sim *sim)
{
  osp_system *s = sim->sys;
  if (s->par.sort_every > 0 && sim->builds_since_sort >= s->par.sort_every) {
    TIMER_START(sim, OSP_T_SORT);
    OSP_TRY(osp_cells_bin(sim->cells, s->x, s->y, s->z, s->nsph));
    OSP_TRY(osp_morton_sort(s, sim->cells));
    sim->builds_since_sort = 0;
    TIMER_STOP(sim, OSP_T_SORT);
  }
  TIMER_START(sim, OSP_T_NEIGH);
  OSP_TRY(osp_neigh_build(sim->nl, sim->cells, s->x, s->y, s->z, s->r, s->body, s->nsph,
                          sim->exec.par_min));
  OSP_TRY(osp_contact_candidates(s, sim->nl, sim->plan, sim->skin2, &sim->exec));
  mark_positions(s);
  sim->moved = 0.0;
  sim->scan_step = s->step;
  sim->scans++;
  sim->scan_id = sim->plan->nscan;
  sim->builds_since_sort++;
  TIMER_STOP(sim, OSP_T_NEIGH);
  return OSP_OK;
}

/* Candidate skin for the next epoch, from the fastest sphere of the last one (it moved d in
 * `steps` steps): wide enough that the next epoch lasts about OSP_SCAN_STEPS steps at that
 * speed, between OSP_SKIN2_MIN_FRAC and OSP_SKIN2_FRAC of the list skin.  A settled bed gets the
 * narrowest (fewest candidates, rare rescans), a pour a wider one. */
static double next_skin2(const osp_sim *sim, double d, long steps)
{
  const double skin = sim->sys->par.skin, lo = OSP_SKIN2_MIN_FRAC * skin, hi = OSP_SKIN2_FRAC * skin;
  const double want = 2.0 * d / (double)(steps > 0 ? steps : 1) * OSP_SCAN_STEPS;
  return want < lo ? lo : (want > hi ? hi : want);
}

/* Rescan the candidates from the list (the spheres moved skin2/2 since the last scan). */
static int rescan(osp_sim *sim, double moved)
{
  TIMER_START(sim, OSP_T_SCAN);
  OSP_TRY(osp_contact_candidates(sim->sys, sim->nl, sim->plan, sim->skin2, &sim->exec));
  mark_positions(sim->sys);
  sim->moved = moved;
  sim->scan_step = sim->sys->step;
  sim->scans++;
  sim->scan_id = sim->plan->nscan;
  TIMER_STOP(sim, OSP_T_SCAN);
  return OSP_OK;
}

/* Pair and wall forces on the spheres (the body reduction is the caller's), right after a
 * rebuild or rescan. */
static int sphere_forces(osp_sim *sim)
{
  osp_system *s = sim->sys;
  TIMER_START(sim, OSP_T_FORCE);
  if (sim->exec.use_ref) osp_contact_forces_ref(s, sim->nl);
  else OSP_TRY(osp_contact_forces_cached(s, sim->nl, sim->plan, &sim->exec));
  TIMER_STOP(sim, OSP_T_FORCE);
  TIMER_START(sim, OSP_T_WALL);
  osp_contact_walls(s, &sim->exec);
  TIMER_STOP(sim, OSP_T_WALL);
  return OSP_OK;
}

int osp_sim_refresh(osp_sim *sim)
{
  osp_system_update_spheres(sim->sys, &sim->exec);
  OSP_TRY(rebuild(sim));
  OSP_TRY(sphere_forces(sim));
  TIMER_START(sim, OSP_T_REDUCE);
  osp_rigid_reduce(sim->sys, &sim->exec);
  TIMER_STOP(sim, OSP_T_REDUCE);
  return OSP_OK;
}

int osp_sim_create(osp_sim **out, osp_system *sys, const osp_exec *ex)
{
  *out = NULL;
  osp_exec exec;
  if (ex) exec = *ex;
  else osp_exec_defaults(&exec);
  if (!(exec.repart_every > 0) || !(exec.repart_tol >= 0.0) || exec.par_min < 0)
    return OSP_ERROR(OSP_EINVAL, "execution settings out of range: repart_every %ld (must be > 0), "
                                 "repart_tol %g (must be >= 0), par_min %d (must be >= 0)",
                     exec.repart_every, exec.repart_tol, exec.par_min);
  osp_sim *sim = calloc(1, sizeof *sim);
  if (!sim) return OSP_ERROR(OSP_ENOMEM, "out of memory for the simulation");
  sim->sys = sys;
  sim->exec = exec;
  if (!(sys->par.skin > 0)) sys->par.skin = 0.2 * sys->rmax;
  sim->skin2 = OSP_SKIN2_FRAC * sys->par.skin;
  double rcut = 2.0 * sys->rmax + sys->par.skin;
  int st = osp_cells_plan(&sim->cells, sys->lx, sys->ly, sys->periodic, rcut);
  if (!st) st = osp_neigh_create(&sim->nl, sys->par.skin);
  if (!st) st = osp_pairplan_create(&sim->plan);
  sim->builds_since_sort = sys->par.sort_every; /* sort at the first build */
  if (!st) st = osp_sim_refresh(sim);
  if (st) {
    sim->sys = NULL; /* the caller keeps sys on failure */
    osp_sim_destroy(&sim);
    return st;
  }
  *out = sim;
  return OSP_OK;
}

osp_system *osp_sim_release(osp_sim **simp)
{
  osp_sim *sim = *simp;
  if (!sim) return NULL;
  osp_system *s = sim->sys;
  sim->sys = NULL;
  osp_sim_destroy(simp);
  return s;
}

void osp_sim_destroy(osp_sim **simp)
{
  osp_sim *sim = *simp;
  if (!sim) return;
  free(sim->slot);
  free(sim->busy);
  osp_system_destroy(&sim->sys);
  osp_cells_destroy(&sim->cells);
  osp_neigh_destroy(&sim->nl);
  osp_pairplan_destroy(&sim->plan);
  free(sim);
  *simp = NULL;
}

/* A rebuild failed because the system blew up: name the step and the worst body. */
static int unstable_report(const osp_sim *sim, const char *what)
{
  const osp_system *s = sim->sys;
  int worst = 0;
  double wz = -1.0;
  for (int b = 0; b < s->nbody; b++) {
    double az = isfinite(s->Z[b]) && isfinite(s->VZ[b]) ? fabs(s->Z[b]) : INFINITY;
    if (az > wz) {
      wz = az;
      worst = b;
    }
  }
  return OSP_ERROR(OSP_EUNSTABLE, "the simulation blew up at step %lld (%s): body %d is at z = %g m",
                   (long long)s->step, what, s->id[worst], s->Z[worst]);
}

/* pause instructions a thread spins at the team barrier before it yields its CPU between
 * looks (~30 us on Zen; a descheduled partner then gets the CPU back at once); none when the
 * team has more threads than the machine has CPUs */
#ifndef OSP_BARRIER_SPIN
#define OSP_BARRIER_SPIN 2000
#endif

/* A sense-reversing barrier for the step loop's team.  libgomp's passive barrier puts the
 * early thread to sleep in the kernel, and waking it costs more than a short wait (on a
 * virtual machine, an interrupt to a halted vCPU: 7 against 5 s for a 2,700-sphere pour on
 * two threads); spinning without end (OMP_WAIT_POLICY=active) starves a descheduled partner
 * on a shared machine.  This one spins briefly, then yields.  The release on arrival and the
 * acquire on leaving order every write of the step before every read after it, as
 * `omp barrier` does. */
typedef struct team_barrier {
  atomic_int count; //!< threads arrived in this round
  atomic_int sense; //!< flips when the last one arrives
} team_barrier;

static void team_wait(team_barrier *b, int team, int *local, long spin)
{
  const int sense = !*local;
  *local = sense;
  if (atomic_fetch_add_explicit(&b->count, 1, memory_order_acq_rel) == team - 1) {
    atomic_store_explicit(&b->count, 0, memory_order_relaxed);
    atomic_store_explicit(&b->sense, sense, memory_order_release);
    return;
  }
  for (long k = 0; atomic_load_explicit(&b->sense, memory_order_acquire) != sense; k++) {
    if (k < spin) OSP_PAUSE();
    else sched_yield();
  }
}

/* What a team running steps shares. */
typedef struct team_run {
  osp_sim *sim;
  long n;          //!< steps asked of the team
  long done;       //!< steps it completed
  int refresh;     //!< it stopped after the sphere update of step `done`: 1 refresh the lists, 2 deal the candidates out again (the threads' speeds moved), then its forces
  double d2;       //!< the largest squared displacement then
  double t_step;   //!< start of that step (its timer)
  double *slot;    //!< [4 team] each thread's largest squared displacement, then its busy time, by the step's parity
  int64_t step0;   //!< the system's step when the team began
  team_barrier bar; //!< the step's barrier
} team_run;

/* Whether the busy times bt of a team of `team` (each thread's since the last rebalance)
 * differ per share of the work by more than sim->exec.repart_tol, a share being the speed the
 * current split was made with. */
static int imbalanced(const osp_sim *sim, const double *bt, int team)
{
  double lo = INFINITY, hi = 0.0;
  for (int t = 0; t < team; t++) {
    const double u = bt[t] / osp_pairplan_speed(sim->plan, team, t);
    lo = u < lo ? u : lo;
    hi = u > hi ? u : hi;
  }
  return lo > 0.0 && hi > (1.0 + sim->exec.repart_tol) * lo;
}

/* Steps on thread t of a team of `team` threads (team 1: one thread, no OpenMP construct at
 * all).  Thread t owns the spheres [s0, s1) of the pair loop's thread plan and their bodies
 * [b0, b1): it integrates them, updates their spheres and computes their forces.  The only
 * reads of another thread's data are the pair loop's of the packed rows (and the maximum
 * displacement of each thread), so one barrier a step suffices when the steps alternate
 * between two sets of rows and two sets of slots: step k + 2 overwrites what step k wrote
 * only after the barrier of step k + 1, which every thread reaches after its step-k pair
 * loop.  Without the second set of rows (the portable loop reads the arrays) a second barrier
 * keeps the arrays from moving while they are read.  Every decision uses values all threads
 * see alike (the slots, the step count from step0), so all take the same branch.  Timers
 * are thread 0's. */
/* One thread's part of a team run: its spheres [s0, s1) and bodies [b0, b1), the pair loop's
 * packed rows (two sets with two or more threads, used in alternate steps: then one barrier a
 * step), its barrier state and its busy time. */
typedef struct team_member {
  int t, team, lead;
  int s0, s1, b0, b1;
  double *rows0, *rows1;
  int one_barrier;
  int sense;
  long spin;
  double *busy, t_mark;
} team_member;

static void member_init(team_member *m, const team_run *r, int t, int team)
{
  const osp_sim *sim = r->sim;
  const osp_system *s = sim->sys;
  const osp_pairplan *plan = sim->plan;
  m->t = t;
  m->team = team;
  m->lead = t == 0;
  m->s0 = 0;
  m->s1 = s->nsph;
  if (team > 1) {
    m->s0 = plan->split[t];
    m->s1 = plan->split[t + 1];
  }
  m->b0 = m->s0 < s->nsph ? s->body[m->s0] : s->nbody;
  m->b1 = m->s1 < s->nsph ? s->body[m->s1] : s->nbody;
  m->rows0 = m->rows1 = NULL;
#ifdef __AVX512F__
  if (sim->exec.contact_packed && !sim->exec.use_ref && plan->cap_pk >= s->nsph) {
    m->rows0 = plan->pk;
    m->rows1 = team > 1 ? plan->pk2 : NULL;
  }
#endif
  m->one_barrier = m->rows1 != NULL;
  m->sense = 0;
  m->spin = OSP_BARRIER_SPIN; /* more threads than CPUs: a spinning thread holds a CPU a
                               * working one needs, so yield at once */
#ifdef _OPENMP
  if (team > omp_get_num_procs()) m->spin = 0;
#endif
  m->busy = team > 1 ? sim->busy + t : NULL;
  m->t_mark = osp_wtime();
}

/* Wait for the team, the wait not counted as busy time. */
static void member_wait(team_member *m, team_run *r)
{
  *m->busy += osp_wtime() - m->t_mark;
  team_wait(&r->bar, m->team, &m->sense, m->spin);
  m->t_mark = osp_wtime();
}

/* Kick, drift, rotate and update the spheres, chunk by chunk of bodies (rigid.h); each thread's
 * largest squared displacement goes to its slot. */
static void move_bodies(team_run *r, const team_member *m, double *rows, double *slot)
{
  osp_sim *sim = r->sim;
  osp_system *s = sim->sys;
  const double dt = s->dt, half = 0.5 * s->dt;
  TIMER_START(sim, OSP_T_DRIFT);
  slot[m->t] = osp_rigid_kick_drift_update_range(s, &sim->exec, half, dt, m->b0, m->b1, rows, half);
  if (m->lead) TIMER_STOP(sim, OSP_T_DRIFT);
}

/* The team's largest squared displacement, every thread the same (NaN included), after the
 * step's barrier; each thread's busy time goes to its slot for the balance. */
static double agree_displacement(team_run *r, team_member *m, double *slot)
{
  osp_sim *sim = r->sim;
  double d2 = 0.0;
  TIMER_START(sim, OSP_T_SPHERES);
  if (m->team > 1) {
    *m->busy += osp_wtime() - m->t_mark;
    slot[2 * m->team + m->t] = *m->busy;
    team_wait(&r->bar, m->team, &m->sense, m->spin);
    m->t_mark = osp_wtime();
  }
  for (int u = 0; u < m->team; u++)
    d2 = slot[u] > d2 || slot[u] != slot[u] ? slot[u] : d2;
  if (m->lead) TIMER_STOP(sim, OSP_T_SPHERES);
  return d2;
}

/* Whether step k must stop the team before its forces: 1 when the lists must be refreshed (a
 * sphere moved half the candidate skin, a NaN, lists changed behind the simulation's back, or
 * a long quiet epoch that a narrower skin would serve), 2 when the threads' speeds moved
 * enough to deal the candidates out again; 0 to go on.  Every thread decides alike. */
static int must_stop(const team_run *r, const team_member *m, long k, double d2, const double *slot)
{
  const osp_sim *sim = r->sim;
  const osp_pairplan *plan = sim->plan;
  const double half2 = 0.5 * sim->skin2;
  const int foreign = plan->nscan != sim->scan_id || plan->cbuild != sim->nl->builds;
  const long quiet = r->step0 + k + 1 - sim->scan_step; /* s->step is the lead's to advance */
  const int narrow = quiet >= 4 * OSP_SCAN_STEPS && next_skin2(sim, sqrt(d2), quiet) < 0.5 * sim->skin2;
  const int stale = sqrt(d2) > half2 || !(d2 == d2) || foreign || narrow;
  if (stale) return 1;
  const int team = m->team;
  const long every = sim->exec.repart_every;
  const int repart = team > 1 && r->n - k > every && (k + 1) % every == 0 &&
                     imbalanced(sim, slot + 2 * team, team);
  return repart ? 2 : 0;
}

/* Pair and floor forces on the thread's spheres. */
static void contact_forces(team_run *r, const team_member *m, double *rows)
{
  osp_sim *sim = r->sim;
  osp_system *s = sim->sys;
  {
    TIMER_START(sim, OSP_T_FORCE);
    if (sim->exec.use_ref) osp_contact_forces_ref(s, sim->nl); /* team 1 only */
    else osp_contact_forces_team(s, sim->plan, &sim->exec, m->t, m->team, rows);
    if (m->lead) TIMER_STOP(sim, OSP_T_FORCE);
  }
  {
    TIMER_START(sim, OSP_T_WALL);
    osp_contact_walls_range(s, m->s0, m->s1);
    if (m->lead) TIMER_STOP(sim, OSP_T_WALL);
  }
}

/* The bodies' forces and torques from their spheres, and the second half kick; with one set of
 * rows the step's second barrier. */
static void reduce_kick(team_run *r, team_member *m)
{
  osp_sim *sim = r->sim;
  osp_system *s = sim->sys;
  TIMER_START(sim, OSP_T_REDUCE);
  osp_rigid_reduce_kick_range(s, &sim->exec, 0.5 * s->dt, m->b0, m->b1);
  if (m->team > 1 && !m->one_barrier) member_wait(m, r);
  if (m->lead) TIMER_STOP(sim, OSP_T_REDUCE);
}

/* r->n steps by one thread of a team of `team` (t = 0 leads): move, agree on the displacement,
 * stop for a refresh or a rebalance, forces, reduce and kick. */
static void run_team(team_run *r, int t, int team)
{
  osp_sim *sim = r->sim;
  osp_system *s = sim->sys;
  team_member m;
  member_init(&m, r, t, team);
  for (long k = 0; k < r->n; k++) {
    double *rows = (k & 1) && m.rows1 ? m.rows1 : m.rows0;
    double *slot = r->slot + (m.one_barrier ? (k & 1) * team : 0);
    const double t_step = osp_wtime();
    move_bodies(r, &m, rows, slot);
    const double d2 = agree_displacement(r, &m, slot);
    const int why = must_stop(r, &m, k, d2, slot);
    if (why) { /* every thread takes the same branch */
      if (m.lead) {
        r->refresh = why;
        r->d2 = d2;
        r->done = k;
        r->t_step = t_step;
      }
      return;
    }
    contact_forces(r, &m, rows);
    reduce_kick(r, &m);
    if (m.lead) {
      s->step++;
#ifndef OSP_NTIMING
      sim->timer[OSP_T_STEP] += osp_wtime() - t_step;
      sim->calls[OSP_T_STEP]++;
#endif
    }
  }
  if (m.busy) *m.busy += osp_wtime() - m.t_mark;
  if (m.lead) {
    r->refresh = 0;
    r->done = r->n;
  }
}

/* team steps a speed measurement needs before it moves the split */
#define OSP_BALANCE_STEPS 20

/* The threads' speeds for the pair loop's next plan (contact.c splits the work in proportion
 * to them), from the time each thread of the team worked, its barrier waits excluded, on its
 * share since the last rebalance: on two vCPUs that do not deliver equal speed (one of them
 * shared with other work, or a core's second hardware thread) equal shares leave one thread
 * waiting at the barrier for 10-35 % of a step.  Half a step towards the measured speeds at a
 * time, within 2x; a change above 2 % re-plans at the scan that follows.  Which thread does
 * what never changes a result. */
static void rebalance(osp_sim *sim, int nt)
{
  osp_pairplan *plan = sim->plan;
  if (nt < 2 || plan->nt != nt || !plan->speed || sim->busy_steps < OSP_BALANCE_STEPS) return;
  double wsum = 0.0, vsum = 0.0;
  int ok = 1;
  for (int t = 0; t < nt; t++) {
    wsum += osp_pairplan_speed(plan, nt, t); /* what the current split was made with */
    ok &= sim->busy[t] > 0.0;
  }
  for (int t = 0; ok && t < nt; t++) vsum += osp_pairplan_speed(plan, nt, t) / sim->busy[t]; /* share / time */
  for (int t = 0; ok && t < nt; t++) {
    const double old = osp_pairplan_speed(plan, nt, t) * nt / wsum;
    const double v = osp_pairplan_speed(plan, nt, t) / sim->busy[t] * nt / vsum;
    double w = 0.5 * (old + v);
    w = w < 0.5 ? 0.5 : (w > 2.0 ? 2.0 : w);
    if (fabs(w - old) > 0.02 * old) plan->dirty = 1;
    plan->speed[t] = w; /* the later threads' old speeds are not this entry */
  }
  if (ok) plan->speed_nt = nt;
  for (int t = 0; t < nt; t++) sim->busy[t] = 0.0;
  sim->busy_steps = 0;
}

int osp_sim_run(osp_sim *sim, long n)
{
  osp_system *s = sim->sys;
  const double half = 0.5 * s->dt;
  long done = 0;
  /* a plan made for another thread count (the caller changed it since the last scan):
   * rebuild, so that the run uses the threads it was given */
  if (!sim->exec.use_ref && sim->plan->nt != osp_contact_team_size(s->nsph, sim->exec.par_min)) {
    int st = rebuild(sim);
    if (!st) st = sphere_forces(sim);
    if (st) return st;
    TIMER_START(sim, OSP_T_REDUCE);
    osp_rigid_reduce(s, &sim->exec);
    TIMER_STOP(sim, OSP_T_REDUCE);
  }
  while (done < n) {
    const osp_pairplan *plan = sim->plan;
    /* the team of the pair loop's current plan; one thread when it is stale or absent */
    int nt = plan->nt > 1 && plan->build == sim->nl->builds && !sim->exec.use_ref ? plan->nt : 1;
    if (2 * nt > sim->cap_slot) {
      free(sim->slot);
      free(sim->busy);
      sim->slot = calloc(4 * (size_t)nt, sizeof *sim->slot);
      sim->busy = calloc(2 * (size_t)nt, sizeof *sim->busy);
      sim->cap_slot = sim->slot && sim->busy ? 2 * nt : 0;
      sim->busy_steps = 0;
      if (!sim->cap_slot) nt = 1;
    }
    double one = 0.0;
    team_run r = {sim, n - done, 0, 0, 0.0, 0.0, nt > 1 ? sim->slot : &one, s->step, {0, 0}};
    if (nt > 1) {
#pragma omp parallel num_threads(nt)
      {
#ifdef _OPENMP
        const int t = omp_get_thread_num();
        if (omp_get_num_threads() == nt) run_team(&r, t, nt);
        else if (t == 0) run_team(&r, 0, 1); /* a smaller team than asked: one thread */
#endif
      }
    } else run_team(&r, 0, 1);
    done += r.done;
    if (nt > 1) sim->busy_steps += r.done;
    rebalance(sim, nt); /* used by the next plan: this run's next scan, or the next run's */
    if (!r.refresh) break;
    int st;
    if (r.refresh == 2) { /* the new speeds, on the same candidates: nothing else moves */
      st = osp_contact_repartition(s, sim->nl, sim->plan);
      sim->reparts++;
    } else {
      /* a refresh in the middle of step `done`: rescan the candidates, or rebuild the list
       * when the displacements since its build may have reached (skin - skin2)/2 */
      const double d2 = r.d2, d = sqrt(d2);
      const int foreign = plan->nscan != sim->scan_id || plan->cbuild != sim->nl->builds;
      if (d2 == d2 && !foreign) sim->skin2 = next_skin2(sim, d, s->step + 1 - sim->scan_step);
      const double build_lim = 0.5 * (s->par.skin - sim->skin2);
      st = d2 == d2 && !foreign && sim->moved + d <= build_lim ? rescan(sim, sim->moved + d) : rebuild(sim);
    }
    if (st == OSP_EUNSTABLE) {
      char why[512];
      snprintf(why, sizeof why, "%s", osp_error_message());
      return unstable_report(sim, why);
    }
    if (st) return st;
    OSP_TRY(sphere_forces(sim));
    {
      TIMER_START(sim, OSP_T_REDUCE);
      osp_rigid_reduce_kick(s, &sim->exec, half);
      TIMER_STOP(sim, OSP_T_REDUCE);
    }
    s->step++;
#ifndef OSP_NTIMING
    sim->timer[OSP_T_STEP] += osp_wtime() - r.t_step;
    sim->calls[OSP_T_STEP]++;
#endif
    done++;
  }
  return OSP_OK;
}

int osp_sim_check(const osp_sim *sim, double max_overlap)
{
  return osp_sim_check_overlap(sim, max_overlap, NULL);
}

int osp_sim_check_overlap(const osp_sim *sim, double max_overlap, double *deepest)
{
  const osp_system *s = sim->sys;
  for (int b = 0; b < s->nbody; b++) {
    double v[] = {s->X[b], s->Y[b], s->Z[b], s->VX[b], s->VY[b], s->VZ[b],
                  s->Lb1[b], s->Lb2[b], s->Lb3[b], s->q0[b]};
    for (unsigned k = 0; k < sizeof v / sizeof v[0]; k++)
      if (!isfinite(v[k]))
        return OSP_ERROR(OSP_EUNSTABLE, "body %d has a non-finite state at step %lld", s->id[b],
                         (long long)s->step);
  }
  int where = -1;
  double ov = osp_contact_max_overlap(s, sim->nl, &where);
  if (deepest) *deepest = ov;
  if (ov > max_overlap)
    return OSP_ERROR(OSP_EUNSTABLE,
                     "body %d overlaps by %.3g of a sphere radius at step %lld (limit %.3g): "
                     "the time step is too large or the stiffness too low",
                     where >= 0 ? s->id[s->body[where]] : -1, ov, (long long)s->step, max_overlap);
  return OSP_OK;
}

void osp_sim_print_timers(const osp_sim *sim, FILE *fp)
{
  double step = sim->timer[OSP_T_STEP];
  double ss = (double)sim->calls[OSP_T_STEP] * sim->sys->nsph;
  fprintf(fp, "%-20s %10s %12s %8s %14s\n", "timer", "calls", "total [s]", "% step",
          "ns/sphere-step");
  for (int t = 0; t < OSP_T_COUNT; t++)
    fprintf(fp, "%-20s %10ld %12.4f %8.2f %14.3f\n", osp_timer_names[t], sim->calls[t],
            sim->timer[t], step > 0 ? 100.0 * sim->timer[t] / step : 0.0,
            ss > 0 ? 1e9 * sim->timer[t] / ss : 0.0);
}
