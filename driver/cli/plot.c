/** \file plot.c  PNG pictures through gnuplot (see plot.h).
 *
 * gnuplot runs as a child process (posix_spawn, stdout and stderr to /dev/null) on a
 * generated script; its exit status decides success.  The shape render is computed here: an
 * orthographic ray cast of the union (for each pixel the highest sphere surface along the
 * view, shaded by a Lambert term plus a small specular highlight from a fixed light), written
 * as an RGB byte image that gnuplot only displays (`with rgbimage`). */
#include "plot.h"

#include "cli.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <spawn.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

extern char **environ;

int plot_wanted(void)
{
  const char *off = getenv("OSPACK_NO_PLOTS");
  return !(off && *off && strcmp(off, "0") != 0);
}

int plot_available(char *out, size_t outsz)
{
  if (!plot_wanted()) return 0;
  const char *path = getenv("PATH");
  if (!path || !*path) return 0;
  for (const char *p = path; *p;) {
    const char *c = strchr(p, ':');
    size_t n = c ? (size_t)(c - p) : strlen(p);
    if (n > 0 && n + 9 < outsz) {
      snprintf(out, outsz, "%.*s/gnuplot", (int)n, p);
      struct stat sb;
      if (stat(out, &sb) == 0 && S_ISREG(sb.st_mode) && access(out, X_OK) == 0) return 1;
    }
    p = c ? c + 1 : p + n;
  }
  return 0;
}

void plot_quote(FILE *fp, const char *s)
{
  fputc('\'', fp);
  for (; *s; s++) {
    if (*s == '\'') fputc('\'', fp);
    fputc(*s, fp);
  }
  fputc('\'', fp);
}

/* directory part of a path ("." when none) */
static void dir_of(const char *path, char *dir, size_t n)
{
  snprintf(dir, n, "%s", path);
  char *slash = strrchr(dir, '/');
  if (!slash)
    snprintf(dir, n, ".");
  else if (slash == dir)
    dir[1] = '\0';
  else
    *slash = '\0';
}

int plot_begin(plot_job *p, const char *cmd, const char *png, int width, int height)
{
  memset(p, 0, sizeof *p);
  p->cmd = cmd;
  if (!plot_available(p->gnuplot, sizeof p->gnuplot)) {
    static int noted = 0; /* one note per process (the optimizer plots every generation) */
    if (!noted && plot_wanted())
      fprintf(stderr, "ospack %s: gnuplot not on PATH: no %s (the CSV files are complete)\n", cmd,
              png);
    noted = 1;
    return 0;
  }
  char dir[4096];
  dir_of(png, dir, sizeof dir);
  if (strlen(png) + 32 >= sizeof p->png || strlen(dir) + 32 >= sizeof p->script) {
    fprintf(stderr, "ospack %s: warning: path '%s' is too long; no picture\n", cmd, png);
    return -1;
  }
  snprintf(p->png, sizeof p->png, "%s", png);
  snprintf(p->script, sizeof p->script, "%s/.ospack-plot.XXXXXX", dir);
  int fd = mkstemp(p->script);
  if (fd < 0) {
    fprintf(stderr, "ospack %s: warning: cannot write a gnuplot script in '%s': %s; no %s\n", cmd,
            dir, strerror(errno), png);
    p->script[0] = '\0';
    return -1;
  }
  p->fp = fdopen(fd, "w");
  if (!p->fp) {
    close(fd);
    unlink(p->script);
    p->script[0] = '\0';
    return -1;
  }
  snprintf(p->tmp, sizeof p->tmp, "%.4000s.tmp%ld.png", png, (long)getpid());
  fprintf(p->fp,
          "if (strstrt(GPVAL_TERMINALS, 'pngcairo') > 0) { set terminal pngcairo size %d,%d "
          "font ',11' } else { set terminal png size %d,%d }\n"
          "set output ",
          width, height, width, height);
  plot_quote(p->fp, p->tmp);
  fprintf(p->fp, "\nset datafile separator ','\n");
  return 1;
}

