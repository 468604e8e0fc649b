#!/usr/bin/env bash
# Small cases under valgrind memcheck: no invalid read or write, no use of an uninitialised
# value, no definitely or indirectly lost block -- on the success paths (shape, pour with every
# output, a one-generation optimize and its resume, gofr of the pour's dump) and on the error
# paths (a malformed shape file, a corrupt checkpoint, bad flags), where the exit status must
# still be the command's own.  Skipped (exit 77) when valgrind is not installed or the build is
# -march=native (valgrind cannot decode AVX-512; .ci/run makes a portable build for this).
# Usage: bash cli_valgrind.sh /path/to/ospack /path/to/tests
set -u
OSPACK=$1
. "$(dirname "$0")/lib_cli.sh"
if ! command -v valgrind > /dev/null 2>&1; then
  echo "SKIP: valgrind is not installed (Debian: apt-get install valgrind)"
  exit 77
fi
if [ "${OSP_BUILD_NATIVE:-OFF}" = ON ]; then
  echo "SKIP: a -march=native build (valgrind cannot decode AVX-512); memcheck runs in a portable build (-DOSP_NATIVE=OFF)"
  exit 77
fi
export OMP_NUM_THREADS=1
VG=(valgrind -q --error-exitcode=99 --leak-check=full --errors-for-leak-kinds=definite,indirect
    --show-leak-kinds=definite,indirect --track-origins=yes)
# memcheck DESC EXPECTED_STATUS ARGS...: runs `ospack ARGS...` under memcheck
memcheck() {
  local desc=$1 want=$2 st
  shift 2
  "${VG[@]}" "$OSPACK" "$@" > "$T/out" 2> "$T/err"
  st=$?
  if [ "$st" -eq 99 ]; then
    bad "$desc: memcheck errors: $(grep '^==' "$T/err" | head -20)"
  elif [ "$st" -ne "$want" ]; then
    bad "$desc: exit $st, expected $want: $(tail -3 "$T/err")"
  else
    ok "$desc (exit $st, memcheck clean)"
  fi
}
tiny="--shape trimer --particles 16 --box-d 2 --t-max 0.02 --phi-points 4000 --threads 1 --quiet"
memcheck "shape trimer" 0 shape --preset trimer --json "$T/s.json"
memcheck "pour with json, dump and profile" 0 pour $tiny --json "$T/p.json" --dump "$T/p.dump" --profile "$T/p.csv"
memcheck "gofr of the dump" 0 gofr --dump "$T/p.dump" --out "$T/g" --rmax 2
opt="--spheres 2 --population 2 --seed 3 --particles 12 --box-d 2 --stiffness 3e-3 --t-max 0.02
     --dt-frac 20 --phi-points 4000 --replicas-incumbent 1 --threads 1 -q"
memcheck "optimize, one generation" 0 optimize --out "$T/o" $opt --generations 1
memcheck "optimize --resume, one more" 0 optimize --resume "$T/o" --generations 2 -q

printf '{"spheres": [{"radius": 1, "theta": 0, "phi": 0, "overlap": 0}, {"radius": "x"' > "$T/bad.json"
memcheck "malformed shape file" 1 pour --shape "$T/bad.json" --particles 10
cp -r "$T/o" "$T/o2" && head -c 300 "$T/o/checkpoint" > "$T/o2/checkpoint"
memcheck "truncated checkpoint" 1 optimize --resume "$T/o2" -q
memcheck "bad flags" 1 pour --particles -3 --seed x --bogus
echo "cli_valgrind: $fails failure(s)"
[ "$fails" -eq 0 ]
