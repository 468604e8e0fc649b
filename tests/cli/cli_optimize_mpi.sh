#!/usr/bin/env bash
# ospack optimize under MPI: 2 ranks reach the same history, population and best shape as one
# process; a run started on 2 ranks and resumed on 3 still does; an error on rank 0 is
# reported once and every rank exits non-zero.  Skipped (exit 77) when ospack was built
# without MPI or no mpirun is installed.
# Usage: bash cli_optimize_mpi.sh /path/to/ospack /path/to/tests
set -u
OSPACK=$1
if ! "$OSPACK" optimize --help | grep -q "MPI: built in"; then
  echo "SKIP: ospack was built without MPI (Debian: apt-get install libopenmpi-dev openmpi-bin)"
  exit 77
fi
if ! command -v mpirun > /dev/null 2>&1; then
  echo "SKIP: no mpirun on PATH (Debian: apt-get install openmpi-bin)"
  exit 77
fi
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
fail() {
  echo "FAIL: $*"
  exit 1
}
# Open MPI refuses root unless told; oversubscribe: the test may have fewer cores than ranks;
# a timeout turns a hung launch into a failure
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
MPIRUN="timeout 300 mpirun --oversubscribe --bind-to none"
# 5 candidates + 2 incumbent pours: shares of unequal size on 2 and 3 ranks
RUN="--spheres 2 --population 5 --seed 21 --particles 60 --box-d 2.5 --stiffness 3e-3 --t-max 0.2
     --dt-frac 20 --phi-points 20000 --replicas-incumbent 2 --threads 1 -q
     --screen-bed-d 6 --screen-box-d 2.5 --screen-phi-points 20000"

"$OSPACK" optimize --out "$T/serial" $RUN --generations 2 2> "$T/s.err" || fail "single-process run: $(cat "$T/s.err")"
$MPIRUN -np 2 "$OSPACK" optimize --out "$T/mpi" $RUN --generations 2 > "$T/m.out" 2> "$T/m.err" ||
  fail "2-rank run: $(cat "$T/m.err")"
grep -q "x 2 ranks" "$T/m.err" || fail "the run did not use 2 ranks: $(cat "$T/m.err")"
grep -q "2 rank(s)" "$T/mpi/log.txt" || fail "log.txt does not record 2 ranks"
cmp -s <(cut -d, -f1-9 "$T/serial/history.csv") <(cut -d, -f1-9 "$T/mpi/history.csv") ||
  fail "2-rank history differs: $(diff "$T/serial/history.csv" "$T/mpi/history.csv")"
for f in population.csv best.json mean.json; do
  cmp -s "$T/serial/$f" "$T/mpi/$f" || fail "$f differs between 1 process and 2 ranks"
done
# the whole CMA-ES state (mean, covariance, paths, step size, random generator, exact hex floats):
# the checkpoint's second part, which holds no wall time
cmaes_state() { sed -n '/^ospack-cmaes-checkpoint /,$p' "$1"; }
[ -n "$(cmaes_state "$T/serial/checkpoint")" ] &&
  cmp -s <(cmaes_state "$T/serial/checkpoint") <(cmaes_state "$T/mpi/checkpoint") ||
  fail "the CMA-ES state differs between 1 process and 2 ranks"

# started on 2 ranks for 1 generation, resumed on 3 ranks to 2 generations
$MPIRUN -np 2 "$OSPACK" optimize --out "$T/mix" $RUN --generations 1 > /dev/null 2> "$T/x.err" ||
  fail "2-rank first part: $(cat "$T/x.err")"
$MPIRUN -np 3 "$OSPACK" optimize --resume "$T/mix" --generations 2 --threads 1 -q > /dev/null 2> "$T/x.err" ||
  fail "3-rank resume: $(cat "$T/x.err")"
cmp -s <(cut -d, -f1-9 "$T/serial/history.csv") <(cut -d, -f1-9 "$T/mix/history.csv") ||
  fail "history after resuming on 3 ranks differs: $(diff "$T/serial/history.csv" "$T/mix/history.csv")"
cmp -s "$T/serial/population.csv" "$T/mix/population.csv" || fail "population.csv differs after resuming on 3 ranks"
cmp -s <(cmaes_state "$T/serial/checkpoint") <(cmaes_state "$T/mix/checkpoint") ||
  fail "the CMA-ES state differs after resuming on 3 ranks"

# an error on rank 0 (no checkpoint) is printed once; mpirun exits non-zero
$MPIRUN -np 2 "$OSPACK" optimize --resume "$T/nowhere" > /dev/null 2> "$T/e.err" && fail "resume of nothing succeeded"
n=$(grep -c '^ospack optimize: ' "$T/e.err")
[ "$n" -eq 1 ] || fail "expected the error once, got $n lines: $(cat "$T/e.err")"
grep -q -F "ospack optimize: cannot resume: '$T/nowhere/checkpoint' not found" "$T/e.err" ||
  fail "resume of nothing: $(cat "$T/e.err")"
# bad flags: every rank parses, one copy of each message
$MPIRUN -np 2 "$OSPACK" optimize --population 1 --out "$T/z" > /dev/null 2> "$T/e.err" && fail "bad flag accepted"
n=$(grep -c '^ospack optimize: ' "$T/e.err")
[ "$n" -eq 1 ] || fail "expected one message for one bad flag, got $n: $(cat "$T/e.err")"
grep -q -F -x "ospack optimize: --population 1 is out of range [2, 100000]" "$T/e.err" ||
  fail "bad flag message: $(cat "$T/e.err")"
echo "cli_optimize_mpi: all checks passed"
