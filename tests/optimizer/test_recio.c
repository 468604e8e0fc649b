/** \file test_recio.c  Checkpoint records (include/ospack/recio.h).
 *
 * Every double comes back bit for bit (denormals, -0, the largest finite values, infinities;
 * NaN stays NaN), and so do the extreme ints, longs and 64-bit words; the running checksum is
 * FNV-1a 64 (published test vectors) of exactly the bytes written; every truncation and every
 * one-byte change of a text fails the checksum; a reader stops at the first missing, short or
 * malformed record and names it. */
#include "ospack/recio.h"
#include "testutil.h"

#include <float.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Everything written by fill() into a malloc'd buffer; *trailer points at the trailer line. */
typedef struct text {
  char *buf;           //!< records + trailer, NUL-terminated
  size_t len;          //!< bytes in buf
  const char *trailer; //!< start of the trailer line "end <16 hex>"
  uint64_t sum;        //!< the writer's running checksum
} text;

static const double special[] = {
    0.0,      -0.0,     DBL_TRUE_MIN, -DBL_TRUE_MIN, 1e-310, DBL_MIN - DBL_TRUE_MIN, DBL_MIN,
    -DBL_MIN, DBL_MAX,  -DBL_MAX,     1.0 / 3.0,     0.1,    1.0 + DBL_EPSILON,      -1e300,
    INFINITY, -INFINITY};
#define NSPECIAL ((long)(sizeof special / sizeof special[0]))
static const int ints[] = {INT_MIN, -1, 0, 1, INT_MAX};
static const uint64_t words[] = {0, 1, 0x8000000000000000ULL, UINT64_MAX, 0x2aULL};

static void fill(osp_rec_writer *w)
{
  osp_rec_put_header(w, "test-records", 3);
  osp_rec_put_d(w, "special", special, NSPECIAL);
  osp_rec_put_1d(w, "nan", NAN);
  osp_rec_put_1l(w, "lmin", LONG_MIN);
  osp_rec_put_1l(w, "lmax", LONG_MAX);
  osp_rec_put_i(w, "ints", ints, 5);
  osp_rec_put_x64(w, "words", words, 5);
  osp_rec_put_d(w, "empty", NULL, 0);
  osp_rec_begin(w, "mixed", 2); /* 2 groups of (long, word, double) */
  for (int j = 0; j < 2; j++) {
    osp_rec_l(w, -7 * j);
    osp_rec_x64(w, words[3 - j]);
    osp_rec_d(w, special[2 + j]);
  }
  osp_rec_end(w);
}

static text write_text(void)
{
  text t = {0};
  FILE *fp = open_memstream(&t.buf, &t.len);
  assert_non_null(fp);
  osp_rec_writer w;
  osp_rec_writer_init(&w, fp);
  fill(&w);
  t.sum = w.sum;
  assert_int_equal(osp_rec_put_trailer(&w, "end"), 0);
  assert_int_equal(fclose(fp), 0);
  assert_int_equal(t.len, strlen(t.buf));
  t.trailer = strstr(t.buf, "\nend ");
  assert_non_null(t.trailer);
  t.trailer++;
  assert_int_equal(strlen(t.trailer), 21); /* "end " 16 hex "\n" */
  return t;
}

/* Read what fill() wrote from [s, end) and check every value; returns r.bad. */
static int read_back(const char *s, const char *end, const char **key, int check)
{
  osp_rec_reader r;
  osp_rec_reader_init(&r, s, end);
  double d[NSPECIAL];
  int iv[5];
  if (!osp_rec_get_word(&r, "test-records") || osp_rec_next_l(&r) != 3) r.bad = 1;
  osp_rec_get_d(&r, "special", d, NSPECIAL);
  double vnan = osp_rec_get_1d(&r, "nan");
  long lmin = osp_rec_get_1l(&r, "lmin"), lmax = osp_rec_get_1l(&r, "lmax");
  osp_rec_get_i(&r, "ints", iv, 5, INT_MIN, INT_MAX);
  uint64_t wv[5] = {0};
  if (osp_rec_get(&r, "words", 5) >= 0)
    for (int i = 0; i < 5; i++)
      wv[i] = osp_rec_next_x64(&r);
  osp_rec_get_d(&r, "empty", NULL, 0);
  long ml[2] = {0};
  uint64_t mw[2] = {0};
  double md[2] = {0};
  if (osp_rec_get(&r, "mixed", 2) >= 0)
    for (int j = 0; j < 2; j++) {
      ml[j] = osp_rec_next_l(&r);
      mw[j] = osp_rec_next_x64(&r);
      md[j] = osp_rec_next_d(&r);
    }
  if (!r.bad && !osp_rec_at_end(&r)) r.bad = 2;
  *key = r.key;
  if (check) {
    assert_int_equal(r.bad, 0);
    for (long i = 0; i < NSPECIAL; i++)
      if (memcmp(&d[i], &special[i], sizeof d[i]) != 0)
        fail_msg("special[%ld] = %a came back as %a", i, special[i], d[i]);
    assert_true(signbit(d[1]) && d[1] == 0.0); /* -0 keeps its sign */
    assert_true(d[2] > 0 && d[2] / 2 == 0);    /* the smallest denormal is not flushed */
    assert_true(isnan(vnan));
    assert_true(lmin == LONG_MIN && lmax == LONG_MAX);
    assert_memory_equal(iv, ints, sizeof ints);
    assert_memory_equal(wv, words, sizeof words);
    for (int j = 0; j < 2; j++) {
      assert_int_equal(ml[j], -7 * j);
      assert_true(mw[j] == words[3 - j]);
      assert_memory_equal(&md[j], &special[2 + j], sizeof md[j]);
    }
  }
  return r.bad;
}

