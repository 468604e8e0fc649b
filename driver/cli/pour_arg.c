/** \file pour_arg.c  Pour flags shared by sweep and gofr (see pour_arg.h). */
#include "pour_arg.h"

#include <string.h>

void pour_arg_defaults(pour_arg *pa, const osp_exec *ex)
{
  memset(pa, 0, sizeof *pa);
  osp_params_defaults(&pa->par);
  osp_pour_defaults(&pa->cfg);
  pa->cfg.exec = *ex;
  pa->particles = pa->cfg.particles;
  pa->seed = 1;
  pa->check = pa->cfg.check_every;
  pa->points = pa->cfg.phi_points;
  pa->sort_every = pa->par.sort_every;
  pa->insert = "rain";
  pa->quench = pa->cfg.quench;
  pa->dt_adapt = pa->cfg.dt_adapt;
}

void pour_arg_options(pour_arg *pa, cli_opt *o)
{
  osp_params *par = &pa->par;
  osp_pour_config *cfg = &pa->cfg;
  const cli_opt t[POUR_ARG_NOPTS] = {
      {"particles", 'N', CLI_INT, &pa->particles, 1, 5000000, "N", "number of particles [900]", 0},
      {"bed-d", 0, CLI_REAL, &cfg->bed_d, 0, 1e4, "H",
       "instead of --particles: as many as make a bed H bounding diameters tall at phi 0.65 [0]", 0},
      {"insert", 0, CLI_STRING, &pa->insert, 1, 0, "MODE",
       "rain: layers of at most --layer-d, each once the bed has landed; column: one column of all "
       "[rain]", 0},
      {"layer-d", 0, CLI_REAL, &cfg->layer_d, 1, 1e5, "X",
       "rain: layer height at most X volume-equivalent diameters [40]", 0},
      {"land-ke", 0, CLI_REAL, &cfg->land_ke, 1e-9, 1e3, "X",
       "rain: next layer when KE/particle < X m g d [0.01]", 0},
      {"seed", 's', CLI_INT, &pa->seed, 0, 9.2e18, "S", "seed (of the first replica) [1]", 0},
      {"box", 0, CLI_REAL, &cfg->box, 0, 10, "M",
       "lateral box side [m] (0 = --box-d x d_volume) [0]", 0},
      {"box-d", 0, CLI_REAL, &cfg->box_d, 1, 1000, "X",
       "box side in volume-equivalent diameters [7.2]", 0},
      {"cylinder", 0, CLI_REAL, &par->cyl_R, 0, 10, "R",
       "pour into a cylinder of inner radius R [m] instead", 0},
      {"stiffness", 0, CLI_REAL, &cfg->stiffness, 0, 1, "X",
       "scale Young's modulus by X; 0: the smallest >= --stiffness-min that keeps the expected "
       "impact and static overlaps below their targets [0]", 0},
      {"stiffness-min", 0, CLI_REAL, &cfg->stiffness_min, 1e-6, 1, "X",
       "chosen stiffness: at least X [0.01]", 0},
      {"overlap-impact", 0, CLI_REAL, &cfg->overlap_impact, 1e-4, 0.5, "X",
       "chosen stiffness: expected impact overlap at most X smallest radii [0.09]", 0},
      {"overlap-static", 0, CLI_REAL, &cfg->overlap_static, 1e-4, 0.5, "X",
       "chosen stiffness: expected static overlap at the bottom at most X smallest radii [0.02]", 0},
      {"youngs-modulus", 'E', CLI_REAL, &par->E, 1e3, 1e13, "PA", "Young's modulus [1.3e9]", 0},
      {"poisson", 0, CLI_REAL, &par->nu, -0.99, 0.499, "NU", "Poisson ratio [0.35]", 0},
      {"density", 0, CLI_REAL, &par->rho, 1, 1e5, "RHO", "density [kg/m^3] [1180]", 0},
      {"restitution", 'e', CLI_REAL, &par->e, 0.01, 1, "E", "coefficient of restitution [0.5]", 0},
      {"gravity", 'g', CLI_REAL, &par->g, 0.01, 1000, "G", "gravity [m/s^2] [9.81]", 0},
      {"dt-frac", 0, CLI_REAL, &par->dt_frac, 5, 1e4, "X", "time step = contact time / X [20]", 0},
      {"column-phi", 0, CLI_REAL, &cfg->phi_column, 0.01, 0.45, "X",
       "packing fraction of the insertion column [0.25]", 0},
      {"ke-threshold", 0, CLI_REAL, &cfg->ke_threshold, 0, 1, "X",
       "settled when KE/particle < X m g d; with the quench, at rest needs every body's KE below X m g d [1e-5]", 0},
      {"t-max", 0, CLI_REAL, &cfg->t_max, 1e-4, 1000, "S", "simulated-time limit [s] [1.5]", 0},
      {"check-every", 0, CLI_INT, &pa->check, 1, 1e7, "STEPS", "steps between checks [500]", 0},
      {"max-overlap", 0, CLI_REAL, &cfg->max_overlap, 1e-4, 1, "X",
       "stop when an overlap exceeds X radii [0.1]", 0},
      {"quench", 0, CLI_INT, &pa->quench, 0, 1, "0|1",
       "1: once the impacts are over (KE/particle < --quench-ke m g d) a FIRE quench takes the bed "
       "to rest; 0: settle by the dynamics alone [1]", 0},
      {"dt-adapt", 0, CLI_INT, &pa->dt_adapt, 0, 1, "0|1",
       "1: before the quench, dt re-chosen every 5 steps as t_c(2 x the fastest sphere) / "
       "--dt-frac, at most t_c / --fire-tc-frac; 0: dt = t_c / --dt-frac throughout [1]", 0},
      {"quench-ke", 0, CLI_REAL, &cfg->quench_ke, 1e-12, 1e3, "X",
       "the quench begins when KE/particle < X m g d [1e-4]", 0},
      {"fire-tc-frac", 0, CLI_REAL, &cfg->fire_tc_frac, 2, 1e4, "X",
       "the quench's largest time step: the contact time / X [10]", 0},
      {"quench-force", 0, CLI_REAL, &cfg->quench_force, 1e-8, 1, "X",
       "at rest when every body's net force < X m g and torque < X m g d (and KE below "
       "--ke-threshold) [0.05]", 0},
      {"sort-every", 0, CLI_INT, &pa->sort_every, 0, 1e6, "K",
       "Morton re-sort every K list builds (0 never) [10]", 0},
      {"phi-points", 0, CLI_INT, &pa->points, 1000, 1e10, "P", "Sobol points for phi [4000000]", 0},
      {"reference-kernel", 0, CLI_FLAG, &pa->ref, 0, 0, NULL, "use the scalar reference force loop",
       0},
  };
  for (int k = 0; k < POUR_ARG_NOPTS; k++)
    o[k] = t[k];
}

