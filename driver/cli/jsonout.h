/** \file jsonout.h  Output files of the commands: atomic JSON, and an up-front writability check. */
#ifndef OSPACK_JSONOUT_H
#define OSPACK_JSONOUT_H

#include <jansson.h>

/** Write `obj` (pretty, 17 significant digits) to `path` atomically.  0 on success; on
 *  failure prints "ospack CMD: ..." and returns 1. */
int json_write_atomic(const char *cmd, json_t *obj, const char *path);

/** Check up front, without creating anything, that the file a flag names can be written: it
 *  is not a directory and its directory exists and is writable.  0, or 1 with
 *  "ospack CMD: --FLAG 'PATH': ..." printed. */
int output_check(const char *cmd, const char *flag, const char *path);

/** mkdir -p of an --out directory, then check it is a writable directory.  0, or 1 with
 *  "ospack CMD: ..." printed. */
int output_mkdir(const char *cmd, const char *dir);

#endif
