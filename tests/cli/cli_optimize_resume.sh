#!/usr/bin/env bash
# ospack optimize --resume: a run killed with SIGKILL at a random moment -- ten times -- and
# resumed each time reaches exactly the history of the uninterrupted run (every column but
# wall_seconds), the same last population, the same best and mean shapes and the same means.csv
# (every generation's mean, rebuilt by the resumes).  Right after each
# kill, history.csv agrees with the checkpoint (it trails it by at most one generation).
# Usage: bash cli_optimize_resume.sh /path/to/ospack /path/to/tests
set -u
OSPACK=$1
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
fail() {
  echo "FAIL: $*"
  exit 1
}
# each kill lets one to two generations pass (one written, then a random delay of up to one
# more): with 16 generations the tenth kill came at generation 9-13 in eight runs; 24 leave room
GENS=24
RUN="--spheres 2 --population 4 --generations $GENS --seed 11 --particles 60 --box-d 2.5
     --stiffness 3e-3 --t-max 0.2 --dt-frac 20 --phi-points 20000 --replicas-incumbent 2 --threads 2 -q
     --screen-bed-d 6 --screen-box-d 2.5 --screen-phi-points 20000"
now() { date +%s.%N; }

t0=$(now)
"$OSPACK" optimize --out "$T/a" $RUN 2> "$T/a.err" || fail "uninterrupted run failed: $(cat "$T/a.err")"
dur=$(awk -v a="$t0" -v b="$(now)" 'BEGIN { printf "%.2f", b - a }')
echo "uninterrupted run: $GENS generations in $dur s"

# launch, wait until the checkpoint has advanced past generation $CK (so every launch makes
# progress however loaded the machine is), then kill -9 after a further random delay drawn
# uniformly from (0, 1) generation time: inside a pour, between generations or during a write
# (empty, and status 0, while there is no checkpoint yet: the loop below must wait then, not
# stop; it stopped when awk failed on the missing file or `[` on an empty number, and the
# kill then came before the first checkpoint, the failure seen once in ~15 runs)
ckgen() { awk '$1 == "nrow" { print $3 }' "$T/b/checkpoint" 2> /dev/null || true; }
kill_random() {
  local delay pid gen waited=0
  delay=$(awk -v r="$RANDOM" -v g="$gen_s" 'BEGIN { printf "%.2f", g * r / 32767 }')
  "$@" > /dev/null 2>&1 &
  pid=$!
  while kill -0 "$pid" 2> /dev/null && gen=$(ckgen) && { [ -z "$gen" ] || [ "$gen" -le "$CK" ]; }; do
    sleep 0.05
    waited=$((waited + 1))
    [ "$waited" -lt 2400 ] || fail "no new generation within 120 s"
  done
  gen=$(ckgen)
  sleep "$delay"
  if kill -0 "$pid" 2> /dev/null; then
    kill -9 "$pid"
    echo "killed $delay s after generation $gen was written"
  else
    echo "note: the run ended before the kill"
  fi
  wait "$pid" 2> /dev/null
}
consistent() {
  local rows ck
  rows=$(($(wc -l < "$T/b/history.csv") - 1))
  ck=$(ckgen)
  echo "  checkpoint at generation $ck, history.csv has $rows rows"
  [ -n "$ck" ] || fail "no readable checkpoint after the kill"
  [ "$rows" -eq "$ck" ] || [ "$rows" -eq $((ck - 1)) ] || fail "history.csv ($rows rows) disagrees with the checkpoint ($ck)"
  CK=$ck
}
# ten kills at random moments, each after at least one new generation
gen_s=$(awk -v d="$dur" -v g="$GENS" 'BEGIN { printf "%.3f", d / g }')
CK=-1
kill_random "$OSPACK" optimize --out "$T/b" $RUN
consistent
kills=1
while [ "$kills" -lt 10 ]; do
  kill_random "$OSPACK" optimize --resume "$T/b" --threads 2 -q
  consistent
  kills=$((kills + 1))
done
[ "$CK" -lt "$GENS" ] || fail "the run completed before the tenth kill: make it longer"
grep -q "resumed at generation" "$T/b/log.txt" || fail "log.txt does not record the resumption"
"$OSPACK" optimize --resume "$T/b" --threads 2 -q 2> "$T/b.err" || fail "final resume failed: $(cat "$T/b.err")"

cmp -s <(cut -d, -f1-9 "$T/a/history.csv") <(cut -d, -f1-9 "$T/b/history.csv") ||
  fail "resumed history differs: $(diff <(cut -d, -f1-9 "$T/a/history.csv") <(cut -d, -f1-9 "$T/b/history.csv"))"
[ "$(wc -l < "$T/b/history.csv")" -eq $((GENS + 1)) ] || fail "resumed history is incomplete"
for f in population.csv best.json mean.json means.csv; do
  cmp -s "$T/a/$f" "$T/b/$f" || fail "$f differs after resuming"
done
# means.csv: one row per generation, 1..GENS in order, the last row the mean of mean.json's run
[ "$(awk -F, 'NR > 1 { if ($1 != NR - 1) bad = 1; n++ } END { print bad ? -1 : n }' "$T/b/means.csv")" -eq "$GENS" ] ||
  fail "means.csv does not hold generations 1..$GENS in order: $(cut -d, -f1 "$T/b/means.csv" | tr '\n' ' ')"
ls "$T/b" | grep -q tmp && fail "temporary files left in the run directory: $(ls "$T/b")"
echo "cli_optimize_resume: all checks passed"
