#!/usr/bin/env bash
# Fuzzes every ffr loader with libFuzzer (docs/fuzzing.md).
#
#   scripts/fuzz.sh [SECONDS_PER_TARGET] [TARGET...]
#
# SECONDS_PER_TARGET defaults to 60; TARGET is one of the names below (default: all), run one
# at a time under `nice -n 10`. The script
#  1. configures build-fuzz/ (clang++, -DFFR_FUZZ=ON: ASan + UBSan + coverage) and builds the
#     targets asked for (FUZZ_SKIP_BUILD=1: use the binaries as they are);
#  2. copies configs/ to build-fuzz/fixtures/configs/ and, for the targets that need them, makes
#     a small design (the chain3 grid: primary, reduced, controller) and the KSA reduced model
#     with the normal build/ffr (built first if missing) into build-fuzz/fixtures/small/, with
#     copies under the names the scenarios give in results/ksa/, so that the scenarios and
#     studies under test resolve their references to valid files;
#  3. seeds build-fuzz/corpus/<target>/ from configs/, the artifacts and the malformed corpus
#     (tests/data/malformed/) the first time; later runs continue from the grown corpus;
#  4. runs each target for SECONDS_PER_TARGET (-max_total_time, -timeout=10, -rss_limit_mb=4096,
#     one job), crash inputs going to build-fuzz/crashes/<target>/;
#  5. appends each run to build-fuzz/fuzz-runs.tsv and writes build-fuzz/fuzz-report.md (per
#     target: the runs, their executions and wall seconds, the totals, the corpus, the crashes).
# Exits 1 if any target left a crash, timeout, leak or out-of-memory input.
set -euo pipefail

# The whole script is one function, read before it runs: editing the file during a run is safe.
main() {

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
B="$ROOT/build-fuzz"
FIX="$B/fixtures"
SECONDS_PER_TARGET="${1:-60}"
shift || true
ALL_TARGETS=(grid scenario mpc_settings primary_artifact reduced_artifact controller
             design_settings reduction_settings study)
if [ $# -gt 0 ]; then TARGETS=("$@"); else TARGETS=("${ALL_TARGETS[@]}"); fi
for t in "${TARGETS[@]}"; do
  case " ${ALL_TARGETS[*]} " in *" $t "*) ;; *)
    echo "fuzz.sh: unknown target \"$t\"; expected one of: ${ALL_TARGETS[*]}" >&2; exit 2 ;;
  esac
done
case "$SECONDS_PER_TARGET" in ''|*[!0-9]*)
  echo "fuzz.sh: SECONDS_PER_TARGET: got \"$SECONDS_PER_TARGET\"; expected a whole number of seconds" >&2
  exit 2 ;;
esac

# Largest input each target may grow to (-max_len), bytes: a little above the largest seed of
# its kind (settings and documents: a few kB; the artifacts: their matrices).
max_len() {
  case "$1" in
    grid|scenario|study) echo 16384 ;;
    mpc_settings|design_settings|reduction_settings) echo 8192 ;;
    primary_artifact|reduced_artifact) echo 65536 ;;
    controller) echo 131072 ;;
  esac
}

# 1. The sanitized build.
mkdir -p "$B"
if [ -z "${FUZZ_SKIP_BUILD:-}" ]; then
  cmake -S "$ROOT" -B "$B" -DFFR_FUZZ=ON -DFFR_BUILD_TESTS=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang > "$B/configure.log" 2>&1 ||
    { cat "$B/configure.log" >&2; exit 1; }
  for t in "${TARGETS[@]}"; do nice -n 10 cmake --build "$B" -j2 --target "fuzz_$t"; done
fi

# 2. Artifacts (normal build) and the fixture folder, when a target needs them.
KSA="$FIX/results/ksa"
S="$FIX/small"
needs_artifacts=0
for t in "${TARGETS[@]}"; do
  case "$t" in scenario|study|primary_artifact|reduced_artifact|controller) needs_artifacts=1 ;; esac
