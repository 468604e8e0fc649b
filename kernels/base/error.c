/** \file error.c  Thread-local error message buffer (see error.h). */
#include "ospack/error.h"

#include <stdarg.h>
#include <stdio.h>

static _Thread_local char osp_errbuf[1024];

int osp_error_set(int code, const char *file, int line, const char *fmt, ...)
{
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(osp_errbuf, sizeof osp_errbuf, fmt, ap);
  va_end(ap);
#ifndef NDEBUG
  size_t n = 0;
  while (n < sizeof osp_errbuf && osp_errbuf[n]) n++;
  if (n + 1 < sizeof osp_errbuf)
    snprintf(osp_errbuf + n, sizeof osp_errbuf - n, " [%s:%d]", file, line);
#else
  (void)file;
  (void)line;
#endif
  return code;
}

const char *osp_error_message(void) { return osp_errbuf; }

void osp_error_clear(void) { osp_errbuf[0] = '\0'; }

const char *osp_strerror(int code)
{
  switch (code) {
  case OSP_OK: return "success";
  case OSP_EINVAL: return "invalid argument";
  case OSP_EIO: return "input/output error";
  case OSP_EFORMAT: return "malformed input";
  case OSP_ENOMEM: return "out of memory";
  case OSP_ERANGE: return "value out of range";
  case OSP_EUNSTABLE: return "simulation unstable";
  case OSP_EFAILED: return "computation failed";
  default: return "unknown error";
  }
}
