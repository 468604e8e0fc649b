/** \file cli.c  Option table parsing (see cli.h). */
#include "cli.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

void cli_error(const char *cmd, const char *fmt, ...)
{
  va_list ap;
  va_start(ap, fmt);
  fprintf(stderr, "ospack %s: ", cmd);
  vfprintf(stderr, fmt, ap);
  fputc('\n', stderr);
  va_end(ap);
}

int cli_parse_list(const char *cmd, const char *flag, const char *text, double *v, int cap)
{
  int n = 0;
  const char *p = text;
  for (;;) {
    char *end;
    errno = 0;
    double x = strtod(p, &end);
    if (end == p || errno == ERANGE || !isfinite(x) || (*end != ',' && *end != '\0')) {
      cli_error(cmd, "--%s: '%s' is not a comma-separated list of numbers", flag, text);
      return -1;
    }
    if (n == cap) {
      cli_error(cmd, "--%s: more than %d numbers", flag, cap);
      return -1;
    }
    v[n++] = x;
    if (*end == '\0') return n;
    p = end + 1;
  }
}

void cli_help(FILE *fp, const char *cmd, const char *usage, const cli_opt *opts, int nopts)
{
  fprintf(fp, "usage: ospack %s %s\n\noptions:\n", cmd, usage ? usage : "[options]");
  for (int i = 0; i < nopts; i++) {
    char left[64];
    const char *mv = opts[i].kind == CLI_FLAG ? "" : (opts[i].metavar ? opts[i].metavar : "X");
    if (opts[i].shortname)
      snprintf(left, sizeof left, "-%c, --%s %s", opts[i].shortname, opts[i].name, mv);
    else
      snprintf(left, sizeof left, "    --%s %s", opts[i].name, mv);
    fprintf(fp, "  %-28s %s\n", left, opts[i].help ? opts[i].help : "");
  }
  fprintf(fp, "  %-28s %s\n", "-h, --help", "show this help and exit");
}

static cli_opt *find_long(cli_opt *opts, int nopts, const char *name, size_t len)
{
  for (int i = 0; i < nopts; i++)
    if (strlen(opts[i].name) == len && strncmp(opts[i].name, name, len) == 0) return &opts[i];
  return NULL;
}

static cli_opt *find_short(cli_opt *opts, int nopts, char c)
{
  for (int i = 0; i < nopts; i++)
    if (opts[i].shortname == c) return &opts[i];
  return NULL;
}

/* Store `val` into o; returns 0 or 1 (problem printed). */
static int store(const char *cmd, cli_opt *o, const char *val)
{
  char *end = NULL;
  int ranged = o->min <= o->max;
  switch (o->kind) {
  case CLI_FLAG: *(int *)o->dest = 1; return 0;
  case CLI_STRING:
    if (!val[0]) {
      cli_error(cmd, "--%s needs a non-empty value", o->name);
      return 1;
    }
    *(const char **)o->dest = val;
    return 0;
  case CLI_INT: {
    errno = 0;
    long v = strtol(val, &end, 10);
    if (errno || end == val || *end) {
      cli_error(cmd, "--%s expects an integer, got '%s'", o->name, val);
      return 1;
    }
    if (ranged && (v < o->min || v > o->max)) {
      cli_error(cmd, "--%s %ld is out of range [%.15g, %.15g]", o->name, v, o->min, o->max);
      return 1;
    }
    *(long *)o->dest = v;
    return 0;
  }
  case CLI_REAL: {
    errno = 0;
    double v = strtod(val, &end);
    if (errno == ERANGE || end == val || *end || !isfinite(v)) {
      cli_error(cmd, "--%s expects a finite number, got '%s'", o->name, val);
      return 1;
    }
    if (ranged && (v < o->min || v > o->max)) {
      cli_error(cmd, "--%s %g is out of range [%g, %g]", o->name, v, o->min, o->max);
      return 1;
    }
    *(double *)o->dest = v;
    return 0;
  }
  }
  return 1;
}

int cli_parse(const char *cmd, int argc, char **argv, int first, cli_opt *opts, int nopts,
              const char **pos, int maxpos, int *npos, const char *usage)
{
  int bad = 0, np = 0, only_pos = 0;
  for (int i = 0; i < nopts; i++) opts[i].seen = 0;
  for (int i = first; i < argc; i++) {
    const char *a = argv[i];
    if (only_pos || a[0] != '-' || a[1] == '\0') {
      if (np < maxpos) pos[np++] = a;
      else {
        cli_error(cmd, "unexpected argument '%s'", a);
        bad++;
      }
      continue;
    }
    if (strcmp(a, "--") == 0) {
      only_pos = 1;
      continue;
    }
    if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
      cli_help(stdout, cmd, usage, opts, nopts);
      return -1;
    }
    cli_opt *o;
    const char *val = NULL;
    if (a[1] == '-') {
      const char *name = a + 2, *eq = strchr(name, '=');
      size_t len = eq ? (size_t)(eq - name) : strlen(name);
      o = find_long(opts, nopts, name, len);
      if (!o) {
        cli_error(cmd, "unknown option '--%.*s' (see ospack %s --help)", (int)len, name, cmd);
        bad++;
        /* its value, if it had one, is not a stray argument of its own */
        if (!eq && i + 1 < argc && argv[i + 1][0] != '-') i++;
        continue;
      }
      if (eq) val = eq + 1;
    } else {
      o = a[2] == '\0' ? find_short(opts, nopts, a[1]) : NULL;
      if (!o) {
        /* a negative number is a positional word, not an option */
        char *end;
        strtod(a, &end);
        if (*end == '\0' && np < maxpos) {
          pos[np++] = a;
          continue;
        }
        cli_error(cmd, "unknown option '%s' (see ospack %s --help)", a, cmd);
        bad++;
        continue;
      }
    }
    if (o->seen) {
      cli_error(cmd, "--%s given more than once", o->name);
      bad++;
    }
    o->seen = 1;
    if (o->kind == CLI_FLAG) {
      if (val) {
        cli_error(cmd, "--%s takes no value", o->name);
        bad++;
        continue;
      }
      *(int *)o->dest = 1;
      continue;
    }
    if (!val) {
      if (i + 1 >= argc) {
        cli_error(cmd, "--%s needs a value (%s)", o->name, o->metavar ? o->metavar : "X");
        bad++;
        continue;
      }
      val = argv[++i];
    }
    bad += store(cmd, o, val);
  }
  if (npos) *npos = np;
  return bad;
}
