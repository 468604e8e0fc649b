/** \file cmd_pour.c  `ospack pour`: one packing (or K replicas) and its phi. */
#include "cli.h"
#include "commands.h"
#include "jsonout.h"
#include "pour_arg.h"
#include "replica.h"
#include "shape_arg.h"

#include "ospack/config.h"
#include "ospack/error.h"
#include "ospack/fileio.h"
#include "ospack/lammps_data.h"
#include "ospack/pour.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#ifdef _OPENMP
#include <omp.h>
#endif

static const char *CMD = "pour";

static void progress_line(void *ctx, double t, double ke, double h, double sps)
{
  (void)ctx;
  fprintf(stderr, "\r  t = %7.4f s   KE/particle = %9.3e J   bed height = %7.2f mm   %8.0f steps/s ",
          t, ke, 1e3 * h, sps);
  fflush(stderr);
}

/* --write-initial: the inserted column, before the first step, as LAMMPS input (lammps_data.h) */
typedef struct initial_ctx {
  const char *prefix; //!< PREFIX.data, PREFIX.rigid
  const char *shape;  //!< shape name for the comment line
  uint64_t seed;
} initial_ctx;

static int write_initial(void *ctx, const osp_system *s)
{
  const initial_ctx *c = ctx;
  char comment[512];
  snprintf(comment, sizeof comment,
           "ospack pour initial column: %d x %s, seed %llu, dt %.9e s, at rest", s->nbody,
           c->shape, (unsigned long long)c->seed, s->dt);
  return osp_lammps_data_write(s, c->prefix, comment);
}

static json_t *result_json(const osp_pour_result *r, unsigned long long seed)
{
  json_t *o = json_pack("{s:f, s:s, s:f, s:f, s:f, s:f, s:i, s:f, s:I, s:I, s:I, s:f, s:f, s:f}",
                        "stiffness", r->stiffness,
                        "stiffness_by", osp_stiffness_by_names[r->stiffness_by], "v_design",
                        r->v_design, "overlap_impact_expected", r->overlap_impact,
                        "overlap_static_expected", r->overlap_static, "overlap_deepest",
                        r->overlap_seen, "layers", r->layers, "t_quench", r->t_quench,
                        "quench_steps", (json_int_t)r->quench_steps, "fire_looks",
                        (json_int_t)r->fire_looks, "fire_stops", (json_int_t)r->fire_stops,
                        "dt_min", r->dt_min, "dt_max", r->dt_max, "column_stretch",
                        r->column_stretch);
  json_t *p = json_pack("{s:I, s:f, s:f, s:f, s:[f,f,f], s:f, s:f, s:f, s:f, s:i, s:i, s:I, s:b, s:s,"
                   " s:f, s:f, s:f, s:f, s:f, s:f, s:f, s:f, s:I}",
                   "seed", (json_int_t)seed, "phi", r->phi.phi, "phi_err", r->phi.phi_err,
                   "phi_com", r->phi.phi_com, "phi_thirds", r->phi.third[0], r->phi.third[1],
                   r->phi.third[2], "z_surface", r->phi.z_surface, "slab_lo", r->phi.z_lo,
                   "slab_hi", r->phi.z_hi, "d", r->phi.d, "particles", r->particles, "spheres",
                   r->spheres, "steps", (json_int_t)r->steps, "settled", r->settled,
                   "stop", osp_stop_names[r->stop],
                   "sim_time", r->sim_time, "dt", r->dt, "t_fall", r->t_fall, "ke_per_particle",
                   r->ke_per_particle, "ke_threshold", r->ke_threshold,
                   "wall_seconds", r->wall_seconds, "sphere_steps_per_second",
                   r->sphere_steps_per_second, "box", r->box, "neighbour_builds",
                   (json_int_t)r->neighbour_builds);
  json_object_update(p, o);
  json_decref(o);
  return p;
}

static int write_profile(const osp_sim *sim, double d, const char *path)
{
  double *z = NULL, *phi = NULL;
  int nb = 0;
  if (osp_phi_profile(sim->sys, 0.1 * d, 20000, &z, &phi, &nb)) {
    cli_error(CMD, "%s", osp_error_message());
    return 1;
  }
  osp_afile af;
  int bad = osp_afile_open(&af, path);
  if (!bad) {
    fprintf(af.fp, "z_m,z_over_d,phi\n");
    for (int b = 0; b < nb; b++) fprintf(af.fp, "%.9g,%.6g,%.6f\n", z[b], z[b] / d, phi[b]);
    bad = osp_afile_commit(&af);
  }
  free(z);
  free(phi);
  if (bad) cli_error(CMD, "%s", osp_error_message());
  return bad;
}

