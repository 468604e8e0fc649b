#!/usr/bin/env bash
# No fused add-subtract in the build: the source writes its fused multiply-adds out (fma(),
# _mm512_fmadd_pd) and builds with -ffp-contract=off, so that every build rounds alike; GCC 12's
# SLP vectoriser can still pair a*b - c with a*b + c into one vfmaddsub/vfmsubadd (it did in
# osp_rigid_angmom_space when osp_quat_to_matrix was inlined there, and in the FIRE look when
# the matrix was inlined into its omp simd loop: the pours' bits changed).  The source never
# writes those instructions, so any in the executable is a contraction the compiler added.
# Exit 77 without objdump.
# Usage: bash cli_fp_contract.sh /path/to/build/ospack /path/to/tests
set -u
OSPACK=$1
command -v objdump > /dev/null || { echo "cli_fp_contract: objdump not found: cannot read the build"; exit 77; }
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
objdump -d --no-show-raw-insn "$OSPACK" > "$T/dis" 2> "$T/err" || { echo "FAIL: objdump: $(cat "$T/err")"; exit 1; }
grep -q "mulsd" "$T/dis" || { echo "FAIL: no floating-point multiply in the disassembly: objdump read nothing useful"; exit 1; }
awk '/^[0-9a-f]+ <.*>:$/ { f = $2 } /vfmaddsub|vfmsubadd/ { print f ": " $0 }' "$T/dis" > "$T/hits"
if [ -s "$T/hits" ]; then
  echo "FAIL: fused add-subtract instructions the source does not write (a contraction -ffp-contract=off forbids):"
  head -20 "$T/hits"
  exit 1
fi
echo "ok: no vfmaddsub/vfmsubadd in $(grep -c '' "$T/dis") lines of disassembly"
