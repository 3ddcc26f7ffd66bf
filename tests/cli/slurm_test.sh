#!/usr/bin/env bash
# slurm_test.sh FFR SOURCE_DIR WORK: studies on a real single-node Slurm cluster (started here by
# scripts/slurm-local.sh and stopped at exit), against the local backend, on the fixture's copy
# of configs/ (WORK, made by ksa_artifacts.sh).
#  1. configs/studies/monte-carlo-40.json (40 cases x 3 variants, 4 shards) on Slurm and locally:
#     cases.csv, summary.md and summary.json identical byte for byte.
#  2. A slower 40-case study (one variant, 600 s runs, 4 shards): one running array task is
#     cancelled with scancel; status reports it CANCELLED with its cases, collect refuses naming
#     them, resubmit reruns only that shard, and the summary then equals the local run's.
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
echo "slurm tests passed"
