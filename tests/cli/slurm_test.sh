#!/usr/bin/env bash
# slurm_test.sh FFR SOURCE_DIR WORK: studies on a real single-node Slurm cluster (started here by
# scripts/slurm-local.sh and stopped at exit), against the local backend, on the fixture's copy
# of configs/ (WORK, made by ksa_artifacts.sh).
#  1. configs/studies/monte-carlo-40.json (40 cases x 3 variants, 4 shards) on Slurm and locally:
#     cases.csv, summary.md and summary.json identical byte for byte.
#  1b. MaxArraySize (set to 4 here, in the test's slurm.conf): a study of more shards is refused
#     by submit before anything is written or queued, naming the limit and the shard size that
#     fits; a submission whose sbatch fails leaves a folder that resubmit completes.
#  2. A slower 40-case study (one variant, 600 s runs, 4 shards): one running array task is
#     cancelled with scancel; status reports it CANCELLED with its cases, collect refuses naming
#     them, resubmit reruns only that shard, and the summary then equals the local run's.
#  3. ffr assess --backend slurm: the KSA contingencies as a 3-task array; the collected
#     assessment equals the local one byte for byte; an array above MaxArraySize is refused.
# Exit 77 (skipped, reason printed) only when the daemons cannot start here.
set -u
ffr=$1; src=$2; work=$3
out=$work/slurm-test; rm -rf "$out"; mkdir -p "$out"
cluster=$(mktemp -d /tmp/ffr-slurm.XXXXXX)
fail() { echo "FAIL: $*"; exit 1; }
cleanup() { bash "$src/scripts/slurm-local.sh" stop "$cluster" >/dev/null 2>&1; rm -rf "$cluster"; }
trap cleanup EXIT
if ! reason=$(FFR_SLURM_PORT=${FFR_SLURM_PORT:-16817} bash "$src/scripts/slurm-local.sh" start "$cluster" 2>&1); then
  echo "SKIPPED: the single-node Slurm cluster did not start here: $(echo "$reason" | tail -n 1)"
  exit 77
fi
echo "$reason"
export SLURM_CONF=$cluster/slurm.conf
# Array indices 0-3 only: the 4-shard studies below fit, more shards do not.
echo "MaxArraySize=4" >> "$cluster/slurm.conf"
scontrol reconfigure || fail "scontrol reconfigure"
scontrol show config | grep -Eq '^MaxArraySize +=  *4$' || fail "MaxArraySize is not 4: $(scontrol show config | grep MaxArraySize)"

now() { date +%s.%N; }
elapsed() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.2f", b - a }'; }
# wait_status DIR WANT_EXIT SECONDS: polls ffr study status until it exits WANT_EXIT.
wait_status() {
  local rc
  for _ in $(seq $(( $3 * 5 ))); do
    "$ffr" study status "$1" > "$1.status" 2>&1; rc=$?
    [ $rc -eq "$2" ] && return 0
    sleep 0.2
  done
  cat "$1.status"; fail "status of $1 did not reach exit $2 within $3 s (last exit $rc)"
}
same_summary() {  # A B
  for f in cases.csv summary.md summary.json; do
    cmp "$1/$f" "$2/$f" || fail "$f differs between $1 and $2"
  done
}

