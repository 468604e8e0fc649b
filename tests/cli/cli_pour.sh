#!/bin/bash
# End-to-end test of `ospack pour` on a tiny, soft pour of spheres: the summary line, the JSON
# keys of the interface contract, the dump (one line per sphere, LAMMPS text), the phi(z)
# profile, determinism (the same seed gives identical dumps and results, on 1 and 2 threads,
# another seed does not), and every bad input refused with exit 1 and its one message, no
# output file.
# usage: cli_pour.sh OSPACK TESTS_DIR
set -u
OSPACK=$1
. "$(dirname "$0")/lib_cli.sh"
# (3.5 d, not 3: a box 3 sphere diameters wide is commensurate with square crystal layers, and
# there phi ranged 0.62-0.74 over 24 seeds)
tiny="--shape sphere --particles 100 --box-d 3.5 --t-max 0.25 --phi-points 20000 --quiet"

"$OSPACK" pour --help > "$T/help" 2>&1 && grep -q -- "--particles" "$T/help" && ok "help" || bad "help"

if "$OSPACK" pour $tiny --seed 3 --json "$T/a.json" --dump "$T/a.dump" --profile "$T/a.csv" > "$T/out" 2> "$T/err"; then
  ok "tiny pour runs"
else
  bad "tiny pour failed: $(cat "$T/err")"
fi
# this pour over seeds 1-24 (--replicas 24): phi = 0.6396 on average, standard deviation 0.0129
# (0.6212-0.6672); one pour within 4 standard deviations, the mean's own error included:
# 4 x 0.0129 x sqrt(1 + 1/24) = 0.053
phi=$(sed -n 's/^phi = \([0-9.]*\) .*/\1/p' "$T/out")
awk -v p="$phi" 'BEGIN { exit !(p > 0.6396 - 0.053 && p < 0.6396 + 0.053) }' && ok "phi $phi in 0.6396 +- 0.053" ||
  bad "phi '$phi' outside 0.6396 +- 0.053 (the measured mean +- 4 standard deviations of one pour)"
for k in dt_adapt quench_force ke_threshold t_max insert; do
  grep -q "\"$k\":" "$T/a.json" && ok "json protocol key $k" || bad "json protocol key $k missing"
done
sed -n '/"protocol": {/,/}/p' "$T/a.json" > "$T/proto"
grep -q '"dt_adapt": 1,' "$T/proto" && grep -Eq '"quench_force": 0\.0500*[0-9]*,' "$T/proto" &&
  grep -Eq '"ke_threshold": (1\.0*[0-9]*e-0?5|1e-0?5),' "$T/proto" &&
  ok "json protocol: the default step and rest rule" || bad "json protocol: $(tr -d '\n' < "$T/proto")"
for k in phi phi_err phi_com particles spheres steps settled wall_seconds sphere_steps_per_second; do
  grep -q "\"$k\":" "$T/a.json" && ok "json key $k" || bad "json key $k missing"
done
n=$(sed -n '4p' "$T/a.dump")
lines=$(( $(wc -l < "$T/a.dump") - 9 ))
[ "$n" = 100 ] && [ "$lines" = 100 ] && ok "dump has 100 spheres" || bad "dump: header $n, lines $lines"
grep -q "^ITEM: ATOMS id mol type x y z radius" "$T/a.dump" && ok "dump columns" || bad "dump columns"
head -1 "$T/a.csv" | grep -q "^z_m,z_over_d,phi$" && ok "profile header" || bad "profile header"
awk -F, 'NR > 1 && ($3 < 0 || $3 > 1) { exit 1 }' "$T/a.csv" && ok "profile values in [0, 1]" || bad "profile values"

"$OSPACK" pour $tiny --seed 3 --dump "$T/b.dump" > /dev/null 2>&1
cmp -s "$T/a.dump" "$T/b.dump" && ok "same seed, same dump" || bad "same seed gave different dumps"
"$OSPACK" pour $tiny --seed 4 --dump "$T/c.dump" > /dev/null 2>&1
cmp -s "$T/a.dump" "$T/c.dump" && bad "another seed gave the same dump" || ok "another seed, another dump"
# every loop threaded (OSPACK_PAR_MIN=0) on two threads: the same dump as the serial default,
# and the same results (the JSON without timings and the thread count: phi, steps, the kinetic
# energy per particle to 17 digits, which holds every velocity and angular momentum) (a short
# pour, and passive waiting: on a busy machine ~6 fork/joins a step crawl)
result() { grep -v -E '"(wall_seconds|sphere_steps_per_second|threads)":' "$1"; }
short="--shape sphere --particles 100 --box-d 3.5 --t-max 0.04 --phi-points 1000 --quiet --seed 3"
"$OSPACK" pour $short --threads 1 --dump "$T/s1.dump" --json "$T/s1.json" > /dev/null 2>&1
OMP_WAIT_POLICY=passive OSPACK_PAR_MIN=0 "$OSPACK" pour $short --threads 2 --dump "$T/s2.dump" --json "$T/s2.json" \
  > /dev/null 2>&1
[ -s "$T/s1.dump" ] && cmp -s "$T/s1.dump" "$T/s2.dump" && ok "threaded loops on 2 threads, same dump" ||
  bad "OSPACK_PAR_MIN=0 --threads 2 changed the dump"
[ -s "$T/s1.json" ] && grep -q '"ke_per_particle"' "$T/s1.json" && cmp -s <(result "$T/s1.json") <(result "$T/s2.json") &&
  ok "threaded loops on 2 threads, same results" ||
  bad "OSPACK_PAR_MIN=0 --threads 2 changed the results: $(diff <(result "$T/s1.json") <(result "$T/s2.json") | head -6)"
