#!/usr/bin/env bash
# plot_test.sh FFR PYTHON SOURCE_DIR OUT: `ffr plot` (docs/plot.md) on the run folders of the
# figure fixture (OUT, figure_inputs.sh): one run and a comparison in each format, at the stated
# width and 300 dpi (check_figures.py file), and the refusals: one line, exit code 2 (bad
# arguments) or 1 (no python3, no matplotlib), no output written.
set -u
ffr=$1; py=$2; src=$3; out=$4
check=$src/tests/cli/check_figures.py
w=$out/plot-test; rm -rf "$w"; mkdir -p "$w"
fail() { echo "FAIL: $*"; exit 1; }
s4=$out/runs/s4-central; s5=$out/runs/s5-central-no-primary; ol=$out/fig2-2030

"$ffr" plot "$s4" -o "$w/one.pdf" || fail "one run to PDF"
"$py" "$check" file "$w/one.pdf" 3.5 || fail "one.pdf"
"$ffr" plot "$s4" "$s5" "$ol" --label "primary + MPC" --label "MPC only" --label "no IBR" \
  --tmax 20 -o "$w/three.png" || fail "three runs to PNG"
"$py" "$check" file "$w/three.png" 7.16 || fail "three.png"
"$ffr" plot "$ol" --regions Central,Western --width page -o "$w/open.svg" || fail "open loop to SVG"
"$py" "$check" file "$w/open.svg" 7.16 || fail "open.svg"
ls -a "$w" | grep -q '\.tmp\.' && fail "temporary files left in $w"

# expect CODE TEXT ARGS...: exit code CODE, one line on stderr containing TEXT, nothing written.
expect() {
  local code=$1 text=$2; shift 2
  local before; before=$(ls -a "$w" "$s4")
  local msg; msg=$("$@" 2>&1 >/dev/null); local rc=$?
  [ $rc -eq "$code" ] || fail "$*: exit $rc, expected $code ($msg)"
  [ "$(printf '%s\n' "$msg" | wc -l)" -eq 1 ] || fail "$*: not one line: $msg"
  case "$msg" in *"$text"*) ;; *) fail "$*: message '$msg' lacks '$text'";; esac
  [ "$(ls -a "$w" "$s4")" = "$before" ] || fail "$*: wrote something"
}
expect 2 "no such folder" "$ffr" plot "$w/none" -o "$w/x.pdf"
expect 2 "holds no timeseries.csv" "$ffr" plot "$w" -o "$w/x.pdf"
expect 2 'expected .pdf, .png or .svg' "$ffr" plot "$s4" -o "$w/x.jpg"
expect 2 "inside the run folder" "$ffr" plot "$s4" -o "$s4/x.pdf"
expect 2 "inside the run folder" "$ffr" plot "$ol" "$s4" -o "$s4/sub/x.pdf"
ln -s "$s4/metrics.json" "$w/link.pdf"
expect 2 "symbolic link" "$ffr" plot "$s4" -o "$w/link.pdf"
rm "$w/link.pdf"
expect 2 "expected one per run" "$ffr" plot "$s4" "$s5" --label a -o "$w/x.pdf"
expect 2 "not in the run" "$ffr" plot "$s4" --regions Nowhere -o "$w/x.pdf"
expect 1 "FFR_PYTHON=/nonexistent/python3 is not an executable" \
  env FFR_PYTHON=/nonexistent/python3 "$ffr" plot "$s4" -o "$w/x.pdf"
# A python3 without matplotlib: a module of that name that fails to import, first on the path.
mkdir -p "$w/nompl/matplotlib"
echo 'raise ImportError("hidden by plot_test.sh")' > "$w/nompl/matplotlib/__init__.py"
expect 1 "python3-matplotlib" env PYTHONPATH="$w/nompl" "$ffr" plot "$s4" -o "$w/x.pdf"
echo "ok: ffr plot"