const char *plot_data_path(plot_job *p, const char *suffix)
{
  snprintf(p->data, sizeof p->data, "%.4000s.tmp%ld.%.16s", p->png, (long)getpid(), suffix);
  return p->data;
}

int plot_end(plot_job *p)
{
  int ok = 0;
  if (p->fp) {
    fprintf(p->fp, "\nset output\n");
    int werr = ferror(p->fp);
    if (fclose(p->fp) != 0) werr = 1;
    p->fp = NULL;
    if (!werr) {
      posix_spawn_file_actions_t fa;
      posix_spawn_file_actions_init(&fa);
      posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
      posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
      posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
      char *args[] = {"gnuplot", p->script, NULL};
      pid_t pid;
      int status = 0;
      if (posix_spawn(&pid, p->gnuplot, &fa, NULL, args, environ) == 0 &&
          waitpid(pid, &status, 0) == pid && WIFEXITED(status) && WEXITSTATUS(status) == 0)
        ok = 1;
      posix_spawn_file_actions_destroy(&fa);
    }
  }
  if (p->script[0]) unlink(p->script);
  if (p->data[0]) unlink(p->data);
  struct stat sb;
  if (ok && stat(p->tmp, &sb) == 0 && sb.st_size > 0 && rename(p->tmp, p->png) == 0) return 1;
  unlink(p->tmp);
  fprintf(stderr, "ospack %s: warning: gnuplot failed; no %s (the CSV files are complete)\n",
          p->cmd, p->png);
  return -1;
}

/* first line of a file contains `word` as a CSV header cell */
static int header_has(const char *csv, const char *word)
{
  FILE *fp = fopen(csv, "r");
  if (!fp) return 0;
  char line[4096];
  int found = 0;
  if (fgets(line, sizeof line, fp)) {
    for (char *tok = strtok(line, ",\r\n"); tok; tok = strtok(NULL, ",\r\n")) {
      while (*tok == ' ')
        tok++;
      size_t n = strlen(tok);
      while (n > 0 && tok[n - 1] == ' ')
        tok[--n] = '\0';
      if (strcmp(tok, word) == 0) found = 1;
    }
  }
  fclose(fp);
  return found;
}

int plot_sweep(const char *cmd, const char *csv, const char *png, const char *xlabel)
{
  plot_job p;
  int st = plot_begin(&p, cmd, png, 900, 600);
  if (st <= 0) return st;
  FILE *fp = p.fp;
  fprintf(fp, "set grid\nset key bottom right\nset xlabel ");
  plot_quote(fp, xlabel);
  fprintf(fp, "\nset ylabel 'packing fraction'\nset title 'phi against the shape parameter "
              "(mean and standard error over replicas)'\nset offsets graph 0.03, graph 0.03, graph "
              "0.1, graph 0.1\n"
              "plot ");
  plot_quote(fp, csv);
  fprintf(fp,
          " using 'value':'phi':'phi_err' with yerrorbars pt 7 ps 1.2 lc rgb '#1f5fa8' title "
          "'phi (union in the slab)', '' using 'value':'phi' with lines lc rgb '#1f5fa8' notitle, "
          "'' using 'value':'phi_com' with linespoints pt 6 dt 2 lc rgb '#c0392b' title "
          "'phi_{com} (centres of mass)'\n");
  return plot_end(&p);
}

int plot_fit(const char *cmd, const char *points_csv, const char *curve_csv, const char *png)
{
  plot_job p;
  int st = plot_begin(&p, cmd, png, 900, 600);
  if (st <= 0) return st;
  FILE *fp = p.fp;
  fprintf(fp, "set grid\nset key bottom left\nset xlabel 'a / R'\nset ylabel 'packing fraction'\n"
              "set title 'two-region wall model fitted to phi in cylinders of radius R'\n"
              "set xrange [0:*]\nset offsets 0, graph 0.05, graph 0.1, graph 0.1\nplot ");
  int err = header_has(points_csv, "phi_err");
  plot_quote(fp, points_csv);
  if (err)
    fprintf(fp, " using 'a_over_R':'phi':'phi_err' with yerrorbars pt 7 ps 1.2 lc rgb '#1f5fa8' "
                "title 'measured'");
  else
    fprintf(fp,
            " using 'a_over_R':'phi' with points pt 7 ps 1.2 lc rgb '#1f5fa8' title 'measured'");
  if (curve_csv) {
    fprintf(fp, ", ");
    plot_quote(fp, curve_csv);
    fprintf(fp, " using 'a_over_R':'phi_fit' with lines lw 2 lc rgb '#c0392b' title 'fit'");
  }
  fprintf(fp, "\n");
  return plot_end(&p);
}

