#!/usr/bin/env bash
# ospack optimize end to end: every bad flag reported on its own line; conflicting --resume
# flags; refused and unwritable output directories (nothing left behind); missing and corrupt
# checkpoints; the files of a tiny real run; the same history on 1 and 2 threads; extending a
# finished run.  Usage: bash cli_optimize.sh /path/to/ospack /path/to/tests
set -u
OSPACK=$1
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
fail() {
  echo "FAIL: $*"
  exit 1
}
# a tiny optimization: dimers, 4 candidates, 2 generations, pours of 60 soft particles
TINY="--spheres 2 --population 4 --generations 2 --seed 5 --particles 60 --box-d 2.5 --stiffness 3e-3
      --t-max 0.2 --dt-frac 20 --phi-points 20000 --replicas-incumbent 2
      --screen-bed-d 6 --screen-box-d 2.5 --screen-phi-points 20000"
HEADER="generation,evaluations,best_phi,median_phi,worst_phi,incumbent_phi,incumbent_err,sigma,failures,wall_seconds"

# ---- help ----
"$OSPACK" optimize --help > "$T/help" || fail "--help did not exit 0"
for f in --spheres --population --generations --seed --out --resume --replicas-incumbent --threads \
         --sigma0 --volume --particles --stiffness --t-max --phi-points; do
  grep -q -- "$f" "$T/help" || fail "--help does not list $f"
done

# ---- every problem on its own line, exit 1, nothing created ----
"$OSPACK" optimize --population 1 --spheres 0 --sigma0 2 --bogus 2> "$T/err" && fail "bad flags accepted"
n=$(grep -c '^ospack optimize: ' "$T/err")
[ "$n" -eq 5 ] || fail "expected 5 problem lines (4 flags + missing --out), got $n: $(cat "$T/err")"
for m in "--population 1 is out of range [2, 100000]" "--spheres 0 is out of range [1, 64]" \
         "--sigma0 2 is out of range [1e-06, 1]" "unknown option '--bogus' (see ospack optimize --help)" \
         "--out DIR is required (or --resume DIR to continue a run)"; do
  grep -q -F -x "ospack optimize: $m" "$T/err" || fail "no line 'ospack optimize: $m': $(cat "$T/err")"
done
"$OSPACK" optimize --out "$T/x" --spheres 2 --x0 1,2,3 2> "$T/err" && fail "--x0 of the wrong length accepted"
grep -q "need 5" "$T/err" || fail "--x0 length message: $(cat "$T/err")"
"$OSPACK" optimize --out "$T/x" --spheres 2 --x0 1,0.5,4,0,0.5 2> "$T/err" && fail "--x0 outside the box accepted"
grep -q "theta1" "$T/err" || fail "--x0 range message does not name theta1: $(cat "$T/err")"
"$OSPACK" optimize --out "$T/x" --spheres 2 --x0 1,a,3 2> "$T/err" && fail "non-numeric --x0 accepted"
grep -q -F -x "ospack optimize: --x0: '1,a,3' is not a comma-separated list of numbers" "$T/err" ||
  fail "non-numeric --x0 message: $(cat "$T/err")"
[ ! -e "$T/x" ] || fail "a rejected command created its output directory"
"$OSPACK" optimize --resume "$T/x" --population 8 --seed 3 --out "$T/y" 2> "$T/err" && fail "conflicting --resume flags accepted"
n=$(grep -c '^ospack optimize: ' "$T/err")
[ "$n" -eq 3 ] || fail "expected 3 lines for --population, --seed and --out with --resume, got $n: $(cat "$T/err")"
for m in "--population cannot be given with --resume: the run keeps the settings of its checkpoint" \
         "--seed cannot be given with --resume: the run keeps the settings of its checkpoint" \
         "--out $T/y and --resume $T/x differ: a resumed run writes into its own directory"; do
  grep -q -F -x "ospack optimize: $m" "$T/err" || fail "no line 'ospack optimize: $m': $(cat "$T/err")"
done

