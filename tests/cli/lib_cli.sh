# Shared by the end-to-end scripts tests/cli_*.sh (sourced, not a test of its own):
#   . "$(dirname "$0")/lib_cli.sh"     after OSPACK=$1 (and SUBCMD=<command> for expect_fail)
# gives a temporary directory $T removed on exit, ok/bad reporters counting failures in
# $fails, skip WHY for a part that cannot run here (counted in $skipped), finish NAME which
# exits 1 after a failure, 77 (ctest's SKIP_RETURN_CODE: "Skipped", never a pass) when a part
# was skipped, else 0, and expect_fail DESC PATTERN ARGS... which passes when
# `ospack $SUBCMD ARGS...` exits non-zero with PATTERN in its output.
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
fails=0
skipped=0
ok() { echo "ok: $1"; }
bad() { echo "FAIL: $1"; fails=$((fails + 1)); }
skip() { echo "SKIP: $1"; skipped=$((skipped + 1)); }
finish() { # name
  if [ "$fails" -gt 0 ]; then
    echo "$1: $fails failed"
    exit 1
  elif [ "$skipped" -gt 0 ]; then
    echo "$1: the rest passed, $skipped part(s) skipped"
    exit 77
  fi
  echo "$1: all passed"
  exit 0
}
expect_fail() { # description pattern args...
  local desc=$1 pat=$2
  shift 2
  if "$OSPACK" "$SUBCMD" "$@" > "$T/err.txt" 2>&1; then
    bad "$desc: accepted"
  elif ! grep -q -- "$pat" "$T/err.txt"; then
    bad "$desc: message lacks '$pat': $(cat "$T/err.txt")"
  else
    ok "$desc"
  fi
}