int plot_history(const char *dir)
{
  char csv[4096], png[4096];
  if (strlen(dir) + 16 >= sizeof csv) return -1;
  snprintf(csv, sizeof csv, "%s/history.csv", dir);
  snprintf(png, sizeof png, "%s/history.png", dir);
  if (access(csv, R_OK) != 0) {
    fprintf(stderr, "ospack optimize: warning: cannot read '%s'; no history plot\n", csv);
    return -1;
  }
  plot_job p;
  int st = plot_begin(&p, "optimize", png, 900, 600);
  if (st <= 0) return st;
  FILE *fp = p.fp;
  fprintf(fp,
          "set grid\nset key bottom right\nset xlabel 'generation'\nset ylabel 'packing fraction'\n"
          "set y2label 'step size sigma'\nset logscale y2\nset y2tics\nset ytics nomirror\n"
          "set title 'CMA-ES history: best, median and worst of each generation'\nplot ");
  plot_quote(fp, csv);
  fprintf(
      fp,
      " using 'generation':'best_phi' with lines lw 1 lc rgb '#2e8b57' title 'best', "
      "'' using 'generation':'median_phi' with lines lw 2 lc rgb '#1f5fa8' title 'median', "
      "'' using 'generation':'worst_phi' with lines lw 1 lc rgb '#999999' title 'worst', "
      "'' using 'generation':'incumbent_phi':'incumbent_err' with yerrorbars pt 7 ps 0.6 "
      "lc rgb '#c0392b' title 'incumbent (re-evaluated)', "
      "'' using 'generation':'sigma' axes x1y2 with lines dt 2 lc rgb '#555555' title 'sigma'\n");
  return plot_end(&p);
}

int plot_gofr(const char *cmd, const char *csv, const char *png)
{
  plot_job p;
  int st = plot_begin(&p, cmd, png, 900, 600);
  if (st <= 0) return st;
  FILE *fp = p.fp;
  fprintf(fp, "set grid\nset key top right\nset xlabel 'r / a'\nset ylabel 'g(r)'\n"
              "set title 'pair correlation of the particle centres'\nplot ");
  plot_quote(fp, csv);
  fprintf(fp, " every ::1 using 1:2 with lines lw 2 title 'g(r)', 1 with lines dt 2 lc rgb 'gray' "
              "notitle\n");
  return plot_end(&p);
}

int plot_sq(const char *cmd, const char *csv, const char *png)
{
  plot_job p;
  int st = plot_begin(&p, cmd, png, 900, 600);
  if (st <= 0) return st;
  FILE *fp = p.fp;
  fprintf(fp, "set grid\nset key top right\nset xlabel 'q a'\nset ylabel 'S(q)'\n"
              "set title 'structure factor'\nplot ");
  plot_quote(fp, csv);
  fprintf(fp, " every ::1 using 1:2 with linespoints pt 7 ps 0.7 title 'FFT of the density field', ");
  plot_quote(fp, csv);
  fprintf(fp, " every ::1 using 1:3 with lines lw 2 title 'transform of g(r)', 1 with lines dt 2 "
              "lc rgb 'gray' notitle\n");
  return plot_end(&p);
}

/* ------------------------------------------------------------------ shape render */

enum { VIEW_PX = 360, GAP = 24, LABEL_PX = 44 };