done
mkdir -p "$FIX"
# Copies only what changed (-u): a run of another target may be reading these files.
mkdir -p "$FIX/configs"
cp -ru "$ROOT/configs/." "$FIX/configs/"
# The malformed scenarios name ../grid-ok.json.
cp -u "$ROOT/tests/data/malformed/grid-ok.json" "$FIX/configs/grid-ok.json"
if [ "$needs_artifacts" -eq 1 ]; then
FFR="$ROOT/build/ffr"
if [ ! -x "$FFR" ]; then
  cmake -S "$ROOT" -B "$ROOT/build" -DCMAKE_BUILD_TYPE=Release
  nice -n 10 cmake --build "$ROOT/build" -j2 --target ffr
fi
mkdir -p "$KSA" "$S"
# A small 3-region design (chain3), the artifact seeds.
CHAIN3="$ROOT/configs/chain3-hydro.json"
[ -f "$S/primary.json" ] || nice -n 10 "$FFR" design-primary "$CHAIN3" -q -o "$S/primary.json"
[ -f "$S/reduced.json" ] || nice -n 10 "$FFR" reduce-model "$CHAIN3" -q -o "$S/reduced.json"
[ -f "$S/controller.json" ] || nice -n 10 "$FFR" design-controller --reduced "$S/reduced.json" \
  --primary "$S/primary.json" --mpc "$ROOT/configs/mpc/generic.json" -q --no-reference-solve \
  -o "$S/controller.json"
# The controller seed: the same design on a 3-step horizon (86 kB; the 30-step one is 1.3 MB,
# most of it the packed QP, too long to mutate quickly).
sed -e 's/"horizon_steps": 30/"horizon_steps": 3/' -e 's/"applied_steps": 20/"applied_steps": 1/' \
  -e 's/"rocof_window_steps": 3/"rocof_window_steps": 2/' "$ROOT/configs/mpc/generic.json" \
  > "$S/mpc-short.json"
[ -f "$S/controller-short.json" ] || nice -n 10 "$FFR" design-controller --reduced "$S/reduced.json" \
  --primary "$S/primary.json" --mpc "$S/mpc-short.json" -q --no-reference-solve \
  -o "$S/controller-short.json"
# The KSA reduced model (seconds to make), a seed of the reduced target.
[ -f "$S/ksa-reduced.json" ] || nice -n 10 "$FFR" reduce-model "$ROOT/configs/ksa-2030.json" -q \
  -o "$S/ksa-reduced.json"
# The files the configs' scenarios name under results/ksa/: the scenario loader only checks that
# they exist (the runner reads them), so copies of the small design stand in for them.
for f in primary primary-ufls; do cp -u "$S/primary.json" "$KSA/$f.json"; done
for f in controller controller-ufls controller-ufls-wide controller-no-primary; do
  cp -u "$S/controller.json" "$KSA/$f.json"
done
fi

# 3. Seeds (copied once; a file larger than the target's max_len is left out).
seeds() {
  local M="$ROOT/tests/data/malformed"
  case "$1" in
    grid) ls "$ROOT"/configs/*.json "$M"/grid/*.json "$M"/grid-ok.json ;;
    scenario) ls "$ROOT"/configs/scenarios/*.json "$M"/scenario/*.json ;;
    study) ls "$ROOT"/configs/studies/*.json ;;
    mpc_settings) ls "$ROOT"/configs/mpc/*.json "$M"/mpc/*.json ;;
    design_settings) ls "$ROOT"/configs/primary/*.json "$M"/primary/*.json ;;
    reduction_settings) ls "$ROOT"/configs/reduction/*.json "$M"/reduction/*.json ;;
    primary_artifact) ls "$S"/primary.json; ls "$ROOT"/results/ksa/primary*.json 2> /dev/null ;;
    reduced_artifact) ls "$S"/reduced.json "$S"/ksa-reduced.json ;;
    controller) ls "$S"/controller-short.json ;;
  esac
}
# A dictionary of the keys and string values the seeds use, so mutations speak the schema.
make_dict() {
  grep -ohE '"[A-Za-z0-9_./+-]{1,40}"' "$@" 2>/dev/null | sort -u | sed 's/"/\\"/g; s/.*/"&"/'
}

