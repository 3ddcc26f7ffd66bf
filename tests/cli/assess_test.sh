#!/usr/bin/env bash
# assess_test.sh FFR WORK: `ffr assess` on the fixture's copy of configs/ and its KSA artifacts
# (WORK, made by ksa_artifacts.sh; docs/assess.md).
#  1. Central's dimensioning incident, the three variants: exit 0, the three files, the verdict
#     table; the full and PI-AGC runs re-checked by tests/assess/recompute.py from the same run
#     made by `ffr simulate` on the scenario document the report records.
#  2. A tightened code (grid_code: the RoCoF limit at half the measured RoCoF, the UFLS threshold
#     halfway to the measured minimum): both checks fail with margins -RoCoF/2 and min/2;
#     --require-pass exits 1, without it 0.
#  3. Runs that do not hold: a PI-AGC at 100x its gain (required), and a plant that diverges
#     (grid_set: the steam droop at 1e-3): marked failed, never passed, the divergence as a
#     FAILED run with its reason; exit 0, and 1 with --require-pass.
#  4. Bad input: exit 2, one line naming the file, pointer and expectation, nothing written.
set -u
ffr=$1; work=$2
src=$(cd "$(dirname "$0")/../.." && pwd)
out=$work/assess-test; rm -rf "$out"; mkdir -p "$out"
fail() { echo "FAIL: $*"; exit 1; }
cfg=$work/configs; res=$work/results/ksa
py() { python3 - "$@"; }

cat > "$out/central.json" <<JSON
{"schema": "ffr.assessment/1", "name": "central",
 "grid": "$cfg/ksa-2030.json", "primary": "$res/primary-ufls.json",
 "controller": "$res/controller-ufls.json", "incidents": ["Central"]}
JSON
"$ffr" assess "$out/central.json" -j 2 -o "$out/a" > "$out/a.txt" 2> "$out/a.err"; rc=$?
[ $rc -eq 0 ] || fail "assess: exit $rc: $(cat "$out/a.err")"
for f in assessment.json assessment.md assessment.svg; do [ -s "$out/a/$f" ] || fail "no $f"; done
grep -q "^incident-Central " "$out/a.txt" || fail "no verdict table: $(cat "$out/a.txt")"
grep -q "^verdict: " "$out/a.txt" || fail "no verdict line"
grep -q "<svg" "$out/a/assessment.svg" || fail "assessment.svg is not an SVG"
for v in full pi-agc; do
  py "$out/a/assessment.json" "$v" "$out/s-$v.json" <<'PY' || fail "scenario of $v"
import json, sys
rep = json.load(open(sys.argv[1]))
run = next(r for r in rep["contingencies"][0]["runs"] if r["variant"] == sys.argv[2])
json.dump(run["scenario"], open(sys.argv[3], "w"))
PY
  "$ffr" simulate "$out/s-$v.json" -q -o "$out/sim-$v" || fail "simulate the $v run"
  python3 "$src/tests/assess/recompute.py" "$out/a/assessment.json" incident-Central "$v" \
    "$out/sim-$v" "$res/controller-ufls.json" || fail "recomputation of the $v run"
done

# 2. A tightened code: limits from the measured values of run 1 (the full architecture, Central).
py "$out/a/assessment.json" "$out/central.json" "$out/tight.json" <<'PY' || fail "tight file"
import json, sys
rep = json.load(open(sys.argv[1]))
run = next(r for r in rep["contingencies"][0]["runs"] if r["variant"] == "full")
reg = next(r for r in run["regions"] if r["region"] == "Central")
ch = {c["name"]: c for c in reg["checks"]}
doc = json.load(open(sys.argv[2]))
doc["variants"] = ["full"]
f0 = 60.0
doc["grid_code"] = {"rocof_limit_hz_per_s": ch["rocof"]["value"] / 2,
                    "ufls_threshold_hz": f0 + reg["min_deviation_hz"] / 2}
