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

int cmd_pour(int argc, char **argv)
{
  shape_arg sa;
  shape_arg_defaults(&sa);
  pour_arg pa;
  pour_arg_defaults(&pa);
  long replicas = 1, threads = 0;
  const char *json = NULL, *dump = NULL, *profile = NULL, *initial = NULL;
  int quiet = 0, timers = 0;
  cli_opt opts[SHAPE_ARG_NOPTS + POUR_ARG_NOPTS + 8];
  int nopts = 0;
  shape_arg_options(&sa, opts);
  nopts += SHAPE_ARG_NOPTS;
  pour_arg_options(&pa, opts + nopts);
  nopts += POUR_ARG_NOPTS;
  const cli_opt more[] = {
      {"replicas", 'K', CLI_INT, &replicas, 1, 10000, "K", "pours with seeds S..S+K-1 [1]", 0},
      {"threads", 't', CLI_INT, &threads, 0, 1024, "T", "OpenMP threads (0 = OMP_NUM_THREADS) [0]", 0},
      {"json", 0, CLI_STRING, &json, 1, 0, "FILE", "write the results as JSON", 0},
      {"dump", 0, CLI_STRING, &dump, 1, 0, "FILE", "write the final packing (LAMMPS dump text)", 0},
      {"profile", 0, CLI_STRING, &profile, 1, 0, "FILE", "write phi(z) as CSV", 0},
      {"write-initial", 0, CLI_STRING, &initial, 1, 0, "PREFIX",
       "write the inserted column (before the first step) as LAMMPS input: PREFIX.data and the "
       "fix rigid/small infile PREFIX.rigid (first replica)", 0},
      {"timers", 0, CLI_FLAG, &timers, 0, 0, NULL, "print the step timer table", 0},
      {"quiet", 'q', CLI_FLAG, &quiet, 0, 0, NULL, "no progress line", 0},
  };
  for (unsigned k = 0; k < sizeof more / sizeof more[0]; k++) opts[nopts++] = more[k];
  int bad = cli_parse(CMD, argc, argv, 1, opts, nopts, NULL, 0, NULL, "[options]");
  if (bad < 0) return 0;
  bad += pour_arg_finish(CMD, &pa);
  if (json) bad += output_check(CMD, "json", json);
  if (dump) bad += output_check(CMD, "dump", dump);
  if (profile) bad += output_check(CMD, "profile", profile);
  if (initial) bad += output_check(CMD, "write-initial", initial);
  if (bad) return 1;
  if (cli_check_only) return 0; /* the CLI fuzz target: arguments checked, nothing run */
  osp_params par = pa.par;
  osp_pour_config cfg = pa.cfg;
  long seed = pa.seed;
  osp_shape shape;
  if (shape_arg_build(CMD, &sa, &shape)) return 1;
#ifdef _OPENMP
  if (threads > 0) omp_set_num_threads((int)threads);
  int nthr = omp_get_max_threads();
#else
  int nthr = 1;
#endif
  int K = (int)replicas;
  int outer = K > 1 ? (K < nthr ? K : nthr) : 1;
  if (!quiet && isatty(2) && outer == 1) cfg.progress = progress_line;
  cfg.particles = osp_pour_particles(&shape, &par, &cfg);
  cfg.bed_d = 0.0;
  char stiff[64];
  if (cfg.stiffness > 0) snprintf(stiff, sizeof stiff, "E x %g", cfg.stiffness);
  else snprintf(stiff, sizeof stiff, "E chosen per pour");
  printf("ospack pour: %s (%d sphere%s), %d particles, %d replica%s, %d thread%s, %s insertion, %s\n",
         shape.name, shape.n, shape.n > 1 ? "s" : "", cfg.particles, K, K > 1 ? "s" : "", nthr,
         nthr > 1 ? "s" : "", cfg.insert == OSP_INSERT_RAIN ? "rain" : "column", stiff);
  fflush(stdout);
  osp_pour_result *res = calloc((size_t)K, sizeof *res);
  int *status = calloc((size_t)K, sizeof *status);
  char (*msg)[1024] = calloc((size_t)K, sizeof *msg);
  osp_sim *keep = NULL;
  if (!res || !status || !msg) {
    cli_error(CMD, "out of memory");
    return 1;
  }
#pragma omp parallel for num_threads(outer) schedule(dynamic)
  for (int k = 0; k < K; k++) {
    osp_pour_config c = cfg;
    c.seed = (uint64_t)seed + (uint64_t)k;
    osp_sim **kp = (k == 0 && (dump || profile || timers)) ? &keep : NULL;
    initial_ctx ic = {initial, shape.name, c.seed};
    if (k == 0 && initial) {
      c.on_start = write_initial;
      c.on_start_ctx = &ic;
    }
    status[k] = osp_pour_run(&shape, &par, &c, &res[k], kp);
    if (status[k]) snprintf(msg[k], sizeof msg[k], "%s", osp_error_message());
  }
  if (cfg.progress) fputc('\n', stderr);
  int failed = 0;
  for (int k = 0; k < K; k++)
    if (status[k]) {
      cli_error(CMD, "replica %d (seed %lld): %s", k, (long long)(seed + k), msg[k]);
      failed++;
    }
  int rc = 0;
  if (failed) {
    rc = 1;
    /* a packing that was poured but could not be measured is still written */
    if (dump && keep && !res[0].phi_measured) {
      if (osp_pour_write_dump(keep, dump)) cli_error(CMD, "%s", osp_error_message());
      else fprintf(stderr, "ospack pour: phi was not measured; the packing of seed %lld is in '%s'\n",
                   (long long)seed, dump);
    }
  } else {
    double wall = 0, sps = 0, *v = malloc(2 * (size_t)K * sizeof *v);
    if (!v) {
      cli_error(CMD, "out of memory");
      osp_sim_destroy(&keep);
      free(res);
      free(status);
      free(msg);
      return 1;
    }
    for (int k = 0; k < K; k++) {
      v[k] = res[k].phi.phi;
      v[K + k] = res[k].phi.phi_com;
      wall += res[k].wall_seconds;
      sps += res[k].sphere_steps_per_second;
    }
    double mean, mc, err = res[0].phi.phi_err, errc = 0.0;
    replica_mean_err(v, K, &mean, &err);
    replica_mean_err(v + K, K, &mc, &errc);
    free(v);
    for (int k = 0; k < K; k++) {
      const osp_pour_result *r = &res[k];
      printf("seed %-6lld phi = %.4f  phi_com = %.4f  thirds %.4f %.4f %.4f  steps %ld  t = %.3f s  %s  %.1f s  %.3g sphere-steps/s\n",
             (long long)(seed + k), r->phi.phi, r->phi.phi_com, r->phi.third[0], r->phi.third[1],
             r->phi.third[2], r->steps, r->sim_time, osp_stop_names[r->stop], r->wall_seconds,
             r->sphere_steps_per_second);
      printf("            E x %.4g (%s: expected overlaps %.3f impact at %.2f m/s, %.3f static, of the "
             "smallest radius; deepest seen %.3f), %d layer%s, dt %.3e s\n",
             r->stiffness, osp_stiffness_by_names[r->stiffness_by], r->overlap_impact, r->v_design,
             r->overlap_static, r->overlap_seen, r->layers, r->layers > 1 ? "s" : "", r->dt);
      if (r->column_stretch > 1.0)
        printf("            insertion jammed at --column-phi %g: the column %.3gx as tall\n",
               cfg.phi_column, r->column_stretch);
    }
    printf("phi = %.4f +- %.4f (%s)   phi_com = %.4f +- %.4f   slab %.2f-%.2f mm, d = %.3f mm\n",
           mean, err, K > 1 ? "standard error over replicas" : "integration bound", mc, errc,
           1e3 * res[0].phi.z_lo, 1e3 * res[0].phi.z_hi, 1e3 * res[0].phi.d);
    if (timers && keep) osp_sim_print_timers(keep, stdout);
    if (json) {
      json_t *reps = json_array();
      for (int k = 0; k < K; k++) json_array_append_new(reps, result_json(&res[k], (unsigned long long)(seed + k)));
      json_t *o = json_pack("{s:s, s:i, s:f, s:f, s:f, s:f, s:i, s:i, s:I, s:b, s:f, s:f, s:i, s:i,"
                            " s:f, s:f, s:f, s:f, s:f, s:f, s:s, s:s, s:o}",
                            "shape", shape.name, "shape_spheres", shape.n, "phi", mean, "phi_err", err,
                            "phi_com", mc, "phi_com_err", errc, "particles", res[0].particles,
                            "spheres", res[0].spheres, "steps", (json_int_t)res[0].steps,
                            "settled", res[0].settled, "wall_seconds", wall,
                            "sphere_steps_per_second", sps / K, "replicas", K, "threads", nthr,
                            "stiffness", res[0].stiffness, "E", par.E * res[0].stiffness, "restitution", par.e,
                            "alpha", res[0].alpha,
                            "dt", res[0].dt, "box", res[0].box, "compiler", OSP_COMPILER, "flags",
                            OSP_BUILD_FLAGS, "runs", reps);
      rc |= json_write_atomic(CMD, o, json);
      json_decref(o);
    }
    if (dump && keep && osp_pour_write_dump(keep, dump)) {
      cli_error(CMD, "%s", osp_error_message());
      rc = 1;
    }
    if (profile && keep) rc |= write_profile(keep, shape.d_bounding, profile);
  }
  osp_sim_destroy(&keep);
  free(res);
  free(status);
  free(msg);
  return rc;
}
