#!/bin/bash
# End-to-end test of `ospack fit`: points generated from known wall-model parameters are fitted
# back (exactly without noise, within the errors with noise), the JSON and curve outputs have
# their keys and headers, and every bad input is refused with exit 1, leaving no output file.
# usage: cli_fit.sh OSPACK TESTS_DIR
set -u
OSPACK=$1
SUBCMD=fit
. "$(dirname "$0")/lib_cli.sh"

# phi(x) = pw + (phi - pw) (1 - l x)^2 with phi = 0.64, phi_wall = 0.55, l = 1.2; NOISE adds
# +-amp in a fixed pattern.  Columns in the order of HEADER.
gen() { # header amp
  awk -v header="$1" -v amp="$2" 'BEGIN {
    print header; n = split(header, h, ",");
    split("0.02 0.04 0.06 0.08 0.1 0.13 0.16 0.2 0.25 0.3", X, " ");
    split("1 -1 -1 1 1 -1 1 -1 -1 1", S, " ");
    for (i = 1; i <= 10; i++) {
      u = 1 - 1.2 * X[i]; v["a_over_R"] = X[i]; v["phi"] = 0.55 + 0.09 * u * u + amp * S[i];
      v["phi_err"] = amp > 0 ? amp : 0.001;
      line = ""; for (k = 1; k <= n; k++) line = line (k > 1 ? "," : "") sprintf("%.10g", v[h[k]]);
      print line;
    }
  }'
}
# value of a numeric key in the pretty-printed JSON
key() { awk -v k="\"$2\":" '$1 == k { v = $2; sub(/,$/, "", v); print v; exit }' "$1"; }
near() { awk -v a="$1" -v b="$2" -v t="$3" 'BEGIN { d = a - b; if (d < 0) d = -d; exit !(d <= t) }'; }

# ---- exact points, weighted
gen "a_over_R,phi,phi_err" 0 > "$T/exact.csv"
if "$OSPACK" fit "$T/exact.csv" --json "$T/exact.json" --out "$T/curve.csv" > "$T/out.txt" 2>&1; then
  ok "fit runs"
else
  bad "fit failed: $(cat "$T/out.txt")"
fi
for k in phi phi_err phi_wall phi_wall_err l l_err chi2 dof points; do
  [ -n "$(key "$T/exact.json" $k)" ] && ok "JSON has $k" || bad "JSON lacks $k"
done
near "$(key "$T/exact.json" phi)" 0.64 1e-7 && ok "phi recovered" || bad "phi = $(key "$T/exact.json" phi)"
near "$(key "$T/exact.json" phi_wall)" 0.55 1e-6 && ok "phi_wall recovered" || bad "phi_wall = $(key "$T/exact.json" phi_wall)"
near "$(key "$T/exact.json" l)" 1.2 1e-5 && ok "l recovered" || bad "l = $(key "$T/exact.json" l)"
[ "$(key "$T/exact.json" dof)" = 7 ] && [ "$(key "$T/exact.json" points)" = 10 ] && ok "dof and points" || bad "dof/points"
grep -q "phi_wall" "$T/out.txt" && grep -q "chi2/dof" "$T/out.txt" && ok "table on stdout" || bad "no table"
[ "$(head -1 "$T/curve.csv")" = "a_over_R,phi_fit" ] && ok "curve header" || bad "curve header"
near "$(awk -F, 'NR == 2 { print $2 }' "$T/curve.csv")" 0.64 1e-6 && ok "curve starts at phi" || bad "curve start"
[ "$(wc -l < "$T/curve.csv")" -gt 100 ] && ok "curve has points" || bad "curve too short"

# ---- noisy points, columns in another order, weighted: within 4 standard errors
gen "phi_err,phi,a_over_R" 0.0005 > "$T/noisy.csv"
"$OSPACK" fit "$T/noisy.csv" --json "$T/noisy.json" > /dev/null 2>&1 || bad "noisy fit failed"
for p in "phi 0.64" "phi_wall 0.55" "l 1.2"; do
  set -- $p
  v=$(key "$T/noisy.json" "$1") e=$(key "$T/noisy.json" "${1}_err")
  near "$v" "$2" "$(awk -v e="$e" 'BEGIN { print 4 * e }')" && ok "$1 = $v +- $e within 4 errors of $2" \
    || bad "$1 = $v +- $e, truth $2"
