/** \file recio.h  Checkpoint records: "key count v1 v2 ..." text lines, exact numbers, checksum.
 *
 * The text both checkpoint files are made of (cmaes_save and the optimizer's checkpoint): a
 * header line "MAGIC VERSION", then one record per line, a key, the number of values and the
 * values, each preceded by one space:
 *
 *     sigma 1 0x1.3333333333333p-2
 *     m 3 0x1p+0 -0x0p+0 0x0.0000000000001p-1022
 *     seed 1 000000000000002a
 *
 * Doubles are C99 hex floats ("%a"), exact for every value: denormals, -0, +-inf and NaN
 * (printed "nan" or "-nan", read back as a NaN) included.  Integers are decimal, 64-bit words
 * (seeds, generator states) 16 hex digits.  The writer keeps a running FNV-1a (64-bit) checksum
 * of every byte it writes; the caller closes the text with the trailer line "ENDKEY <16 hex>"
 * (osp_rec_put_trailer), and a loader checks it (osp_rec_sum_ok) before parsing, so truncation
 * and corruption are caught whatever they hit.
 *
 * The reader is a cursor over the checksummed part of a buffer.  Each get names the record it
 * expects (key, and the count unless it is -1); the first problem sets `bad` and leaves `key`
 * naming the record being read; every later call is a no-op returning 0 (or -1), so a loader
 * reads a block of records and tests `bad` once ("bad or missing record '%s'").  Tokens are
 * separated by spaces and newlines and are at most 63 characters long.
 *
 * Plain stdio, no allocation; nothing is printed. */
#ifndef OSPACK_RECIO_H
#define OSPACK_RECIO_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

/* ---- writer ---- */

typedef struct osp_rec_writer {
  FILE *fp;     //!< destination stream (not closed here)
  uint64_t sum; //!< FNV-1a 64 of every byte written since osp_rec_writer_init
  int bad;      //!< a write failed (sticky)
} osp_rec_writer;

/** Start writing records to fp; the checksum starts empty. */
void osp_rec_writer_init(osp_rec_writer *w, FILE *fp);

/** Header line "magic version". */
void osp_rec_put_header(osp_rec_writer *w, const char *magic, int version);

/** A record value by value: osp_rec_begin writes "key cnt", each osp_rec_d/l/x64 one value
 *  (" %a", " %ld", " %016" PRIx64), osp_rec_end the newline.  The caller writes cnt values. */
void osp_rec_begin(osp_rec_writer *w, const char *key, long cnt);
void osp_rec_d(osp_rec_writer *w, double v);
void osp_rec_l(osp_rec_writer *w, long v);
void osp_rec_x64(osp_rec_writer *w, uint64_t v);
void osp_rec_end(osp_rec_writer *w);

/** Whole records: cnt doubles, ints or 64-bit words; one double; one long. */
void osp_rec_put_d(osp_rec_writer *w, const char *key, const double *v, long cnt);
void osp_rec_put_i(osp_rec_writer *w, const char *key, const int *v, long cnt);
void osp_rec_put_x64(osp_rec_writer *w, const char *key, const uint64_t *v, long cnt);
void osp_rec_put_1d(osp_rec_writer *w, const char *key, double v);
void osp_rec_put_1l(osp_rec_writer *w, const char *key, long v);

/** Trailer line "endkey <checksum as 16 hex digits>" (the trailer itself is not summed).
 *  Returns 0 when every write since osp_rec_writer_init succeeded, else -1. */
int osp_rec_put_trailer(osp_rec_writer *w, const char *endkey);

/* ---- checksum ---- */

/** FNV-1a 64 of s[0..len). */
uint64_t osp_rec_checksum(const char *s, size_t len);

/** 1 when the 16 characters at hex are the checksum of s[0..len) in hex, else 0. */
int osp_rec_sum_ok(const char *hex, const char *s, size_t len);

/* ---- reader ---- */

typedef struct osp_rec_reader {
  const char *s;   //!< cursor
  const char *end; //!< end of the checksummed part
  const char *key; //!< record being read, for messages ("header" before the first)
  int bad;         //!< a problem was seen (sticky)
} osp_rec_reader;

/** Read records from [s, end). */
void osp_rec_reader_init(osp_rec_reader *r, const char *s, const char *end);

/** 1 when the next token is `word` (a header's magic), else 0; never sets bad. */
int osp_rec_get_word(osp_rec_reader *r, const char *word);

/** Expect "key cnt" and return cnt; want >= 0 requires cnt == want.  -1 (bad set) when the
 *  key differs, the count is not a non-negative integer or not the one wanted. */
long osp_rec_get(osp_rec_reader *r, const char *key, long want);

/** The next value of the current record: a double, a decimal long, a hex 64-bit word. */
double osp_rec_next_d(osp_rec_reader *r);
long osp_rec_next_l(osp_rec_reader *r);
uint64_t osp_rec_next_x64(osp_rec_reader *r);

/** Whole records: one double or long (0 on failure); cnt doubles; cnt ints in [lo, hi]. */
double osp_rec_get_1d(osp_rec_reader *r, const char *key);
long osp_rec_get_1l(osp_rec_reader *r, const char *key);
void osp_rec_get_d(osp_rec_reader *r, const char *key, double *v, long cnt);
void osp_rec_get_i(osp_rec_reader *r, const char *key, int *v, long cnt, int lo, int hi);

/** The most values the rest of the text can still hold (each takes at least two bytes, a
 *  separator and a digit): a loader refuses a count above it before allocating for it. */
size_t osp_rec_room(const osp_rec_reader *r);

/** Skip white space; 1 when nothing is left before the end. */
int osp_rec_at_end(osp_rec_reader *r);

#endif