static void render_view(const osp_shape *s, int view, double half, unsigned char *img, int stride,
                        int x0, int y0)
{
  /* (u, v, w): u to the right, v up, w towards the viewer; u x v = w */
  static const int ax[3][3] = {{1, 2, 0}, {0, 2, 1}, {0, 1, 2}};
  static const double wsign[3] = {1, -1, 1};
  const double L[3] = {-0.35, 0.45, 0.82}, ln = sqrt(L[0] * L[0] + L[1] * L[1] + L[2] * L[2]);
  const double l[3] = {L[0] / ln, L[1] / ln, L[2] / ln};
  double H[3] = {l[0], l[1], l[2] + 1.0}, hn = sqrt(H[0] * H[0] + H[1] * H[1] + H[2] * H[2]);
  for (int k = 0; k < 3; k++)
    H[k] /= hn;
  const double base[3] = {70, 130, 200};
  for (int py = 0; py < VIEW_PX; py++)
    for (int px = 0; px < VIEW_PX; px++) {
      double u = -half + (px + 0.5) * (2 * half / VIEW_PX),
             v = -half + (py + 0.5) * (2 * half / VIEW_PX);
      double best = -INFINITY, n[3] = {0, 0, 0};
      for (int i = 0; i < s->n; i++) {
        double cu = s->c[i][ax[view][0]], cv = s->c[i][ax[view][1]],
               cw = wsign[view] * s->c[i][ax[view][2]];
        double du = u - cu, dv = v - cv, q = s->r[i] * s->r[i] - du * du - dv * dv;
        if (q <= 0) continue;
        double w = cw + sqrt(q);
        if (w > best) {
          best = w;
          n[0] = du / s->r[i];
          n[1] = dv / s->r[i];
          n[2] = (w - cw) / s->r[i];
        }
      }
      unsigned char *o = img + 3 * ((size_t)(y0 + py) * stride + x0 + px);
      if (best == -INFINITY) continue;
      double diff = fmax(0.0, n[0] * l[0] + n[1] * l[1] + n[2] * l[2]);
      double spec = pow(fmax(0.0, n[0] * H[0] + n[1] * H[1] + n[2] * H[2]), 40.0);
      for (int k = 0; k < 3; k++) {
        double c = base[k] * (0.25 + 0.85 * diff) + 255.0 * 0.35 * spec;
        o[k] = (unsigned char)(c < 0 ? 0 : (c > 255 ? 255 : c));
      }
    }
}

int plot_shape(const char *cmd, const osp_shape *s, const char *png)
{
  const int W = 3 * VIEW_PX + 4 * GAP, Hh = VIEW_PX + GAP + LABEL_PX;
  plot_job p;
  int st = plot_begin(&p, cmd, png, W, Hh + 40);
  if (st <= 0) return st;
  unsigned char *img = malloc((size_t)W * Hh * 3);
  if (!img) {
    fclose(p.fp);
    p.fp = NULL;
    return plot_end(&p);
  }
  memset(img, 255, (size_t)W * Hh * 3);
  double half = 0.5 * s->d_bounding * 1.04;
  for (int v = 0; v < 3; v++)
    render_view(s, v, half, img, W, GAP + v * (VIEW_PX + GAP), LABEL_PX);
  const char *dpath = plot_data_path(&p, "rgb");
  FILE *df = fopen(dpath, "wb");
  int bad = !df || fwrite(img, 1, (size_t)W * Hh * 3, df) != (size_t)W * Hh * 3;
  if (df && fclose(df) != 0) bad = 1;
  free(img);
  if (bad) {
    fclose(p.fp);
    p.fp = NULL;
    return plot_end(&p);
  }
  FILE *fp = p.fp;
  fprintf(fp,
          "unset border\nunset tics\nunset key\nset lmargin at screen 0\nset rmargin at screen 1\n"
          "set bmargin at screen 0\nset tmargin at screen %.6f\nset xrange [-0.5:%d.5]\nset yrange "
          "[-0.5:%d.5]\n",
          (double)Hh / (Hh + 40), W - 1, Hh - 1);
  fprintf(
      fp,
      "set title \"%s: %d sphere%s, V = %.4g m^3, bounding diameter %.4g mm, aspect ratio %.3f\" "
      "noenhanced\n",
      s->name, s->n, s->n > 1 ? "s" : "", s->volume, 1e3 * s->d_bounding, s->aspect_ratio);
  static const char *const what[3] = {"along principal axis 1 (smallest moment)",
                                      "along principal axis 2",
                                      "along principal axis 3 (largest moment)"};
  for (int v = 0; v < 3; v++)
    fprintf(fp, "set label %d \"view %s\" at %d,%d center front noenhanced\n", v + 1, what[v],
            GAP + v * (VIEW_PX + GAP) + VIEW_PX / 2, LABEL_PX / 2);
  fprintf(fp, "plot ");
  plot_quote(fp, dpath);
  fprintf(fp, " binary array=(%d,%d) format='%%uchar%%uchar%%uchar' with rgbimage\n", W, Hh);
  return plot_end(&p);
}

