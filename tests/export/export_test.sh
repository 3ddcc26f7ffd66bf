#!/usr/bin/env bash
# export_test.sh FFR FFR_RUN WORK_DIR: `ffr export` (docs/matlab.md) and `--timeseries npy`
# (docs/outputs.md §3.1), on the KSA artifacts of the fixture (tests/cli/ksa_artifacts.sh):
#   1 the model, reduced model, primary design, controller and two runs of s4-central (one with
#     timeseries.csv, one with timeseries.npy) exported into one .mat, which Octave
#     (check_export.m) and scipy.io.loadmat (check_export.py) load and compare with the JSON and
#     CSV files and with independent oracles (DC gains, F_i(s) in closed form, eig(A - M C),
#     the unconstrained QP minimiser, 1/(2H) in B);
#   2 ffr-run --timeseries npy writes the same timeseries.npy as ffr simulate, byte for byte;
#   3 refused: an input of an unknown schema, a folder that is no run, -o not .mat, -o naming an
#     input; each with exit code 2, one line on stderr, and the output left as it was.
set -u
ffr=$(realpath "$1"); run=$(realpath "$2"); work=$(realpath "$3")
here=$(cd "$(dirname "$0")" && pwd)
out=$work/export; rm -rf "$out"; mkdir -p "$out"
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }
cfg=$work/configs; art=$work/results/ksa
"$ffr" build-model "$cfg/ksa-2030.json" -q -o "$out/model.json" || fail "build-model"
cp "$art/reduced.json" "$art/primary.json" "$art/controller.json" "$art/controller.qp.bin" "$out/"  # the QP in its binary sidecar
sc=$cfg/scenarios/s4-central.json
"$ffr" simulate "$sc" --primary "$out/primary.json" --controller "$out/controller.json" -q -o "$out/run" ||
  fail "simulate (csv)"
"$ffr" simulate "$sc" --primary "$out/primary.json" --controller "$out/controller.json" -q \
  --timeseries npy -o "$out/run_npy" || fail "simulate --timeseries npy"
[ -f "$out/run_npy/timeseries.npy" ] && [ ! -e "$out/run_npy/timeseries.csv" ] ||
  fail "--timeseries npy: expected timeseries.npy and no timeseries.csv"
"$run" "$sc" --primary "$out/primary.json" --controller "$out/controller.json" -q \
  --timeseries npy -o "$out/run_npy.ffr-run" || fail "ffr-run --timeseries npy"
cmp -s "$out/run_npy/timeseries.npy" "$out/run_npy.ffr-run/timeseries.npy" ||
  fail "ffr-run and ffr simulate wrote different timeseries.npy"

# 1 the export, loaded by Octave and scipy.
(cd "$out" && "$ffr" export model.json reduced.json primary.json controller.json run run_npy -q \
   -o all.mat) || fail "export"
octave-cli --no-gui --quiet "$here/check_export.m" "$out/all.mat" "$out" 2>"$out/octave.err" ||
  { fail "Octave: check_export.m"; grep -v "ignoring const execution_exception" "$out/octave.err"; }
/usr/bin/python3 "$here/check_export.py" "$out/all.mat" "$out" || fail "scipy: check_export.py"

# 2b the longest names: a region of 45 characters and a tie-line "N-S" give columns that are
# MATLAB identifiers of at most 63 characters, in the open loop and in design-primary's table.
src=$(cd "$here/../data/malformed" && pwd)
/usr/bin/python3 - "$src" "$out" <<'PY'
import json, sys
src, out = sys.argv[1:3]
g = json.load(open(f"{src}/grid-ok.json"))
n = "North" + "x" * 40  # 45 characters: io::kMaxColumnNamePart
g["regions"][0]["name"] = n
g["tie_lines"][0].update({"from": n, "name": "N-S"})
json.dump(g, open(f"{out}/long-names.grid.json", "w"))
s = json.load(open(f"{src}/scenario-ok.json"))
s.update({"grid": "long-names.grid.json", "events": [{"region": n, "time_s": 0.0, "magnitude_pu": -0.02}]})
json.dump(s, open(f"{out}/long-names.scenario.json", "w"))
PY
"$ffr" simulate "$out/long-names.scenario.json" -q -o "$out/long-names" || fail "simulate with 45-character names"
"$ffr" design-primary "$out/long-names.grid.json" -q --starts 1 --responses "$out/long-names.responses.csv" \
  -o "$out/long-names.primary.json" || fail "design-primary with 45-character names"
# The longest columns: rocof_<45>_hz_per_s (60) and df_<45>_without_ibr_hz (63, the limit).
for f_len in "$out/long-names/timeseries.csv:60" "$out/long-names.responses.csv:63"; do
  f=${f_len%:*}; want=${f_len##*:}
  bad=$(head -n 1 "$f" | tr ',' '\n' | grep -Evx '[A-Za-z][A-Za-z0-9_]{0,62}')
  [ -z "$bad" ] || fail "$f: not MATLAB identifiers: $bad"
  longest=$(head -n 1 "$f" | tr ',' '\n' | awk '{ if (length($0) > n) n = length($0) } END { print n }')
  [ "$longest" = "$want" ] || fail "$f: longest column $longest characters, expected $want"
done
grep -q ',ptie_N_S_pu,' "$out/long-names/timeseries.csv" || fail "no column ptie_N_S_pu for the line N-S"

# 3 refused inputs: exit 2, one line naming the file, the output as it was.
echo "previous" >"$out/keep.mat"
refused() {
  local what=$1 want=$2 target=$3; shift 3
  local before; before=$(cat "$target" 2>/dev/null || echo ABSENT)
  "$ffr" export "$@" -o "$target" >"$out/stdout" 2>"$out/stderr"; local rc=$?
  [ "$rc" -eq 2 ] || fail "$what: exit code $rc, expected 2"
  [ "$(wc -l <"$out/stderr")" -eq 1 ] || fail "$what: expected one line on stderr, got: $(cat "$out/stderr")"
  grep -qF -- "$want" "$out/stderr" || fail "$what: stderr $(cat "$out/stderr"), expected it to contain: $want"
  [ "$(cat "$target" 2>/dev/null || echo ABSENT)" = "$before" ] || fail "$what: the output changed"
  [ -z "$(ls -a "$(dirname "$target")" | grep '\.tmp\.')" ] || fail "$what: a temporary file was left"
}
refused "unknown schema" "$cfg/ksa-2030.json: /schema: got \"ffr.grid/1\"; expected one of \"ffr.model/1\"" \
  "$out/keep.mat" "$out/model.json" "$cfg/ksa-2030.json"
mkdir -p "$out/not-a-run"
refused "a folder with no metrics.json" "$out/not-a-run/metrics.json" "$out/keep.mat" "$out/not-a-run"
refused "-o not .mat" "expected a file name ending in .mat" "$out/keep.txt" "$out/model.json"
cp "$out/model.json" "$out/model-json.mat"  # an input named like an output
refused "-o naming an input" "is the input $out/model-json.mat (the same file)" "$out/model-json.mat" \
  "$out/model-json.mat"

if [ "$failures" -ne 0 ]; then echo "$failures failure(s)"; exit 1; fi
echo "export: 6 artifacts exported, loaded by Octave and scipy; ffr-run's .npy identical; 4 refusals"
