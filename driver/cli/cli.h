/** \file cli.h  Declarative command-line options: one table per command, every problem reported.
 *
 * A command lists its options in a cli_opt table; cli_parse() fills the destinations, checks
 * types and ranges, and prints one line on stderr for *every* problem it finds (unknown flag,
 * missing value, not a number, out of range, repeated flag) before returning the count, so a
 * user fixes a command line in one go (CoMD's sanityChecks).  `--help` prints the table. */
#ifndef OSPACK_CLI_H
#define OSPACK_CLI_H

#include "ospack/exec.h"

#include <stdio.h>

typedef enum cli_kind {
  CLI_FLAG,   //!< no value; dest is int*, set to 1
  CLI_INT,    //!< dest is long*; min/max inclusive
  CLI_REAL,   //!< dest is double*; finite, min/max inclusive
  CLI_STRING, //!< dest is const char**
} cli_kind;

typedef struct cli_opt {
  const char *name;    //!< long name without dashes ("particles")
  char shortname;      //!< one-letter alias ('o') or 0
  cli_kind kind;
  void *dest;
  double min, max;     //!< allowed range for CLI_INT / CLI_REAL (ignored if min > max)
  const char *metavar; //!< "N", "FILE", ...
  const char *help;    //!< one line; the default is part of it
  int seen;            //!< set by cli_parse when the option was given
} cli_opt;

/** What every command gets beside its command line (driver/main.c fills it once). */
typedef struct cli_context {
  osp_exec exec;  //!< execution settings of every simulation and pour the command makes
                  //!< (osp_exec_defaults; par_min from the environment variable OSPACK_PAR_MIN)
  int check_only; //!< 1: return right after the arguments are parsed and checked (0 when they
                  //!< are good), before reading an input file, creating an output or starting any
                  //!< work: the command-line fuzz target (tests/fuzz/fuzz_cli.c); 0 in ospack
} cli_context;

/** Parse argv[first..argc).  Non-option words go to pos[] (at most maxpos; more is an error).
 *  Returns 0 on success, -1 if --help was printed (caller exits 0), or the number of
 *  problems (each already printed on stderr as "ospack CMD: ..."). */
int cli_parse(const char *cmd, int argc, char **argv, int first, cli_opt *opts, int nopts,
              const char **pos, int maxpos, int *npos, const char *usage);

/** Print the usage line and the option table. */
void cli_help(FILE *fp, const char *cmd, const char *usage, const cli_opt *opts, int nopts);

/** Report one problem in the house format ("ospack CMD: message") on stderr. */
void cli_error(const char *cmd, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/** Parse "a,b,c" (finite numbers, at most cap) into v for flag `--flag`; the count, or -1 with
 *  one message printed ("--flag: 'TEXT' is not a comma-separated list of numbers", "--flag:
 *  more than CAP numbers"). */
int cli_parse_list(const char *cmd, const char *flag, const char *text, double *v, int cap);

#endif
