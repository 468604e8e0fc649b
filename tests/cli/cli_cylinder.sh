#!/bin/bash
# End-to-end validation of pouring into a cylindrical container (`ospack pour --cylinder R`):
# small, soft pours of spheres and of trimers.  No sphere ends up outside the wall or below the
# floor beyond the soft contact overlap, the dump is a closed box of side 2R, many spheres rest
# against the wall (the wall acts), phi of the whole cross-section is sensible and agrees with
# the centre-of-mass estimate, and impossible containers are refused.  (The wall force itself,
# Hertz, radial, never attractive, and phi in very narrow containers are unit-tested in
# tests/shape/test_export.c.)
# usage: cli_cylinder.sh OSPACK TESTS_DIR
set -u
OSPACK=$1
. "$(dirname "$0")/lib_cli.sh"
SMALL="--stiffness 0.001 --t-max 0.4 --phi-points 50000 --quiet --threads 2"

check_bed() { # tag dump R phi_lo phi_hi out
  local tag=$1 dump=$2 R=$3 lo=$4 hi=$5 out=$6
  grep -q "^ITEM: BOX BOUNDS ff ff" "$dump" && awk -v R="$R" 'NR == 6 || NR == 7 { if ($1 != 0 || ($2 - 2 * R) > 1e-12 || (2 * R - $2) > 1e-12) b = 1 } END { exit b }' "$dump" \
    && ok "$tag: dump box [0, 2R]^2, not periodic" || bad "$tag: dump box: $(sed -n 5,8p "$dump")"
  # wall: rho + r - R <= 5 % of r; floor: z - r >= -5 % of r; and the wall is touched
  awk -v R="$R" 'NR > 9 { ex = $4 - R; ey = $5 - R; w = (sqrt(ex * ex + ey * ey) + $7 - R) / $7; f = ($7 - $6) / $7;
                 if (w > mw) mw = w; if (f > mf) mf = f; if (w > -0.1) nw++; n++ }
                 END { printf "max wall overlap %.4f r, max floor overlap %.4f r, %d of %d spheres at the wall\n", mw, mf, nw, n;
                       exit !(n > 0 && mw < 0.05 && mf < 0.05 && nw > 0.2 * n) }' "$dump" > "$T/wall.txt" \
    && ok "$tag: inside the wall and above the floor, $(cat "$T/wall.txt")" || bad "$tag: $(cat "$T/wall.txt")"
  # (the summary line must be there: without it the check fails, it does not pass)
  awk -v lo="$lo" -v hi="$hi" '/^phi = / { n++; p = $3; for (i = 4; i < NF; i++) if ($i == "phi_com") c = $(i + 2) }
       END { exit !(n == 1 && p > lo && p < hi && c > lo - 0.04 && c < hi + 0.04) }' "$out" \
    && ok "$tag: $(grep '^phi = ' "$out" | cut -c1-60)" || bad "$tag: phi outside ($lo, $hi): $(cat "$out")"
  awk '/^seed / { for (i = 1; i <= NF; i++) if ($i == "thirds") { a = $(i + 1); b = $(i + 2); c = $(i + 3) } }
       END { exit !(a > 0.4 && b > 0.4 && c > 0.4) }' "$out" && ok "$tag: phi in every third of the slab" || bad "$tag: thirds"
}

# ---- 100 spheres of radius a = 2 mm in R = 8 mm (a/R = 0.25): slab about 2 d thick
if "$OSPACK" pour --shape sphere --particles 100 --cylinder 0.008 $SMALL --dump "$T/sph.dump" > "$T/sph.txt" 2>&1; then
  ok "sphere pour in a cylinder"
  # this pour over seeds 1-24 (--replicas 24): phi = 0.5815 on average, standard deviation 0.0134
  # (0.5608-0.6053); one pour within 4 standard deviations, the mean's error included: +- 0.055
  check_bed spheres "$T/sph.dump" 0.008 0.527 0.636 "$T/sph.txt"
else
  bad "sphere pour failed: $(cat "$T/sph.txt")"
fi

# ---- 60 trimers (delta 0.45) in R = 7 mm: rotating bodies against the wall
if "$OSPACK" pour --shape trimer --particles 60 --cylinder 0.007 $SMALL --dump "$T/tri.dump" > "$T/tri.txt" 2>&1; then
  ok "trimer pour in a cylinder"
  check_bed trimers "$T/tri.dump" 0.007 0.55 0.72 "$T/tri.txt"
  # the dump draws: a cut through the axis shows the walls at x = 0 and 2R
  if command -v gnuplot > /dev/null 2>&1; then
    "$OSPACK" export --dump "$T/tri.dump" --cutaway "$T/cut.png" > /dev/null 2>&1 && [ -s "$T/cut.png" ] \
      && ok "cut-away of the cylinder bed" || bad "cut-away of the cylinder bed"
  else
    skip "the cut-away PNG: gnuplot not on PATH (Debian: apt-get install gnuplot-nox)"
  fi
else
  bad "trimer pour failed: $(cat "$T/tri.txt")"
fi

# ---- containers that cannot be filled
if "$OSPACK" pour --shape trimer --particles 10 --cylinder 0.002 $SMALL > /dev/null 2> "$T/err.txt"; then
  bad "a cylinder narrower than the particle was accepted"
else
  grep -q "smaller than the particle" "$T/err.txt" && ok "cylinder narrower than the particle refused" || bad "message: $(cat "$T/err.txt")"
fi
if "$OSPACK" pour --particles 10 --cylinder 0.01 --box 0.03 $SMALL > /dev/null 2> "$T/err.txt"; then
  bad "--cylinder with --box accepted"
else
  grep -q "exclude each other" "$T/err.txt" && ok "--cylinder and --box exclude each other" || bad "message: $(cat "$T/err.txt")"
fi

finish cli_cylinder