/* Everything the command line says. */
typedef struct pour_args {
  shape_arg sa;        //!< the shape
  pour_arg pa;         //!< the pour's physics and protocol
  long replicas;       //!< K pours, seeds S..S+K-1
  long threads;        //!< OpenMP threads (0 = OMP_NUM_THREADS)
  const char *json;    //!< --json FILE
  const char *dump;    //!< --dump FILE
  const char *profile; //!< --profile FILE
  const char *initial; //!< --write-initial PREFIX
  int quiet, timers;
} pour_args;

/* Parse the command line into *a (the pours with the execution settings ex) and check it: 0,
 * -1 after --help, else the number of problems (each printed). */
static int parse(int argc, char **argv, const osp_exec *ex, pour_args *a)
{
  *a = (pour_args){.replicas = 1};
  shape_arg_defaults(&a->sa);
  pour_arg_defaults(&a->pa, ex);
  cli_opt opts[SHAPE_ARG_NOPTS + POUR_ARG_NOPTS + 8];
  int nopts = 0;
  shape_arg_options(&a->sa, opts);
  nopts += SHAPE_ARG_NOPTS;
  pour_arg_options(&a->pa, opts + nopts);
  nopts += POUR_ARG_NOPTS;
  const cli_opt more[] = {
      {"replicas", 'K', CLI_INT, &a->replicas, 1, 10000, "K", "pours with seeds S..S+K-1 [1]", 0},
      {"threads", 't', CLI_INT, &a->threads, 0, 1024, "T", "OpenMP threads (0 = OMP_NUM_THREADS) [0]", 0},
      {"json", 0, CLI_STRING, &a->json, 1, 0, "FILE", "write the results as JSON", 0},
      {"dump", 0, CLI_STRING, &a->dump, 1, 0, "FILE", "write the final packing (LAMMPS dump text)", 0},
      {"profile", 0, CLI_STRING, &a->profile, 1, 0, "FILE", "write phi(z) as CSV", 0},
      {"write-initial", 0, CLI_STRING, &a->initial, 1, 0, "PREFIX",
       "write the inserted column (before the first step) as LAMMPS input: PREFIX.data and the "
       "fix rigid/small infile PREFIX.rigid (first replica)", 0},
      {"timers", 0, CLI_FLAG, &a->timers, 0, 0, NULL, "print the step timer table", 0},
      {"quiet", 'q', CLI_FLAG, &a->quiet, 0, 0, NULL, "no progress line", 0},
  };
  for (unsigned k = 0; k < sizeof more / sizeof more[0]; k++) opts[nopts++] = more[k];
  int bad = cli_parse(CMD, argc, argv, 1, opts, nopts, NULL, 0, NULL, "[options]");
  if (bad < 0) return -1;
  bad += pour_arg_finish(CMD, &a->pa);
  if (a->json) bad += output_check(CMD, "json", a->json);
  if (a->dump) bad += output_check(CMD, "dump", a->dump);
  if (a->profile) bad += output_check(CMD, "profile", a->profile);
  if (a->initial) bad += output_check(CMD, "write-initial", a->initial);
  return bad;
}

/* The K pours and their results. */
typedef struct pour_set {
  osp_shape shape;         //!< the particle
  osp_params par;          //!< the physics
  osp_pour_config cfg;     //!< the protocol (particles resolved); replica k gets seed + k
  long seed;               //!< seed of the first replica
  int K;                   //!< replicas
  int nthr;                //!< OpenMP threads
  int outer;               //!< replicas poured at once
  osp_pour_result *res;    //!< [K]
  int *status;             //!< [K] osp_pour_run's status
  char (*msg)[1024];       //!< [K] its message
  osp_sim *keep;           //!< the first replica's system, when an output needs it
} pour_set;

static void set_free(pour_set *p)
{
  osp_sim_destroy(&p->keep);
  free(p->res);
  free(p->status);
  free(p->msg);
}

/* The shape, the threads, the particle count; the header line; the result arrays.  0 or 1
 * (problem printed). */
