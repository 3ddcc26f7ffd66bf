#!/usr/bin/env bash
# interrupt_test.sh FFR SOURCE_DIR KSA_WORK: an interrupted command leaves the previous artifact
# byte-identical, no temporary file, exits 130 (SIGINT) or 143 (SIGTERM) and says so on stderr.
# Long commands are started in the background and signalled once their first progress line is
# on stderr (polled, so the test does not depend on the machine's speed):
#   design-primary (one file), SIGINT then SIGTERM;
#   study run into a folder holding the complete previous run of the same study (plan, shards,
#   cases.csv, summary.md, summary.json), SIGINT after its first shard. The study has 48 one-case
#   shards (about 2 s at -j 1) so the signal nearly always lands while shards are running; if a
#   loaded machine delays it past the last shard, it lands while the outputs are being put in
#   place and the run must say "written in full" instead. Either way the folder must end up
#   byte-identical: the study's outputs do not depend on the run.
# KSA_WORK is the copy of configs/ with design artifacts made by ksa_artifacts.sh.
set -u
set -m  # job control: background jobs get SIGINT's default action, not "ignored"
ffr=$1; src=$2; work=$3
out=$work/interrupt-test; rm -rf "$out"; mkdir -p "$out"
fail() { echo "FAIL: $*"; exit 1; }

# wait_for PATTERN FILE PID: polls FILE for PATTERN (a basic regex) while PID runs (at most 120 s).
wait_for() {
  local i
  for ((i = 0; i < 1200; i++)); do
    grep -q -- "$1" "$2" 2>/dev/null && return 0
    kill -0 "$3" 2>/dev/null || return 1
    sleep 0.1
  done
  return 1
}

# interrupt SIGNAL CODE TARGET PATTERN ERR CMD...: runs CMD in the background, sends SIGNAL once
# PATTERN is in ERR (CMD's stderr), requires exit code CODE and stderr's last line to say TARGET
# was left as it was (or, with COMMITTED_OK=1, that it was written in full).
interrupt() {
  local sig=$1 code=$2 target=$3 pattern=$4 err=$5; shift 5
  "$@" 2>"$err" &
  local pid=$!
  wait_for "$pattern" "$err" "$pid" || { kill -KILL "$pid" 2>/dev/null; fail "$sig: no '$pattern' before the command ended: $(tail -n 2 "$err")"; }
  kill -"$sig" "$pid"
  wait "$pid"; local rc=$?
  [ "$rc" -eq "$code" ] || fail "$sig: exit code $rc, expected $code"
  local last; last=$(tail -n 1 "$err")
  [ "$last" = "error: interrupted by $sig; $target left as it was" ] && return 0
  if [ "${COMMITTED_OK:-0}" = 1 ]; then
    case $last in
      "error: interrupted by $sig; $target written in full ("*) echo "note: $sig landed while the outputs were being put in place"; return 0 ;;
    esac
  fi
  fail "$sig: stderr ends with: $last"
}

# 1. design-primary: the previous primary.json (a quick 1-start design) survives a long design.
grid=$src/configs/ksa-2030.json
prev=$out/primary.json
"$ffr" design-primary "$grid" --starts 1 -q -o "$prev" || fail "the previous design"
cp "$prev" "$out/primary.json.before"
for sc in "INT 130" "TERM 143"; do
  set -- $sc
  interrupt "SIG$1" "$2" "$prev" "start  1/" "$out/dp-$1.err" \
    "$ffr" design-primary "$grid" --starts 400 --threads 1 -v -o "$prev"
  cmp -s "$prev" "$out/primary.json.before" || fail "SIG$1: $prev changed"
  leftover=$(find "$out" -name '.*.tmp.*')
  [ -z "$leftover" ] || fail "SIG$1: temporary files left: $leftover"
done

# 2. study run: a complete previous run of the study survives an interrupted re-run.
sed 's|"count": [0-9]*|"count": 48|; s|"shard_size": [0-9]*|"shard_size": 1|' \
  "$work/configs/studies/monte-carlo.json" > "$work/configs/studies/mc-interrupt.json"
study=$work/configs/studies/mc-interrupt.json
dir=$out/study
"$ffr" study run "$study" -q -j 2 -o "$dir" || fail "the previous study run"
(cd "$dir" && find . -type f | sort | xargs sha256sum) > "$out/study.before"
COMMITTED_OK=1 interrupt SIGINT 130 "$dir" "shard .*done" "$out/study.err" "$ffr" study run "$study" -j 1 -o "$dir"
(cd "$dir" && find . -type f | sort | xargs sha256sum) > "$out/study.after"
cmp -s "$out/study.before" "$out/study.after" || fail "the study folder changed: $(diff "$out/study.before" "$out/study.after")"
leftover=$(find "$out" -name '.*.tmp.*')
[ -z "$leftover" ] || fail "study run: temporary files left: $leftover"
echo "ok: design-primary SIGINT 130, SIGTERM 143; study run SIGINT 130; outputs unchanged, no temporary files"