static void test_checksum_is_fnv1a(void **unused)
{
  (void)unused;
  /* FNV-1a 64 test vectors (Fowler/Noll/Vo reference test suite) */
  assert_true(osp_rec_checksum("", 0) == 0xcbf29ce484222325ULL);
  assert_true(osp_rec_checksum("a", 1) == 0xaf63dc4c8601ec8cULL);
  assert_true(osp_rec_checksum("foobar", 6) == 0x85944171f73967e8ULL);
  /* the running sum is the checksum of exactly the bytes before the trailer, and the trailer
   * carries it */
  text t = write_text();
  assert_true(t.sum == osp_rec_checksum(t.buf, (size_t)(t.trailer - t.buf)));
  char hex[17];
  snprintf(hex, sizeof hex, "%016llx", (unsigned long long)t.sum);
  assert_memory_equal(t.trailer + 4, hex, 16);
  assert_true(osp_rec_sum_ok(t.trailer + 4, t.buf, (size_t)(t.trailer - t.buf)));
  free(t.buf);
}

static void test_round_trip(void **unused)
{
  (void)unused;
  text t = write_text();
  const char *key;
  read_back(t.buf, t.trailer, &key, 1);
  /* writing what was read gives the same bytes (one record suffices: all share the code) */
  double d[NSPECIAL];
  osp_rec_reader r;
  osp_rec_reader_init(&r, t.buf, t.trailer);
  assert_true(osp_rec_get_word(&r, "test-records"));
  assert_int_equal(osp_rec_next_l(&r), 3);
  osp_rec_get_d(&r, "special", d, NSPECIAL);
  assert_int_equal(r.bad, 0);
  char *b2 = NULL;
  size_t l2 = 0;
  FILE *fp = open_memstream(&b2, &l2);
  assert_non_null(fp);
  osp_rec_writer w;
  osp_rec_writer_init(&w, fp);
  osp_rec_put_header(&w, "test-records", 3);
  osp_rec_put_d(&w, "special", d, NSPECIAL);
  fclose(fp);
  assert_memory_equal(b2, t.buf, l2);
  assert_int_equal(strncmp(t.buf + l2, "nan 1 ", 6), 0); /* exactly the first two lines */
  free(b2);
  free(t.buf);
}

static void test_truncation_rejected(void **unused)
{
  (void)unused;
  text t = write_text();
  size_t n = (size_t)(t.trailer - t.buf);
  for (size_t cut = 0; cut < n; cut++) {
    /* the checksum catches every truncation ... */
    if (osp_rec_sum_ok(t.trailer + 4, t.buf, cut)) fail_msg("cut at %zu passes the checksum", cut);
    /* ... and the reader alone catches every one that removes a whole token */
    const char *key;
    const char *next = t.buf + cut;
    while (next < t.trailer && *next != ' ' && *next != '\n')
      next++;
    int whole_token_lost = next < t.trailer - 1; /* more than the rest of one token is gone */
    if (whole_token_lost && !read_back(t.buf, t.buf + cut, &key, 0))
      fail_msg("cut at %zu read as complete", cut);
  }
  /* a missing record is named: cut at the start of each line */
  for (const char *line = strchr(t.buf, '\n') + 1; line < t.trailer;
       line = strchr(line, '\n') + 1) {
    char want[64];
    sscanf(line, "%63s", want);
    const char *key;
    assert_true(read_back(t.buf, line, &key, 0));
    assert_string_equal(key, want);
  }
  free(t.buf);
}

