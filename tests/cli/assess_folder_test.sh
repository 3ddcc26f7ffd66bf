#!/usr/bin/env bash
# assess_folder_test.sh FFR WORK: `ffr assess --backend slurm` folders without a scheduler
# (docs/assess.md section 8), on the fixture's copy of configs/ and its KSA artifacts (WORK).
# The real cluster run is in slurm_test.sh; here every shard is run by hand with run-shard:
#  1. --dry-run plans 5 contingencies in shards of 2 (array 0-2); status: exit 4, every shard
#     missing; collect: exit 2 naming the contingencies without results, nothing written.
#  2. The three shards by hand: status exit 0; collect writes assessment.json, .md and .svg,
#     identical byte for byte to the same assessment on local threads (the oracle: the local
#     path, which cli.assess checks against ffr simulate).
#  3. A shard file cut short and one edited: status names each as invalid (exit 4), collect
#     refuses; resubmit without Slurm fails at sbatch, after setting the invalid file aside.
#  4. Refusals (exit 2): a second plan into the folder, a shard out of range, an input changed
#     since the plan.
set -u
ffr=$1; work=$2
out=$work/assess-folder-test; rm -rf "$out"; mkdir -p "$out"
fail() { echo "FAIL: $*"; exit 1; }
cfg=$work/configs; res=$work/results/ksa
# A copy of the KSA assessment with absolute paths (step 4 edits it), two variants.
cat > "$out/ksa.json" <<JSON
{"schema": "ffr.assessment/1", "name": "ksa-folder",
 "grid": "$cfg/ksa-2030.json", "primary": "$res/primary-ufls.json",
 "controller": "$res/controller-ufls.json", "variants": ["full", "primary-only"],
 "scenarios": [{"scenario": "$cfg/scenarios/s7-multi-area.json",
                "controller": "$res/controller-ufls-wide.json"}]}
JSON
"$ffr" assess "$out/ksa.json" -q -j 2 -o "$out/local" || fail "local assessment"

# 1. The plan.
d=$out/folder
"$ffr" assess "$out/ksa.json" --backend slurm --shard-size 2 --dry-run -o "$d" > "$out/plan.txt" 2>&1 \
  || fail "dry-run plan: $(cat "$out/plan.txt")"
[ -s "$d/plan.json" ] || fail "no plan.json"
grep -q "^#SBATCH --array=0-2$" "$d/slurm/assess.sbatch" || fail "the script has no 3-task array: $(cat "$d/slurm/assess.sbatch")"
grep -q " assess run-shard --shard \"\$SLURM_ARRAY_TASK_ID\" " "$d/slurm/assess.sbatch" || fail "the script does not run assess run-shard"
"$ffr" assess status "$d" > "$out/st1.txt"; rc=$?
[ $rc -eq 4 ] || fail "status before any shard: exit $rc, expected 4: $(cat "$out/st1.txt")"
[ "$(grep -c ': missing: ' "$out/st1.txt")" -eq 3 ] || fail "status should list 3 missing shards: $(cat "$out/st1.txt")"
grep -q "^contingencies without results: incident-Central, incident-Eastern, incident-Southern, incident-Western, s7-multi-area; rerun them with: ffr assess resubmit " "$out/st1.txt" \
  || fail "status should name the contingencies: $(cat "$out/st1.txt")"
msg=$("$ffr" assess collect "$d" 2>&1); rc=$?
[ $rc -eq 2 ] || fail "collect before the shards: exit $rc: $msg"
echo "$msg" | grep -q "contingencies without results: incident-Central, incident-Eastern (shard 0: missing)" || fail "collect message: $msg"
[ -e "$d/assessment.json" ] && fail "collect wrote assessment.json with shards missing"

