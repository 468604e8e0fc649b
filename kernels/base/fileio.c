/** \file fileio.c  Atomic file output and bounded whole-file input (see fileio.h). */
#include "ospack/fileio.h"

#include "ospack/error.h"

#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

int osp_afile_open(osp_afile *af, const char *path)
{
  memset(af, 0, sizeof *af);
  size_t n = strlen(path);
  if (n == 0 || n + 16 >= sizeof af->path)
    return OSP_ERROR(OSP_EINVAL, "output path '%s' is empty or too long", path);
  memcpy(af->path, path, n + 1);
  snprintf(af->tmp, sizeof af->tmp, "%s.tmpXXXXXX", path);
  int fd = mkstemp(af->tmp);
  if (fd < 0)
    return OSP_ERROR(OSP_EIO, "cannot create '%s': %s", path, strerror(errno));
  /* mkstemp creates the file 0600; give it the permissions a plain fopen would */
  static mode_t mask = (mode_t)-1;
  if (mask == (mode_t)-1) {
    mask = umask(022);
    umask(mask);
  }
  fchmod(fd, 0666 & ~mask);
  af->fp = fdopen(fd, "w");
  if (!af->fp) {
    int e = errno;
    close(fd);
    unlink(af->tmp);
    return OSP_ERROR(OSP_EIO, "cannot write '%s': %s", path, strerror(e));
  }
  return OSP_OK;
}

static void fsync_parent(const char *path)
{
  char dir[4096];
  snprintf(dir, sizeof dir, "%s", path);
  char *slash = strrchr(dir, '/');
  if (slash == dir) slash[1] = '\0';
  else if (slash) *slash = '\0';
  else snprintf(dir, sizeof dir, ".");
  int fd = open(dir, O_RDONLY | O_DIRECTORY);
  if (fd >= 0) {
    fsync(fd);
    close(fd);
  }
}

int osp_afile_commit(osp_afile *af)
{
  if (!af->fp) return OSP_ERROR(OSP_EINVAL, "commit of a file that is not open");
  int bad = ferror(af->fp);
  if (fflush(af->fp) != 0) bad = 1;
  int e = errno;
  if (!bad && fsync(fileno(af->fp)) != 0) {
    bad = 1;
    e = errno;
  }
  if (fclose(af->fp) != 0 && !bad) {
    bad = 1;
    e = errno;
  }
  af->fp = NULL;
  if (bad) {
    unlink(af->tmp);
    return OSP_ERROR(OSP_EIO, "cannot write '%s': %s", af->path, strerror(e ? e : EIO));
  }
  if (rename(af->tmp, af->path) != 0) {
    e = errno;
    unlink(af->tmp);
    return OSP_ERROR(OSP_EIO, "cannot rename onto '%s': %s", af->path, strerror(e));
  }
  fsync_parent(af->path);
  return OSP_OK;
}

void osp_afile_abort(osp_afile *af)
{
  if (af->fp) {
    fclose(af->fp);
    af->fp = NULL;
  }
  if (af->tmp[0]) unlink(af->tmp);
  af->tmp[0] = '\0';
}

int osp_read_file(const char *path, size_t max_bytes, char **out, size_t *len)
{
  *out = NULL;
  if (len) *len = 0;
  FILE *fp = fopen(path, "rb");
  if (!fp) return OSP_ERROR(OSP_EIO, "cannot open '%s': %s", path, strerror(errno));
  size_t cap = 4096, n = 0;
  char *buf = malloc(cap + 1);
  if (!buf) {
    fclose(fp);
    return OSP_ERROR(OSP_ENOMEM, "out of memory reading '%s'", path);
  }
  for (;;) {
    if (n == cap) {
      if (cap >= max_bytes) {
        free(buf);
        fclose(fp);
        return OSP_ERROR(OSP_EFORMAT, "'%s' is larger than %zu bytes", path, max_bytes);
      }
      cap = cap * 2 > max_bytes ? max_bytes : cap * 2;
      char *nb = realloc(buf, cap + 1);
      if (!nb) {
        free(buf);
        fclose(fp);
        return OSP_ERROR(OSP_ENOMEM, "out of memory reading '%s'", path);
      }
      buf = nb;
    }
    size_t got = fread(buf + n, 1, cap - n, fp);
    n += got;
    if (got == 0) break;
  }
  int err = ferror(fp);
  fclose(fp);
  if (err) {
    free(buf);
    return OSP_ERROR(OSP_EIO, "cannot read '%s' (is it a directory?)", path);
  }
  buf[n] = '\0';
  *out = buf;
  if (len) *len = n;
  return OSP_OK;
}