done
# ---- the same without phi_err: errors scaled by chi2/dof, weighted = false
cut -d, -f2,3 "$T/noisy.csv" > "$T/noerr.csv"
"$OSPACK" fit "$T/noerr.csv" --json "$T/noerr.json" > /dev/null 2>&1 || bad "unweighted fit failed"
grep -q '"weighted": false' "$T/noerr.json" && ok "unweighted fit" || bad "weighted flag"
near "$(key "$T/noerr.json" phi)" 0.64 "$(awk -v e="$(key "$T/noerr.json" phi_err)" 'BEGIN { print 4 * e }')" \
  && ok "unweighted phi within 4 errors" || bad "unweighted phi"

# ---- bad input
echo '{"keep": 1}' > "$T/keep.json"
bad_csv() { # description pattern contents
  printf "$3" > "$T/bad.csv"
  expect_fail "$1" "$2" "$T/bad.csv" --json "$T/keep.json" --out "$T/never.csv"
}
expect_fail "no input" "no input file" --json "$T/keep.json"
expect_fail "missing file" "cannot open" "$T/none.csv" --json "$T/keep.json"
expect_fail "two inputs" "one input file" "$T/exact.csv" "$T/noisy.csv"
expect_fail "unknown flag" "unknown option" "$T/exact.csv" --weights
expect_fail "json in a missing directory" "does not exist" "$T/exact.csv" --json "$T/no/dir/x.json"
expect_fail "json and out the same" "same file" "$T/exact.csv" --json "$T/x.json" --out "$T/x.json"
expect_fail "json is a directory" "is a directory" "$T/exact.csv" --json "$T"
bad_csv "wrong header" "unknown column 'R'" "R,phi\n0.1,0.6\n0.2,0.58\n0.3,0.55\n0.4,0.5\n"
bad_csv "header without phi" "must name a_over_R and phi" "a_over_R,phi_err\n0.1,0.6\n0.2,0.58\n0.3,0.55\n0.4,0.5\n"
bad_csv "non-numeric cell" "bad.csv:3: phi '0.5x'" "a_over_R,phi\n0.1,0.6\n0.2,0.5x\n0.3,0.55\n0.4,0.5\n"
bad_csv "missing cell" "1 cells, the header has 2" "a_over_R,phi\n0.1,0.6\n0.2\n0.3,0.55\n0.4,0.5\n"
bad_csv "too few points" "at least 4" "a_over_R,phi\n0.1,0.6\n0.2,0.58\n0.3,0.55\n"
bad_csv "a_over_R = 0" "a_over_R = 0 is not in (0, 1)" "a_over_R,phi\n0,0.6\n0.2,0.58\n0.3,0.55\n0.4,0.5\n"
bad_csv "a_over_R >= 1" "a_over_R = 1.5" "a_over_R,phi\n0.1,0.6\n1.5,0.58\n0.3,0.55\n0.4,0.5\n"
bad_csv "phi_err <= 0" "phi_err = -0.01 is not positive" \
  "a_over_R,phi,phi_err\n0.1,0.6,0.01\n0.2,0.58,0.01\n0.3,0.55,-0.01\n0.4,0.5,0.01\n"
bad_csv "fit that cannot converge" "did not converge" \
  "a_over_R,phi\n0.05,0.63\n0.1,0.62\n0.15,0.61\n0.2,0.60\n0.25,0.59\n"
bad_csv "empty file" "no header" ""
[ "$(cat "$T/keep.json")" = '{"keep": 1}' ] && ok "existing JSON untouched by failed runs" || bad "JSON overwritten"
[ ! -e "$T/never.csv" ] && ok "no curve written by failed runs" || bad "curve written on failure"
ls "$T" | grep -q tmp && bad "temporary files left" || ok "no temporaries left"

if [ "$fails" -eq 0 ]; then echo "cli_fit: all passed"; exit 0; fi
echo "cli_fit: $fails failed"
exit 1
