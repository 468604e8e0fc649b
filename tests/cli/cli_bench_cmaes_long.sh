#!/bin/bash
# End-to-end: `ospack bench cmaes --quick` prints the table and writes a valid JSON list;
# bad options exit 1 with one message each and leave no file behind; the whole table (n = 10
# and 20, 11 seeds, ~15 s) within 1.10 x the reference on every row that has one
# (cli_bench_cmaes.sh full; CI runs its n = 10 rows).
# usage: bash cli_bench_cmaes_long.sh /path/to/ospack /path/to/tests
set -u
OSPACK=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

"$OSPACK" bench cmaes --quick --json "$tmp/c.json" > "$tmp/out" 2> "$tmp/err" || fail "quick run exited $?: $(cat "$tmp/err")"
for f in sphere ellipsoid rosenbrock rastrigin; do
  grep -q "^$f  *10 " "$tmp/out" || fail "no row for $f n=10"
done
grep -q "noisy sphere" "$tmp/out" || fail "no noisy-sphere comparison"
grep -q "cost of one generation" "$tmp/out" || fail "no timing"
grep -q "^ *97 " "$tmp/out" || fail "no timing at n = 97"
for k in function n lambda evaluations_median successes runs; do
  grep -q "\"$k\"" "$tmp/c.json" || fail "key $k missing from the JSON"
done
[ "$(grep -c '"function"' "$tmp/c.json")" -eq 4 ] || fail "expected 4 entries in --quick mode"
# every quick case must converge in all 3 runs
[ "$(grep -c '"successes": 3' "$tmp/c.json")" -eq 4 ] || fail "a quick case did not converge 3/3"
ls "$tmp" | grep -q tmp && fail "temporary file left behind"

"$OSPACK" bench cmaes --runs 0 --bogus > /dev/null 2> "$tmp/err2" && fail "bad options accepted"
[ "$(wc -l < "$tmp/err2")" -eq 2 ] || fail "expected one message per problem: $(cat "$tmp/err2")"
grep -q "^ospack bench cmaes: --runs 0 is out of range \[1, 101\]$" "$tmp/err2" || fail "--runs 0 message: $(cat "$tmp/err2")"
grep -q "^ospack bench cmaes: unknown option '--bogus'" "$tmp/err2" || fail "--bogus message: $(cat "$tmp/err2")"
"$OSPACK" bench cmaes --quick --json "$tmp/no/such/dir/x.json" > /dev/null 2> "$tmp/err3" && fail "unwritable --json accepted"
grep -q "^ospack bench cmaes: cannot create '$tmp/no/such/dir/x.json': No such file or directory$" "$tmp/err3" ||
  fail "unwritable --json message: $(cat "$tmp/err3")"
"$OSPACK" bench cmaes --help | grep -q -- "--runs" || fail "--help does not list --runs"
bash "$(dirname "$0")/cli_bench_cmaes.sh" "$OSPACK" "$2" full > "$tmp/full" || fail "the whole table: $(grep FAIL "$tmp/full")"
echo "PASS"
