#!/bin/bash
# End-to-end test of `ospack sweep` (and of `ospack gofr --shape`, the other command that pours
# through the shared pour flags): a two-point sweep of tiny, soft pours gives a CSV with one
# header line and one row per point with a sensible phi, the same particle volume at every
# point, a PNG only with gnuplot (without it the script exits 77, skipped); points whose shape
# cannot be built or whose bed is too thin are kept as nan with the reason while the sweep goes
# on (exit 1); bad flags give one message each and exit 1 without creating the output directory.
# usage: cli_sweep.sh OSPACK TESTS_DIR
set -u
OSPACK=$1
SUBCMD=sweep
. "$(dirname "$0")/lib_cli.sh"
SMALL="--stiffness 0.001 --t-max 0.2 --phi-points 20000 --box-d 4 --threads 2"

# ---- a good sweep: ring of 1 sphere (a sphere) and of 2 (a dimer), 150 particles each
if "$OSPACK" sweep ring --from 1 --to 2 --particles 150 $SMALL --out "$T/s1" > "$T/o1.txt" 2> "$T/e1.txt"; then
  ok "sweep runs"
else
  bad "sweep failed: $(cat "$T/o1.txt" "$T/e1.txt")"
fi
csv=$T/s1/sweep.csv
[ "$(head -1 "$csv")" = "param,value,phi,phi_err,phi_com,phi_com_err,replicas,settled,particles,spheres,volume_m3,d_bounding_m,aspect_ratio,wall_s,reason" ] \
  && ok "sweep.csv header" || bad "sweep.csv header: $(head -1 "$csv")"
[ "$(wc -l < "$csv")" -eq 3 ] && ok "one row per point" || bad "sweep.csv has $(wc -l < "$csv") lines"
awk -F, 'NR > 1 { n++; if ($1 != "ring_spheres" || $2 != n || $10 != n || $9 != 150 || !($3 > 0.55 && $3 < 0.8) || $15 != "") b = 1 }
         END { exit b || n != 2 }' "$csv" && ok "rows: values 1, 2; phi in (0.55, 0.8); no failure" || bad "rows: $(cat "$csv")"
# every shape rescaled to the volume of a sphere of radius a = 2 mm (3.35103e-08 m^3)
awk -F, 'NR > 1 && $11 != "3.35103e-08" { b = 1 } END { exit b }' "$csv" && ok "fixed particle volume" || bad "volumes differ"
awk -F, 'NR == 2 { exit !($13 == 1) } ' "$csv" && ok "ring of one sphere is a sphere (aspect 1)" || bad "aspect of a sphere"
if command -v gnuplot > /dev/null 2>&1; then
  [ -s "$T/s1/sweep.png" ] && ok "sweep.png with gnuplot" || bad "no sweep.png"
else
  skip "sweep.png: gnuplot not on PATH (Debian: apt-get install gnuplot-nox)"
fi
[ -z "$(find "$T/s1" -name '*.tmp*' -o -name '.ospack-plot*')" ] && ok "no temporaries" || bad "temporaries left"

# ---- failing points are marked, the sweep goes on: theta 5 deg cannot be built (apex too far),
# theta 60 deg is poured but 20 particles are too few for a slab
if "$OSPACK" sweep theta --from 5 --to 60 --points 2 --particles 20 $SMALL --out "$T/s2" --no-plots \
  > "$T/o2.txt" 2> "$T/e2.txt"; then
  bad "a sweep with failed points exited 0"
else
  ok "failed points: exit 1"
fi
awk -F, 'NR == 2 { a = ($3 == "nan" && $15 ~ /^shape: trimer/) } NR == 3 { b = ($3 == "nan" && $15 ~ /too thin/) }
         END { exit !(a && b && NR == 3) }' "$T/s2/sweep.csv" \
  && ok "nan + reason for each failed point" || bad "failed rows: $(cat "$T/s2/sweep.csv")"
grep -q "2 of 2 points failed" "$T/e2.txt" && ok "failure summary on stderr" || bad "no summary: $(cat "$T/e2.txt")"

