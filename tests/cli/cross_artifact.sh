#!/usr/bin/env bash
# cross_artifact.sh FFR SOURCE_DIR WORK_DIR: artifacts that do not belong together, or that are
# stale, are refused (exit code 2) with a message naming both files, the field and the command
# to re-run; a CVODE failure stops a run (exit code 1) leaving nothing behind. Each case is made
# from the small grid tests/data/malformed/grid-ok.json in WORK_DIR (removed at the end).
set -u
ffr=$(cd "$(dirname "$1")" && pwd)/$(basename "$1"); src=$2; w=$3  # ffr absolute: cases cd
expect=$src/tests/cli/expect_error.sh
rm -rf "$w"; mkdir -p "$w"
[ -n "${KEEP:-}" ] || trap 'rm -rf "$w"' EXIT
fail=0
check() {  # check NAME REGEX ARGS...: expect_error.sh with a regex, reporting the case's name
  local name=$1 regex=$2; shift 2
  if ! out=$("$expect" "$ffr" "re:$regex" "$@"); then echo "FAIL $name: $out"; fail=1; else echo "ok   $name"; fi
}
set -e
cp "$src/tests/data/malformed/grid-ok.json" "$w/grid.json"
"$ffr" reduce-model "$w/grid.json" -q -o "$w/red.json"
"$ffr" design-primary "$w/grid.json" -q --starts 2 -o "$w/prim.json"
"$ffr" design-primary "$src/configs/chain3-hydro.json" -q --starts 2 -o "$w/chain3.prim.json"
mpc=$src/configs/mpc/generic.json
"$ffr" design-controller --reduced "$w/red.json" --primary "$w/prim.json" --mpc "$mpc" -q \
  --no-reference-solve -o "$w/ctl.json"
# A primary.json with its last region removed.
python3 - "$w/prim.json" "$w/prim-cut.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1])); d["regions"].pop()
json.dump(d, open(sys.argv[2], "w"), indent=1)
PY
# ... with its payload hash made again, as if ffr had written it so: the check behind the hash.
python3 "$src/tests/cli/payload_hash.py" "$w/prim-cut.json"
scenario() {  # scenario FILE GRID PRIMARY CONTROLLER [INTEGRATOR]
  cat > "$1" <<JSON
{"schema": "ffr.scenario/1", "name": "cross", "grid": "$2", "duration_s": 2.0,
 "events": [{"region": "North", "time_s": 0.0, "magnitude_pu": -0.02}],
 "control": {"primary": "$3", "secondary": "mpc", "controller": "$4"}${5:+, "integrator": $5}}
JSON
}
scenario "$w/s-ok.json" "$w/grid.json" "$w/prim.json" "$w/ctl.json"
scenario "$w/s-cut.json" "$w/grid.json" "$w/prim-cut.json" "$w/ctl.json"
scenario "$w/s-chain3.json" "$src/configs/chain3-hydro.json" "$w/chain3.prim.json" "$w/ctl.json"
"$ffr" simulate "$w/s-ok.json" -q -o "$w/run-ok"  # the artifacts as made belong together
set +e
h='"[0-9a-f]{64}"'

check design-controller.primary-region-removed \
  "^error: $w/prim-cut.json: /regions: got North; expected the regions of $w/red.json \(North, South\) in that order \(the file was edited or truncated: re-run ffr design-primary $w/grid.json -o $w/prim-cut.json\)$" \
  design-controller --reduced "$w/red.json" --primary "$w/prim-cut.json" --mpc "$mpc" -q -o "$w/x.json"
check simulate.primary-region-removed \
  "^error: $w/prim-cut.json: /regions: got North; expected the regions of $w/grid.json \(North, South\) in that order \(the file was edited or truncated: re-run ffr design-primary $w/grid.json -o $w/prim-cut.json\)$" \
  simulate "$w/s-cut.json" -q -o "$w/run-x"
check simulate.controller-for-another-grid \
  "^error: $w/ctl.json: /source/grid_hash_sha256: got $h; expected $h, the hash of $src/configs/chain3-hydro.json \(stale or made for another grid: re-run reduce-model, design-primary and design-controller\)$" \
  simulate "$w/s-chain3.json" -q -o "$w/run-x"

# CVODE that may take one step: exit code 1, the time and the state named, nothing written.
cat > "$w/s-cvode.json" <<JSON
{"schema": "ffr.scenario/1", "name": "cvode-1-step", "grid": "$w/grid.json", "duration_s": 2.0,
 "events": [{"region": "North", "time_s": 0.0, "magnitude_pu": -0.02}],
 "integrator": {"max_num_steps": 1}}
