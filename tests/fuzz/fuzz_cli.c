/** \file fuzz_cli.c  Fuzz target: the command line of every `ospack` command.
 *
 * The input is a command line: words separated by NUL or newline bytes, the first naming the
 * command ("pour", "bench", ...; `ospack` itself is implied), the rest its arguments, as a
 * shell would hand them to main().  The words go to the command's real entry point (the same
 * table as driver/main.c), with check_only set in the context it gets (cli.h; the execution
 * settings are the defaults): each command parses and checks all of its arguments (cli_parse,
 * ranges, combinations, paths) and returns before it reads an input file, creates an output,
 * or pours anything.
 *
 * In this mode the commands only stat() and access() the paths they are given: nothing is
 * created or written (tests/fuzz/run also runs the fuzzer in a temporary directory, so a
 * relative path names nothing of the project).  The exit status must be 0 or 1, and nothing
 * may crash or leak.
 * State kept between inputs: the thread-local error message (cleared after each input). */
#include "cli.h"
#include "commands.h"

#include "ospack/error.h"

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_WORDS 64
#define MAX_INPUT 4096

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static const osp_command commands[] = {
    {"shape", cmd_shape, ""},   {"pour", cmd_pour, ""},   {"optimize", cmd_optimize, ""},
    {"bench", cmd_bench, ""},   {"fit", cmd_fit, ""},     {"gofr", cmd_gofr, ""},
    {"sweep", cmd_sweep, ""},   {"export", cmd_export, ""},
};
static const int ncommands = (int)(sizeof commands / sizeof commands[0]);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
  if (size > MAX_INPUT) return 0;
  char *buf = malloc(size + 1);
  if (!buf) return 0;
  memcpy(buf, data, size);
  buf[size] = '\0';
  char *argv[MAX_WORDS + 1];
  int argc = 0;
  char *w = buf;
  for (size_t i = 0; i <= size && argc < MAX_WORDS; i++)
    if (i == size || buf[i] == '\0' || buf[i] == '\n') {
      buf[i] = '\0';
      argv[argc++] = w;
      w = buf + i + 1;
    }
  argv[argc] = NULL;
  cli_context cx = {.check_only = 1}; /* check only, with the default execution settings */
  osp_exec_defaults(&cx.exec);
  int rc = 0;
  for (int k = 0; k < ncommands; k++)
    if (argc >= 1 && strcmp(argv[0], commands[k].name) == 0) {
      rc = commands[k].run(argc, argv, &cx);
      break;
    }
  free(buf);
  if (rc != 0 && rc != 1) abort(); /* an exit status the shell would not expect */
  osp_error_clear();
  fflush(stdout);
  return 0;
}
