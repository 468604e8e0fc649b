/** \file replay.c  Replay a fuzz corpus without libFuzzer (the normal build and ctest).
 *
 * usage: fuzz_<target>_replay DIR|FILE ...
 * Calls the target's LLVMFuzzerInitialize (when it has one) and then LLVMFuzzerTestOneInput
 * once for every regular file of each directory (in name order) and every file named.  A
 * crash input kept in tests/fuzz/corpus/<target>/ thus stays a regression test: it aborts (or
 * trips a sanitizer in a -DOSP_SANITIZE=ON build) and ctest reports the failure.  The
 * replay runs under a 2 GiB address-space limit, so an input that makes a reader allocate
 * gigabytes shows up too (the targets treat "out of memory" as a failure). */
#include "ospack/error.h"
#include "ospack/fileio.h"

#include <dirent.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>

/* address-space limit of a replay (not under AddressSanitizer, which reserves terabytes): an
 * input that makes a reader allocate gigabytes fails there as it fails libFuzzer's
 * -malloc_limit_mb */
#define REPLAY_AS_BYTES ((rlim_t)2 << 30)

int LLVMFuzzerInitialize(int *argc, char ***argv) __attribute__((weak));
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* the largest input replayed (libFuzzer's default -max_len is far smaller) */
#define REPLAY_MAX_BYTES ((size_t)64 << 20)

static int run_file(const char *path)
{
  char *buf = NULL;
  size_t len = 0;
  if (osp_read_file(path, REPLAY_MAX_BYTES, &buf, &len)) {
    fprintf(stderr, "replay: %s\n", osp_error_message());
    return 1;
  }
  LLVMFuzzerTestOneInput((const uint8_t *)buf, len);
  free(buf);
  return 0;
}

static int cmp_name(const void *a, const void *b)
{
  return strcmp(*(char *const *)a, *(char *const *)b);
}

/* Every regular file of dir, in name order; returns the count run, or -1 on an error. */
static long run_dir(const char *dir)
{
  DIR *d = opendir(dir);
  if (!d) {
    fprintf(stderr, "replay: cannot open directory '%s'\n", dir);
    return -1;
  }
  char **names = NULL;
  size_t n = 0, cap = 0;
  struct dirent *e;
  while ((e = readdir(d))) {
    if (e->d_name[0] == '.') continue;
    if (n == cap) {
      cap = cap ? 2 * cap : 64;
      char **nn = realloc(names, cap * sizeof *nn);
      if (!nn) break;
      names = nn;
    }
    size_t l = strlen(dir) + strlen(e->d_name) + 2;
    if (!(names[n] = malloc(l))) break;
    snprintf(names[n++], l, "%s/%s", dir, e->d_name);
  }
  const int short_of_memory = e != NULL; /* the loop stopped before the end of the directory */
  closedir(d);
  qsort(names, n, sizeof *names, cmp_name);
  long count = 0;
  int bad = 0;
  for (size_t i = 0; i < n; i++) {
    struct stat sb;
    if (stat(names[i], &sb) == 0 && S_ISREG(sb.st_mode)) {
      bad |= run_file(names[i]);
      count++;
    }
    free(names[i]);
  }
  free(names);
  if (short_of_memory) fprintf(stderr, "replay: out of memory listing '%s'\n", dir);
  return bad || short_of_memory ? -1 : count;
}

int main(int argc, char **argv)
{
  if (argc < 2) {
    fprintf(stderr, "usage: %s DIR|FILE ...  (runs the fuzz target on every input)\n", argv[0]);
    return 1;
  }
#ifndef __SANITIZE_ADDRESS__
  struct rlimit rl = {REPLAY_AS_BYTES, REPLAY_AS_BYTES};
  setrlimit(RLIMIT_AS, &rl);
#endif
  if (LLVMFuzzerInitialize) LLVMFuzzerInitialize(&argc, &argv);
  long total = 0;
  for (int i = 1; i < argc; i++) {
    struct stat sb;
    long c;
    if (stat(argv[i], &sb) == 0 && S_ISDIR(sb.st_mode)) c = run_dir(argv[i]);
    else c = run_file(argv[i]) ? -1 : 1;
    if (c < 0) return 1;
    total += c;
  }
  printf("replayed %ld inputs: no crash\n", total);
  return 0;
}
