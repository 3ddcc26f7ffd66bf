#!/usr/bin/env bash
# simulate_and_compare.sh FFR SCENARIO OUTDIR ANSWER TABLE: runs `FFR simulate SCENARIO -q -o
# OUTDIR`, then compares OUTDIR/metrics.json with the answer file ANSWER
# (tests/data/answers/<run>.metrics.json) under the tolerance table TABLE
# (tests/data/answers/tolerances.json) with compare_json.py. Fails if either step fails.
set -u
ffr=$1; scenario=$2; out=$3; answer=$4; table=$5
here=$(cd "$(dirname "$0")" && pwd)
rm -rf "$out"
"$ffr" simulate "$scenario" -q -o "$out" || { echo "FAIL: ffr simulate $scenario exited $?"; exit 1; }
/usr/bin/python3 "$here/compare_json.py" "$out/metrics.json" "$answer" --table "$table"