# 2. Every shard by hand, then collect.
for k in 0 1 2; do "$ffr" assess run-shard --shard $k -j 2 -q -o "$d" || fail "run-shard $k"; done
"$ffr" assess status "$d" > "$out/st2.txt"; rc=$?
[ $rc -eq 0 ] || fail "status after the shards: exit $rc: $(cat "$out/st2.txt")"
grep -q "^complete: judge with: ffr assess collect " "$out/st2.txt" || fail "status: $(cat "$out/st2.txt")"
"$ffr" assess collect "$d" > "$out/collect.txt" || fail "collect"
grep -q "^verdict: " "$out/collect.txt" || fail "collect printed no verdict: $(cat "$out/collect.txt")"
for f in assessment.json assessment.md assessment.svg; do
  cmp "$out/local/$f" "$d/$f" || fail "$f differs between the local run and the collected shards"
done
echo "collected shards = local run (assessment.json, .md, .svg identical)"

# 3. Invalid shard files.
cp "$d/shards/shard-00001.json" "$out/shard1.json"
head -c 2000 "$out/shard1.json" > "$d/shards/shard-00001.json"
python3 - "$d/shards/shard-00002.json" <<'PY' || fail "edit shard 2"
import json, sys
doc = json.load(open(sys.argv[1]))
doc["runs"][0]["regions"][0]["min_deviation_hz"] *= 0.5
json.dump(doc, open(sys.argv[1], "w"))
PY
"$ffr" assess status "$d" > "$out/st3.txt"; rc=$?
[ $rc -eq 4 ] || fail "status with invalid shards: exit $rc"
grep -q "shard 1 (incident-Southern, incident-Western): FAILED: invalid shard file: shards/shard-00001.json: not valid JSON (cut short?)" "$out/st3.txt" \
  || fail "status should name the cut shard: $(cat "$out/st3.txt")"
grep -q "shard 2 (s7-multi-area): FAILED: invalid shard file: shards/shard-00002.json: its runs do not match their hash (edited?)" "$out/st3.txt" \
  || fail "status should name the edited shard: $(cat "$out/st3.txt")"
msg=$("$ffr" assess collect "$d" 2>&1); rc=$?
[ $rc -eq 2 ] || fail "collect with invalid shards: exit $rc: $msg"
echo "$msg" | grep -q "s7-multi-area (shard 2: its runs do not match their hash (edited?))" || fail "collect message: $msg"
cmp "$out/local/assessment.json" "$d/assessment.json" || fail "a refused collect changed assessment.json"
# No sbatch here (or no cluster): resubmit fails at sbatch, having set the invalid files aside.
PATH=/nonexistent "$ffr" assess resubmit "$d" > "$out/re.txt" 2>&1; rc=$?
[ $rc -ne 0 ] || fail "resubmit without sbatch succeeded"
grep -q "sbatch .* failed" "$out/re.txt" || fail "resubmit message: $(cat "$out/re.txt")"
[ -e "$d/shards/shard-00001.json.rejected" ] || fail "the invalid shard 1 was not set aside"
cp "$out/shard1.json" "$d/shards/shard-00001.json"
"$ffr" assess run-shard --shard 2 -q -o "$d" || fail "rerun shard 2"
"$ffr" assess status "$d" > /dev/null || fail "status after the repair"

# 4. Refusals.
msg=$("$ffr" assess "$out/ksa.json" --backend slurm --dry-run -o "$d" 2>&1); rc=$?
[ $rc -eq 2 ] || fail "a second plan into the folder: exit $rc"
echo "$msg" | grep -q "already holds a planned assessment (plan.json)" || fail "second plan: $msg"
msg=$("$ffr" assess run-shard --shard 3 -o "$d" 2>&1); rc=$?
[ $rc -eq 2 ] || fail "run-shard 3: exit $rc"
echo "$msg" | grep -q "^error: --shard: got 3; expected a shard in \[0, 2\] of " || fail "run-shard 3: $msg"
sed -i 's/"ksa-folder"/"ksa-folder-2"/' "$out/ksa.json"
msg=$("$ffr" assess status "$d" 2>&1); rc=$?
[ $rc -eq 2 ] || fail "status after the assessment changed: exit $rc: $msg"
echo "$msg" | grep -q "plan.json: /inputs/0/hash_sha256: $out/ksa.json changed since the assessment was planned" || fail "changed input: $msg"
[ "$(echo "$msg" | wc -l)" -eq 1 ] || fail "the message is not one line: $msg"
echo "PASS"