if OSPACK_PAR_MIN=lots "$OSPACK" pour $tiny > "$T/pm.txt" 2>&1; then
  bad "OSPACK_PAR_MIN=lots accepted"
else
  grep -q "OSPACK_PAR_MIN" "$T/pm.txt" && ok "bad OSPACK_PAR_MIN refused" || bad "bad OSPACK_PAR_MIN: $(cat "$T/pm.txt")"
fi

# --write-initial: the inserted column as LAMMPS input, before the first step (trimers: 3 spheres
# a body, so 30 bodies, 90 atoms; the pour itself is a few steps of the falling column)
"$OSPACK" pour --particles 30 --box-d 3 --t-max 0.01 --phi-points 1000 --quiet --write-initial "$T/init" \
  > /dev/null 2> "$T/err" || bad "30-trimer pour with --write-initial: $(cat "$T/err")"
atoms=$(awk '$2 == "atoms" { print $1; exit }' "$T/init.data" 2> /dev/null)
rows=$(awk '/^Atoms/ { a = 1; next } /^Molecules/ { a = 0 } a && NF == 7' "$T/init.data" 2> /dev/null | wc -l)
mols=$(awk '/^Molecules/ { m = 1; next } m && NF == 2 { print $2 }' "$T/init.data" 2> /dev/null | sort -un | wc -l)
[ "$atoms" = 90 ] && [ "$rows" = 90 ] && [ "$mols" = 30 ] && ok "--write-initial data: 90 atoms in 30 molecules" \
  || bad "--write-initial data: header '$atoms', $rows atom rows, $mols molecules"
nb=$(sed -n '3p' "$T/init.rigid" 2> /dev/null)
[ "$nb" = 30 ] && [ "$(awk 'NR > 3' "$T/init.rigid" | wc -l)" = 30 ] && ok "--write-initial rigid infile: 30 bodies" \
  || bad "--write-initial rigid infile: '$nb'"
# at rest: every body velocity and angular momentum in the infile is zero
awk 'NR > 3 { for (k = 12; k <= 17; k++) if ($k != 0) exit 1 }' "$T/init.rigid" && ok "--write-initial column at rest" \
  || bad "--write-initial: moving bodies"
grep -q "ospack pour initial column: 30 x trimer, seed 1, dt" "$T/init.data" && ok "--write-initial comment line" \
  || bad "--write-initial comment: $(head -1 "$T/init.data")"
if "$OSPACK" pour $tiny --write-initial /nonexistent/dir/init > /dev/null 2> "$T/err"; then
  bad "--write-initial into a missing directory accepted"
elif grep -q "^ospack pour: --write-initial '/nonexistent/dir/init': directory '/nonexistent/dir' does not exist$" "$T/err" \
     && [ "$(wc -l < "$T/err")" = 1 ]; then
  ok "--write-initial into a missing directory refused before the pour: $(cat "$T/err")"
else
  bad "--write-initial into a missing directory: $(cat "$T/err")"
fi
mkdir "$T/adir"
if "$OSPACK" pour $tiny --write-initial "$T/adir" > /dev/null 2> "$T/err"; then
  bad "--write-initial naming a directory accepted"
elif grep -q "is a directory" "$T/err" && [ "$(wc -l < "$T/err")" = 1 ]; then
  ok "--write-initial naming a directory refused"
else
  bad "--write-initial naming a directory: $(cat "$T/err")"
fi

refuse() { # description, the message (a grep pattern for the one line of stderr), args...
  local d=$1 msg=$2
  shift 2
  rm -f "$T/x.json"
  if "$OSPACK" pour "$@" --json "$T/x.json" > /dev/null 2> "$T/err"; then
    bad "$d: accepted"
  elif [ "$(wc -l < "$T/err")" != 1 ] || [ -e "$T/x.json" ]; then
    bad "$d: not one message, or an output file was left: $(cat "$T/err")"
  elif ! grep -q -- "^ospack pour: $msg" "$T/err"; then
    bad "$d: the message is not 'ospack pour: $msg': $(cat "$T/err")"
  else
    ok "$d: $(head -1 "$T/err")"
  fi
}
refuse "negative particle count" "--particles -5 is out of range \[1, 5000000\]$" --particles -5
refuse "not a number" "--particles expects an integer, got 'lots'$" --particles lots
refuse "unknown flag" "unknown option '--partcles' (see ospack pour --help)$" --partcles 10
refuse "restitution above 1" "--restitution 1.5 is out of range \[0.01, 1\]$" --restitution 1.5
refuse "unknown preset" "unknown shape preset 'nosuchshape' (known: sphere, trimer," --shape nosuchshape
refuse "missing shape file" "cannot open shape file '/nonexistent/shape.json': No such file or directory$" \
  --shape /nonexistent/shape.json
refuse "box too small for the particle" \
  "replica 0 (seed 1): box 0.005 x 0.005 m is smaller than twice the contact range 0.0044 m$" $tiny --box 0.005
refuse "bed too thin to measure" \
  "replica 0 (seed 1): the bed is too thin to measure phi: surface at [0-9.]* m = [0-9.]* d, the slab \[3 d, surface - 2 d\] is empty (use more particles)$" \
  --shape sphere --particles 20 --box-d 3 --t-max 0.1 --quiet
refuse "cylinder and box together" "--cylinder and --box exclude each other$" --cylinder 0.02 --box 0.03
if "$OSPACK" pour $tiny --json /nonexistent/dir/x.json > /dev/null 2> "$T/err"; then
  bad "unwritable json directory accepted"
elif grep -q "directory '/nonexistent/dir' does not exist" "$T/err" && [ "$(wc -l < "$T/err")" = 1 ]; then
  ok "unwritable json directory refused before the pour: $(cat "$T/err")"
else
  bad "unwritable json directory: $(cat "$T/err")"
fi

finish cli_pour
