/** \file fuzz_shape.c  Fuzz target: the shape-file reader (kernels/shape/shape_io.c).
 *
 * The input is the content of a shape file.  osp_shape_parse is what osp_shape_read calls
 * after reading the file, so every byte sequence a user can put in a file reaches the same
 * checks: control bytes, JSON syntax (jansson), structure, values, then the union geometry of
 * the spheres (osp_shape_from_spheres).  A problem must come back as a status with a message
 * naming the file, never as a crash, a leak or undefined behaviour.  No global state; the
 * error message is cleared after each input. */
#include "ospack/error.h"
#include "ospack/shape.h"

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static int finite_sizes(const osp_shape *s)
{
  const double v[] = {s->volume,     s->volume_err,   s->d_volume,     s->d_bounding,
                      s->aspect_ratio, s->inertia[0], s->inertia[1],   s->inertia[2],
                      s->extent[0],  s->extent[1],    s->extent[2],    s->com_input[0],
                      s->com_input[1], s->com_input[2]};
  for (size_t k = 0; k < sizeof v / sizeof v[0]; k++)
    if (!isfinite(v[k])) return 0;
  for (int k = 0; k < 9; k++)
    if (!isfinite(s->axes[k / 3][k % 3])) return 0;
  for (int i = 0; i < s->n; i++)
    if (!(isfinite(s->c[i][0]) && isfinite(s->c[i][1]) && isfinite(s->c[i][2]) && s->r[i] > 0 &&
          isfinite(s->r[i])))
      return 0;
  return 1;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
  static osp_shape s; /* 20 kB: not on the stack */
  memset(&s, 0, sizeof s);
  int st = osp_shape_parse(&s, (const char *)data, size, "fuzz.json");
  if (st == OSP_OK) {
    /* a shape that was accepted is a valid shape: spheres, a positive volume, finite sizes */
    if (s.n < 1 || s.n > OSP_SHAPE_MAX || !(s.volume > 0) || !finite_sizes(&s)) abort();
  } else if (!osp_error_message()[0] || st == OSP_ENOMEM) {
    abort(); /* every refusal says why; a shape file never needs gigabytes */
  }
  osp_error_clear();
  return 0;
}
