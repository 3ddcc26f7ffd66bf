#!/usr/bin/env bash
# readme_pipeline_test.sh FFR SOURCE_DIR WORK: the README's pipeline ("The pipeline on the KSA
# case", its first sh block) run as written in an empty folder that holds only build/ffr and
# configs/ (links): every command exits 0 and writes what it names. The closed-loop run is
# scenario 4 with the artifacts the earlier commands made; its metrics.json must reproduce the
# recorded answer tests/data/answers/s4-central.metrics.json (made by the main job's artifacts,
# which the README's commands make the same way) within tests/data/answers/tolerances.json.
set -u
ffr=$1; src=$2; work=$3
fail() { echo "FAIL: $*"; exit 1; }
rm -rf "$work"; mkdir -p "$work/build"
ln -s "$ffr" "$work/build/ffr"
ln -s "$src/configs" "$work/configs"
# The block: from the section heading to its first ``` fence pair; continuation lines joined.
python3 - "$src/README.md" > "$work/pipeline.sh" <<'PY' || fail "no pipeline block in README.md"
import sys
lines = open(sys.argv[1]).read().split("\n")
start = lines.index("## The pipeline on the KSA case")
i = next(k for k in range(start, len(lines)) if lines[k].startswith("```sh"))
j = next(k for k in range(i + 1, len(lines)) if lines[k].startswith("```"))
block = "\n".join(lines[i + 1:j]).replace("\\\n", " ")
cmds = [l.split("  #")[0].strip() for l in block.split("\n") if l.strip()]
if len(cmds) < 5: sys.exit("fewer than 5 commands")
print("\n".join(cmds))
PY
echo "--- the README's pipeline:"; cat "$work/pipeline.sh"
cd "$work" || fail "cd $work"
n=0
while IFS= read -r cmd; do
  n=$((n + 1))
  case "$cmd" in build/ffr\ *) ;; *) fail "command $n does not run build/ffr: $cmd" ;; esac
  bash -c "$cmd" > "step$n.log" 2>&1 || { cat "step$n.log"; fail "command $n exited $?: $cmd"; }
  out=$(echo "$cmd" | sed -n 's/.* -o \([^ ]*\).*/\1/p')
  [ -n "$out" ] && [ -e "$out" ] || fail "command $n wrote no $out: $cmd"
done < pipeline.sh
[ -f runs/s4/metrics.json ] || fail "the pipeline has no closed-loop run into runs/s4"
# Every number is compared; the scenario's hash is not the file's: the run's document is the file
# with --primary and --controller in place (metrics.json's artifacts name the files used).
python3 "$src/tests/cli/compare_json.py" runs/s4/metrics.json "$src/tests/data/answers/s4-central.metrics.json" \
  --table "$src/tests/data/answers/tolerances.json" --ignore /scenario/hash_sha256 || fail "runs/s4/metrics.json does not reproduce the recorded s4 answer"
# The overrides' refusals: exit 2, one line, nothing written.
msg=$(build/ffr simulate configs/scenarios/s4-central.json --primary nope.json -o bad1 2>&1); rc=$?
[ $rc -eq 2 ] || fail "--primary nope.json: exit $rc: $msg"
echo "$msg" | grep -qx 'error: --primary: got "nope.json"; expected a file (.*)' || fail "--primary nope.json: $msg"
msg=$(build/ffr simulate configs/scenarios/fig2-ksa-2030.json --controller controller.json -o bad2 2>&1); rc=$?
[ $rc -eq 2 ] || fail "--controller on an open-loop scenario: exit $rc: $msg"
echo "$msg" | grep -qx 'error: --controller: configs/scenarios/fig2-ksa-2030.json has no control block (an open-loop run uses no controller): nothing to replace' \
  || fail "--controller on an open-loop scenario: $msg"
[ ! -e bad1 ] && [ ! -e bad2 ] || fail "a refused run wrote its folder"
# --grid: the open-loop Fig. 2 run on the pre-RES grid through the 2030 scenario equals the
# pre-RES scenario's own run in every number (the two scenarios differ only in their grid).
build/ffr simulate configs/scenarios/fig2-ksa-2030.json --grid configs/ksa-pre-res.json -q -o fig2-grid || fail "--grid"
build/ffr simulate configs/scenarios/fig2-ksa-pre-res.json -q -o fig2-pre || fail "fig2 pre-RES"
python3 "$src/tests/cli/compare_json.py" fig2-grid/metrics.json fig2-pre/metrics.json \
  --ignore /scenario --ignore /grid/file || fail "--grid does not give the pre-RES run"
echo "PASS: $n commands of the README's pipeline ran in an empty folder; s4 reproduces its answer"
