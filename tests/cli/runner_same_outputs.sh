#!/usr/bin/env bash
# runner_same_outputs.sh FFR FFR_RUN SOURCE_DIR WORK_DIR: every committed scenario (the names in
# SOURCE_DIR/configs/scenarios, run from the copy of configs/ in WORK_DIR that has the design
# artifacts, tests/cli/ksa_artifacts.sh; other tests add scenarios of their own to the copy), run
# by `ffr simulate` and by `ffr-run`, gives the same files (both call closedloop::simulate):
# every file byte for byte, except mpc_log.csv's solve_time_s column, a wall-clock measurement
# that differs between any two runs (compared with that column removed, byte for byte).
set -u
ffr=$1; run=$2; src=$3; work=$4
out=$work/runner-same
rm -rf "$out"; mkdir -p "$out"
status=0; n=0
for committed in "$src"/configs/scenarios/*.json; do
  stem=$(basename "$committed" .json)
  scenario=$work/configs/scenarios/$stem.json
  "$ffr" simulate "$scenario" -q -o "$out/$stem.ffr" || { echo "$stem: ffr simulate failed"; status=1; continue; }
  "$run" "$scenario" -q -o "$out/$stem.run" || { echo "$stem: ffr-run failed"; status=1; continue; }
  same=1
  a=$(cd "$out/$stem.ffr" && ls); b=$(cd "$out/$stem.run" && ls)
  [ "$a" = "$b" ] || { echo "$stem: different files: [$a] vs [$b]"; same=0; }
  for f in $a; do
    if [ "$f" = mpc_log.csv ]; then
      col=$(head -n 1 "$out/$stem.ffr/$f" | tr ',' '\n' | grep -nx solve_time_s | cut -d: -f1)
      [ -n "$col" ] || { echo "$stem: mpc_log.csv has no solve_time_s column"; same=0; continue; }
      cmp -s <(cut -d, -f"$col" --complement "$out/$stem.ffr/$f") \
             <(cut -d, -f"$col" --complement "$out/$stem.run/$f") ||
        { echo "$stem: $f differs (solve times aside)"; same=0; }
    else
      cmp -s "$out/$stem.ffr/$f" "$out/$stem.run/$f" || { echo "$stem: $f differs"; same=0; }
    fi
  done
  if [ "$same" = 1 ]; then n=$((n + 1)); else status=1; fi
done
total=$(ls "$src"/configs/scenarios/*.json | wc -l)
echo "$n of $total scenarios: ffr simulate and ffr-run wrote identical files"
[ "$n" -eq "$total" ] || status=1
exit $status
