/** \file recio.c  Checkpoint records (see recio.h).
 *
 * FNV-1a 64 (Fowler, Noll, Vo): h = 0xcbf29ce484222325; for each byte b, h = (h ^ b) *
 * 0x100000001b3 mod 2^64.  The multiplier is odd, so every step is a bijection of h: a file
 * that differs from the one summed in a single byte always fails the check.  It is a guard
 * against truncation and accidents, not against a forger. */
#include "ospack/recio.h"

#include <inttypes.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#define FNV_OFFSET 0xcbf29ce484222325ULL
#define FNV_PRIME 0x100000001b3ULL
#define TOKEN_CAP 64

static uint64_t fnv1a_more(uint64_t h, const char *s, size_t len)
{
  for (size_t i = 0; i < len; i++) {
    h ^= (unsigned char)s[i];
    h *= FNV_PRIME;
  }
  return h;
}

uint64_t osp_rec_checksum(const char *s, size_t len)
{
  return fnv1a_more(FNV_OFFSET, s, len);
}

int osp_rec_sum_ok(const char *hex, const char *s, size_t len)
{
  char h[17], *e;
  memcpy(h, hex, 16);
  h[16] = '\0';
  uint64_t sum = strtoull(h, &e, 16);
  return !*e && sum == osp_rec_checksum(s, len);
}

/* ---- writer ---- */

static void emit(osp_rec_writer *w, const char *s, size_t len)
{
  w->sum = fnv1a_more(w->sum, s, len);
  if (fwrite(s, 1, len, w->fp) != len) w->bad = 1;
}

/* One formatted number (TOKEN_CAP is ample for any of them) */
__attribute__((format(printf, 2, 3))) static void emitf(osp_rec_writer *w, const char *fmt, ...)
{
  char b[TOKEN_CAP];
  va_list ap;
  va_start(ap, fmt);
  int n = vsnprintf(b, sizeof b, fmt, ap);
  va_end(ap);
  if (n < 0 || (size_t)n >= sizeof b)
    w->bad = 1;
  else
    emit(w, b, (size_t)n);
}

void osp_rec_writer_init(osp_rec_writer *w, FILE *fp)
{
  w->fp = fp;
  w->sum = FNV_OFFSET;
  w->bad = 0;
}

void osp_rec_put_header(osp_rec_writer *w, const char *magic, int version)
{
  emit(w, magic, strlen(magic));
  emitf(w, " %d\n", version);
}

void osp_rec_begin(osp_rec_writer *w, const char *key, long cnt)
{
  emit(w, key, strlen(key));
  emitf(w, " %ld", cnt);
}

void osp_rec_d(osp_rec_writer *w, double v)
{
  emitf(w, " %a", v);
}
void osp_rec_l(osp_rec_writer *w, long v)
{
  emitf(w, " %ld", v);
}
void osp_rec_x64(osp_rec_writer *w, uint64_t v)
{
  emitf(w, " %016" PRIx64, v);
}
void osp_rec_end(osp_rec_writer *w)
{
  emit(w, "\n", 1);
}

void osp_rec_put_d(osp_rec_writer *w, const char *key, const double *v, long cnt)
{
  osp_rec_begin(w, key, cnt);
  for (long i = 0; i < cnt; i++)
    osp_rec_d(w, v[i]);
  osp_rec_end(w);
}

void osp_rec_put_i(osp_rec_writer *w, const char *key, const int *v, long cnt)
{
  osp_rec_begin(w, key, cnt);
  for (long i = 0; i < cnt; i++)
    osp_rec_l(w, v[i]);
  osp_rec_end(w);
}

void osp_rec_put_x64(osp_rec_writer *w, const char *key, const uint64_t *v, long cnt)
{
  osp_rec_begin(w, key, cnt);
  for (long i = 0; i < cnt; i++)
    osp_rec_x64(w, v[i]);
  osp_rec_end(w);
}

void osp_rec_put_1d(osp_rec_writer *w, const char *key, double v)
{
  osp_rec_put_d(w, key, &v, 1);
}

void osp_rec_put_1l(osp_rec_writer *w, const char *key, long v)
{
  osp_rec_begin(w, key, 1);
  osp_rec_l(w, v);
  osp_rec_end(w);
}

