#!/usr/bin/env bash
# The layers include only downwards (driver/CMakeLists.txt):
#   include/ospack, kernels/  <-  driver/cmaes/  <-  driver/study/  <-  driver/cli/  <-  driver/bench/  <-  driver/main.c
# and perf/ (the microbenchmarks) sits on the kernels beside them; only driver/bench/cmd_bench*.c
# include perf/.  Every #include "..." of the tree is checked against the headers its folder
# may use, and the header graph must have no cycle.  Usage: bash cli_layers.sh OSPACK TESTS
set -u
S=$(cd "$2/.." && pwd)
cd "$S" || exit 1
bad=0
headers() { for d in "$@"; do for h in "$d"/*.h; do [ -e "$h" ] && basename "$h"; done; done; }
PUBLIC=$( (headers include/ospack | sed "s|^|ospack/|"; echo ospack/config.h) | tr "\n" " ")
# check FOLDER FILE-PATTERN ALLOWED-HEADERS...: each quoted include of the files is allowed
check() {
  local dir=$1 pat=$2 f inc
  shift 2
  local allowed=" $PUBLIC $* "
  for f in $dir/$pat; do
    [ -e "$f" ] || continue
    while read -r inc; do
      [[ "$allowed" == *" $inc "* ]] && continue
      echo "FAIL: $f includes \"$inc\", which its layer may not use"
      bad=1
    done < <(sed -n 's/^#include "\([^"]*\)".*/\1/p' "$f")
  done
}
check include/ospack '*.h'
for k in kernels/*/; do check "${k%/}" '*.[ch]' $(headers kernels/*); done
check driver/cmaes '*.[ch]' $(headers driver/cmaes)
check driver/study '*.[ch]' $(headers driver/study)
check driver/cli '*.[ch]' $(headers driver/cli driver/study)
check driver/bench '*.[ch]' $(headers driver/bench driver/cli driver/study driver/cmaes perf)
check driver main.c $(headers driver/cli)
check perf '*.[ch]' $(headers perf)
# the header graph (edges header -> included header, by file name): tsort reports a cycle
edges=$(for h in include/ospack/*.h kernels/*/*.h driver/*/*.h perf/*.h; do
          sed -n 's/^#include "\([^"]*\)".*/\1/p' "$h" | while read -r inc; do
            echo "$(basename "$h") $(basename "$inc")"
          done
        done)
T=$(mktemp)
if ! echo "$edges" | tsort > /dev/null 2> "$T"; then
  echo "FAIL: the headers include each other in a cycle: $(cat "$T")"
  bad=1
fi
rm -f "$T"
[ "$bad" = 0 ] && echo "ok: every include points down its layer, no include cycle"
exit $bad