int pour_arg_finish(const char *cmd, pour_arg *pa)
{
  int bad = 0;
  if (pa->par.cyl_R > 0 && pa->cfg.box > 0) {
    cli_error(cmd, "--cylinder and --box exclude each other");
    bad++;
  }
  if (!strcmp(pa->insert, "rain")) pa->cfg.insert = OSP_INSERT_RAIN;
  else if (!strcmp(pa->insert, "column")) pa->cfg.insert = OSP_INSERT_COLUMN;
  else {
    cli_error(cmd, "--insert '%s': rain or column", pa->insert);
    bad++;
  }
  if (pa->cfg.bed_d > 0 && pa->cfg.bed_d < 5.5) {
    cli_error(cmd, "--bed-d %g: a bed under 5.5 d leaves no slab to measure (3 d above the floor "
              "to 2 d below the surface)", pa->cfg.bed_d);
    bad++;
  }
  if (pa->cfg.bed_d > 0 && pa->particles != pa->cfg.particles) {
    cli_error(cmd, "--bed-d and --particles exclude each other");
    bad++;
  }
  pa->cfg.quench = (int)pa->quench;
  pa->cfg.dt_adapt = (int)pa->dt_adapt;
  pa->cfg.particles = (int)pa->particles;
  pa->cfg.seed = (uint64_t)pa->seed;
  pa->cfg.check_every = (int)pa->check;
  pa->cfg.phi_points = pa->points;
  pa->cfg.exec.use_ref = pa->ref;
  pa->par.sort_every = (int)pa->sort_every;
  return bad;
}
