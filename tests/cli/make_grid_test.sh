#!/usr/bin/env bash
# make_grid_test.sh FFR WORK SOURCE: make-grid's grid code and dimensioning incidents, and the
# UFLS-constrained primary design on its grids (configs/primary/scaling.json, as the scaling
# study runs it), then the PI-AGC check on the command line.
#  - the grid-code block follows f0 (60 Hz: KSA-like UFLS 59.85 Hz; 50 Hz: ENTSO-E-like 49.0 Hz);
#  - every region has an incident in (0, its largest machine / S_T], and a region whose incident
#    was reduced says so in its note;
#  - oracle for make-grid's a-priori feasibility estimate: design-primary with the nadir
#    constraint at each region's own incident succeeds, and every region's designed isolated
#    nadir for its incident (primary.json event_nadir_with_ibr_hz) is above UFLS + margin;
#  - the hydro ring (tests/data/ring3-hydro.json) with its primary: K_I = 0.15 refused (exit 2,
#    one line naming the spectral radius, the gain and the period, nothing written), "rule" runs
#    with metrics.json's agc.stable true and spectral_radius < 1.
set -u
ffr=$1; work=$2; src=$3
rm -rf "$work"; mkdir -p "$work"
status=0
fail() { echo "FAIL: $*"; status=1; }

for case in "4 ring 1 60" "4 mesh 2 60" "10 ring 1 60" "10 mesh 3 60" "10 ring 1 50" "4 mesh 4 50"; do
  set -- $case
  n=$1; topo=$2; seed=$3; f0=$4
  g="$work/g-$n-$topo-$seed-$f0.json"
  "$ffr" make-grid --regions "$n" --topology "$topo" --seed "$seed" --f0-hz "$f0" -q -o "$g" ||
    { fail "make-grid $case"; continue; }
  settings="$work/settings-$n-$topo-$seed-$f0.json"
  python3 - "$g" "$src/configs/primary/scaling.json" "$settings" "$f0" <<'PY' || fail "grid checks $case"
import json, sys
g = json.load(open(sys.argv[1])); s = json.load(open(sys.argv[2])); f0 = float(sys.argv[4])
code = g["grid_code"]
want = 59.85 if f0 == 60 else 49.0
assert g["f0_hz"] == f0 and code["ufls_threshold_hz"] == want, code
assert "ufls_threshold_hz" not in g
d_min = 1.0
for r in g["regions"]:
    total = r["ibr_capacity_gw"] + sum(u["capacity_gw"] for u in r["units"])
    nominal = min(max(u["capacity_gw"] for u in r["units"]), 1.0) / total
    d = r["dimensioning_incident_pu"]
    # 1e-12 relative: the same quotient formed in C++ and printed with 17 digits.
    assert 0 < d <= nominal * (1 + 1e-12), (r["name"], d, nominal)
    assert (d < nominal * (1 - 1e-12)) == ("reduced by make-grid" in r.get("note", "")), r["name"]
    d_min = min(d_min, d)
json.dump(s, open(sys.argv[3], "w"))
assert s["nadir_constraint"]["enabled"] is True
assert s["nadir_constraint"]["event"] == "dimensioning_incident"
PY
  p="$work/p-$n-$topo-$seed-$f0.json"
  "$ffr" design-primary "$g" --settings "$settings" -q -o "$p" > "$work/dp.log" 2>&1 ||
    { fail "design-primary (UFLS-constrained) $case: $(head -c 400 "$work/dp.log")"; continue; }
  python3 - "$p" "$g" "$settings" <<'PY' || fail "designed nadirs $case"
import json, sys
p = json.load(open(sys.argv[1])); g = json.load(open(sys.argv[2])); s = json.load(open(sys.argv[3]))
ufls = g["grid_code"]["ufls_threshold_hz"] - g["f0_hz"]
margin = s["nadir_constraint"]["margin_hz"]
incidents = {r["name"]: r["dimensioning_incident_pu"] for r in g["regions"]}
for r in p["regions"]:
    # The constraint is at the region's own incident (nadir_event_pu = -incident, exactly).
    assert r["nadir_event_pu"] == -incidents[r["name"]], (r["name"], r["nadir_event_pu"])
    # 1e-6 Hz: the solver's constraint tolerance on the nadir.
    assert r["event_nadir_with_ibr_hz"] >= ufls + margin - 1e-6, (r["name"], r["event_nadir_with_ibr_hz"], ufls + margin)
PY
done

# The PI-AGC check on the hydro ring.
cp "$src/tests/data/ring3-hydro.json" "$work/ring.json"
"$ffr" design-primary "$work/ring.json" -q -o "$work/ring-primary.json" || fail "design-primary ring"
for gain in 0.15 '"rule"'; do
  cat > "$work/ring-agc.json" <<JSON
{"schema": "ffr.scenario/1", "name": "ring-agc", "grid": "ring.json", "duration_s": 60.0,
 "events": [{"region": "R1", "time_s": 0.0, "magnitude_pu": -0.02}],
 "control": {"primary": "ring-primary.json", "secondary": "pi_agc",
             "agc": {"integral_gain_per_s": $gain, "period_s": 4.0}}}
JSON
  rm -rf "$work/run"
  "$ffr" simulate "$work/ring-agc.json" -o "$work/run" > "$work/out.txt" 2> "$work/err.txt"; rc=$?
  if [ "$gain" = 0.15 ]; then
    [ "$rc" -eq 2 ] || fail "K_I = 0.15: exit $rc, expected 2"
    [ "$(wc -l < "$work/err.txt")" -eq 1 ] || fail "K_I = 0.15: not one line: $(cat "$work/err.txt")"
    grep -Eq '^error: .*ring-agc\.json: /control/agc/integral_gain_per_s: the PI-AGC loop is unstable: spectral radius 1\.[0-9]+ .* at the 4 s period; .* with K_I = 0\.15 1/s' "$work/err.txt" ||
      fail "K_I = 0.15 message: $(cat "$work/err.txt")"
    [ -e "$work/run" ] && fail "K_I = 0.15: $work/run written"
  else
    [ "$rc" -eq 0 ] || fail "rule: exit $rc: $(cat "$work/err.txt")"
    python3 -c "
import json, sys
a = json.load(open(sys.argv[1]))['agc']
assert a['gain_source'] == 'rule' and a['stable'] is True and a['spectral_radius'] < 1, a
" "$work/run/metrics.json" || fail "rule: metrics.json agc"
  fi
done
exit $status
