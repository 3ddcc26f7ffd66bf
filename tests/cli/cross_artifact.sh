#!/usr/bin/env bash
# cross_artifact.sh FFR SOURCE_DIR WORK_DIR: artifacts that do not belong together, or that are
# stale, are refused (exit code 2) with a message naming both files, the field and the command
# to re-run; a CVODE failure stops a run (exit code 1) leaving nothing behind. Each case is made
# from the small grid tests/data/malformed/grid-ok.json in WORK_DIR (removed at the end).
set -u
ffr=$1; src=$2; w=$3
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
h='"[0-9a-f]{16}"'

check design-controller.primary-region-removed \
  "^error: $w/prim-cut.json: /regions: got North; expected the regions of $w/red.json \(North, South\) in that order \(the file was edited or truncated: re-run ffr design-primary $w/grid.json -o $w/prim-cut.json\)$" \
  design-controller --reduced "$w/red.json" --primary "$w/prim-cut.json" --mpc "$mpc" -q -o "$w/x.json"
check simulate.primary-region-removed \
  "^error: $w/prim-cut.json: /regions: got North; expected the regions of $w/grid.json \(North, South\) in that order \(the file was edited or truncated: re-run ffr design-primary $w/grid.json -o $w/prim-cut.json\)$" \
  simulate "$w/s-cut.json" -q -o "$w/run-x"
check simulate.controller-for-another-grid \
  "^error: $w/ctl.json: /source/grid_hash_fnv1a64: got $h; expected $h, the hash of $src/configs/chain3-hydro.json \(stale or made for another grid: re-run reduce-model, design-primary and design-controller\)$" \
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
  "^error: $w/ctl.json: /source/reduced/hash_fnv1a64: got $h; expected $h, the hash of $w/red.json now \(stale: $w/ctl.json was made for another reduced model; re-run ffr design-controller --reduced $w/red.json --primary $w/prim.json --mpc $mpc -o $w/ctl.json\)$" \
  simulate "$w/s-ok.json" -q -o "$w/run-x"

# The grid file changes after the design: reduced.json and primary.json are stale.
sed -i '0,/"damping_pu": 1.0/s//"damping_pu": 1.1/' "$w/grid.json"
check design-controller.stale-reduced \
  "^error: $w/red.json: /source/grid_hash_fnv1a64: got $h; expected $h, the hash of $w/grid.json now \(stale: $w/red.json was made for another version of the grid; re-run ffr reduce-model $w/grid.json -o $w/red.json with the settings it was made with\)$" \
  design-controller --reduced "$w/red.json" --primary "$w/prim.json" --mpc "$mpc" -q -o "$w/x.json"
check simulate.stale-primary \
  "^error: $w/prim.json: /source/grid_hash_fnv1a64: got $h; expected $h, the hash of $w/grid.json \(stale or made for another grid: re-run ffr design-primary $w/grid.json -o $w/prim.json\)$" \
  simulate "$w/s-ok.json" -q -o "$w/run-x"
exit $fail
