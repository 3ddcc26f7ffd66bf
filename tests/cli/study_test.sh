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
# Bad shard files (docs/study.md, "Shard files"): each is FAILED in status (exit 4), named by
# collect (exit 2, no summary), and resubmit reruns it; the summary is then the local run's.
sed 's|"seed": [0-9]*|"seed": 7|' "$study" > "$work/configs/studies/mc-small-other.json"
"$ffr" study run-shard "$work/configs/studies/mc-small-other.json" --shard 1 -q -o "$out/other" || fail "run-shard of another study"
shard=$out/submit/shards/shard-00001.csv
cp "$shard" "$out/good1.csv"
for bad in truncated empty garbage edited foreign-study foreign-shard; do
  case $bad in
    truncated) head -c $(( $(wc -c < "$out/good1.csv") * 2 / 3 )) "$out/good1.csv" > "$shard"; why="no footer line (#ffr-shard ...) at the end" ;;
    empty) : > "$shard"; why="empty; expected a shard file with its footer" ;;
    garbage) printf '\177ELF\002\001\001\000garbage' > "$shard"; why="no footer line (#ffr-shard ...) at the end" ;;
    edited)  # one digit of the first row's worst_min_deviation_hz
      /usr/bin/python3 - "$out/good1.csv" "$shard" <<'PY'
import sys
lines = open(sys.argv[1]).read().split("\n")
f = lines[1].split(","); v = f[9]
f[9] = v[:-1] + ("8" if v[-1] == "9" else str(int(v[-1]) + 1))
lines[1] = ",".join(f); open(sys.argv[2], "w").write("\n".join(lines))
PY
      why="footer sha256=" ;;
    foreign-study) cp "$out/other/shards/shard-00001.csv" "$shard"; why="footer study=" ;;
    foreign-shard) cp "$out/submit/shards/shard-00000.csv" "$shard"; why="footer shard=0; expected 1" ;;
  esac
  cmp -s "$shard" "$out/good1.csv" && fail "$bad: the shard file was not changed"
  "$ffr" study status "$out/submit" > "$out/status.txt"; rc=$?
  [ $rc -eq 4 ] || fail "status with a $bad shard file: exit $rc, expected 4"
  grep -qF "shard 1 (cases 4-7): FAILED: invalid shard file: shards/shard-00001.csv: $why" "$out/status.txt" \
    || fail "status should report the $bad shard 1 FAILED ($why): $(cat "$out/status.txt")"
  [ $bad != edited ] || grep -Eq "footer sha256=[0-9a-f]{64} but the rows hash to [0-9a-f]{64}: the file was edited or damaged$" "$out/status.txt" \
    || fail "status should say the edited shard's hash does not match: $(cat "$out/status.txt")"
  grep -q "1 failed or missing" "$out/status.txt" || fail "$bad: status summary line: $(head -1 "$out/status.txt")"
  rm -f "$out/submit/summary.json"
  msg=$("$ffr" study collect "$out/submit" 2>&1); rc=$?
  [ $rc -eq 2 ] || fail "collect with a $bad shard file: exit $rc, expected 2"
  echo "$msg" | grep -qF "incomplete: 1 of 2 shards missing or invalid: shard 1 (cases 4-7) invalid: $out/submit/shards/shard-00001.csv: $why" \
    || fail "collect with a $bad shard: $msg"
  [ ! -e "$out/submit/summary.json" ] || fail "$bad: a summary was written"
  msg=$("$ffr" study resubmit "$out/submit" -j 2 2>&1) || fail "resubmit of the $bad shard: $msg"
  echo "$msg" | grep -q "resubmitted 1 shard (1) of study" || fail "resubmit should rerun shard 1 ($bad): $msg"
  cmp "$shard" "$out/good1.csv" || fail "$bad: the rerun shard differs"
  [ -e "$shard.rejected" ] || fail "$bad: the rejected file was not kept"
  cmp "$out/local/summary.json" "$out/submit/summary.json" || fail "$bad: the summary after resubmit differs"
done

# The largest allowed study (monte_carlo count 1e7, 400000 shards) is counted and planned at
# once: only the cases shown are planned (docs/study.md, "Limits"). Under 1 GB of address space,
# which the whole list of 1e7 planned cases would not fit in.
sed 's|"count": [0-9]*|"count": 10000000|' "$study" > "$work/configs/studies/mc-max.json"
# Under AddressSanitizer (scripts/sanitize.sh sets ASAN_OPTIONS) a virtual-memory limit is
# impossible (its shadow memory alone reserves terabytes of address space): there the plan runs
# without the limit, and ASan's own checks stand in; the normal build runs it under the limit.
if [ -n "${ASAN_OPTIONS:-}" ]; then vlimit=unlimited; else vlimit=1000000; fi
msg=$( (ulimit -v "$vlimit"; "$ffr" study plan "$work/configs/studies/mc-max.json") 2>&1); rc=$?
[ $rc -eq 0 ] || fail "study plan of 1e7 cases: exit $rc: $(echo "$msg" | tail -n 1)"
echo "$msg" | grep -q "10000000 cases x 3 variants = 30000000 runs, 2500000 shards of 4 cases" || fail "plan of 1e7 cases: $msg"
echo "$msg" | grep -q "(9999995 more)" || fail "plan of 1e7 cases: $msg"

# An input changed after submission: refused, naming the file.
cp -r "$out/submit" "$out/stale"
/usr/bin/python3 - "$out/stale/plan.json" <<'PY'
import json, sys
p = json.load(open(sys.argv[1])); p["inputs"][0]["hash_sha256"] = "0000000000000000"
json.dump(p, open(sys.argv[1], "w"), indent=1)
PY
msg=$("$ffr" study collect "$out/stale" 2>&1); rc=$?
[ $rc -eq 2 ] || fail "collect with a changed input: exit $rc, expected 2"
echo "$msg" | grep -q "/inputs/0/hash_sha256: .* changed since the study was submitted" || fail "changed input: $msg"

# A sweep case equals the scenario it edits: D = 0.6 against s6-damping-0.6.
"$ffr" study run "$work/configs/studies/damping-sweep.json" -q -o "$out/sweep" || fail "sweep"
"$ffr" simulate "$work/configs/scenarios/s6-damping-0.6.json" -q -o "$out/s6" || fail "s6"
want=$(/usr/bin/python3 -c "import json;print(repr(json.load(open('$out/s6/metrics.json'))['regions'][0]['min_deviation_hz']))")
got=$(awk -F, 'NR==2 {print $5}' "$out/sweep/cases.csv")
/usr/bin/python3 -c "import sys; a,b=float('$want'),float('$got'); sys.exit(0 if abs(a-b)<=1e-9*abs(a) else 1)" \
  || fail "sweep D=0.6 min deviation $got, scenario s6-damping-0.6 $want"
echo "study tests passed"
