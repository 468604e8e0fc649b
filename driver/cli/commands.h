/** \file commands.h  The subcommands of `ospack`; each lives in driver/cli/cmd_<name>.c.
 *  A command gets its command line and the context main() made (cli.h: the execution settings,
 *  check-only mode) and returns the process exit status (0 success, 1 bad input or failure). */
#ifndef OSPACK_COMMANDS_H
#define OSPACK_COMMANDS_H

#include "cli.h"

typedef int (*osp_command_fn)(int argc, char **argv, const cli_context *cx);

typedef struct osp_command {
  const char *name;    //!< "shape"
  osp_command_fn run;  //!< called with argv[0] == the command name
  const char *summary; //!< one line for `ospack --help`
} osp_command;

int cmd_shape(int argc, char **argv, const cli_context *cx);
int cmd_pour(int argc, char **argv, const cli_context *cx);
int cmd_bench(int argc, char **argv, const cli_context *cx);
int cmd_optimize(int argc, char **argv, const cli_context *cx);
int cmd_fit(int argc, char **argv, const cli_context *cx);
int cmd_gofr(int argc, char **argv, const cli_context *cx);
int cmd_sweep(int argc, char **argv, const cli_context *cx);
int cmd_export(int argc, char **argv, const cli_context *cx);

/** `ospack bench cmaes` (driver/bench/cmd_bench_cmaes.c). */
int bench_cmaes_main(int argc, char **argv, const cli_context *cx);

/** The time-step suites `ospack bench collide|drift|approach` (driver/bench/cmd_bench_dt.c). */
int bench_collide_main(int argc, char **argv, const cli_context *cx);
int bench_drift_main(int argc, char **argv, const cli_context *cx);
int bench_approach_main(int argc, char **argv, const cli_context *cx);

#endif
