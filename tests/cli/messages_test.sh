#!/usr/bin/env bash
# messages_test.sh FFR DATA ARTIFACTS WORK: messages that must name the real cause
# (docs/hardening.md §9), through the command line:
#  - a Tustin prediction that diverges is named, with its spectral radius and error (exit 1),
#    not blamed on the weights;
#  - a value a study's sweep puts into the grid or the scenario is named by the study's pointer
#    (exit 2), not only by the file it was put into.
# DATA is tests/data/malformed, ARTIFACTS the folder of fixture.mpc-artifacts (ok.reduced.json,
# ok.primary.json). Computed numbers in the messages vary with the BLAS kernel: matched by regex.
set -u
ffr=$1; data=$2; art=$3; work=$4
here=$(cd "$(dirname "$0")" && pwd)
rm -rf "$work"; mkdir -p "$work"; cd "$work" || exit 1
cp "$data/grid-ok.json" grid.json
cp "$data/scenario-ok.json" scenario.json
sed -i 's/"grid-ok.json"/"grid.json"/' scenario.json
fail=0

# check NAME RC REGEX CMD...: CMD exits RC with its first stderr line matching REGEX.
check() {
  local name=$1 want_rc=$2 regex=$3; shift 3
  local rc first
  "$@" >/dev/null 2>stderr.txt; rc=$?
  first=$(head -n 1 stderr.txt)
  if [ "$rc" -ne "$want_rc" ]; then
    printf 'FAIL %s: exit code %s, expected %s (stderr: %s)\n' "$name" "$rc" "$want_rc" "$first"; fail=1; return
  fi
  if ! printf '%s\n' "$first" | grep -Eq -- "$regex"; then
    printf 'FAIL %s\n  got:    %s\n  wanted: /%s/\n' "$name" "$first" "$regex"; fail=1; return
  fi
  printf 'ok   %s\n' "$name"
}

# The Tustin prediction, unstable: a primary design with a strong droop (d_c = 500 pu, h_c = 0)
# at dt_s = 2 s; the exact embedding of the same loop is stable.
python3 - "$art/ok.primary.json" <<'EOF'
import json, sys
d = json.load(open(sys.argv[1]))
for r in d["regions"]:
    r["d_c"] = 500.0
    r["h_c"] = 0.0
json.dump(d, open("strong.primary.json", "w"), indent=1)
EOF
python3 "$here/payload_hash.py" strong.primary.json  # consistent: only the design is strong
python3 - "$data/../../../configs/mpc/generic.json" <<'EOF'
import json, sys
d = json.load(open(sys.argv[1]))
d["primary_embedding"] = "tustin"
d["dt_s"] = 2.0
json.dump(d, open("tustin.json", "w"), indent=1)
d = json.load(open(sys.argv[1]))
d["q"] = 1e12
d["r"] = 1e-12
d["slack_weights"] = {k: 1e12 for k in d["slack_weights"]}
d["slack_quadratic_weight"] = 1e12
json.dump(d, open("extreme.json", "w"), indent=1)
EOF
num='[-+0-9.e]+'
check "tustin prediction unstable" 1 \
  "^error: design-controller: the tustin prediction is unstable at dt_s = 2 s \(spectral radius of Phi $num > 1; the continuous loop's, by the exact embedding, 0\.$num\); its prediction error against the continuous loop over the horizon \(30 steps after a -0\.02 pu step\) is $num Hz, the exact embedding's $num Hz; use primary_embedding \"exact\" or a shorter dt_s in tustin\.json$" \
  "$ffr" design-controller --reduced "$art/ok.reduced.json" --primary strong.primary.json \
         --mpc tustin.json --no-reference-solve -q -o tustin.controller.json
[ -e tustin.controller.json ] && { echo "FAIL: tustin.controller.json was written"; fail=1; }

# A study's sweep value refused by the grid reader (through the scenario's grid_set) and by the
# scenario reader: the message names the study's axis value (the study command names the files
# by absolute paths).
cat > grid-axis.json <<'EOF'
{"schema": "ffr.study/1", "name": "grid-axis", "seed": 1, "shard_size": 2,
 "variants": [{"name": "open", "scenario": "scenario.json"}],
 "sweep": {"axes": [{"name": "damping", "grid": ["/regions/1/damping_pu"], "values": [1.0, -1]}]}}
EOF
check "grid value from a study axis" 2 \
  "^error: (.*/)?grid-axis\.json: case 1, variant open: (.*/)?grid\.json: /regions/1/damping_pu: got -1; expected a number in \[0, 1000\] \(pu on the region base\) \(set by (.*/)?grid-axis\.json: /sweep/axes/0/values/1\)$" \
  "$ffr" study run grid-axis.json -o grid-axis.out -j 1 -q
cat > scenario-axis.json <<'EOF'
{"schema": "ffr.study/1", "name": "scenario-axis", "seed": 1, "shard_size": 2,
 "variants": [{"name": "open", "scenario": "scenario.json"}],
 "sweep": {"axes": [{"name": "size", "scenario": ["/events/0/magnitude_pu"], "values": [-0.02, -20]}]}}
EOF
check "scenario value from a study axis" 2 \
  "^error: (.*/)?scenario-axis\.json: case 1, variant open: (.*/)?scenario\.json: /events/0/magnitude_pu: got -20; expected a number in \[-1, 1\] \(pu of the region base, generation minus load\) \(set by (.*/)?scenario-axis\.json: /sweep/axes/0/values/1\)$" \
  "$ffr" study run scenario-axis.json -o scenario-axis.out -j 1 -q
exit $fail