# ---- unwritable output, missing checkpoint ----
touch "$T/plain"
"$OSPACK" optimize --out "$T/plain/run" $TINY 2> "$T/err" && fail "output below a regular file accepted"
grep -q "cannot create output directory" "$T/err" || fail "unwritable --out message: $(cat "$T/err")"
[ ! -e "$T/plain/run" ] || fail "something was written below the unwritable --out"
"$OSPACK" optimize --out "$T/no/such/parent" $TINY 2> "$T/err" && fail "output with a missing parent accepted"
grep -q "cannot create output directory" "$T/err" || fail "missing parent message: $(cat "$T/err")"
"$OSPACK" optimize --resume "$T/nowhere" 2> "$T/err" && fail "--resume of a missing run accepted"
grep -q "not found" "$T/err" || fail "missing checkpoint message: $(cat "$T/err")"

# ---- a tiny run on 2 threads ----
"$OSPACK" optimize --out "$T/a" $TINY --threads 2 2> "$T/a.err" || fail "tiny run failed: $(cat "$T/a.err")"
for f in checkpoint history.csv population.csv best.json mean.json log.txt; do
  [ -s "$T/a/$f" ] || fail "run directory lacks $f"
done
[ "$(head -1 "$T/a/history.csv")" = "$HEADER" ] || fail "history header: $(head -1 "$T/a/history.csv")"
[ "$(wc -l < "$T/a/history.csv")" -eq 3 ] || fail "history.csv should have a header and 2 rows"
[ "$(grep -c '^ospack optimize: gen ' "$T/a.err")" -eq 2 ] || fail "expected one progress line per generation"
# every row: generation g, evaluations >= 4 g, phi values in (0, 1) or nan, sigma > 0
awk -F, 'NR > 1 {
  if ($1 != NR - 1 || $2 < 4 * $1 || $8 <= 0) bad = 1
  for (k = 3; k <= 6; k++) if ($k != "nan" && ($k <= 0 || $k >= 1)) bad = 1
} END { exit bad }' "$T/a/history.csv" || fail "implausible history: $(cat "$T/a/history.csv")"
grep -q '"spheres"' "$T/a/best.json" || fail "best.json is not a shape file"
grep -q "screening pour of the candidates: the pour above with a bed of 6 bounding diameters" "$T/a/log.txt" ||
  fail "log.txt does not state the screening pour: $(cat "$T/a/log.txt")"
[ "$(head -1 "$T/a/population.csv")" = "generation,round,candidate,seed,status,phi,r0,r1,theta1,azimuth1,o1" ] ||
  fail "population header: $(head -1 "$T/a/population.csv")"
[ "$(wc -l < "$T/a/population.csv")" -ge 5 ] || fail "population.csv should hold the 4 candidates"

# the same directory again is refused and left alone
cp "$T/a/history.csv" "$T/a.hist"
"$OSPACK" optimize --out "$T/a" $TINY 2> "$T/err" && fail "an existing run was overwritten"
grep -q "already holds" "$T/err" || fail "existing run message: $(cat "$T/err")"
cmp -s "$T/a/history.csv" "$T/a.hist" || fail "the refused command changed history.csv"

# ---- 1 thread: the same history (all columns but wall_seconds) and population ----
"$OSPACK" optimize --out "$T/b" $TINY --threads 1 -q 2> "$T/b.err" || fail "1-thread run failed: $(cat "$T/b.err")"
cmp -s <(cut -d, -f1-9 "$T/a/history.csv") <(cut -d, -f1-9 "$T/b/history.csv") ||
  fail "history differs between 1 and 2 threads: $(diff "$T/a/history.csv" "$T/b/history.csv")"
cmp -s "$T/a/population.csv" "$T/b/population.csv" || fail "population differs between 1 and 2 threads"
# the whole CMA-ES state (mean, covariance, paths, step size, random generator, exact hex floats):
# the checkpoint's second part, which holds no wall time
cmaes_state() { sed -n '/^ospack-cmaes-checkpoint /,$p' "$1"; }
[ -n "$(cmaes_state "$T/a/checkpoint")" ] && cmp -s <(cmaes_state "$T/a/checkpoint") <(cmaes_state "$T/b/checkpoint") ||
  fail "the CMA-ES state differs between 1 and 2 threads: $(diff <(cmaes_state "$T/a/checkpoint") <(cmaes_state "$T/b/checkpoint") | head -4)"

