#!/bin/bash
# End-to-end test of `ospack export`: a binary and an ASCII STL of the trimer (size, header, the
# command's own read-back check: closed, oriented, volume within the stated bound), a LAMMPS
# molecule file of an asymmetric shape given as a file (sections, masses summing to the header
# mass, which is rho x the union volume, not the sum of the spheres), LAMMPS itself taking the
# header's mass and inertia when it is on PATH, pictures with and without gnuplot (shape render,
# cut-away of a dump, fit, optimization history), and bad input refused with exit 1, one message
# per problem and no file written.  A part that cannot run here (no lmp, no gnuplot) makes the
# script exit 77 (skipped), not 0.
# usage: cli_export.sh OSPACK TESTS_DIR
set -u
OSPACK=$1
SUBCMD=export
. "$(dirname "$0")/lib_cli.sh"
is_png() { [ -s "$1" ] && [ "$(head -c 4 "$1" | od -An -c | tr -d ' ')" = "211PNG" ]; }

# ---- STL, binary (default: millimetres, resolution 100)
if "$OSPACK" export --shape trimer --stl "$T/tri.stl" --resolution 40 > "$T/o1.txt" 2>&1; then
  ok "export --stl runs"
else
  bad "export --stl failed: $(cat "$T/o1.txt")"
fi
nt=$(od -An -t u4 -j 80 -N 4 "$T/tri.stl" | tr -d ' ')
size=$(stat -c %s "$T/tri.stl")
[ -n "$nt" ] && [ "$nt" -gt 1000 ] && [ "$size" -eq $((84 + 50 * nt)) ] \
  && ok "binary STL: 84 + 50 x $nt bytes" || bad "binary STL size $size for '$nt' triangles"
head -c 5 "$T/tri.stl" | grep -q solid && bad "binary header starts with 'solid'" || ok "binary header not 'solid'"
grep -q "0 open, 0 non-manifold, 0 inconsistently oriented; Euler characteristic 2" "$T/o1.txt" \
  && ok "read back: closed, oriented, one ball-like surface" || bad "read-back check: $(cat "$T/o1.txt")"
# enclosed volume vs union: |relative difference| below the stated bound, union = 65.432261 mm^3
awk '/enclosed volume/ { for (i = 1; i <= NF; i++) { if ($i == "difference") d = $(i + 1); if ($i == "bound") b = $(i + 1) }
       for (i = 1; i <= NF; i++) if ($i == "union") u = $(i + 1) }
     END { sub(/\)/, "", b); if (d < 0) d = -d; exit !(d > 0 && d < b && u > 65.4322 && u < 65.4323) }' "$T/o1.txt" \
  && ok "STL volume within the stated bound of the union's 65.4323 mm^3" || bad "STL volume line: $(grep enclosed "$T/o1.txt")"

# ---- STL, ASCII in metres
"$OSPACK" export --shape trimer --stl "$T/tri_a.stl" --ascii --stl-unit m --resolution 20 > "$T/o2.txt" 2>&1
[ "$(head -c 6 "$T/tri_a.stl")" = "solid " ] && tail -1 "$T/tri_a.stl" | grep -q "^endsolid" \
  && ok "ASCII STL: solid ... endsolid" || bad "ASCII STL framing"
nf=$(grep -c "facet normal" "$T/tri_a.stl")
nv=$(grep -c "vertex" "$T/tri_a.stl")
[ "$nv" -eq $((3 * nf)) ] && ok "ASCII STL: 3 vertices per facet ($nf facets)" || bad "ASCII STL: $nv vertices, $nf facets"
awk '$1 == "vertex" { for (k = 2; k <= 4; k++) { v = $k < 0 ? -$k : $k; if (v > m) m = v } } END { exit !(m > 0.0028 && m < 0.0029) }' \
  "$T/tri_a.stl" && ok "ASCII STL in metres (bounding radius 1.45 a = 2.9 mm)" || bad "ASCII STL coordinates not in metres"
grep -q "Euler characteristic 2" "$T/o2.txt" && ok "ASCII read back closed" || bad "ASCII check: $(cat "$T/o2.txt")"

# ---- LAMMPS molecule of an asymmetric shape from a file (positional SHAPE)
cat > "$T/asym.json" <<'EOF'
{"name": "asym", "spheres": [{"center": [0, 0, 0], "radius": 0.001},
  {"center": [0.0011, 0.0003, 0], "radius": 0.0006}, {"center": [0.0002, 0.0009, 0.0005], "radius": 0.00035}]}
EOF
if "$OSPACK" export "$T/asym.json" --lammps-mol "$T/asym.mol" --density 1000 --type 3 > "$T/o3.txt" 2>&1; then
  ok "export --lammps-mol from a shape file"
else
  bad "export --lammps-mol failed: $(cat "$T/o3.txt")"
fi
grep -q "^3 atoms" "$T/asym.mol" && ok "3 atoms" || bad "atom count line"
for sec in Coords Types Diameters Masses; do
  grep -q "^$sec$" "$T/asym.mol" && ok "section $sec" || bad "no section $sec"