# 1. The 40-case Monte Carlo study on both backends.
study=$work/configs/studies/monte-carlo-40.json
"$ffr" study plan "$study" | head -n 1
t0=$(now)
"$ffr" study submit "$study" --backend local -j 2 -q -o "$out/local" || fail "local submit"
t1=$(now)
"$ffr" study submit "$study" --backend slurm --time 10:00 -o "$out/slurm" || fail "slurm submit"
wait_status "$out/slurm" 0 300
t2=$(now)
echo "--- status after the array finished:"; cat "$out/slurm.status"
"$ffr" study collect "$out/slurm" || fail "slurm collect"
same_summary "$out/local" "$out/slurm"
echo "40-case study: local backend $(elapsed "$t0" "$t1") s, Slurm backend (submit to every shard done) $(elapsed "$t1" "$t2") s; summaries identical"
grep -q "^#SBATCH --array=0-3$" "$out/slurm/slurm/study.sbatch" || fail "the sbatch script has no 4-task array"
# Two lost shard files: resubmit sends exactly those two array indices, and the summary is the same.
rm "$out/slurm/shards/shard-00001.csv" "$out/slurm/shards/shard-00003.csv"
"$ffr" study status "$out/slurm" > "$out/slurm.status"; rc=$?
[ $rc -eq 4 ] || fail "status with two shard files gone: exit $rc, expected 4"
grep -q "cases without results: 10-19, 30-39" "$out/slurm.status" || fail "status should name cases 10-19 and 30-39"
"$ffr" study resubmit "$out/slurm" 2>&1 | tee "$out/resubmit.txt"
grep -q "array 1,3 (2 shards)" "$out/resubmit.txt" || fail "resubmit should send array 1,3"
wait_status "$out/slurm" 0 300
"$ffr" study collect "$out/slurm" -q || fail "collect after resubmit"
same_summary "$out/local" "$out/slurm"

# 1b. MaxArraySize = 4: 8 shards of 5 cases are refused before anything is written or queued.
msg=$("$ffr" study submit "$study" --backend slurm --shard-size 5 -q -o "$out/too-many" 2>&1); rc=$?
echo "--- submit of 8 shards with MaxArraySize 4 (exit $rc): $msg"
[ $rc -eq 2 ] || fail "submit above MaxArraySize: exit $rc, expected 2"
echo "$msg" | grep -qxF "error: study monte-carlo-40: 8 shards of 5 cases need Slurm array indices up to 7; the cluster's MaxArraySize is 4 (indices 0-3, scontrol show config): use --shard-size 10 or more (at most 4 shards for 40 cases), or ask for a larger MaxArraySize; nothing was submitted" \
  || fail "submit above MaxArraySize: $msg"
[ ! -e "$out/too-many" ] || fail "a refused submission left a folder: $(ls -R "$out/too-many")"
"$ffr" study submit "$study" --backend slurm --shard-size 10 --dry-run -q -o "$out/fits" || fail "the shard size the message names"
# A submission whose sbatch fails (a controller that does not answer, here a stand-in sbatch):
# exit 1, and the folder it leaves is completed by resubmit.
sed 's|"count": [0-9]*|"count": 8|; s|"shard_size": [0-9]*|"shard_size": 4|; s|"name": "monte-carlo-40"|"name": "mc-8"|' \
  "$study" > "$work/configs/studies/mc-8.json"
mkdir -p "$out/fakebin"
printf '#!/bin/sh\necho "sbatch: error: Batch job submission failed: Unable to contact slurm controller (connect failure)" >&2\nexit 1\n' > "$out/fakebin/sbatch"
chmod +x "$out/fakebin/sbatch"
msg=$(PATH="$out/fakebin:$PATH" "$ffr" study submit "$work/configs/studies/mc-8.json" --backend slurm -q -o "$out/failed" 2>&1); rc=$?
echo "--- submit whose sbatch fails (exit $rc): $msg"
[ $rc -eq 1 ] || fail "submit with a failing sbatch: exit $rc, expected 1"
echo "$msg" | grep -q "Unable to contact slurm controller" || fail "the sbatch error is not passed on: $msg"
"$ffr" study status "$out/failed" > "$out/failed.status"; rc=$?
[ $rc -eq 4 ] || fail "status after a failed submission: exit $rc, expected 4"
grep -q "2 shards: 0 done, 0 pending or running, 2 failed or missing" "$out/failed.status" || fail "status after a failed submission: $(cat "$out/failed.status")"
"$ffr" study resubmit "$out/failed" 2>&1 | tee "$out/resubmit-failed.txt"
grep -q "array 0-1 (2 shards)" "$out/resubmit-failed.txt" || fail "resubmit should send array 0-1"
wait_status "$out/failed" 0 300
"$ffr" study collect "$out/failed" -q || fail "collect after the resubmitted failed submission"
"$ffr" study submit "$work/configs/studies/mc-8.json" --backend local -j 2 -q -o "$out/failed-local" || fail "local mc-8"
same_summary "$out/failed-local" "$out/failed"

