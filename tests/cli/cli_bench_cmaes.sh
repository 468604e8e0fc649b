#!/bin/bash
# `ospack bench cmaes` against its reference: on every row with a reference figure, ospack's
# median evaluations to f < 1e-8 are at most 1.10 x the reference's (the README's claim); the
# table names the reference's source beside it, and a row without a reference figure
# (Rastrigin) says so instead of showing a number of ospack's own.  By default the n = 10 rows
# (sphere, ellipsoid, Rosenbrock, Rastrigin), 11 seeds as in the reference, ~2 s; with a third
# argument `full` the whole table (n = 10 and 20; cli_bench_cmaes_long.sh).  The CMA-ES runs
# are seeded: the same build gives the same medians every time, so 1.10 is not widened for
# noise (the 11 seeds are the reference's own count).
# usage: bash cli_bench_cmaes.sh OSPACK TESTS_DIR [full]
set -u
OSPACK=$1
. "$(dirname "$0")/lib_cli.sh"
if [ "${3:-}" = full ]; then
  args=(--runs 11) rows=8 refrows=6
else
  args=(--quick --runs 11) rows=4 refrows=3
fi
if "$OSPACK" bench cmaes "${args[@]}" --json "$T/c.json" > "$T/out" 2> "$T/err"; then
  ok "bench cmaes ${args[*]} runs"
else
  bad "bench cmaes ${args[*]} failed: $(cat "$T/err")"
fi
grep -q "^reference: Hansen's c-cmaes (github.com/CMA-ES/c-cmaes, commit b1c6beb6)," "$T/out" &&
  grep -q "^  11 seeds, x0 ~ U\[-5,5\]^n, sigma0 = 2.5, default lambda, median evaluations to f < 1e-8;" "$T/out" &&
  ok "the table names the reference's source" || bad "no source of the reference: $(head -12 "$T/out")"

# one line per row from the JSON: function n evaluations successes runs reference
awk '/^  {/ { f = ""; n = ""; e = ""; s = ""; r = ""; ref = "" }
     { v = $2; sub(/,$/, "", v); gsub(/"/, "", v) }
     $1 == "\"function\":" { f = v } $1 == "\"n\":" { n = v } $1 == "\"evaluations_median\":" { e = v }
     $1 == "\"successes\":" { s = v } $1 == "\"runs\":" { r = v } $1 == "\"reference_evaluations\":" { ref = v }
     /^  }/ { print f, n, e, s, r, ref }' "$T/c.json" > "$T/rows"
[ "$(wc -l < "$T/rows")" -eq "$rows" ] && ok "$rows rows in the JSON" || bad "rows: $(cat "$T/rows")"
[ "$(awk '$6 != "null"' "$T/rows" | wc -l)" -eq "$refrows" ] && ok "$refrows rows with a reference figure" ||
  bad "rows with a reference: $(cat "$T/rows")"
while read -r f n e s r ref; do
  if [ "$ref" = null ]; then
    # the printed reference column of a row without a figure holds no number
    awk -v f="$f" -v n="$n" '$1 == f && $2 == n { found = 1; ok = $6 == "none" && $7 == "-" } END { exit !(found && ok) }' "$T/out" &&
      ok "$f n = $n: no reference figure, and the table says so" || bad "$f n = $n: reference column: $(grep "^$f  *$n " "$T/out")"
    continue
  fi
  awk -v e="$e" -v ref="$ref" -v s="$s" 'BEGIN { exit !(s > 0 && e > 0 && ref > 0 && e <= 1.10 * ref) }' &&
    ok "$f n = $n: $e evaluations <= 1.10 x the reference's $ref ($s/$r runs reached 1e-8)" ||
    bad "$f n = $n: $e evaluations ($s/$r runs reached 1e-8) against the reference's $ref: more than 1.10 x"
  # the printed row agrees with the JSON
  awk -v f="$f" -v n="$n" -v e="$e" -v ref="$ref" '$1 == f && $2 == n { found = 1; ok = $4 == e && $6 == ref && $7 == sprintf("%.3f", e / ref) }
       END { exit !(found && ok) }' "$T/out" && ok "$f n = $n: the table's row agrees" ||
    bad "$f n = $n: table row $(grep "^$f  *$n " "$T/out")"
done < "$T/rows"
finish cli_bench_cmaes
