#!/usr/bin/env bash
# study_test.sh FFR WORK: the study commands on the fixture's copy of configs/ (WORK, made by
# ksa_artifacts.sh): a planned Monte Carlo study is deterministic, a shard rerun alone gives the
# same bytes, collect refuses an incomplete study, and a sweep case equals the scenario it edits.
set -u
ffr=$1; work=$2
out=$work/study-test; rm -rf "$out"; mkdir -p "$out"
fail() { echo "FAIL: $*"; exit 1; }
sed 's|"count": [0-9]*|"count": 8|; s|"shard_size": [0-9]*|"shard_size": 4|' \
  "$work/configs/studies/monte-carlo.json" > "$work/configs/studies/mc-small.json"
study=$work/configs/studies/mc-small.json

"$ffr" study plan "$study" > "$out/plan1.txt" || fail "plan"
"$ffr" study plan "$study" > "$out/plan2.txt" || fail "plan again"
grep -q "8 cases x 3 variants = 24 runs, 2 shards of 4 cases" "$out/plan1.txt" || fail "plan size: $(head -1 "$out/plan1.txt")"
cmp -s "$out/plan1.txt" "$out/plan2.txt" || fail "plan not deterministic"

"$ffr" study run "$study" -q -j 2 -o "$out/local" || fail "local run"
[ "$(wc -l < "$out/local/cases.csv")" -eq 25 ] || fail "cases.csv should have 24 rows and a header"
"$ffr" study run-shard "$study" --shard 1 -q -o "$out/alone" || fail "run-shard"
cmp "$out/local/shards/shard-00001.csv" "$out/alone/shards/shard-00001.csv" || fail "shard 1 rerun alone differs"

# An incomplete study: only shard 0. collect must refuse and write no summary.
mkdir -p "$out/partial/shards"
cp "$out/local/plan.json" "$out/partial/"
cp "$out/local/shards/shard-00000.csv" "$out/partial/shards/"
msg=$("$ffr" study collect "$out/partial" 2>&1); rc=$?
[ $rc -eq 2 ] || fail "collect on an incomplete study: exit $rc, expected 2"
echo "$msg" | grep -q "incomplete: 1 of 2 shards missing: shard 1 (cases 4-7)" || fail "collect message: $msg"
[ ! -e "$out/partial/summary.md" ] || fail "a partial summary was written"
cp "$out/local/shards/shard-00001.csv" "$out/partial/shards/"
"$ffr" study collect "$out/partial" -q || fail "collect after completing"
cmp "$out/local/cases.csv" "$out/partial/cases.csv" || fail "collected cases differ from the local run"
cmp "$out/local/summary.json" "$out/partial/summary.json" || fail "collected summary differs"

# The local backend behind submit/status/resubmit: the same bytes as run; a lost shard is
# reported missing with its cases, resubmit reruns only it; submit refuses a used folder.
"$ffr" study submit "$study" -q -j 2 -o "$out/submit" || fail "submit --backend local"
cmp "$out/local/summary.json" "$out/submit/summary.json" || fail "submit and run summaries differ"
"$ffr" study status "$out/submit" > "$out/status.txt"; rc=$?
[ $rc -eq 0 ] || fail "status of a complete study: exit $rc"
grep -q "2 shards: 2 done, 0 pending or running, 0 failed or missing" "$out/status.txt" || fail "status: $(head -1 "$out/status.txt")"
rm "$out/submit/shards/shard-00000.csv" "$out/submit/summary.json"
"$ffr" study status "$out/submit" > "$out/status.txt"; rc=$?
[ $rc -eq 4 ] || fail "status with a shard missing: exit $rc, expected 4"
grep -q "shard 0 (cases 0-3): missing" "$out/status.txt" || fail "status should report shard 0 missing: $(cat "$out/status.txt")"
"$ffr" study resubmit "$out/submit" -q || fail "local resubmit"
cmp "$out/local/summary.json" "$out/submit/summary.json" || fail "resubmitted summary differs"
msg=$("$ffr" study submit "$study" -q -o "$out/submit" 2>&1); rc=$?
[ $rc -eq 2 ] || fail "submit into a used folder: exit $rc, expected 2"
echo "$msg" | grep -q "already holds a submitted study" || fail "submit into a used folder: $msg"
# An input changed after submission: refused, naming the file.
cp -r "$out/submit" "$out/stale"
/usr/bin/python3 - "$out/stale/plan.json" <<'PY'
import json, sys
p = json.load(open(sys.argv[1])); p["inputs"][0]["hash_fnv1a64"] = "0000000000000000"
json.dump(p, open(sys.argv[1], "w"), indent=1)
PY
msg=$("$ffr" study collect "$out/stale" 2>&1); rc=$?
[ $rc -eq 2 ] || fail "collect with a changed input: exit $rc, expected 2"
echo "$msg" | grep -q "/inputs/0/hash_fnv1a64: .* changed since the study was submitted" || fail "changed input: $msg"

# A sweep case equals the scenario it edits: D = 0.6 against s6-damping-0.6.
"$ffr" study run "$work/configs/studies/damping-sweep.json" -q -o "$out/sweep" || fail "sweep"
"$ffr" simulate "$work/configs/scenarios/s6-damping-0.6.json" -q -o "$out/s6" || fail "s6"
want=$(/usr/bin/python3 -c "import json;print(repr(json.load(open('$out/s6/metrics.json'))['regions'][0]['nadir_hz']))")
got=$(awk -F, 'NR==2 {print $5}' "$out/sweep/cases.csv")
/usr/bin/python3 -c "import sys; a,b=float('$want'),float('$got'); sys.exit(0 if abs(a-b)<=1e-9*abs(a) else 1)" \
  || fail "sweep D=0.6 nadir $got, scenario s6-damping-0.6 $want"
echo "study tests passed"
