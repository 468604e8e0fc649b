/** \file fuzz_checkpoint.c  Fuzz target: the optimizer checkpoint reader.
 *
 * The input is the content of an `ospack optimize` checkpoint file: the optimizer's records
 * (driver/study/optimize.c, closed by "optimizer-end <FNV-1a>") followed by the CMA-ES state
 * (driver/cmaes/cmaes.c cmaes_load, closed by "end <FNV-1a>"), both read through driver/cmaes/recio.c.
 * osp_opt_load parses a checkpoint held in memory exactly as `ospack optimize --resume` parses
 * the file, without touching the disk.
 *
 * Both parts carry a checksum, so almost every mutation would stop at "checksum mismatch".
 * Each input is therefore loaded twice: as it is (the checksum and trailer checks), and with
 * both checksums recomputed in place (the record parsers behind them).  A problem must come
 * back as a status with a message, never as a crash, a leak or undefined behaviour, and never
 * as "out of memory": a count in the file that the file cannot hold is refused before it is
 * allocated for.  An accepted checkpoint must pass osp_opt_check, the check of a new run's
 * settings.  (tests/optimizer/test_optimize.c holds the settings regressions to their exact refusals.) */
#include "optimize.h"
#include "ospack/recio.h"

#include "ospack/error.h"

#include <inttypes.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define OPT_END "optimizer-end "
#define FUZZ_MAX_BYTES ((size_t)1 << 20)

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* Write the checksum of s[0..len) as 16 hex digits at hex. */
static void put_sum(char *hex, const char *s, size_t len)
{
  char h[17];
  snprintf(h, sizeof h, "%016" PRIx64, osp_rec_checksum(s, len));
  memcpy(hex, h, 16);
}

/* Recompute the two checksums of a checkpoint in place, where the trailers are found. */
static void fix_sums(char *b, size_t len)
{
  const size_t k = strlen(OPT_END);
  char *mark = NULL;
  for (size_t i = 0; i + k + 16 <= len; i++)
    if ((i == 0 || b[i - 1] == '\n') && memcmp(b + i, OPT_END, k) == 0) {
      mark = b + i;
      break;
    }
  if (!mark) return;
  put_sum(mark + k, b, (size_t)(mark - b));
  char *rest = mark + k + 17; /* past "<16 hex>\n" */
  if (rest > b + len || len < 21) return;
  char *tr = b + len - 21; /* the CMA-ES trailer "end <16 hex>\n" closes the file */
  if (tr >= rest && memcmp(tr, "end ", 4) == 0) put_sum(tr + 4, rest, (size_t)(tr - rest));
}

static void load(const char *text, size_t len)
{
  osp_opt *o = NULL;
  if (osp_opt_load(&o, text, len, "fuzz-checkpoint") == OSP_OK) {
    const osp_opt_config *c = osp_opt_get_config(o);
    if (!o || c->spheres < 1 || c->spheres > OSP_OPT_MAX_SPHERES) abort();
    /* an accepted checkpoint holds settings a new run would accept: the pour and material
     * settings too (regress-hang-check-every-0, regress-modulus-nan, regress-t-max-inf) */
    if (osp_opt_check(c) != OSP_OK) abort();
    double p[OSP_OPT_MAX_PARAMS];
    (void)osp_opt_best(o, p);
    (void)osp_opt_generation(o);
    (void)osp_opt_stop_reason(o);
    osp_opt_free(&o);
  } else if (o || !osp_error_message()[0] || strstr(osp_error_message(), "out of memory")) {
    abort(); /* a refusal leaves nothing allocated and says why; an input of at most 1 MiB
              * never needs gigabytes (the replay runs under a 2 GiB address-space limit) */
  }
  osp_error_clear();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
  if (size > FUZZ_MAX_BYTES) return 0;
  load((const char *)data, size);
  char *b = malloc(size ? size : 1);
  if (!b) return 0;
  if (size) memcpy(b, data, size);
  fix_sums(b, size);
  if (size && memcmp(b, data, size) != 0) load(b, size);
  free(b);
  return 0;
}