done
awk '$2 == "mass" { M = $1 } /^Masses$/ { s = 1; next } s && NF == 2 { sum += $2; n++ }
     END { d = (sum - M) / M; if (d < 0) d = -d; exit !(n == 3 && d < 1e-12) }' "$T/asym.mol" \
  && ok "per-sphere masses sum to the header mass" || bad "masses do not sum to the header mass"
# header mass = density x union volume (from `ospack shape`), and below the sum of the spheres
V=$("$OSPACK" shape "$T/asym.json" 2>/dev/null | awk '$1 == "volume" { print $2; exit }')
awk -v V="$V" '$2 == "mass" { M = $1 } END { sum = 1000 * 4 / 3 * 3.14159265358979 * (1e-9 + 0.216e-9 + 0.042875e-9);
     d = (M - 1000 * V) / M; if (d < 0) d = -d; exit !(V > 0 && d < 1e-8 && M < sum) }' "$T/asym.mol" \
  && ok "header mass = rho V of the union (< the spheres summed)" || bad "header mass vs rho V (V = $V)"
awk '/^Types$/ { s = 1; next } /^[A-Z]/ { s = 0 } s && NF == 2 && $2 != 3 { b = 1 } END { exit b }' "$T/asym.mol" \
  && ok "--type 3 on every sphere" || bad "types"
awk '$4 == "com" { exit !($1 == 0 && $2 == 0 && $3 == 0) }' "$T/asym.mol" && ok "com 0 0 0 (body frame)" || bad "com line"

# LAMMPS (when installed) must take the header's rigid-body properties (fix deposit + rigid/small mol)
if command -v lmp > /dev/null 2>&1; then
  "$OSPACK" export --shape trimer --lammps-mol "$T/tri.mol" > "$T/o4.txt" 2>&1
  cat > "$T/in.check" <<EOF
units si
atom_style sphere
atom_modify map array
boundary f f f
region box block -0.01 0.01 -0.01 0.01 -0.01 0.01
create_box 1 box
comm_modify cutoff 0.01
fix mol all property/atom mol ghost yes
molecule tri $T/tri.mol
fix rig all rigid/small molecule mol tri
fix dep all deposit 1 0 1 12345 region box near 0.0001 mol tri rigid rig
compute rl all rigid/local rig mass inertiax inertiay inertiaz
dump d all local 1 $T/rl.txt c_rl[*]
dump_modify d first no format float %.12g
run 2
EOF
  (cd "$T" && timeout 60 lmp -in in.check -log none -screen none > /dev/null 2>&1)
  # mass and the sorted principal moments against the header
  awk 'FNR == NR { if ($2 == "mass") M = $1; if ($7 == "inertia") { I[1] = $1; I[2] = $2; I[3] = $3 } next }
       NF == 4 && $1 + 0 > 0 { m = $1; J[1] = $2; J[2] = $3; J[3] = $4 }
       END { for (a = 1; a <= 3; a++) for (b = a + 1; b <= 3; b++) { if (I[a] > I[b]) { t = I[a]; I[a] = I[b]; I[b] = t } if (J[a] > J[b]) { t = J[a]; J[a] = J[b]; J[b] = t } }
             e = (m - M) / M; if (e < 0) e = -e; for (a = 1; a <= 3; a++) { d = (J[a] - I[a]) / I[a]; if (d < 0) d = -d; if (d > e) e = d }
             exit !(m > 0 && e < 1e-9) }' "$T/tri.mol" "$T/rl.txt" 2>/dev/null \
    && ok "LAMMPS takes the union mass and inertia from the molecule file" || bad "LAMMPS rigid body differs: $(tail -1 "$T/rl.txt" 2>/dev/null)"
else
  skip "LAMMPS's mass and inertia check: lmp not on PATH (Debian: apt-get install lammps)"
fi

# ---- pictures
env PATH=/nonexistent "$OSPACK" export --shape sphere --png "$T/none.png" > /dev/null 2> "$T/o5.txt"
rc=$?
[ $rc -eq 0 ] && [ ! -e "$T/none.png" ] && grep -q "gnuplot not on PATH" "$T/o5.txt" \
  && ok "no gnuplot: exit 0, a note, no PNG" || bad "no gnuplot: rc $rc, $(cat "$T/o5.txt")"
