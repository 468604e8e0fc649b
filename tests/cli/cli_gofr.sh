#!/bin/bash
# End-to-end test of `ospack gofr` on a generated fcc slab: g(r) peaks at the neighbour distance,
# S(q) at the (111) reflection, bodies (mol) give the same answer as their centres, plots only
# with gnuplot (without it the script exits 77, skipped), every bad input refused with exit 1
# and old outputs left untouched.
# usage: cli_gofr.sh OSPACK TESTS_DIR
set -u
OSPACK=$1
SUBCMD=gofr
. "$(dirname "$0")/lib_cli.sh"

# fcc slab, nearest-neighbour distance 2.2 a (cube edge b = 2.2 sqrt 2), 6 x 6 x 10 cells, sphere
# radius 1: as single spheres, or as dimers (mol) of two spheres at +-0.3 along x about each site,
# some of them split by the periodic x boundary.  ORDER permutes the ATOMS columns.
gen() { # mode file
  awk -v mode="$1" 'BEGIN {
    nc = 6; nz = 10; b = 2.2 * sqrt(2); L = nc * b; H = nz * b + 2;
    split("0 0 0 0.5 0.5 0 0.5 0 0.5 0 0.5 0.5", B, " ");
    per = (mode == "mol") ? 2 : 1;
    printf "ITEM: TIMESTEP\n7\nITEM: NUMBER OF ATOMS\n%d\nITEM: BOX BOUNDS pp pp ff\n", 4 * nc * nc * nz * per;
    printf "0 %.15g\n0 %.15g\n0 %.15g\n", L, L, H;
    if (mode == "mol") print "ITEM: ATOMS id mol type x y z radius"; else print "ITEM: ATOMS x y z radius id type";
    id = 0; site = 0;
    for (i = 0; i < nc; i++) for (j = 0; j < nc; j++) for (k = 0; k < nz; k++) for (s = 0; s < 4; s++) {
      x = (i + B[3*s+1]) * b + 0.1; y = (j + B[3*s+2]) * b + 0.3; z = (k + B[3*s+3]) * b + 1.0;
      site++;
      if (mode == "mol") {
        for (t = -1; t <= 1; t += 2) {
          xx = x + 0.3 * t; if (xx < 0) xx += L; if (xx >= L) xx -= L;
          printf "%d %d 1 %.12g %.12g %.12g 1\n", ++id, site, xx, y, z;
        }
      } else printf "%.12g %.12g %.12g 1 %d 1\n", x, y, z, ++id;
    }
  }' > "$2"
}
gen spheres "$T/fcc.dump"
gen mol "$T/fccmol.dump"

# ---- a good run without gnuplot on PATH: CSVs, no PNGs, exit 0
if env PATH=/nonexistent "$OSPACK" gofr --dump "$T/fcc.dump" --out "$T/o1" > "$T/o1.txt" 2>&1; then
  ok "gofr runs"
else
  bad "gofr failed: $(cat "$T/o1.txt")"
fi
[ -f "$T/o1/gofr.csv" ] && [ -f "$T/o1/sq.csv" ] && ok "CSV files written" || bad "CSV files missing"
[ ! -e "$T/o1/gofr.png" ] && [ ! -e "$T/o1/sq.png" ] && ok "no PNG without gnuplot" || bad "PNG without gnuplot"
grep -q "gnuplot not on PATH" "$T/o1.txt" && ok "says why there are no plots" || bad "no note about gnuplot"
grep -q "agreement: first peak" "$T/o1.txt" && ok "agreement summary" || bad "no agreement line"
[ "$(head -1 "$T/o1/gofr.csv")" = "r_over_a,g" ] && ok "gofr.csv header" || bad "gofr.csv header"
[ "$(head -1 "$T/o1/sq.csv")" = "q_times_a,S_fft,S_from_g" ] && ok "sq.csv header" || bad "sq.csv header"
[ "$(wc -l < "$T/o1/gofr.csv")" -eq 201 ] && ok "200 g(r) bins" || bad "gofr.csv has $(wc -l < "$T/o1/gofr.csv") lines"
[ "$(wc -l < "$T/o1/sq.csv")" -eq 33 ] && ok "32 S(q) shells on a 64^3 grid" || bad "sq.csv has $(wc -l < "$T/o1/sq.csv") lines"

