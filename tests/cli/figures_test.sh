#!/usr/bin/env bash
# figures_test.sh PYTHON SOURCE_DIR OUT: the main job's plotting (results/plot/figures.py, as
# results/Makefile runs it) on the fixture's folder OUT (figure_inputs.sh), then every figure
# checked as printed (check_figures.py: PDF page size, PNG size and dpi, fonts >= 8 pt, the
# Bode figure's error against the H-inf norm), the Monte Carlo figure, and a figure drawn again
# is the same bytes.
set -u
py=$1; src=$2; out=$3
fail() { echo "FAIL: $*"; exit 1; }
"$py" "$src/results/plot/figures.py" main "$out" || fail "figures.py main"
"$py" "$src/tests/cli/check_figures.py" main "$out" "$src/results/Makefile" || fail "check_figures"
for f in pdf png; do cp "$out/damping-sweep.$f" "$out/damping-sweep.first.$f"; done
"$py" "$src/results/plot/figures.py" main "$out" --only damping-sweep --jobs 1 || fail "--only"
for f in pdf png; do
  cmp -s "$out/damping-sweep.$f" "$out/damping-sweep.first.$f" || fail "damping-sweep.$f differs when drawn again"
done
# The Monte Carlo figure (results/Makefile's monte-carlo target), both formats at page width.
"$py" "$src/results/plot/figures.py" study "$out/monte-carlo" -o "$out/monte-carlo.pdf" \
  -o "$out/monte-carlo.png" || fail "figures.py study"
for f in pdf png; do "$py" "$src/tests/cli/check_figures.py" file "$out/monte-carlo.$f" 7.16 || fail "monte-carlo.$f"; done
ls -a "$out" | grep -q '\.tmp\.' && fail "temporary files left in $out"
# A folder without the runs: one line naming what is missing, exit code 2, no manifest written.
mkdir -p "$out/empty"
msg=$("$py" "$src/results/plot/figures.py" main "$out/empty" 2>&1); rc=$?
[ $rc -eq 2 ] || fail "figures.py main on an empty folder: exit $rc, expected 2 ($msg)"
[ "$(printf '%s\n' "$msg" | wc -l)" -eq 1 ] || fail "more than one line: $msg"
[ ! -e "$out/empty/figures.json" ] || fail "a manifest was written for an empty folder"
echo "ok: figures"
