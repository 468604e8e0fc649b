/** \file main.c  `ospack`: dispatch to the subcommands (a flat table, see commands.h). */
#include "commands.h"
#include "ospack/config.h"
#include "ospack/exec.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const osp_command commands[] = {
    {"shape", cmd_shape, "build or read a particle shape; print its volume, inertia and sizes"},
    {"pour", cmd_pour, "pour a packing under gravity, let it settle and measure phi"},
    {"optimize", cmd_optimize, "CMA-ES search for the shape that packs densest (checkpointed, resumable)"},
    {"bench", cmd_bench, "microbenchmarks per step, machine ceilings, scaling; CMA-ES reference table"},
    {"fit", cmd_fit, "fit the two-region wall model phi(a/R) to extrapolate phi, phi_wall and l"},
    {"gofr", cmd_gofr, "g(r) and S(q) (FFT and from g) of the particle centres of a packing"},
    {"sweep", cmd_sweep, "phi against one shape parameter (delta, theta, ring, spheroid, ellipsoid)"},
    {"export", cmd_export, "STL for 3D printing, LAMMPS molecule file with the exact inertia, pictures"},
};
static const int ncommands = (int)(sizeof commands / sizeof commands[0]);

static void usage(FILE *fp)
{
  fprintf(fp, "ospack %s: the particle shapes that pack densest when poured\n\n"
              "usage: ospack <command> [options]    (ospack <command> --help for its options)\n\n"
              "commands:\n",
          OSP_VERSION);
  for (int i = 0; i < ncommands; i++) fprintf(fp, "  %-10s %s\n", commands[i].name, commands[i].summary);
  fprintf(fp, "\n  --version  print version, compiler and flags\n  --help     this text\n");
}

/* The execution settings the environment asks for, read once for every command: the defaults
 * (osp_exec_defaults), and from OSPACK_PAR_MIN, when it is set, par_min (exec.h: the sphere
 * count up to which a system runs on one thread).  0, or 1 with the problem printed. */
static int exec_from_env(osp_exec *ex)
{
  osp_exec_defaults(ex);
  const char *v = getenv("OSPACK_PAR_MIN");
  if (!v) return 0;
  char *end;
  errno = 0;
  long n = strtol(v, &end, 10);
  if (end == v || *end != '\0' || errno || n < 0 || n > 1000000000L) {
    fprintf(stderr, "ospack: OSPACK_PAR_MIN='%s' must be an integer in [0, 1e9]\n", v);
    return 1;
  }
  ex->par_min = (int)n;
  return 0;
}

int main(int argc, char **argv)
{
  cli_context cx = {.check_only = 0};
  if (exec_from_env(&cx.exec)) return 1;
  if (argc < 2) {
    usage(stderr);
    return 1;
  }
  if (strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0 || strcmp(argv[1], "help") == 0) {
    usage(stdout);
    return 0;
  }
  if (strcmp(argv[1], "--version") == 0) {
    printf("ospack %s (%s; %s)\n", OSP_VERSION, OSP_COMPILER, OSP_BUILD_FLAGS);
    return 0;
  }
  for (int i = 0; i < ncommands; i++)
    if (strcmp(argv[1], commands[i].name) == 0) return commands[i].run(argc - 1, argv + 1, &cx);
  fprintf(stderr, "ospack: unknown command '%s' (see ospack --help)\n", argv[1]);
  return 1;
}
