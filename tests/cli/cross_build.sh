#!/usr/bin/env bash
# Cross-build test: the native build (-march=native: the AVX-512 kernels of contact.c, rigid.c
# and sim.c on a machine that has AVX-512), the AVX2 build (-DOSP_ARCH=x86-64-v3) and the
# portable build (-DOSP_NATIVE=OFF) pour the same seed to the same packing, on one thread and
# on two (OSPACK_PAR_MIN=0: the threaded step however small the system), for trimers and for a
# shape of unequal radii (touching-trimer).  Every pour is compared with the native one-thread
# pour: the dump byte for byte (positions to 12 significant digits: a pour is chaotic, so a
# difference in the last bit of any position, velocity, orientation or angular momentum grows
# past that long before the end) and the JSON result without its timings and build fields (phi,
# steps, the kinetic energy per particle to 17 digits, surface and slab).
# The kernels' fused multiply-adds are written out (_mm512_fmadd_pd in the AVX-512 bodies,
# fma() in the portable loops and the rotation; the build forbids contraction), and a fused
# multiply-add is one correctly rounded operation on every target: an instruction on native
# and x86-64-v3, a libm call in the x86-64 build (glibc picks its FMA3 version where the CPU
# has one, a software one elsewhere: the same value, slower), so the three builds still give
# the same bits, and this test still asserts it.
# usage: bash tests/cli/cross_build.sh NATIVE_OSPACK X86_64_V3_OSPACK PORTABLE_OSPACK
# Exit 0: the same everywhere; 1: a difference or a failed pour; 77: cannot test here (this
# machine has no AVX-512, so the native build would not run the AVX-512 code).
set -u
if [ $# -ne 3 ]; then
  echo "usage: $0 NATIVE_OSPACK X86_64_V3_OSPACK PORTABLE_OSPACK" >&2
  exit 2
fi
NAMES=(native x86-64-v3 portable)
BINS=("$1" "$2" "$3")
MARCH=("-march=native" "-march=x86-64-v3" "-march=x86-64 ")
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
fails=0
ok() { echo "ok: $1"; }
bad() { echo "FAIL: $1"; fails=$((fails + 1)); }

if ! grep -q '\bavx512f\b' /proc/cpuinfo 2> /dev/null; then
  echo "SKIP: this machine has no AVX-512: the native build would not run the AVX-512 kernels"
  exit 77
fi
# the three binaries are the three builds (not one binary named three times)
for k in 0 1 2; do
  v=$("${BINS[$k]}" --version 2>&1) || { bad "${NAMES[$k]}: '${BINS[$k]}' --version failed: $v"; continue; }
  case "$v " in
    *"${MARCH[$k]}"*) ok "${NAMES[$k]} build: ${MARCH[$k]}" ;;
    *) bad "${NAMES[$k]}: '${BINS[$k]}' is not built with ${MARCH[$k]}: $v" ;;
  esac
done
[ "$fails" -eq 0 ] || exit 1

# the JSON result without what depends on the machine, the build or the thread count
result() { grep -v -E '"(wall_seconds|sphere_steps_per_second|threads|compiler|flags)":' "$1"; }

# (the touching trimer's small spheres at E x 0.1: at E x 0.01 these small pours reach overlaps
# of 0.08-0.1 of the small radius, at the health check's limit; at E x 0.1 below 0.05)
POURS=("--shape trimer --particles 300 --box-d 4 --t-max 0.2 --phi-points 20000 --seed 5"
       "--shape touching-trimer --stiffness 0.1 --particles 300 --box-d 4 --t-max 0.2 --phi-points 20000 --seed 6")
for p in 0 1; do
  tag=$(echo "${POURS[$p]}" | awk '{ print $2 }')
  for k in 0 1 2; do
    for th in 1 2; do
      out="$T/$tag-${NAMES[$k]}-$th"
      if [ "$th" = 1 ]; then
        env -u OSPACK_PAR_MIN "${BINS[$k]}" pour ${POURS[$p]} --threads 1 --quiet --dump "$out.dump" \
          --json "$out.json" > "$out.txt" 2>&1
      else
        OSPACK_PAR_MIN=0 OMP_WAIT_POLICY=passive "${BINS[$k]}" pour ${POURS[$p]} --threads 2 --quiet \
          --dump "$out.dump" --json "$out.json" > "$out.txt" 2>&1
      fi
      st=$?
      if [ "$st" -ne 0 ] || [ ! -s "$out.dump" ] || [ ! -s "$out.json" ]; then
        bad "$tag, ${NAMES[$k]}, $th thread(s): the pour failed (exit $st): $(tail -2 "$out.txt")"
        continue
      fi
      grep -q "^ospack pour: .* $th thread" "$out.txt" || bad "$tag, ${NAMES[$k]}: did not run on $th thread(s): $(head -1 "$out.txt")"
      ref="$T/$tag-native-1"
      [ "$out" = "$ref" ] && continue
      if [ ! -s "$ref.dump" ]; then
        bad "$tag, ${NAMES[$k]}, $th thread(s): no native one-thread pour to compare with"
      elif ! cmp -s "$ref.dump" "$out.dump"; then
        bad "$tag, ${NAMES[$k]}, $th thread(s): the dump differs from the native one-thread dump in $(diff "$ref.dump" "$out.dump" | grep -c '^>') of $(wc -l < "$ref.dump") lines"
      elif ! cmp -s <(result "$ref.json") <(result "$out.json"); then
        bad "$tag, ${NAMES[$k]}, $th thread(s): the JSON result differs: $(diff <(result "$ref.json") <(result "$out.json") | head -6)"
      else
        ok "$tag, ${NAMES[$k]}, $th thread(s): the same dump and result as native on one thread"
      fi
    done
  done
done
# the comparison has something to compare: the pours collided (steps, a bed, moving bodies)
awk '/"steps":/ { s = $2 + 0 } /"ke_per_particle":/ { k = $2 + 0 } END { exit !(s > 10000 && k > 0) }' \
  "$T/trimer-native-1.json" && ok "the trimer pour ran $(grep -m1 '"steps"' "$T/trimer-native-1.json" | tr -d ' ,')" ||
  bad "the reference pour did not run: $(cat "$T/trimer-native-1.json")"
if [ "$fails" -eq 0 ]; then
  echo "cross_build: all passed"
  exit 0
fi
echo "cross_build: $fails failed"
exit 1