/* ------------------------------------------------------------------ cut-away */

int plot_cutaway(const char *cmd, const osp_dump *d, double y0, const char *png, const char *title)
{
  if (d->n == 0) return -1;
  if (isnan(y0)) y0 = 0.5 * (d->lo[1] + d->hi[1]);
  double a = 0, top = d->lo[2];
  for (size_t i = 0; i < d->n; i++) {
    a += d->r[i];
    top = fmax(top, d->z[i] + d->r[i]);
  }
  a /= (double)d->n;
  const double lx = (d->hi[0] - d->lo[0]) / a, hz = (top - d->lo[2]) / a;
  int wpx = 1000, hpx = (int)(wpx * hz / lx) + 80;
  if (hpx < 300) hpx = 300;
  if (hpx > 2400) { /* a tall bed: keep the height, narrow the picture */
    hpx = 2400;
    wpx = (int)(2400 * lx / hz) + 80;
    if (wpx < 300) wpx = 300;
  }
  plot_job p;
  int st = plot_begin(&p, cmd, png, wpx, hpx);
  if (st <= 0) return st;
  FILE *fp = p.fp;
  static const unsigned colours[8] = {0x1f5fa8, 0xc0392b, 0x2e8b57, 0xe69f00,
                                      0x8e44ad, 0x16a085, 0x7f8c8d, 0xd35400};
  fprintf(fp, "set datafile separator whitespace\n$cut << EOD\n");
  size_t ncut = 0;
  for (size_t i = 0; i < d->n; i++) {
    double dy = d->y[i] - y0;
    if (d->periodic[1]) {
      double ly = d->hi[1] - d->lo[1];
      dy -= ly * rint(dy / ly);
    }
    double q = d->r[i] * d->r[i] - dy * dy;
    if (q <= 0) continue;
    unsigned long long key =
        d->has_mol ? (unsigned long long)d->mol[i] : (unsigned long long)d->id[i];
    unsigned col = colours[(key * 2654435761ULL >> 7) % 8];
    double x = d->x[i];
    if (d->periodic[0]) {
      double lxx = d->hi[0] - d->lo[0];
      x = d->lo[0] + fmod(fmod(x - d->lo[0], lxx) + lxx, lxx);
    }
    fprintf(fp, "%.6g %.6g %.6g %u\n", (x - d->lo[0]) / a, (d->z[i] - d->lo[2]) / a, sqrt(q) / a,
            col);
    ncut++;
  }
  fprintf(fp, "EOD\n");
  fprintf(
      fp,
      "set size ratio -1\nunset key\nset xlabel 'x / a'\nset ylabel 'z / a'\n"
      "set xrange [0:%.6g]\nset yrange [0:%.6g]\nset title \"%s: section y = %.5g, %zu spheres cut "
      "(a = mean sphere radius = %.4g)\" noenhanced\n",
      lx, hz * 1.02, title ? title : "packing", y0, ncut, a);
  fprintf(
      fp,
      "set style fill solid 0.85 noborder\nplot $cut using 1:2:3:4 with circles lc rgb variable\n");
  return plot_end(&p);
}
