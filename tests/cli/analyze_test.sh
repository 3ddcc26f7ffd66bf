#!/usr/bin/env bash
# analyze_test.sh FFR PYTHON SOURCE_DIR WORK: `ffr analyze` on the fixture's KSA artifacts
# (ksa_artifacts.sh): the document (checked by analyze_check.py against its own oracles), the
# summary, the figure as printed (check_figures.py), and every refusal with exit code 2, one
# line naming the file and what was expected, and nothing written.
set -u
ffr=$1; py=$2; src=$3; work=$4
cfg=$work/configs; art=$work/results/ksa
out=$work/analyze-test; rm -rf "$out"; mkdir -p "$out"
fail() { echo "FAIL: $*"; exit 1; }
grid=$cfg/ksa-2030.json
inputs=(--grid "$grid" --primary "$art/primary-ufls.json" --reduced "$art/reduced.json")

"$ffr" analyze "${inputs[@]}" --controller "$art/controller-ufls.json" --variations \
  --damping 0.8,1.0 --inertia-scale 0.9,1.0 -o "$out/analysis.json" > "$out/summary.txt" \
  || fail "ffr analyze exit $?"
for want in "Primary loops L_i" "Full plant with primary control" "Closed-loop certificate" \
            "Plant variations (4 cases)" "wrote $out/analysis.json"; do
  grep -qF "$want" "$out/summary.txt" || fail "summary lacks '$want': $(cat "$out/summary.txt")"
done
[ "$(wc -l < "$out/summary.txt")" -le 24 ] || fail "summary longer than a screen"
"$ffr" build-model "$grid" -q -o "$out/model.json" || fail "build-model"
"$py" "$src/tests/cli/analyze_check.py" "$out/analysis.json" "$out/model.json" "$art/primary-ufls.json" \
  || fail "analyze_check.py"
# Without a controller: no certificate, said in one line.
"$ffr" analyze "${inputs[@]}" --points-per-decade 10 -o "$out/plain.json" > "$out/plain.txt" \
  || fail "ffr analyze without --controller"
grep -q "Closed-loop certificate skipped: no --controller" "$out/plain.txt" || fail "no skip line"
"$py" -c "import json,sys; d=json.load(open(sys.argv[1])); assert d['certificate'] is None and d['variations'] is None" \
  "$out/plain.json" || fail "plain.json has a certificate"

# The figure, both formats at page width, and a refusal of a file that is not an analysis.
"$py" "$src/results/plot/figures.py" analysis "$out/analysis.json" -o "$out/analysis.pdf" \
  -o "$out/analysis.png" || fail "figures.py analysis"
for f in pdf png; do "$py" "$src/tests/cli/check_figures.py" file "$out/analysis.$f" 7.16 || fail "analysis.$f"; done
msg=$("$py" "$src/results/plot/figures.py" analysis "$art/primary-ufls.json" -o "$out/bad.pdf" 2>&1); rc=$?
[ $rc -eq 2 ] || fail "figures.py analysis on primary.json: exit $rc ($msg)"
printf '%s\n' "$msg" | grep -Eq '^error: .*primary-ufls.json: /schema: got "ffr.primary/1"; expected "ffr.analysis/1" \(ffr analyze\)$' \
  || fail "figures.py message: $msg"
[ ! -e "$out/bad.pdf" ] || fail "bad.pdf written"

# refuse REGEX ARGS...: exit code 2, one line on stderr matching REGEX, nothing on stdout, the
# -o target not created.
refuse() {
  local regex=$1; shift
  rm -f "$out/refused.json"
  local stdout; stdout=$("$ffr" analyze "$@" -o "$out/refused.json" 2>"$out/err.txt"); local rc=$?
  [ $rc -eq 2 ] || fail "exit $rc, expected 2: $* ($(cat "$out/err.txt"))"
  # One line (a command-line parse error adds CLI11's "Run with --help for usage.").
  [ "$(grep -vc '^Run with --help for usage.$' "$out/err.txt")" -eq 1 ] || fail "not one line: $(cat "$out/err.txt")"
  grep -Eq -- "$regex" "$out/err.txt" || fail "stderr: $(cat "$out/err.txt"); wanted /$regex/"
  [ -z "$stdout" ] || fail "stdout not empty: $stdout"
  [ ! -e "$out/refused.json" ] || fail "refused.json written: $*"
  ls -a "$out" | grep -q '\.tmp' && fail "temporary file left: $(ls -a "$out")"
  return 0
}
refuse '^error: .*/reduced.json: /source/grid_hash_sha256: got "[0-9a-f]+"; expected "[0-9a-f]+", the hash of .*chain3-hydro.json \(stale or made for another grid: re-run ffr reduce-model .*chain3-hydro.json\)$' \
  --grid "$cfg/chain3-hydro.json" --primary "$art/primary-ufls.json" --reduced "$art/reduced.json"
refuse '^error: .*controller-ufls.json: /source/primary/hash_sha256: got "[0-9a-f]+"; expected "[0-9a-f]+", the hash of .*/primary.json \(give the primary design the controller was designed with, or re-run design-controller with it\)$' \
  --grid "$grid" --primary "$art/primary.json" --reduced "$art/reduced.json" --controller "$art/controller-ufls.json"
refuse '^error: --variations: the certificate.s sweep needs the controller; expected --controller controller.json too$' \
  "${inputs[@]}" --variations
refuse '^error: --w-max 0\.010*: expected a frequency above --w-min 1\.0*' "${inputs[@]}" --w-min 1 --w-max 0.01
refuse '^error: .*--damping' "${inputs[@]}" --damping 0.8,-1
refuse '^error: .*nonexistent.json' --grid "$grid" --primary "$art/nonexistent.json" --reduced "$art/reduced.json"
# The output onto an input is refused before any work, and the input left as it was.
before=$(cksum < "$art/reduced.json")
rc=0; "$ffr" analyze "${inputs[@]}" -o "$art/reduced.json" 2>"$out/err.txt" || rc=$?
[ $rc -eq 2 ] || fail "-o onto an input: exit $rc"
grep -q "^error: -o " "$out/err.txt" || fail "-o onto an input: $(cat "$out/err.txt")"
[ "$(cksum < "$art/reduced.json")" = "$before" ] || fail "reduced.json changed"
echo "ok: analyze"
