/** \file pour_arg.h  The physical and protocol flags of a pour (--particles, --seed, --box,
 *  --cylinder, --stiffness, -E, ..., --phi-points), shared by every command that pours
 *  (pour, sweep, gofr): one table, so names, ranges and defaults agree. */
#ifndef OSPACK_POUR_ARG_H
#define OSPACK_POUR_ARG_H

#include "cli.h"
#include "ospack/pour.h"
#include "ospack/system.h"

typedef struct pour_arg {
  osp_params par;      //!< physical parameters (cyl_R from --cylinder)
  osp_pour_config cfg; //!< protocol (particles, seed, ... filled by pour_arg_finish)
  long particles;      //!< --particles
  long seed;           //!< --seed (first replica)
  long check;          //!< --check-every
  long points;         //!< --phi-points
  long sort_every;     //!< --sort-every
  int ref;             //!< --reference-kernel
  const char *insert;  //!< --insert rain|column
  long quench;         //!< --quench
  long dt_adapt;       //!< --dt-adapt
} pour_arg;

/** The defaults, the pours with the execution settings ex (--reference-kernel then sets their
 *  use_ref). */
void pour_arg_defaults(pour_arg *pa, const osp_exec *ex);

#define POUR_ARG_NOPTS 32

/** Write the POUR_ARG_NOPTS options into opts[0..POUR_ARG_NOPTS). */
void pour_arg_options(pour_arg *pa, cli_opt *opts);

/** Check the combinations (e.g. --cylinder with --box) and copy the values into par and cfg.
 *  Returns the number of problems (each printed). */
int pour_arg_finish(const char *cmd, pour_arg *pa);

#endif