# g(r): the highest bin holds the nearest-neighbour distance 2.2 a, nothing closer
awk -F, 'NR > 1 { if ($2 > gm) { gm = $2; rm = $1 } if ($1 < 2.1 && $2 != 0) close_ = 1 }
         END { d = rm - 2.2; if (d < 0) d = -d; exit !(d < 0.05 && !close_) }' "$T/o1/gofr.csv" \
  && ok "g(r) peak at the neighbour distance 2.2 a" || bad "g(r) peak misplaced"
# S(q): the highest FFT shell holds the (111) reflection 2 pi sqrt 3 / b = 3.50 / a (shell width 0.34)
awk -F, 'NR > 1 { if ($2 > sm) { sm = $2; qm = $1 } }
         END { q = 2 * 3.14159265 * sqrt(3) / (2.2 * sqrt(2)); d = qm - q; if (d < 0) d = -d; exit !(d < 0.34 && sm > 2) }' \
  "$T/o1/sq.csv" && ok "S(q) peak at the (111) reflection" || bad "S(q) peak misplaced"

# ---- bodies: dimers about each site give the same g(r) and S(q) as the sites themselves
"$OSPACK" gofr --dump "$T/fccmol.dump" --out "$T/o2" --zlo 6 --zhi 27 --rmax 9 --no-plots > /dev/null 2>&1
"$OSPACK" gofr --dump "$T/fcc.dump" --out "$T/o3" --zlo 6 --zhi 27 --rmax 9 --no-plots > /dev/null 2>&1
cmp -s "$T/o2/gofr.csv" "$T/o3/gofr.csv" && cmp -s "$T/o2/sq.csv" "$T/o3/sq.csv" \
  && ok "mol bodies -> centres (minimum image across the boundary)" || bad "mol bodies differ from their centres"

# ---- with gnuplot on PATH (when the machine has it): PNGs appear
if command -v gnuplot > /dev/null 2>&1; then
  "$OSPACK" gofr --dump "$T/fcc.dump" --out "$T/o4/nested" > /dev/null 2>&1
  [ -s "$T/o4/nested/gofr.png" ] && [ -s "$T/o4/nested/sq.png" ] && ok "PNGs with gnuplot (and mkdir -p)" \
    || bad "no PNGs although gnuplot is on PATH"
  ls "$T/o4/nested" | grep -q tmp && bad "temporary files left" || ok "no temporaries left"
else
  skip "the PNG outputs: gnuplot not on PATH (Debian: apt-get install gnuplot-nox)"
fi

# ---- --phi: the phi code of `ospack pour` (osp_phi_measure) on a dump.  On a pour's own dump it
# gives the pour's phi and phi_com (the dump holds the same spheres; phi_com from the mol
# centres and the union volume of the first body); on the fcc slab, about the crystal's
# 16 pi / (3 b^3) = 0.5563 (the slab cuts the layers at arbitrary heights).
"$OSPACK" pour --particles 120 --box-d 3 --t-max 0.3 --phi-points 20000 --seed 2 --quiet \
  --json "$T/p.json" --dump "$T/p.dump" > /dev/null 2>&1 || bad "trimer pour for --phi failed"
if "$OSPACK" gofr --dump "$T/p.dump" --phi --phi-points 20000 > "$T/phi.txt" 2> "$T/err.txt"; then
  ok "gofr --phi without --out runs"
else
  bad "gofr --phi failed: $(cat "$T/err.txt")"
fi
want=$(awk '/^  "phi": / { p = $2 } /^  "phi_com": / { c = $2 } END { sub(",", "", p); sub(",", "", c); print p, c }' "$T/p.json")
got=$(sed -n 's/.*phi = \([0-9.]*\) .*phi_com = \([0-9.]*\) .*/\1 \2/p' "$T/phi.txt")
awk -v w="$want" -v g="$got" 'BEGIN { split(w, a, " "); split(g, b, " ");
  exit !(b[1] != "" && sprintf("%.6f", a[1]) == b[1] && sprintf("%.6f", a[2]) == b[2]) }' \
  && ok "--phi of a pour's dump = the pour's phi and phi_com ($got)" || bad "--phi '$got', pour '$want'"
