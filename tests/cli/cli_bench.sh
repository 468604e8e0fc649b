#!/bin/bash
# End-to-end: `ospack bench` on a tiny bed (a 60-particle template, 120 particles, 1 repeat) prints
# the step table with every row and the run configuration, writes a JSON list with the keys
# scripts rely on, the run suite writes a LAMMPS bed whose counts match, and bad flags exit 1 with
# one message each and leave no file behind.
# usage: bash cli_bench.sh /path/to/ospack /path/to/tests
set -u
OSPACK=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
tiny="--template 60 --template-time 0.15 --particles 120 --repeats 1 --relax 5"
export OMP_WAIT_POLICY=passive

"$OSPACK" bench steps $tiny --steps 3 --threads 1 --quick --json "$tmp/s.json" > "$tmp/out" 2> "$tmp/err" ||
  fail "steps suite exited $?: $(cat "$tmp/err")"
for row in "cell binning" "Morton sort" "neighbour list" "pair forces (fast)" "pair forces (reference)" \
           "half kick" "drift + rotate" "sphere update" "floor contacts" "body reduce" "whole step"; do
  grep -q "^$row" "$tmp/out" || fail "no row '$row' in the table"
done
for w in "compiler" "flags" "threads" "fast pair loop over reference" "ceilings of this machine"; do
  grep -q "$w" "$tmp/out" || fail "no '$w' in the output"
done
for k in name ns_per_item items threads median_s min_s unit sphere_steps_per_second; do
  grep -q "\"$k\"" "$tmp/s.json" || fail "key $k missing from the JSON"
done
[ "$(grep -c '"sphere_steps_per_second"' "$tmp/s.json")" -eq 1 ] || fail "expected one whole-step entry"
# the whole step did 360 spheres x 3 steps per sample
grep -A3 '"name": "whole step"' "$tmp/s.json" | grep -q '"items": 1080' || fail "whole-step items != 360 x 3"
ls "$tmp" | grep -q tmp && fail "temporary file left behind"

"$OSPACK" bench run $tiny --steps 4 --threads 1 --write-lammps "$tmp/bed" > "$tmp/run" 2> "$tmp/err" ||
  fail "run suite exited $?: $(cat "$tmp/err")"
grep -q "^sphere_steps_per_second: " "$tmp/run" || fail "run prints no rate"
grep -q "^360 atoms" "$tmp/bed.data" || fail "data file does not hold 360 atoms"
[ "$(sed -n 3p "$tmp/bed.rigid")" = 120 ] || fail "rigid infile does not list 120 bodies"
[ "$(grep -c . "$tmp/bed.rigid")" -eq 123 ] || fail "rigid infile has the wrong number of lines"

# scaling: the sizes up to --particles (1,000 and 1,200), the same steps at each, one CSV row each
"$OSPACK" bench scaling --template 60 --template-time 0.15 --particles 1200 --repeats 3 --relax 5 --steps 4 \
  --threads 1 --csv "$tmp/sc.csv" > "$tmp/sc" 2> "$tmp/err" || fail "scaling suite exited $?: $(cat "$tmp/err")"
grep -q "3 rounds of 4 steps at every size" "$tmp/sc" || fail "scaling does not state its rounds and steps"
grep -q "^cost per sphere-step grows x[0-9.]* from 1000 to 1200 particles (median of 3 rounds" "$tmp/sc" ||
  fail "scaling prints no growth: $(tail -3 "$tmp/sc")"
[ "$(grep -c . "$tmp/sc.csv")" -eq 3 ] || fail "scaling CSV: expected a header and 2 rows"
awk -F, 'NR > 1 && $4 != 4 { exit 1 }' "$tmp/sc.csv" || fail "scaling CSV: steps per sample is not 4 at every size"

# approach: the default pour's protocol stepped in the bench loop; a few trimers for 10 ms
"$OSPACK" bench approach --particles 30 --t-max 0.01 --window 0.005 --phi-points 0 > "$tmp/ap" 2> "$tmp/err" ||
  fail "approach suite exited $?: $(cat "$tmp/err")"
grep -q "pour: 30 trimers, box 36.0 mm, E x 0.01" "$tmp/ap" || fail "approach does not pour the default trimer bed: $(head -12 "$tmp/ap")"

"$OSPACK" bench steps --particles 0 --bogus > /dev/null 2> "$tmp/err2" && fail "bad options accepted"
[ "$(wc -l < "$tmp/err2")" -eq 2 ] || fail "expected one message per problem: $(cat "$tmp/err2")"
grep -q -F -x "ospack bench steps: --particles 0 is out of range [1, 400000]" "$tmp/err2" &&
  grep -q -F -x "ospack bench steps: unknown option '--bogus' (see ospack bench steps --help)" "$tmp/err2" ||
  fail "messages for --particles 0 --bogus: $(cat "$tmp/err2")"
# refused DESC MESSAGE ARGS...: `ospack bench ARGS...` exits 1 with MESSAGE as its one line
refused() {
  local d=$1 want=$2
  shift 2
  "$OSPACK" bench "$@" > /dev/null 2> "$tmp/err3"
  local rc=$?
  [ "$rc" -eq 1 ] && [ "$(cat "$tmp/err3")" = "$want" ] || fail "$d: exit $rc, '$(cat "$tmp/err3")', want '$want'"
}
refused "peak with --csv" "ospack bench peak: unknown option '--csv' (see ospack bench peak --help)" peak --csv x.csv
refused "an unknown suite" "ospack bench: unknown suite 'nosuch' (see ospack bench --help)" nosuch
refused "--repeats 2x" "ospack bench steps: --repeats expects an integer, got '2x'" steps --repeats 2x
refused "unwritable --json" "ospack bench steps: cannot create '$tmp/no/such/dir/x.json': No such file or directory" \
  steps $tiny --json "$tmp/no/such/dir/x.json"
"$OSPACK" bench --help | grep -q "scaling" || fail "--help does not list the suites"
"$OSPACK" bench scaling --help | grep -q -- "--million" || fail "scaling --help does not list --million"
echo "PASS"