static int setup(const pour_args *a, pour_set *p)
{
  p->par = a->pa.par;
  p->cfg = a->pa.cfg;
  p->seed = a->pa.seed;
  shape_arg sa = a->sa;
  if (shape_arg_build(CMD, &sa, &p->shape)) return 1;
#ifdef _OPENMP
  if (a->threads > 0) omp_set_num_threads((int)a->threads);
  p->nthr = omp_get_max_threads();
#else
  p->nthr = 1;
#endif
  const int K = p->K = (int)a->replicas, nthr = p->nthr;
  p->outer = K > 1 ? (K < nthr ? K : nthr) : 1;
  osp_pour_config *cfg = &p->cfg;
  if (!a->quiet && isatty(2) && p->outer == 1) cfg->progress = progress_line;
  cfg->particles = osp_pour_particles(&p->shape, &p->par, cfg);
  cfg->bed_d = 0.0;
  char stiff[64];
  if (cfg->stiffness > 0) snprintf(stiff, sizeof stiff, "E x %g", cfg->stiffness);
  else snprintf(stiff, sizeof stiff, "E chosen per pour");
  printf("ospack pour: %s (%d sphere%s), %d particles, %d replica%s, %d thread%s, %s insertion, %s\n",
         p->shape.name, p->shape.n, p->shape.n > 1 ? "s" : "", cfg->particles, K, K > 1 ? "s" : "",
         nthr, nthr > 1 ? "s" : "", cfg->insert == OSP_INSERT_RAIN ? "rain" : "column", stiff);
  fflush(stdout);
  p->res = calloc((size_t)K, sizeof *p->res);
  p->status = calloc((size_t)K, sizeof *p->status);
  p->msg = calloc((size_t)K, sizeof *p->msg);
  if (!p->res || !p->status || !p->msg) {
    cli_error(CMD, "out of memory");
    return 1;
  }
  return 0;
}

/* The K pours, `outer` at once; the first keeps its system when --dump, --profile or --timers
 * need it, and writes --write-initial. */
static void run_pours(const pour_args *a, pour_set *p)
{
  const osp_shape *shape = &p->shape;
#pragma omp parallel for num_threads(p->outer) schedule(dynamic)
  for (int k = 0; k < p->K; k++) {
    osp_pour_config c = p->cfg;
    c.seed = (uint64_t)p->seed + (uint64_t)k;
    osp_sim **kp = (k == 0 && (a->dump || a->profile || a->timers)) ? &p->keep : NULL;
    initial_ctx ic = {a->initial, shape->name, c.seed};
    if (k == 0 && a->initial) {
      c.on_start = write_initial;
      c.on_start_ctx = &ic;
    }
    p->status[k] = osp_pour_run(shape, &p->par, &c, &p->res[k], kp);
    if (p->status[k]) snprintf(p->msg[k], sizeof p->msg[k], "%s", osp_error_message());
  }
  if (p->cfg.progress) fputc('\n', stderr);
}

/* One line on stderr per failed replica, and the packing of the first when it was poured but
 * could not be measured; the number of failed replicas. */
static int report_failures(const pour_args *a, const pour_set *p)
{
  int failed = 0;
  for (int k = 0; k < p->K; k++)
    if (p->status[k]) {
      cli_error(CMD, "replica %d (seed %lld): %s", k, (long long)(p->seed + k), p->msg[k]);
      failed++;
    }
  /* a packing that was poured but could not be measured is still written */
  if (failed && a->dump && p->keep && !p->res[0].phi_measured) {
    if (osp_pour_write_dump(p->keep, a->dump)) cli_error(CMD, "%s", osp_error_message());
    else fprintf(stderr, "ospack pour: phi was not measured; the packing of seed %lld is in '%s'\n",
                 (long long)p->seed, a->dump);
  }
  return failed;
}

/* phi and phi_com over the replicas: mean and error (the integration bound for one). */
typedef struct pour_means {
  double phi, phi_err, phi_com, phi_com_err;
} pour_means;

static int replica_means(const pour_set *p, pour_means *m)
{
  const int K = p->K;
  double *v = malloc(2 * (size_t)K * sizeof *v);
  if (!v) {
    cli_error(CMD, "out of memory");
    return 1;
  }
  for (int k = 0; k < K; k++) {
    v[k] = p->res[k].phi.phi;
    v[K + k] = p->res[k].phi.phi_com;
  }
  m->phi_err = p->res[0].phi.phi_err;
  m->phi_com_err = 0.0;
  replica_mean_err(v, K, &m->phi, &m->phi_err);
  replica_mean_err(v + K, K, &m->phi_com, &m->phi_com_err);
  free(v);
  return 0;
}