json.dump(doc, open(sys.argv[3], "w"))
PY
"$ffr" assess "$out/tight.json" -q -j 2 -o "$out/t" || fail "tightened assessment: exit $?"
"$ffr" assess "$out/tight.json" -q -j 2 --require-pass -o "$out/t2"; rc=$?
[ $rc -eq 1 ] || fail "--require-pass on a failing check: exit $rc, expected 1"
py "$out/a/assessment.json" "$out/t/assessment.json" "$out/t/assessment.md" <<'PY' || fail "tightened verdict"
import json, sys
ref = json.load(open(sys.argv[1])); rep = json.load(open(sys.argv[2])); md = open(sys.argv[3]).read()
def central(r):
    run = next(x for x in r["contingencies"][0]["runs"] if x["variant"] == "full")
    return run, next(x for x in run["regions"] if x["region"] == "Central")
_, r0 = central(ref); run, r1 = central(rep)
c0 = {c["name"]: c for c in r0["checks"]}; c1 = {c["name"]: c for c in r1["checks"]}
errs = []
# The same run (same artifacts, same scenario): the measured values are unchanged, 1e-12 relative.
for k in ("rocof", "ufls"):
    if abs(c1[k]["value"] - c0[k]["value"]) > 1e-12 * abs(c0[k]["value"]):
        errs.append(f"{k} value changed: {c0[k]['value']} -> {c1[k]['value']}")
    if c1[k]["passed"] or not c1[k]["margin"] < 0:
        errs.append(f"{k}: passed={c1[k]['passed']} margin={c1[k]['margin']}, expected failed, < 0")
# margins: limit - value = -value/2 (RoCoF); min - limit = min/2 (UFLS), 1e-9 relative (the
# threshold passes through f0 = 60 Hz: 60 + min/2 - 60 loses ~1e-14 Hz).
want = {"rocof": -c0["rocof"]["value"] / 2, "ufls": r0["min_deviation_hz"] / 2}
for k, w in want.items():
    if abs(c1[k]["margin"] - w) > 1e-9 * abs(w):
        errs.append(f"{k} margin {c1[k]['margin']}, expected {w}")
if run["passed"] or rep["passed"]:
    errs.append("the run or the assessment passed with failing checks")
if rep["variants"][0]["passed"] or rep["contingencies"][0]["required_variants_passed"]:
    errs.append("the variant or the contingency passed")
if "| Central | rocof |" not in md or "| Central | ufls |" not in md or "UFLS" not in md:
    errs.append("assessment.md does not list the failing rocof and ufls checks")
print("\n".join(errs)); sys.exit(1 if errs else 0)
PY

# 3. Runs that do not hold.
cat > "$out/diverge.json" <<JSON
{"schema": "ffr.scenario/1", "name": "droop-diverges", "grid": "$cfg/ksa-2030.json",
 "duration_s": 30.0, "events": [{"region": "Central", "time_s": 0.0, "magnitude_pu": -0.02}],
 "grid_set": [{"pointer": "/turbine_parameter_sets/steam_reheat_kundur/r_pu", "value": 1e-3}]}
JSON
cat > "$out/bad-runs.json" <<JSON
{"schema": "ffr.assessment/1", "name": "bad-runs",
 "grid": "$cfg/ksa-2030.json", "primary": "$res/primary-ufls.json",
 "controller": "$res/controller-ufls.json", "incidents": ["Central"],
 "scenarios": ["$out/diverge.json"],
 "variants": [{"name": "pi-agc-hot", "mode": "pi-agc", "required": true,
               "agc": {"integral_gain_per_s": 10.0, "period_s": 4.0}}]}
JSON
"$ffr" assess "$out/bad-runs.json" -j 2 -o "$out/b" > "$out/b.txt" 2>&1; rc=$?
[ $rc -eq 0 ] || fail "an assessment with failing runs: exit $rc, expected 0: $(tail -3 "$out/b.txt")"
"$ffr" assess "$out/bad-runs.json" -q -j 2 --require-pass -o "$out/b2"; rc=$?
[ $rc -eq 1 ] || fail "--require-pass with failing runs: exit $rc, expected 1"
py "$out/b/assessment.json" "$out/b/assessment.md" <<'PY' || fail "failing runs"
import json, sys
rep = json.load(open(sys.argv[1])); md = open(sys.argv[2]).read()
errs = []
runs = {c["name"]: c["runs"][0] for c in rep["contingencies"]}
hot = runs["incident-Central"]
if hot["passed"]:
    errs.append("the PI-AGC at 100x its gain passed")