# ---- bad flags: one message each, exit 1, no output directory
expect_fail "no PARAM" "no PARAM" --from 0 --to 1 --out "$T/bad"
expect_fail "unknown PARAM" "unknown PARAM 'size'" size --from 0 --to 1 --out "$T/bad"
expect_fail "no --from" "--from A is required" delta --to 0.5 --out "$T/bad"
expect_fail "no --out" "--out DIR is required" delta --from 0 --to 0.5
expect_fail "delta out of range" "outside the range of delta" delta --from 0 --to 2 --out "$T/bad"
expect_fail "non-integer sphere count" "needs an integer" ring --from 3 --to 4.5 --out "$T/bad"
expect_fail "more points than integers" "more values than the 2 integers" ring --from 3 --to 4 --points 3 --out "$T/bad"
expect_fail "--shape with a sweep" "unknown option '--shape'" delta --from 0 --to 0.5 --shape sphere --out "$T/bad"
expect_fail "--aspect with delta" "does not apply to a sweep over delta" delta --from 0 --to 0.5 --aspect 2 --out "$T/bad"
expect_fail "--cylinder with --box" "exclude each other" delta --from 0 --to 0.5 --cylinder 0.01 --box 0.03 --out "$T/bad"
expect_fail "--points 1 with a range" "--points 1 needs" delta --from 0 --to 0.5 --points 1 --out "$T/bad"
expect_fail "bad number" "expects a finite number" delta --from zero --to 0.5 --out "$T/bad"
"$OSPACK" sweep size --to 2 --replicas 0 > /dev/null 2> "$T/err.txt"
[ "$(grep -c '^ospack sweep: ' "$T/err.txt")" -ge 4 ] && ok "every problem reported, one line each" \
  || bad "problems: $(cat "$T/err.txt")"
[ ! -e "$T/bad" ] && ok "no output directory from refused runs" || bad "refused run created --out"

# ---- gofr pours a packing itself (--shape + pour flags) and analyses it
if "$OSPACK" gofr --shape sphere --particles 300 --box-d 5 --stiffness 0.001 --t-max 0.2 --phi-points 20000 --rmax 4 \
  --grid 16 --no-plots --out "$T/g1" --save-dump "$T/g1.dump" > "$T/o3.txt" 2> "$T/e3.txt"; then
  ok "gofr --shape pours and analyses"
else
  bad "gofr --shape failed: $(cat "$T/o3.txt" "$T/e3.txt")"
fi
grep -q "poured 300 x sphere" "$T/e3.txt" && ok "gofr says what it poured" || bad "no pour line: $(cat "$T/e3.txt")"
[ -s "$T/g1/gofr.csv" ] && [ -s "$T/g1/sq.csv" ] && ok "gofr CSVs from a poured bed" || bad "gofr CSVs missing"
# g(r) of touching hard spheres: nothing closer than the contact distance 2 a (soft overlaps < 3 %)
awk -F, 'NR > 1 && $1 < 1.9 && $2 > 0 { b = 1 } END { exit b }' "$T/g1/gofr.csv" && ok "no pair closer than 1.9 a" || bad "overlapping centres"
# the saved dump, analysed again, gives the same g(r)
"$OSPACK" gofr --dump "$T/g1.dump" --rmax 4 --grid 16 --no-plots --out "$T/g2" > /dev/null 2>&1
cmp -s "$T/g1/gofr.csv" "$T/g2/gofr.csv" && ok "--save-dump + --dump give the same g(r)" || bad "saved dump differs"
if "$OSPACK" gofr --shape sphere --dump "$T/g1.dump" --out "$T/g3" > /dev/null 2> "$T/err.txt"; then
  bad "gofr with --dump and --shape accepted"
else
  grep -q "one or the other" "$T/err.txt" && ok "gofr: --dump and --shape exclude each other" || bad "gofr message: $(cat "$T/err.txt")"
fi
if "$OSPACK" gofr --shape sphere --cylinder 0.01 --out "$T/g3" > /dev/null 2> "$T/err.txt"; then
  bad "gofr in a cylinder accepted"
else
  grep -q "periodic in x and y" "$T/err.txt" && ok "gofr: no cylinder" || bad "gofr message: $(cat "$T/err.txt")"
fi

finish cli_sweep
