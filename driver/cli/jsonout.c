/** \file jsonout.c  Atomic JSON output. */
#include "jsonout.h"

#include "cli.h"
#include "ospack/error.h"
#include "ospack/fileio.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

int json_write_atomic(const char *cmd, json_t *obj, const char *path)
{
  osp_afile af;
  if (osp_afile_open(&af, path)) {
    cli_error(cmd, "%s", osp_error_message());
    return 1;
  }
  if (json_dumpf(obj, af.fp, JSON_INDENT(2) | JSON_REAL_PRECISION(17)) != 0) {
    osp_afile_abort(&af);
    cli_error(cmd, "cannot write JSON to '%s'", path);
    return 1;
  }
  fputc('\n', af.fp);
  if (osp_afile_commit(&af)) {
    cli_error(cmd, "%s", osp_error_message());
    return 1;
  }
  return 0;
}

int output_check(const char *cmd, const char *flag, const char *path)
{
  struct stat sb;
  if (stat(path, &sb) == 0 && S_ISDIR(sb.st_mode)) {
    cli_error(cmd, "--%s '%s' is a directory", flag, path);
    return 1;
  }
  char dir[4096];
  snprintf(dir, sizeof dir, "%s", path);
  char *slash = strrchr(dir, '/');
  if (!slash)
    snprintf(dir, sizeof dir, ".");
  else if (slash == dir)
    dir[1] = '\0';
  else
    *slash = '\0';
  if (stat(dir, &sb) != 0 || !S_ISDIR(sb.st_mode)) {
    cli_error(cmd, "--%s '%s': directory '%s' does not exist", flag, path, dir);
    return 1;
  }
  if (access(dir, W_OK | X_OK) != 0) {
    cli_error(cmd, "--%s '%s': directory '%s' is not writable: %s", flag, path, dir, strerror(errno));
    return 1;
  }
  return 0;
}

int output_mkdir(const char *cmd, const char *dir)
{
  char p[4096];
  if (strlen(dir) >= sizeof p - 32) {
    cli_error(cmd, "--out '%s' is too long", dir);
    return 1;
  }
  snprintf(p, sizeof p, "%s", dir);
  for (char *s = p + 1; *s; s++) { /* each parent, then the directory itself */
    if (*s != '/') continue;
    *s = '\0';
    if (mkdir(p, 0777) != 0 && errno != EEXIST) {
      cli_error(cmd, "cannot create directory '%s': %s", p, strerror(errno));
      return 1;
    }
    *s = '/';
  }
  if (mkdir(p, 0777) != 0 && errno != EEXIST) {
    cli_error(cmd, "cannot create directory '%s': %s", p, strerror(errno));
    return 1;
  }
  struct stat sb;
  if (stat(p, &sb) != 0 || !S_ISDIR(sb.st_mode)) {
    cli_error(cmd, "--out '%s' is not a directory", p);
    return 1;
  }
  if (access(p, W_OK | X_OK) != 0) {
    cli_error(cmd, "--out '%s' is not writable: %s", p, strerror(errno));
    return 1;
  }
  return 0;
}