# A task that fails is reported by its case and error: a sweep whose second case is an
# out-of-range load step (refused when the case is loaded, inside the array task).
cat > "$work/configs/studies/fail-sweep.json" <<'EOF'
{"schema": "ffr.study/1", "name": "fail-sweep",
 "variants": [{"name": "full", "scenario": "../scenarios/s4-central.json"}],
 "sweep": {"axes": [{"name": "step_pu", "scenario": ["/events/0/magnitude_pu"], "values": [-0.02, -5.0]}]},
 "shard_size": 1}
EOF
"$ffr" study submit "$work/configs/studies/fail-sweep.json" --backend slurm -q -o "$out/fail" || fail "slurm submit (failing sweep)"
wait_status "$out/fail" 4 120
echo "--- ffr study status of a study whose second case is invalid:"; cat "$out/fail.status"
grep -q "shard 0 (cases 0-0): done" "$out/fail.status" || fail "shard 0 should be done"
grep -Eq "shard 1 \(cases 1-1\): FAILED \[job [0-9]+_1\]: .*case 1, variant full: .*magnitude_pu" "$out/fail.status" \
  || fail "status does not report case 1's error"

# 2. Cancel one running task, then resubmit.
# Each case runs FFR_TEST_SLURM_CANCEL_S simulated seconds (default 600), so that a shard lasts
# long enough to be caught running; the sanitizer build, ~5-10x slower, sets 120.
cancel_s=${FFR_TEST_SLURM_CANCEL_S:-600.0}
sed "s|\"duration_s\": 60.0|\"duration_s\": $cancel_s|" "$work/configs/scenarios/s4-central.json" \
  > "$work/configs/scenarios/s4-central-long.json"
grep -q "\"duration_s\": $cancel_s," "$work/configs/scenarios/s4-central-long.json" || fail "s4-central.json no longer has a 60 s duration to replace"
/usr/bin/python3 - "$study" "$work/configs/studies/mc-cancel.json" <<'EOF'
import json, sys
d = json.load(open(sys.argv[1]))
d["name"] = "mc-cancel"
d["variants"] = [{"name": "full", "scenario": "../scenarios/s4-central-long.json"}]
json.dump(d, open(sys.argv[2], "w"), indent=1)
EOF
slow=$work/configs/studies/mc-cancel.json
"$ffr" study submit "$slow" --backend slurm --time 10:00 -q -o "$out/cancel" || fail "slurm submit (cancel study)"
job=$(/usr/bin/python3 -c "import json;print(json.load(open('$out/cancel/slurm/jobs.json'))[0]['job_id'])")
victim=""
for _ in $(seq 600); do
  for k in 0 1 2 3; do
    # Slurm says RUNNING before the batch script has started; wait for the task's ffr itself,
    # so that the cancellation reaches it (not only Slurm's SIGKILL after KillWait).
    st=$(squeue -h -j "${job}_$k" -o %T 2>/dev/null)
    if [ "$st" = RUNNING ] && [ ! -e "$out/cancel/shards/shard-0000$k.csv" ] &&
       pgrep -f -- "study run-shard --shard $k -j 1 -o $out/cancel\$" >/dev/null; then victim=$k; break 2; fi
  done
  sleep 0.1
done
[ -n "$victim" ] || fail "no task of job $job was seen running"
scancel "${job}_$victim" || fail "scancel ${job}_$victim"
echo "--- cancelled array task ${job}_$victim (shard $victim) while its ffr ran"
wait_status "$out/cancel" 4 300
echo "--- ffr study status, after the other tasks finished:"; cat "$out/cancel.status"
grep -q "shard $victim (cases $((victim * 10))-$((victim * 10 + 9))): CANCELLED \[job ${job}_$victim\]" "$out/cancel.status" \
  || fail "status does not report shard $victim cancelled"