/* Two lines per replica and the summary line on stdout. */
static void print_results(const pour_set *p, const pour_means *m)
{
  const int K = p->K;
  for (int k = 0; k < K; k++) {
    const osp_pour_result *r = &p->res[k];
    printf("seed %-6lld phi = %.4f  phi_com = %.4f  thirds %.4f %.4f %.4f  steps %ld  t = %.3f s  %s  %.1f s  %.3g sphere-steps/s\n",
           (long long)(p->seed + k), r->phi.phi, r->phi.phi_com, r->phi.third[0], r->phi.third[1],
           r->phi.third[2], r->steps, r->sim_time, osp_stop_names[r->stop], r->wall_seconds,
           r->sphere_steps_per_second);
    printf("            E x %.4g (%s: expected overlaps %.3f impact at %.2f m/s, %.3f static, of the "
           "smallest radius; deepest seen %.3f), %d layer%s, dt %.3e s",
           r->stiffness, osp_stiffness_by_names[r->stiffness_by], r->overlap_impact, r->v_design,
           r->overlap_static, r->overlap_seen, r->layers, r->layers > 1 ? "s" : "", r->dt);
    if (r->dt_min < r->dt_max) printf(" (t_c / %.3g; taken %.3e-%.3e s)", p->par.dt_frac, r->dt_min, r->dt_max);
    printf("\n");
    if (r->column_stretch > 1.0)
      printf("            insertion jammed at --column-phi %g: the column %.3gx as tall\n",
             p->cfg.phi_column, r->column_stretch);
  }
  const osp_phi_result *ph = &p->res[0].phi;
  printf("phi = %.4f +- %.4f (%s)   phi_com = %.4f +- %.4f   slab %.2f-%.2f mm, d = %.3f mm\n",
         m->phi, m->phi_err, K > 1 ? "standard error over replicas" : "integration bound",
         m->phi_com, m->phi_com_err, 1e3 * ph->z_lo, 1e3 * ph->z_hi, 1e3 * ph->d);
}

/* --json FILE: the means, the run configuration and every replica.  0 or 1 (problem printed). */
static int write_json(const pour_set *p, const pour_means *m, const char *path)
{
  const int K = p->K;
  const osp_pour_result *r0 = &p->res[0];
  double wall = 0, sps = 0;
  for (int k = 0; k < K; k++) {
    wall += p->res[k].wall_seconds;
    sps += p->res[k].sphere_steps_per_second;
  }
  json_t *reps = json_array();
  for (int k = 0; k < K; k++) json_array_append_new(reps, result_json(&p->res[k], (unsigned long long)(p->seed + k)));
  json_t *proto = json_pack("{s:s, s:f, s:i, s:f, s:f, s:f, s:i, s:f, s:f}", "insert",
                            p->cfg.insert == OSP_INSERT_COLUMN ? "column" : "rain", "dt_frac",
                            p->par.dt_frac, "dt_adapt", p->cfg.dt_adapt, "t_max", p->cfg.t_max,
                            "ke_threshold", p->cfg.ke_threshold, "quench_ke", p->cfg.quench_ke,
                            "quench", p->cfg.quench, "quench_force", p->cfg.quench_force,
                            "fire_tc_frac", p->cfg.fire_tc_frac);
  json_t *o = json_pack("{s:s, s:i, s:f, s:f, s:f, s:f, s:i, s:i, s:I, s:b, s:f, s:f, s:i, s:i,"
                        " s:f, s:f, s:f, s:f, s:f, s:f, s:s, s:s, s:o, s:o}",
                        "shape", p->shape.name, "shape_spheres", p->shape.n, "phi", m->phi, "phi_err",
                        m->phi_err, "phi_com", m->phi_com, "phi_com_err", m->phi_com_err, "particles",
                        r0->particles, "spheres", r0->spheres, "steps", (json_int_t)r0->steps,
                        "settled", r0->settled, "wall_seconds", wall,
                        "sphere_steps_per_second", sps / K, "replicas", K, "threads", p->nthr,
                        "stiffness", r0->stiffness, "E", p->par.E * r0->stiffness, "restitution", p->par.e,
                        "alpha", r0->alpha,
                        "dt", r0->dt, "box", r0->box, "compiler", OSP_COMPILER, "flags",
                        OSP_BUILD_FLAGS, "protocol", proto, "runs", reps);
  int rc = json_write_atomic(CMD, o, path);
  json_decref(o);
  return rc;
}

/* Every replica succeeded: the results on stdout, the timers, and the output files; the exit
 * status. */
static int report(const pour_args *a, const pour_set *p)
{
  pour_means m;
  if (replica_means(p, &m)) return 1;
  print_results(p, &m);
  if (a->timers && p->keep) osp_sim_print_timers(p->keep, stdout);
  int rc = 0;
  if (a->json) rc |= write_json(p, &m, a->json);
  if (a->dump && p->keep && osp_pour_write_dump(p->keep, a->dump)) {
    cli_error(CMD, "%s", osp_error_message());
    rc = 1;
  }
  if (a->profile && p->keep) rc |= write_profile(p->keep, p->shape.d_bounding, a->profile);
  return rc;
}

int cmd_pour(int argc, char **argv, const cli_context *cx)
{
  pour_args a;
  int bad = parse(argc, argv, &cx->exec, &a);
  if (bad < 0) return 0;
  if (bad) return 1;
  if (cx->check_only) return 0; /* the CLI fuzz target: arguments checked, nothing run */
  pour_set p = {0};
  int rc = setup(&a, &p);
  if (!rc) {
    run_pours(&a, &p);
    rc = report_failures(&a, &p) ? 1 : report(&a, &p);
  }
  set_free(&p);
  return rc;
}