if hot["ran"]:
    # It ran (no set-up refusal): its frequency checks must say why it fails.
    bad = [c["name"] for r in hot["regions"] for c in r["checks"] if not c["passed"]]
    if not any(n in ("ufls", "over_frequency", "recovery", "rocof") for n in bad):
        errs.append(f"PI-AGC at 100x gain failed only {bad}")
elif not hot["failure"]:
    errs.append("the refused PI-AGC run has no reason")
d = runs["droop-diverges"]
if d["ran"] or d["passed"] or d["status"] != "failed_run" or "diverge" not in (d["failure"] or ""):
    errs.append(f"the diverging plant: ran={d['ran']} status={d['status']} failure={d['failure']!r}")
if rep["passed"] or rep["variants"][0]["passed"]:
    errs.append("the assessment passed")
if "the run did not complete" not in md:
    errs.append("assessment.md does not report the run that did not complete")
print("\n".join(errs)); sys.exit(1 if errs else 0)
PY
grep -q "FAILED (run)" "$out/b.txt" || fail "the table does not mark the diverged run: $(cat "$out/b.txt")"

# 4. Bad input: exit 2, one line, nothing written.
bad() {  # bad NAME REGEX JSON_EDIT(python on doc) [FLAGS...]
  local name=$1 regex=$2 edit=$3; shift 3
  py "$out/central.json" "$out/bad-$name.json" "$edit" <<'PY'
import json, sys
doc = json.load(open(sys.argv[1])); exec(sys.argv[3]); json.dump(doc, open(sys.argv[2], "w"))
PY
  "$ffr" assess "$out/bad-$name.json" "$@" -q -o "$out/bad-$name" 2> "$out/bad.err"; local rc=$?
  [ $rc -eq 2 ] || fail "$name: exit $rc, expected 2: $(cat "$out/bad.err")"
  [ "$(wc -l < "$out/bad.err")" -eq 1 ] || fail "$name: not one line: $(cat "$out/bad.err")"
  grep -Eq -- "$regex" "$out/bad.err" || fail "$name: message $(cat "$out/bad.err"), wanted /$regex/"
  [ ! -e "$out/bad-$name" ] || fail "$name: output written"
}
bad schema 'bad-schema\.json: /schema: got "ffr.study/1"; expected "ffr.assessment/1"' 'doc["schema"] = "ffr.study/1"'
bad key 'bad-key\.json: /.*"incident"' 'doc["incident"] = True'
bad mode 'bad-mode\.json: /variants/0/mode: got "agc"; expected one of' 'doc["variants"] = [{"mode": "agc"}]'
bad region 'bad-region\.json: /incidents/0: got "Northern"; expected a region of' 'doc["incidents"] = ["Northern"]'
bad duration 'bad-duration\.json: /duration_s: got 1(\.0)?; expected at least' 'doc["duration_s"] = 1.0'
bad primary 'bad-primary\.json: /primary: .*does not exist' 'doc["primary"] = "nowhere.json"'
bad rocof 'bad-rocof\.json: /grid_code/rocof_limit_hz_per_s: got -1; expected' 'doc["grid_code"] = {"rocof_limit_hz_per_s": -1}'
bad nocontroller 'bad-nocontroller\.json: /variants/0: .*needs "controller"' 'del doc["controller"]; doc["variants"] = ["full"]'
bad variants '--variants: got "mpc"; expected full, primary-only or pi-agc' 'pass' --variants full,mpc
"$ffr" assess -q -o "$out/noflags" 2> "$out/bad.err"; rc=$?
[ $rc -eq 2 ] && grep -q -- "--grid: required without an assessment file" "$out/bad.err" || fail "no file, no flags: exit $rc: $(cat "$out/bad.err")"
echo "assess: all checks passed"