msg=$("$ffr" study collect "$out/cancel" 2>&1); rc=$?
echo "--- ffr study collect (exit $rc):"; echo "$msg"
[ $rc -eq 2 ] || fail "collect on the cancelled study: exit $rc, expected 2"
echo "$msg" | grep -q "incomplete: 1 of 4 shards missing: shard $victim (cases $((victim * 10))-$((victim * 10 + 9)))" || fail "collect message"
[ ! -e "$out/cancel/summary.md" ] || fail "a partial summary was written"
ls "$out/cancel/shards" | grep -v '\.csv$' | grep -q . && fail "a temporary or partial shard file was left: $(ls "$out/cancel/shards")"
echo "--- ffr study resubmit:"
"$ffr" study resubmit "$out/cancel" || fail "resubmit"
wait_status "$out/cancel" 0 300
"$ffr" study collect "$out/cancel" -q || fail "collect after resubmit"
echo "--- status after resubmit:"; cat "$out/cancel.status"
"$ffr" study submit "$slow" --backend local -j 2 -q -o "$out/cancel-local" || fail "local run of the cancel study"
same_summary "$out/cancel-local" "$out/cancel"
[ "$(/usr/bin/python3 -c "import json;print(len(json.load(open('$out/cancel/slurm/jobs.json'))))")" -eq 2 ] \
  || fail "resubmit should have made exactly one more job"
# 3. ffr assess --backend slurm (docs/assess.md section 8): the KSA contingencies in shards of 2
#    (array 0-2) on the cluster; the collected report equals the local run's byte for byte. One
#    contingency per task (5 shards > MaxArraySize 4) is refused before anything is written.
cat > "$out/assess.json" <<JSON
{"schema": "ffr.assessment/1", "name": "ksa-slurm",
 "grid": "$work/configs/ksa-2030.json", "primary": "$work/results/ksa/primary-ufls.json",
 "controller": "$work/results/ksa/controller-ufls.json", "variants": ["full", "primary-only"],
 "scenarios": [{"scenario": "$work/configs/scenarios/s7-multi-area.json",
                "controller": "$work/results/ksa/controller-ufls-wide.json"}]}
JSON
msg=$("$ffr" assess "$out/assess.json" --backend slurm -q -o "$out/assess-too-many" 2>&1); rc=$?
[ $rc -eq 2 ] || fail "assess with 5 shards above MaxArraySize 4: exit $rc: $msg"
echo "$msg" | grep -qxF "error: assessment ksa-slurm: 5 shards of 1 contingencies need Slurm array indices up to 4; the cluster's MaxArraySize is 4 (indices 0-3, scontrol show config): use --shard-size 2 or more (at most 4 shards for 5 contingencies), or ask for a larger MaxArraySize; nothing was submitted" \
  || fail "assess above MaxArraySize: $msg"
[ ! -e "$out/assess-too-many" ] || fail "a refused assessment left a folder"
"$ffr" assess "$out/assess.json" -q -j 2 -o "$out/assess-local" || fail "local assessment"
t0=$(now)
"$ffr" assess "$out/assess.json" --backend slurm --shard-size 2 --time 10:00 -o "$out/assess" || fail "slurm assessment"
rc=1
for _ in $(seq 1500); do
  "$ffr" assess status "$out/assess" > "$out/assess.status" 2>&1; rc=$?
  [ $rc -eq 0 ] && break
  [ $rc -eq 3 ] || break
  sleep 0.2
done
[ $rc -eq 0 ] || { cat "$out/assess.status"; fail "assess status did not reach exit 0 (last exit $rc)"; }
t1=$(now)
echo "--- ffr assess status:"; cat "$out/assess.status"
grep -q "^#SBATCH --array=0-2$" "$out/assess/slurm/assess.sbatch" || fail "the assess script has no 3-task array"
"$ffr" assess collect "$out/assess" -q || fail "assess collect"
for f in assessment.json assessment.md assessment.svg; do
  cmp "$out/assess-local/$f" "$out/assess/$f" || fail "$f differs between the local and the Slurm assessment"
done
echo "assessment on Slurm (submit to every shard done) $(elapsed "$t0" "$t1") s; report identical to the local run's"

echo "slurm tests passed"