# a small dump: two layers of spheres, two of them cut by the plane y = 2
cat > "$T/bed.dump" <<'EOF'
ITEM: TIMESTEP
0
ITEM: NUMBER OF ATOMS
4
ITEM: BOX BOUNDS pp pp ff
0 4
0 4
0 4
ITEM: ATOMS id mol x y z radius
1 1 1 2 1 1
2 1 3 1.5 1 1
3 2 1 0.5 3 1
4 2 3 3.8 3 1
EOF
printf 'a_over_R,phi,phi_err\n0.05,0.63,0.002\n0.1,0.62,0.002\n0.2,0.6,0.003\n0.3,0.58,0.003\n' > "$T/pts.csv"
printf 'a_over_R,phi_fit\n0,0.64\n0.3,0.58\n' > "$T/curve.csv"
printf 'param,value,phi,phi_err,phi_com,phi_com_err\nring_spheres,3,0.72,0.001,0.72,0.002\nring_spheres,4,0.716,0.001,0.717,0.002\n' > "$T/sweep.csv"
mkdir -p "$T/run"
printf 'generation,evaluations,best_phi,median_phi,worst_phi,incumbent_phi,incumbent_err,sigma,failures,wall_seconds\n' > "$T/run/history.csv"
for g in 0 1 2 3; do echo "$g,$((40 * (g + 1))),0.6$((5 + g)),0.6$((3 + g)),0.6$((1 + g)),0.6$((4 + g)),0.002,0.$((3 - g))5,0,10" >> "$T/run/history.csv"; done
if command -v gnuplot > /dev/null 2>&1; then
  "$OSPACK" export --shape trimer --png "$T/tri.png" > /dev/null 2>&1 && is_png "$T/tri.png" && ok "shape render PNG" || bad "shape render"
  "$OSPACK" export --dump "$T/bed.dump" --cutaway "$T/cut.png" --cut-y 2 > "$T/o6.txt" 2>&1 && is_png "$T/cut.png" \
    && ok "cut-away PNG" || bad "cut-away: $(cat "$T/o6.txt")"
  "$OSPACK" export --fit "$T/pts.csv" --curve "$T/curve.csv" --png "$T/fit.png" > /dev/null 2>&1 && is_png "$T/fit.png" \
    && ok "fit PNG" || bad "fit plot"
  "$OSPACK" export --history "$T/run" > /dev/null 2>&1 && is_png "$T/run/history.png" && ok "history PNG" || bad "history plot"
  "$OSPACK" export --sweep "$T/sweep.csv" --png "$T/sw.png" > /dev/null 2>&1 && is_png "$T/sw.png" && ok "sweep PNG" || bad "sweep plot"
  [ -z "$(find "$T" -name '*.tmp*' -o -name '.ospack-plot*')" ] && ok "no temporaries left" || bad "temporary files left"
else
  skip "the PNG outputs: gnuplot not on PATH (Debian: apt-get install gnuplot-nox)"
fi

# ---- bad input
expect_fail "nothing to do" "nothing to do"
expect_fail "unknown preset" "unknown shape preset" --shape blob --stl "$T/x.stl"
expect_fail "missing shape file" "cannot read\|No such file\|not found" "$T/none.json" --stl "$T/x.stl"
expect_fail "file and --shape" "not both" "$T/asym.json" --shape trimer --stl "$T/x.stl"
expect_fail "output directory missing" "does not exist" --shape trimer --stl "$T/no/x.stl"
expect_fail "output is a directory" "is a directory" --shape trimer --stl "$T"
expect_fail "resolution too low" "out of range" --shape trimer --stl "$T/x.stl" --resolution 3
expect_fail "bad STL unit" "mm or m" --shape trimer --stl "$T/x.stl" --stl-unit cm
expect_fail "density without --lammps-mol" "applies to --lammps-mol only" --shape trimer --stl "$T/x.stl" --density 1000
expect_fail "negative density" "out of range" --shape trimer --lammps-mol "$T/x.mol" --density -5
expect_fail "same file twice" "name the same file" --shape trimer --stl "$T/x.out" --lammps-mol "$T/x.out"
expect_fail "dump without cutaway" "go together" --dump "$T/bed.dump"
expect_fail "fit without png" "needs --png" --fit "$T/pts.csv"
expect_fail "sweep without png" "needs --png" --sweep "$T/sweep.csv"
expect_fail "sweep from a file that is not one" "not a sweep.csv" --sweep "$T/pts.csv" --png "$T/x.png"
expect_fail "two uses at once" "separate uses" --shape trimer --stl "$T/x.stl" --history "$T/run"
expect_fail "history without history.csv" "cannot read" --history "$T"
expect_fail "cut outside the box" "outside the box" --dump "$T/bed.dump" --cutaway "$T/x.png" --cut-y 9
[ ! -e "$T/x.stl" ] && [ ! -e "$T/x.mol" ] && [ ! -e "$T/x.out" ] && [ ! -e "$T/x.png" ] \
  && ok "no output from refused runs" || bad "a refused run wrote a file"
# every problem reported, one line each
"$OSPACK" export --shape trimer --stl "$T/no/x.stl" --stl-unit cm --resolution 2 > /dev/null 2> "$T/err.txt"
[ "$(grep -c '^ospack export: ' "$T/err.txt")" -ge 3 ] && ok "three problems, three lines" || bad "problems: $(cat "$T/err.txt")"
# a failed export leaves an existing file alone
cp "$T/tri.stl" "$T/keep.stl"
expect_fail "an impossible trimer" "trimer: at delta 0.45 the apex angle 5 deg puts the apex sphere 8.934 a from the others" \
  --shape trimer --theta 5 --stl "$T/tri.stl"
cmp -s "$T/tri.stl" "$T/keep.stl" && ok "old STL untouched by a failed export" || bad "old STL changed"

finish cli_export