int osp_rec_put_trailer(osp_rec_writer *w, const char *endkey)
{
  if (fprintf(w->fp, "%s %016" PRIx64 "\n", endkey, w->sum) < 0) w->bad = 1;
  return w->bad || ferror(w->fp) ? -1 : 0;
}

/* ---- reader ---- */

void osp_rec_reader_init(osp_rec_reader *r, const char *s, const char *end)
{
  r->s = s;
  r->end = end;
  r->key = "header";
  r->bad = 0;
}

static void skip_ws(osp_rec_reader *r)
{
  while (r->s < r->end && (*r->s == ' ' || *r->s == '\n'))
    r->s++;
}

/* One whitespace-delimited token into tok[TOKEN_CAP] (NUL-terminated); 0 when none or too
 * long. */
static int token(osp_rec_reader *r, char *tok)
{
  skip_ws(r);
  size_t k = 0;
  while (r->s < r->end && *r->s != ' ' && *r->s != '\n') {
    if (k + 1 >= TOKEN_CAP) return 0;
    tok[k++] = *r->s++;
  }
  tok[k] = '\0';
  return k > 0;
}

/* The next token of a record, or NULL (bad set) when there is none. */
static const char *value_token(osp_rec_reader *r, char *tok)
{
  if (r->bad) return NULL;
  if (!token(r, tok)) {
    r->bad = 1;
    return NULL;
  }
  return tok;
}

int osp_rec_get_word(osp_rec_reader *r, const char *word)
{
  char tok[TOKEN_CAP];
  return token(r, tok) && strcmp(tok, word) == 0;
}

long osp_rec_get(osp_rec_reader *r, const char *key, long want)
{
  char tok[TOKEN_CAP], *e;
  if (r->bad) return -1;
  r->key = key;
  if (!token(r, tok) || strcmp(tok, key) != 0 || !token(r, tok)) {
    r->bad = 1;
    return -1;
  }
  long cnt = strtol(tok, &e, 10);
  if (*e || cnt < 0 || (want >= 0 && cnt != want)) {
    r->bad = 1;
    return -1;
  }
  return cnt;
}

double osp_rec_next_d(osp_rec_reader *r)
{
  char tok[TOKEN_CAP], *e;
  if (!value_token(r, tok)) return 0;
  double v = strtod(tok, &e);
  if (*e) r->bad = 1;
  return v;
}

long osp_rec_next_l(osp_rec_reader *r)
{
  char tok[TOKEN_CAP], *e;
  if (!value_token(r, tok)) return 0;
  long v = strtol(tok, &e, 10);
  if (*e) r->bad = 1;
  return v;
}

uint64_t osp_rec_next_x64(osp_rec_reader *r)
{
  char tok[TOKEN_CAP], *e;
  if (!value_token(r, tok)) return 0;
  unsigned long long v = strtoull(tok, &e, 16);
  if (*e) r->bad = 1;
  return (uint64_t)v;
}

double osp_rec_get_1d(osp_rec_reader *r, const char *key)
{
  return osp_rec_get(r, key, 1) < 0 ? 0 : osp_rec_next_d(r);
}

long osp_rec_get_1l(osp_rec_reader *r, const char *key)
{
  return osp_rec_get(r, key, 1) < 0 ? 0 : osp_rec_next_l(r);
}

void osp_rec_get_d(osp_rec_reader *r, const char *key, double *v, long cnt)
{
  if (osp_rec_get(r, key, cnt) < 0) return;
  for (long i = 0; i < cnt && !r->bad; i++)
    v[i] = osp_rec_next_d(r);
}

void osp_rec_get_i(osp_rec_reader *r, const char *key, int *v, long cnt, int lo, int hi)
{
  if (osp_rec_get(r, key, cnt) < 0) return;
  for (long i = 0; i < cnt && !r->bad; i++) {
    long x = osp_rec_next_l(r);
    if (x < lo || x > hi) r->bad = 1;
    v[i] = (int)x;
  }
}

size_t osp_rec_room(const osp_rec_reader *r)
{
  return r->s < r->end ? (size_t)(r->end - r->s) / 2 : 0;
}

int osp_rec_at_end(osp_rec_reader *r)
{
  skip_ws(r);
  return r->s == r->end;
}