STAMP="$(date -u +%Y-%m-%dT%H:%M:%SZ)"
RUNS="$B/fuzz-runs.tsv"
[ -f "$RUNS" ] || printf 'started_utc\ttarget\tseconds_asked\twall_s\texecutions\tcorpus_files\tnew_crashes\n' > "$RUNS"
status=0
for t in "${TARGETS[@]}"; do
  corpus="$B/corpus/$t"
  crashes="$B/crashes/$t"
  mkdir -p "$corpus" "$crashes" "$B/dict" "$B/logs"
  ml="$(max_len "$t")"
  mapfile -t seed_files < <(seeds "$t")
  if [ -z "$(ls -A "$corpus")" ]; then
    for f in "${seed_files[@]}"; do
      [ "$(stat -c %s "$f")" -le "$ml" ] && cp "$f" "$corpus/seed-$(basename "$(dirname "$f")")-$(basename "$f")"
    done
  fi
  make_dict "${seed_files[@]}" > "$B/dict/$t.dict"
  before="$(ls "$crashes" | wc -l)"
  log="$B/logs/$t-$STAMP.log"
  echo "fuzz.sh: $t for ${SECONDS_PER_TARGET} s (max_len $ml, log $log)"
  t0="$(date +%s.%N)"
  rc=0
  FFR_FUZZ_FIXTURES="$FIX" ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1}" \
    nice -n 10 "$B/fuzz_$t" "$corpus" -max_total_time="$SECONDS_PER_TARGET" -timeout=10 \
    -rss_limit_mb=4096 -max_len="$ml" -print_final_stats=1 \
    -dict="$B/dict/$t.dict" -artifact_prefix="$crashes/" > "$log" 2>&1 || rc=$?
  t1="$(date +%s.%N)"
  wall="$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.0f", b - a }')"
  execs="$(grep -ho 'stat::number_of_executed_units: [0-9]*' "$log" | tail -1 | awk '{ print $2 }')"
  files="$(ls "$corpus" | wc -l)"
  new=$(( $(ls "$crashes" | wc -l) - before ))
  printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$STAMP" "$t" "$SECONDS_PER_TARGET" "$wall" "${execs:-0}" \
    "$files" "$new" >> "$RUNS"
  echo "fuzz.sh: $t: ${execs:-0} executions in $wall s, corpus $files files, $new new crash inputs (exit $rc)"
  if [ "$rc" -ne 0 ] || [ "$new" -ne 0 ]; then status=1; grep -m3 -E 'ERROR|fuzz:|SUMMARY' "$log" || true; fi
done

# 5. The report: every run so far, and the totals per target.
{
  echo "# Fuzzing report"
  echo
  echo "Written by scripts/fuzz.sh at $(date -u +%Y-%m-%dT%H:%M:%SZ) ($(git -C "$ROOT" rev-parse --short HEAD))."
  echo "Executions: libFuzzer's final stat::number_of_executed_units of each run."
  echo
  echo "| target | runs | executions | wall s | corpus files | corpus bytes | crash files |"
  echo "|---|---:|---:|---:|---:|---:|---:|"
  for t in "${ALL_TARGETS[@]}"; do
    [ -d "$B/corpus/$t" ] || continue
    read -r n e w < <(awk -F'\t' -v t="$t" 'NR > 1 && $2 == t { n++; e += $5; w += $4 }
                                            END { print n + 0, e + 0, w + 0 }' "$RUNS")
    bytes="$(du -sb "$B/corpus/$t" | cut -f1)"
    echo "| $t | $n | $e | $w | $(ls "$B/corpus/$t" | wc -l) | $bytes | $(ls "$B/crashes/$t" 2>/dev/null | wc -l) |"
  done
  echo
  echo "## Runs"
  echo
  echo "| started (UTC) | target | seconds asked | wall s | executions | corpus files | new crash files |"
  echo "|---|---|---:|---:|---:|---:|---:|"
  awk -F'\t' 'NR > 1 { printf "| %s | %s | %s | %s | %s | %s | %s |\n", $1, $2, $3, $4, $5, $6, $7 }' "$RUNS"
  echo
  echo "## Crash files"
  echo
  found=0
  for t in "${ALL_TARGETS[@]}"; do
    for f in "$B/crashes/$t"/*; do
      [ -e "$f" ] || continue
      found=1
      echo "- $t: ${f#$B/}"
    done
  done
  [ "$found" -eq 1 ] || echo "none"
} > "$B/fuzz-report.md"
echo "fuzz.sh: report in $B/fuzz-report.md"
exit "$status"
}

main "$@"; exit $?