[ ! -e "$T/o6" ] && ! ls "$T" | grep -q '^gofr.csv$' && ok "--phi alone writes no files" || bad "--phi alone wrote files"
"$OSPACK" gofr --dump "$T/fcc.dump" --phi --out "$T/o6" --no-plots > "$T/phi2.txt" 2>&1 \
  && grep -q "phi = " "$T/phi2.txt" && [ -f "$T/o6/gofr.csv" ] && ok "--phi with --out: phi and g(r)" \
  || bad "--phi with --out: $(cat "$T/phi2.txt")"
fcc=$(sed -n 's/.*phi = \([0-9.]*\) .*/\1/p' "$T/phi2.txt")
awk -v p="$fcc" 'BEGIN { d = p - 0.5563; if (d < 0) d = -d; exit !(p != "" && d < 0.03) }' \
  && ok "--phi of the fcc slab $fcc ~ 0.5563" || bad "--phi of the fcc slab '$fcc'"
awk 'NR == 4 { print 3; next } NR <= 12 { print }' "$T/fcc.dump" > "$T/thin3.dump"
expect_fail "--phi of a bed too thin" "phi: the bed is too thin to measure phi" --dump "$T/thin3.dump" --phi
expect_fail "--phi-points with --dump out of range" "out of range" --dump "$T/fcc.dump" --phi --phi-points 10

# ---- bad input: exit 1, a message naming the problem, old results untouched
cp "$T/o1/gofr.csv" "$T/before.csv"
expect_fail "no --dump" "--dump FILE is required" --out "$T/o1"
expect_fail "no --out" "--out DIR is required" --dump "$T/fcc.dump"
expect_fail "missing dump" "cannot read --dump" --dump "$T/none.dump" --out "$T/o1"
expect_fail "odd grid" "must be even" --dump "$T/fcc.dump" --out "$T/o1" --grid 63
expect_fail "grid out of range" "out of range" --dump "$T/fcc.dump" --out "$T/o1" --grid 2
expect_fail "rmax beyond L/2" "exceeds half" --dump "$T/fcc.dump" --out "$T/o1" --rmax 10
expect_fail "bins not a number" "expects an integer" --dump "$T/fcc.dump" --out "$T/o1" --bins lots
expect_fail "zlo above zhi" "must be below" --dump "$T/fcc.dump" --out "$T/o1" --zlo 20 --zhi 10
expect_fail "empty slab" "no point lies in the slab" --dump "$T/fcc.dump" --out "$T/o1" --zlo 40 --zhi 50
expect_fail "unknown flag" "unknown option" --dump "$T/fcc.dump" --out "$T/o1" --colour red
touch "$T/afile"
expect_fail "--out is a file" "not a directory" --dump "$T/fcc.dump" --out "$T/afile"
head -n 1000 "$T/fcc.dump" > "$T/short.dump"
expect_fail "truncated dump" "ends after" --dump "$T/short.dump" --out "$T/o5"
sed 's/^ITEM: BOX BOUNDS pp pp ff$/ITEM: BOX BOUNDS ff pp ff/' "$T/fcc.dump" > "$T/ff.dump"
sed -i '10,$s/^\([^ ]*\) /0.5 /' "$T/ff.dump" # keep x inside the now closed box
expect_fail "not periodic in x" "periodic in x and y" --dump "$T/ff.dump" --out "$T/o1"
sed '12s/ 1 [0-9]* 1$/ 0 12 1/' "$T/fcc.dump" > "$T/r0.dump"
expect_fail "zero radius" "radius 0 is not positive" --dump "$T/r0.dump" --out "$T/o1"
awk 'NR == 4 { print 3; next } NR <= 12 { print }' "$T/fcc.dump" > "$T/thin.dump"
expect_fail "bed too thin for the automatic slab" "thinner than 5 d" --dump "$T/thin.dump" --out "$T/o1"
cmp -s "$T/o1/gofr.csv" "$T/before.csv" && ok "old results untouched by failed runs" || bad "old results changed"
[ ! -e "$T/o5" ] || bad "output directory created by a failed run"

finish cli_gofr