static void test_checksum_mismatch_rejected(void **unused)
{
  (void)unused;
  text t = write_text();
  size_t n = (size_t)(t.trailer - t.buf);
  for (size_t i = 0; i < n; i++) { /* every one-byte change, in every byte */
    for (int bit = 0; bit < 8; bit++) {
      t.buf[i] ^= (char)(1 << bit);
      if (osp_rec_sum_ok(t.trailer + 4, t.buf, n))
        fail_msg("flipping bit %d of byte %zu passes the checksum", bit, i);
      t.buf[i] ^= (char)(1 << bit);
    }
  }
  assert_true(osp_rec_sum_ok(t.trailer + 4, t.buf, n));
  char bad[17];
  memcpy(bad, t.trailer + 4, 16);
  bad[15] = bad[15] == '0' ? '1' : '0'; /* a wrong digit */
  assert_false(osp_rec_sum_ok(bad, t.buf, n));
  memcpy(bad, "zzzzzzzzzzzzzzzz", 16); /* not hex */
  assert_false(osp_rec_sum_ok(bad, t.buf, n));
  free(t.buf);
}

static int read_one(const char *s, long want, double *v, long cnt, const char **key)
{
  osp_rec_reader r;
  osp_rec_reader_init(&r, s, s + strlen(s));
  if (want == -2) { /* ints in [0, 9] */
    int iv[4];
    osp_rec_get_i(&r, "k", iv, cnt, 0, 9);
  } else if (osp_rec_get(&r, "k", want) >= 0) {
    for (long i = 0; i < cnt; i++)
      v[i] = osp_rec_next_d(&r);
  }
  if (!r.bad && !osp_rec_at_end(&r)) r.bad = 2;
  *key = r.key;
  return r.bad;
}

static void test_malformed_records_rejected(void **unused)
{
  (void)unused;
  double v[4] = {0};
  const char *key;
  assert_int_equal(read_one("k 2 0x1p+0 2\n", 2, v, 2, &key), 0);
  assert_true(v[0] == 1 && v[1] == 2);
  assert_int_equal(read_one("q 2 1 2\n", 2, v, 2, &key), 1); /* another key */
  assert_string_equal(key, "k");
  assert_int_equal(read_one("k 3 1 2 3\n", 2, v, 3, &key), 1); /* count not the one wanted */
  assert_int_equal(read_one("k -1 1\n", -1, v, 0, &key), 1);   /* negative count */
  assert_int_equal(read_one("k 2x 1 2\n", -1, v, 0, &key), 1); /* count not a number */
  assert_int_equal(read_one("k 2 1 two\n", 2, v, 2, &key), 1); /* value not a number */
  assert_int_equal(read_one("k 2 1\n", 2, v, 2, &key), 1);     /* value missing */
  assert_int_equal(read_one("k 2 1 2 3\n", 2, v, 2, &key), 2); /* data after the last record */
  assert_int_equal(read_one("k", 1, v, 1, &key), 1);           /* count missing */
  assert_int_equal(read_one("", 1, v, 1, &key), 1);            /* nothing */
  char longtok[100] = "k 1 0x1";
  memset(longtok + 7, '0', 70); /* a 73-character number is refused, not cut */
  longtok[77] = '\0';
  assert_int_equal(read_one(longtok, 1, v, 1, &key), 1);
  assert_int_equal(read_one("k 3 0 9 5\n", -2, v, 3, &key), 0);
  assert_int_equal(read_one("k 3 0 10 5\n", -2, v, 3, &key), 1); /* int out of range */
  assert_int_equal(read_one("k 1 -1\n", -2, v, 1, &key), 1);

  /* the first problem sticks: later gets are no-ops returning 0 and the key stays */
  osp_rec_reader r;
  const char *s = "a 1 zz\nb 1 0x1p+0\n";
  osp_rec_reader_init(&r, s, s + strlen(s));
  assert_true(osp_rec_get_1d(&r, "a") == 0);
  assert_true(r.bad);
  assert_true(osp_rec_get_1d(&r, "b") == 0); /* though "b 1 0x1p+0" is fine */
  assert_string_equal(r.key, "a");
  /* a header word that does not match is reported without setting bad */
  osp_rec_reader_init(&r, s, s + strlen(s));
  assert_false(osp_rec_get_word(&r, "b"));
  assert_false(r.bad);
}

static void test_write_failure_reported(void **unused)
{
  (void)unused;
  FILE *fp = fopen("/dev/null", "r"); /* writes to a read-only stream fail */
  assert_non_null(fp);
  osp_rec_writer w;
  osp_rec_writer_init(&w, fp);
  fill(&w);
  assert_int_equal(osp_rec_put_trailer(&w, "end"), -1);
  fclose(fp);
}

int main(void)
{
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_checksum_is_fnv1a),
      cmocka_unit_test(test_round_trip),
      cmocka_unit_test(test_truncation_rejected),
      cmocka_unit_test(test_checksum_mismatch_rejected),
      cmocka_unit_test(test_malformed_records_rejected),
      cmocka_unit_test(test_write_failure_reported),
  };
  return osp_run_tests(tests);
}
