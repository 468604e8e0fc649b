/** \file angmom.c  A body's angular momentum in the space frame (rigid.h).
 *
 * Apart from rigid.c on purpose: there GCC 12 inlines osp_quat_to_matrix into this
 * straight-line code and its SLP vectoriser pairs q1 q2 - q0 q3 with q1 q2 + q0 q3 into one
 * vfmsubadd, a fused multiply-add that -ffp-contract=off forbids (tests/cli/cli_fp_contract.sh
 * looks for such instructions in the build).  Here the matrix comes from the out-of-line
 * function. */
#include "ospack/rigid.h"

void osp_rigid_angmom_space(const osp_system *s, int b, double L[3])
{
  double A[9];
  osp_quat_to_matrix(s->q0[b], s->q1[b], s->q2[b], s->q3[b], A);
  double l1 = s->Lb1[b], l2 = s->Lb2[b], l3 = s->Lb3[b];
  L[0] = A[0] * l1 + A[1] * l2 + A[2] * l3;
  L[1] = A[3] * l1 + A[4] * l2 + A[5] * l3;
  L[2] = A[6] * l1 + A[7] * l2 + A[8] * l3;
}