# ---- a finished run: resuming does nothing, --generations extends it ----
"$OSPACK" optimize --resume "$T/b" 2> "$T/err" || fail "resume of a finished run: $(cat "$T/err")"
grep -q "completed 2 of 2" "$T/err" || fail "no note that the run had finished: $(cat "$T/err")"
"$OSPACK" optimize --resume "$T/b" --generations 3 -q 2> "$T/err" || fail "extension failed: $(cat "$T/err")"
[ "$(wc -l < "$T/b/history.csv")" -eq 4 ] || fail "extended history should have 3 rows"
cmp -s <(head -3 "$T/b/history.csv" | cut -d, -f1-9) <(cut -d, -f1-9 "$T/a/history.csv") ||
  fail "extension changed the earlier rows"

# ---- uncertainty handling: re-pours happen, the noise is logged, a resumed run is exact ----
"$OSPACK" optimize --out "$T/u" ${TINY/--generations 2/--generations 3} --uh 3 -q 2> "$T/err" ||
  fail "--uh run failed: $(cat "$T/err")"
awk -F, 'NR == 2 && $2 <= 4 { bad = 1 } END { exit bad }' "$T/u/history.csv" ||
  fail "--uh: generation 1 should re-pour some candidates: $(cat "$T/u/history.csv")"
grep -q "noise measure s = " "$T/u/log.txt" || fail "--uh: the noise measure is not logged"
"$OSPACK" optimize --out "$T/v" ${TINY/--generations 2/--generations 1} --uh 3 -q 2> "$T/err" ||
  fail "--uh first part failed: $(cat "$T/err")"
"$OSPACK" optimize --resume "$T/v" --generations 3 -q 2> "$T/err" || fail "--uh resume failed: $(cat "$T/err")"
cmp -s <(cut -d, -f1-9 "$T/u/history.csv") <(cut -d, -f1-9 "$T/v/history.csv") ||
  fail "--uh: the resumed history differs: $(diff "$T/u/history.csv" "$T/v/history.csv")"
"$OSPACK" optimize --resume "$T/v" --uh 2 2> "$T/err" && fail "--uh accepted with --resume"
grep -q -- "--uh cannot be given with --resume" "$T/err" || fail "--uh with --resume: $(cat "$T/err")"
# the rest rule is the run's: logged, kept in the checkpoint, refused with --resume
grep -q "at rest below 0.05 m g), dt re-chosen" "$T/v/log.txt" || fail "the default rest rule and step are not logged: $(grep 'pour: quench' "$T/v/log.txt")"
"$OSPACK" optimize --resume "$T/v" --quench-force 0.02 2> "$T/err" && fail "--quench-force accepted with --resume"
grep -q -- "--quench-force cannot be given with --resume" "$T/err" || fail "--quench-force with --resume: $(cat "$T/err")"
"$OSPACK" optimize --out "$T/q" ${TINY/--generations 2/--generations 1} --quench-force 0.01 --dt-adapt 0 -q 2> "$T/err" ||
  fail "--quench-force run failed: $(cat "$T/err")"
grep -q "at rest below 0.01 m g), dt fixed" "$T/q/log.txt" || fail "--quench-force 0.01 --dt-adapt 0 not logged: $(grep 'pour: quench' "$T/q/log.txt")"
"$OSPACK" optimize --resume "$T/q" --generations 2 -q 2> "$T/err" || fail "--quench-force run resume failed: $(cat "$T/err")"
grep -c "at rest below 0.01 m g), dt fixed" "$T/q/log.txt" | grep -qx 2 || fail "the resumed run lost its rest rule: $(grep 'pour: quench' "$T/q/log.txt")"

# ---- a corrupt checkpoint is refused with a clear message ----
cp -r "$T/a" "$T/c"
printf 'Z' | dd of="$T/c/checkpoint" bs=1 seek=300 conv=notrunc 2> /dev/null
"$OSPACK" optimize --resume "$T/c" 2> "$T/err" && fail "corrupt checkpoint accepted"
grep -q "corrupt" "$T/err" || fail "corrupt checkpoint message: $(cat "$T/err")"
head -c 500 "$T/a/checkpoint" > "$T/c/checkpoint"
"$OSPACK" optimize --resume "$T/c" 2> "$T/err" && fail "truncated checkpoint accepted"
grep -q "truncated" "$T/err" || fail "truncated checkpoint message: $(cat "$T/err")"

echo "cli_optimize: all checks passed"
