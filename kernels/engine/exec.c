/** \file exec.c  The default execution settings (see exec.h). */
#include "ospack/exec.h"

void osp_exec_defaults(osp_exec *ex)
{
  ex->contact_packed = 1;
  ex->rigid_simd = 1;
  ex->repart_every = 100;
  ex->repart_tol = 0.05;
  ex->use_ref = 0;
  ex->par_min = 16384;
}
