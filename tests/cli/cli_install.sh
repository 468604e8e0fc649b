#!/usr/bin/env bash
# The installed library: `cmake --install` of this build into a temporary prefix puts the
# public headers (with the generated config.h), libospack and libospack_cmaes, ospack.pc and
# the CMake package in place; tests/external/uses_ospack.c, a program outside the tree, then
# builds against that copy twice, with find_package(ospack) and with pkg-config, and runs
# (sphere volume, a 24-sphere pour, a CMA-ES minimum).  Exit 77 only when a tool it needs
# (cmake, pkg-config, a C compiler) is missing.
# Usage: bash cli_install.sh /path/to/build/ospack /path/to/tests
set -u
B=$(dirname "$1") # the build directory: ospack is built at its top
S=$2
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
fail() {
  echo "FAIL: $*"
  exit 1
}
# the compiler of this build (a sanitizer or fuzz build's libraries need its runtime)
CC=$(sed -n 's/^CMAKE_C_COMPILER:[A-Z]*=//p' "$B/CMakeCache.txt" 2> /dev/null)
CC=${CC:-cc}
for tool in cmake pkg-config "$CC"; do
  command -v "$tool" > /dev/null || { echo "cli_install: $tool not found: cannot build a program against the install"; exit 77; }
done
P=$T/prefix

cmake --install "$B" --prefix "$P" > "$T/install.txt" 2>&1 || fail "cmake --install: $(cat "$T/install.txt")"
for f in include/ospack/config.h include/ospack/shape.h include/ospack/pour.h include/ospack/cmaes.h \
         include/ospack/recio.h lib/libospack.a lib/libospack_cmaes.a lib/pkgconfig/ospack.pc \
         lib/cmake/ospack/ospackConfig.cmake lib/cmake/ospack/ospackConfigVersion.cmake \
         lib/cmake/ospack/ospackTargets.cmake; do
  [ -f "$P/$f" ] || fail "the install has no $f"
done
! grep -q 'testfns\|bench_\|ospack_perf' "$P"/lib/cmake/ospack/*.cmake || fail "the CMake package names a private part"
echo "ok: installed headers, libraries, ospack.pc, CMake package"

# 1. CMake: find_package(ospack) -> ospack::ospack, ospack::cmaes
cmake -S "$S/external" -B "$T/b" -DCMAKE_PREFIX_PATH="$P" -DCMAKE_BUILD_TYPE=Release -DCMAKE_C_COMPILER="$CC" \
  > "$T/cfg.txt" 2>&1 || fail "find_package(ospack): $(cat "$T/cfg.txt")"
cmake --build "$T/b" > "$T/build.txt" 2>&1 || fail "building against the CMake package: $(cat "$T/build.txt")"
"$T/b/uses_ospack" > "$T/run1.txt" 2>&1 || fail "uses_ospack (CMake build): $(cat "$T/run1.txt")"
[ "$(grep -c '^ok: ' "$T/run1.txt")" = 3 ] || fail "uses_ospack (CMake build) ran $(cat "$T/run1.txt")"
echo "ok: find_package(ospack) build runs: $(tr '\n' ';' < "$T/run1.txt")"

# 2. pkg-config (static libraries: the dependencies come with --static)
export PKG_CONFIG_PATH=$P/lib/pkgconfig
pkg-config --exists ospack || fail "pkg-config does not find ospack.pc: $(pkg-config --print-errors ospack 2>&1)"
[ "$(pkg-config --modversion ospack)" = "$(sed -n 's/^#define OSP_VERSION "\(.*\)"/\1/p' "$P/include/ospack/config.h")" ] ||
  fail "ospack.pc version $(pkg-config --modversion ospack) is not config.h's"
flags=$(pkg-config --static --cflags --libs ospack) || fail "pkg-config --static --cflags --libs ospack"
for want in -lospack_cmaes -lospack -lgsl -lfftw3 -ljansson -lm; do
  [[ " $flags " == *" $want "* ]] || fail "pkg-config --static --libs lacks $want: $flags"
done
# shellcheck disable=SC2086  # the flags are words
"$CC" -std=c17 -O2 "$S/external/uses_ospack.c" -o "$T/uses_pc" $flags > "$T/cc.txt" 2>&1 ||
  fail "$CC ... \$(pkg-config --static --cflags --libs ospack): $(cat "$T/cc.txt")"
"$T/uses_pc" > "$T/run2.txt" 2>&1 || fail "uses_ospack (pkg-config build): $(cat "$T/run2.txt")"
cmp -s "$T/run1.txt" "$T/run2.txt" || fail "the two builds print differently: $(cat "$T/run1.txt" "$T/run2.txt")"
echo "ok: pkg-config build runs the same"