JSON
rm -rf "$w/run-x"
"$ffr" simulate "$w/s-cvode.json" -q -o "$w/run-x" >/dev/null 2>"$w/err"; rc=$?
first=$(head -n 1 "$w/err")
if [ "$rc" -ne 1 ] || ! printf '%s\n' "$first" | grep -Eq \
  "^error: simulate: CVODE stopped at t = [0-9.e-]+ s \(target [0-9.e-]+ s\): CV_TOO_MUCH_WORK .*; largest weighted local error in state [0-9]+ = X\[[0-9]+\] \"[^\"]+\" \($w/s-cvode.json\); the run is stopped and nothing is written \(raise integrator.max_num_steps or check the grid's stability\)$" \
  || [ -e "$w/run-x" ]; then
  echo "FAIL simulate.cvode-too-much-work: exit $rc, stderr: $first"; fail=1
else
  echo "ok   simulate.cvode-too-much-work"
fi

# Another reduced model of the same grid replaces red.json: the controller is stale.
"$ffr" reduce-model "$w/grid.json" -q --order 2 -o "$w/red.json"
check simulate.controller-for-another-reduced-model \
  "^error: $w/ctl.json: /source/reduced/hash_sha256: got $h; expected $h, the hash of $w/red.json now \(stale: $w/ctl.json was made for another reduced model; re-run ffr design-controller --reduced $w/red.json --primary $w/prim.json --mpc $mpc -o $w/ctl.json\)$" \
  simulate "$w/s-ok.json" -q -o "$w/run-x"

# The grid file changes after the design: reduced.json and primary.json are stale.
sed -i '0,/"damping_pu": 1.0/s//"damping_pu": 1.1/' "$w/grid.json"
check design-controller.stale-reduced \
  "^error: $w/red.json: /source/grid_hash_sha256: got $h; expected $h, the hash of $w/grid.json now \(stale: $w/red.json was made for another version of the grid; re-run ffr reduce-model $w/grid.json -o $w/red.json with the settings it was made with\)$" \
  design-controller --reduced "$w/red.json" --primary "$w/prim.json" --mpc "$mpc" -q -o "$w/x.json"
check simulate.stale-primary \
  "^error: $w/prim.json: /source/grid_hash_sha256: got $h; expected $h, the hash of $w/grid.json \(stale or made for another grid: re-run ffr design-primary $w/grid.json -o $w/prim.json\)$" \
  simulate "$w/s-ok.json" -q -o "$w/run-x"

# The same verdict from any working directory (docs/hardening.md section 7): artifacts made from
# $w/cwd with relative paths record their inputs relative to themselves. Run from cwd/ and from
# cwd/results/, with an unrelated file at the path an input had relative to the first.
c=$w/cwd
mkdir -p "$c/results"
cp "$src/tests/data/malformed/grid-ok.json" "$c/grid.json"
cp "$mpc" "$c/mpc.json"
(cd "$c" && "$ffr" reduce-model grid.json -q -o results/red.json &&
  "$ffr" design-primary grid.json -q --starts 2 -o results/prim.json &&
  "$ffr" design-controller --reduced results/red.json --primary results/prim.json --mpc mpc.json \
    -q --no-reference-solve -o results/ctl.json)
cat > "$c/results/s.json" <<JSON
{"schema": "ffr.scenario/1", "name": "cwd", "grid": "../grid.json", "duration_s": 2.0,
 "events": [{"region": "North", "time_s": 0.0, "magnitude_pu": -0.02}],
 "control": {"primary": "prim.json", "secondary": "mpc", "controller": "ctl.json"}}
JSON
# A second controller made from cwd/results/, as make -C results makes them (../mpc2.json).
cp "$mpc" "$c/mpc2.json"
(cd "$c/results" && "$ffr" design-controller --reduced red.json --primary prim.json --mpc ../mpc2.json \
  -q --no-reference-solve -o ctl2.json)
sed 's/"ctl.json"/"ctl2.json"/' "$c/results/s.json" > "$c/results/s2.json"
echo '{"schema": "ffr.mpc/1", "note": "an unrelated file at the old relative path"}' > "$c/results/mpc.json"
echo '{"an": "unrelated file"}' > "$c/results/grid.json"
# verdict NAME WANT_RC REGEX DIR ARGS...: ffr ARGS... run in DIR exits WANT_RC and, if it fails,
# its first stderr line matches REGEX.
verdict() {
  local name=$1 want=$2 regex=$3 dir=$4; shift 4
  rm -rf "$c/run-v" "$c/results/run-v"
  (cd "$dir" && "$ffr" "$@" >/dev/null 2>"$c/err"); local rc=$?
  local first; first=$(head -n 1 "$c/err")
  if [ "$rc" -ne "$want" ] || { [ "$want" -ne 0 ] && ! printf '%s\n' "$first" | grep -Eq -- "$regex"; }; then
    echo "FAIL $name: exit $rc (wanted $want), stderr: $first"; fail=1
  else
    echo "ok   $name"
  fi
}
verdict cwd.simulate-from-root 0 "" "$c" simulate results/s.json -q -o run-v
verdict cwd.simulate-from-results 0 "" "$c/results" simulate s.json -q -o run-v
verdict cwd.design-controller-from-root 0 "" "$c" design-controller --reduced results/red.json \
  --primary results/prim.json --mpc mpc.json -q --no-reference-solve -o run-v
