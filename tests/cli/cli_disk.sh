#!/usr/bin/env bash
# Full disk and read-only output on a real (small) tmpfs:
#  - `pour` onto a full disk: exit 1, a message naming the file and "No space left on device",
#    no output file and no temporary file left behind;
#  - `optimize --resume` onto a full disk: exit 1 with the same kind of message, the last good
#    checkpoint kept byte for byte, and once space is freed the run resumes and ends exactly
#    where the uninterrupted run ends;
#  - a read-only file system: `pour` refuses before it simulates, `optimize --resume` refuses
#    and leaves the checkpoint as it was.
# Needs mount(2) (root): otherwise the test reports itself skipped (exit 77).
# Usage: bash cli_disk.sh /path/to/ospack /path/to/tests
set -u
OSPACK=$1
. "$(dirname "$0")/lib_cli.sh"
M="$T/mnt"
mkdir -p "$M"
if ! mount -t tmpfs -o size=256k,nr_inodes=64 ospack-test "$M" 2> /dev/null; then
  echo "SKIP: cannot mount a tmpfs here (needs root)"
  exit 77
fi
trap 'umount "$M" 2> /dev/null; rm -rf "$T"' EXIT
fill() { dd if=/dev/zero of="$M/filler" bs=4k > /dev/null 2>&1 || true; sync; }
unfill() { rm -f "$M/filler"; }
leftovers() { ls -A "$M" "$@" | grep -E '\.tmp|~$' || true; }

# ---- pour onto a full disk ----
tiny="--shape sphere --particles 60 --box-d 2.5 --t-max 0.15 --phi-points 20000 --quiet"
fill
# (stdout apart from stderr here, so expect_fail, which merges them, does not serve)
if "$OSPACK" pour $tiny --json "$M/a.json" --dump "$M/a.dump" > "$T/out" 2> "$T/err"; then
  bad "pour onto a full disk exited 0"
else
  grep -q "No space left on device" "$T/err" && ok "pour: full disk reported" ||
    bad "pour: message lacks 'No space left on device': $(cat "$T/err")"
  [ "$(grep -vc "cannot write '$M/a\.\(json\|dump\)': No space left on device" "$T/err")" -eq 0 ] &&
    ok "pour: one line per unwritten file" || bad "pour: stderr: $(cat "$T/err")"
fi
[ ! -e "$M/a.json" ] && [ ! -e "$M/a.dump" ] && ok "pour: no output file on a full disk" ||
  bad "pour: output left on a full disk: $(ls "$M")"
[ -z "$(leftovers)" ] && ok "pour: no temporary file left" || bad "pour: left $(leftovers)"
unfill

# ---- optimize: the last good checkpoint survives a full disk ----
TINY="--spheres 2 --population 4 --seed 5 --particles 60 --box-d 2.5 --stiffness 3e-3
      --t-max 0.2 --dt-frac 20 --phi-points 20000 --replicas-incumbent 2 --threads 1 -q"
"$OSPACK" optimize --out "$T/ref" $TINY --generations 4 2> "$T/err" || bad "reference run failed: $(cat "$T/err")"
"$OSPACK" optimize --out "$M/run" $TINY --generations 2 2> "$T/err" || bad "run on the tmpfs failed: $(cat "$T/err")"
cp "$M/run/checkpoint" "$T/ck.good"
fill
SUBCMD=optimize
expect_fail "optimize: full disk reported" "No space left on device" --resume "$M/run" --generations 4 -q
cmp -s "$M/run/checkpoint" "$T/ck.good" && ok "optimize: last good checkpoint kept" ||
  bad "optimize: the checkpoint changed on a full disk"
[ -z "$(leftovers "$M/run")" ] && ok "optimize: no temporary file left" || bad "optimize: left $(leftovers "$M/run")"
unfill
if "$OSPACK" optimize --resume "$M/run" --generations 4 -q 2> "$T/err"; then
  ok "optimize: resumes once space is free"
  cmp -s <(cut -d, -f1-9 "$T/ref/history.csv") <(cut -d, -f1-9 "$M/run/history.csv") &&
    ok "optimize: resumed history equals the uninterrupted one" ||
    bad "optimize: history differs: $(diff <(cut -d, -f1-9 "$T/ref/history.csv") <(cut -d, -f1-9 "$M/run/history.csv"))"
  cmp -s "$T/ref/population.csv" "$M/run/population.csv" && ok "optimize: same last population" ||
    bad "optimize: last population differs"
else
  bad "optimize: resume after freeing space failed: $(cat "$T/err")"
fi

# ---- a read-only file system ----
cp "$M/run/checkpoint" "$T/ck.good"
mount -o remount,ro "$M" || bad "cannot remount read-only"
SUBCMD=pour
expect_fail "pour: read-only reported" "Read-only file system" ${tiny/--t-max 0.15/--t-max 5} --json "$M/b.json"
grep -q "^seed" "$T/err.txt" && bad "pour: simulated before refusing the output" || ok "pour: refused before simulating"
SUBCMD=optimize
expect_fail "optimize: read-only reported" "Read-only file system" --resume "$M/run" --generations 6 -q
cmp -s "$M/run/checkpoint" "$T/ck.good" && ok "optimize: checkpoint unchanged on a read-only file system" ||
  bad "optimize: checkpoint changed"
echo "cli_disk: $fails failure(s)"
[ "$fails" -eq 0 ]
