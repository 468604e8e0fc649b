/** \file plot.h  PNG pictures through gnuplot, when gnuplot is on PATH.
 *
 * The CSV files are a command's results; pictures are a convenience.  Every plot_* function
 * therefore returns 1 when it wrote the PNG, 0 when it skipped it because gnuplot is not on
 * PATH (after one line on stderr saying so), and -1 when gnuplot failed (after a one-line
 * warning); none of them ever makes a command fail.  A PNG is drawn into a temporary file in
 * the target's directory and renamed onto the target, so a reader never sees half a picture;
 * the generated gnuplot script and any image data are temporaries that are always removed.
 * The note about a missing gnuplot is printed once per process.  Set OSPACK_NO_PLOTS=1 in the
 * environment to skip every picture silently. */
#ifndef OSPACK_PLOT_H
#define OSPACK_PLOT_H

#include "ospack/dump.h"
#include "ospack/shape.h"

#include <stdio.h>

/** One picture being made: plot_begin() opens the script, the caller writes gnuplot commands
 *  to `fp` (terminal and output are already set), plot_end() runs gnuplot and renames. */
typedef struct plot_job {
  FILE *fp;           //!< the script; write plot commands here
  const char *cmd;    //!< command name for messages ("sweep")
  char gnuplot[4096]; //!< gnuplot executable
  char script[4096];  //!< temporary script path
  char tmp[4096];     //!< temporary PNG path
  char png[4096];     //!< final PNG path
  char data[4096];    //!< optional temporary data file (plot_data_path), removed by plot_end
} plot_job;

/** 1 unless OSPACK_NO_PLOTS asks to skip every picture. */
int plot_wanted(void);

/** 1 if gnuplot is on PATH (and OSPACK_NO_PLOTS is not set); its path in `out`. */
int plot_available(char *out, size_t outsz);

/** Start a picture of width x height pixels.  Returns 1 (write to p->fp), 0 (gnuplot not on
 *  PATH: note printed, nothing to do) or -1 (could not write the script: warning printed). */
int plot_begin(plot_job *p, const char *cmd, const char *png, int width, int height);

/** Name a temporary data file beside the PNG (p->data); plot_end removes it. */
const char *plot_data_path(plot_job *p, const char *suffix);

/** Run gnuplot on the script and rename the PNG into place.  1 on success, -1 on failure
 *  (warning printed).  Always removes the temporaries. */
int plot_end(plot_job *p);

/** Write s as a gnuplot single-quoted string. */
void plot_quote(FILE *fp, const char *s);

/** phi (with error bars) and phi_com against the swept parameter, from a sweep.csv. */
int plot_sweep(const char *cmd, const char *csv, const char *png, const char *xlabel);

/** The wall-model fit: measured points (columns a_over_R, phi[, phi_err]) and the fitted
 *  curve (columns a_over_R, phi_fit, as `ospack fit --out` writes it; NULL for points only). */
int plot_fit(const char *cmd, const char *points_csv, const char *curve_csv, const char *png);

/** Optimization history: DIR/history.csv (columns generation, best_phi, median_phi,
 *  worst_phi, incumbent_phi, incumbent_err, sigma) drawn into DIR/history.png.  The optimizer
 *  calls it after writing each history (cheap: one gnuplot run). */
int plot_history(const char *dir);

/** g(r) of `ospack gofr` (columns r_over_a, g), with the line g = 1. */
int plot_gofr(const char *cmd, const char *csv, const char *png);

/** S(q) of `ospack gofr` (columns q_times_a, S_fft, S_from_g): the FFT shells as points, the
 *  transform of g(r) as a line, and the line S = 1. */
int plot_sq(const char *cmd, const char *csv, const char *png);

/** A shape rendered (ray-cast, shaded) in three orthographic views along its principal
 *  axes. */
int plot_shape(const char *cmd, const osp_shape *s, const char *png);

/** A cut through a packing: the sections of the spheres by the plane y = y0, as discs in the
 *  x-z plane coloured by body.  NAN for y0 takes the middle of the box. */
int plot_cutaway(const char *cmd, const osp_dump *d, double y0, const char *png, const char *title);

#endif