verdict cwd.design-controller-from-results 0 "" "$c/results" design-controller --reduced red.json \
  --primary prim.json --mpc ../mpc.json -q --no-reference-solve -o run-v
# An edited controller (the observer gain x 1000) is refused; with --accept-edited it runs, and
# says so on stderr and in metrics.json.
python3 - "$c/results/ctl.json" "$c/results/ctl-edited.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
d["observer"]["gain"] = [[x * 1000 for x in row] for row in d["observer"]["gain"]]
json.dump(d, open(sys.argv[2], "w"), indent=1)
PY
sed 's/"ctl.json"/"ctl-edited.json"/' "$c/results/s.json" > "$c/results/s-edited.json"
verdict simulate.controller-edited 2 \
  "^error: results/ctl-edited\.json: /payload_hash_sha256: got $h; expected $h, the hash of the content now \(the file was edited after ffr wrote it; re-run ffr design-controller --reduced results/red\.json --primary results/prim\.json --mpc mpc\.json -o results/ctl-edited\.json, or pass --accept-edited to use it as it is\)$" \
  "$c" simulate results/s-edited.json -q -o run-v
verdict simulate.controller-edited-accepted 0 "" "$c" simulate results/s-edited.json --accept-edited -q -o run-v
if ! grep -q "^warning: results/ctl-edited.json was edited after ffr wrote it; used as it is (--accept-edited; recorded in metrics.json)$" "$c/err" ||
   ! python3 - "$c/run-v/metrics.json" <<'PY'
import json, sys
a = json.load(open(sys.argv[1]))["artifacts"]
sys.exit(0 if a["accept_edited"] is True and a["controller"]["edited"] is True and a["primary"]["edited"] is False else 1)
PY
then echo "FAIL simulate.controller-edited-accepted: no warning or metrics.json does not record it"; fail=1; fi

# The MPC settings edited since the controller was made: refused from both folders, for a
# controller made from cwd/ and for one made from cwd/results/ (as make -C results makes them).
verdict cwd.made-from-results-run-from-root 0 "" "$c" simulate results/s2.json -q -o run-v
sed -i 's/"horizon_steps": [0-9]*/&0/' "$c/mpc.json" "$c/mpc2.json"
cmp -s "$mpc" "$c/mpc.json" && { echo "FAIL cwd: the MPC settings edit did not change the file"; fail=1; }
stale="/source/mpc_settings/hash_sha256: got $h; expected $h, the hash of (\.\./)?mpc\.json now \(stale: "
verdict cwd.stale-mpc-from-root 2 "^error: results/ctl\.json: $stale" "$c" simulate results/s.json -q -o run-v
verdict cwd.stale-mpc-from-results 2 "^error: ctl\.json: $stale" "$c/results" simulate s.json -q -o run-v
stale2="/source/mpc_settings/hash_sha256: got $h; expected $h, the hash of (\.\./)?mpc2\.json now \(stale: "
verdict cwd.stale-mpc-made-from-results-run-from-root 2 "^error: results/ctl2\.json: $stale2" "$c" \
  simulate results/s2.json -q -o run-v
verdict cwd.stale-mpc-made-from-results-run-from-results 2 "^error: ctl2\.json: $stale2" "$c/results" \
  simulate s2.json -q -o run-v
# The grid edited since reduced.json was made: design-controller refuses from both folders.
sed -i '0,/"damping_pu": 1.0/s//"damping_pu": 1.1/' "$c/grid.json"
grid_stale="/source/grid_hash_sha256: got $h; expected $h, the hash of (\.\./)?grid\.json now \(stale: "
verdict cwd.stale-grid-from-root 2 "^error: results/red\.json: $grid_stale" "$c" design-controller \
  --reduced results/red.json --primary results/prim.json --mpc "$mpc" -q -o run-v
verdict cwd.stale-grid-from-results 2 "^error: red\.json: $grid_stale" "$c/results" design-controller \
  --reduced red.json --primary prim.json --mpc "$mpc" -q -o run-v

exit $fail
