#!/usr/bin/env bash
# controller_sidecar_test.sh FFR SOURCE_DIR WORK_DIR: the QP's matrices in the binary sidecar
# (docs/controller.md "The binary sidecar"). design-controller writes CTL.json and CTL.qp.bin by
# default; the sidecar's recorded size and SHA-256 are checked with `stat` and `sha256sum`
# (tools independent of ffr); every QP matrix in it is bit for bit the one --inline-qp writes in
# base64; a run with either file gives the same timeseries.csv byte for byte (the same doubles,
# so the same arithmetic); and a missing, truncated or damaged sidecar, a record pointing
# outside it, or a sidecar path that is an input or a link is refused with exit code 2 and one
# line, nothing written. Also `simulate --timings`'s line.
set -u
ffr=$(cd "$(dirname "$1")" && pwd)/$(basename "$1"); src=$2; w=$3
expect=$src/tests/cli/expect_error.sh
py=/usr/bin/python3
rm -rf "$w"; mkdir -p "$w"
[ -n "${KEEP:-}" ] || trap 'rm -rf "$w"' EXIT
fail=0
check() {  # check NAME REGEX ARGS...
  local name=$1 regex=$2; shift 2
  if ! out=$("$expect" "$ffr" "re:$regex" "$@"); then echo "FAIL $name: $out"; fail=1; else echo "ok   $name"; fi
}
ok() { echo "ok   $1"; }
bad() { echo "FAIL $1"; fail=1; }
set -e
cp "$src/tests/data/malformed/grid-ok.json" "$w/grid.json"
"$ffr" reduce-model "$w/grid.json" -q -o "$w/red.json"
"$ffr" design-primary "$w/grid.json" -q --starts 2 -o "$w/prim.json"
mpc=$src/configs/mpc/generic.json
design() { "$ffr" design-controller --reduced "$w/red.json" --primary "$w/prim.json" --mpc "$mpc" -q --no-reference-solve "$@"; }
design -o "$w/ctl.json"
design --inline-qp -o "$w/inline.json"
set +e

# 1. The files, and the record checked by tools independent of ffr.
[ -f "$w/ctl.qp.bin" ] && [ ! -e "$w/inline.qp.bin" ] && ok files.sidecar-only-by-default || bad files.sidecar-only-by-default
rec=$($py -c 'import json,sys; b=json.load(open(sys.argv[1]))["qp"]["binary"]; print(b["file"], b["bytes"], b["sha256"])' "$w/ctl.json")
[ "$rec" = "ctl.qp.bin $(stat -c %s "$w/ctl.qp.bin") $(sha256sum "$w/ctl.qp.bin" | cut -d' ' -f1)" ] \
  && ok record.size-and-sha256sum || bad "record.size-and-sha256sum: $rec"

# 2. Every QP matrix in the sidecar equals, bit for bit, the inline file's base64.
if $py - "$w/ctl.json" "$w/ctl.qp.bin" "$w/inline.json" <<'PY'
import base64, json, sys
side = json.load(open(sys.argv[1]))["qp"]; blob = open(sys.argv[2], "rb").read()
inl = json.load(open(sys.argv[3]))["qp"]
names = ["H", "G", "c", "A", "E", "lower", "upper"]
for k in names:
    s, i = side[k], inl[k]
    assert s["encoding"] == "f64le-rowmajor" and (s["rows"], s["cols"]) == (i["rows"], i["cols"]), k
    n = 8 * s["rows"] * s["cols"]
    assert blob[s["offset_bytes"]:s["offset_bytes"] + n] == base64.b64decode(i["data"]), k
assert sum(8 * side[k]["rows"] * side[k]["cols"] for k in names) == len(blob)  # nothing else in it
PY
then ok matrices.bit-identical; else bad matrices.bit-identical; fi

# 3. The same run from either file.
scen() { cat > "$1" <<JSON
{"schema": "ffr.scenario/1", "name": "sidecar", "grid": "grid.json", "duration_s": 5.0,
 "events": [{"region": "North", "time_s": 0.0, "magnitude_pu": -0.02}],
 "control": {"primary": "prim.json", "secondary": "mpc", "controller": "$2"}}
JSON
}
scen "$w/s-side.json" ctl.json; scen "$w/s-inline.json" inline.json
"$ffr" simulate "$w/s-side.json" -q -o "$w/run-side" && "$ffr" simulate "$w/s-inline.json" -q -o "$w/run-inline" \
  && cmp -s "$w/run-side/timeseries.csv" "$w/run-inline/timeseries.csv" && ok run.same-timeseries || bad run.same-timeseries

# --timings: one line on stderr whose stages add up to at most the time in simulate (each is a
# part of it, measured by the same clock); nothing on stderr without it.
err=$("$ffr" simulate "$w/s-side.json" -q --timings -o "$w/run-timed" 2>&1 >/dev/null)
if printf '%s\n' "$err" | $py -c '
import re, sys
lines = sys.stdin.read().splitlines()
assert len(lines) == 1, lines
m = re.fullmatch(r"timings: load ([0-9.]+) ms, run ([0-9.]+) ms, metrics ([0-9.]+) ms, format ([0-9.]+) ms, write ([0-9.]+) ms, sync ([0-9.]+) ms; in simulate ([0-9.]+) ms", lines[0])
assert m, lines[0]
v = [float(x) for x in m.groups()]
assert sum(v[:6]) <= v[6] + 0.06, v  # each printed to 0.01 ms
'; then ok timings.line; else bad "timings.line: $err"; fi
[ -z "$("$ffr" simulate "$w/s-side.json" -q -o "$w/run-timed" 2>&1)" ] && ok timings.silent-without || bad timings.silent-without

# 4. Refusals. Each damaged copy is made in its own folder (the sidecar's name is relative).
copy() {  # copy DIR: ctl.json and its sidecar into $w/DIR, with the scenario
  mkdir -p "$w/$1"; cp "$w/ctl.json" "$w/ctl.qp.bin" "$w/$1/"
  scen "$w/$1/s.json" ctl.json; sed -i 's|"grid.json"|"../grid.json"|; s|"prim.json"|"../prim.json"|' "$w/$1/s.json"
}
copy missing; rm "$w/missing/ctl.qp.bin"
check sidecar.missing "^error: $w/missing/ctl.json: /qp/binary/file: $w/missing/ctl.qp.bin: does not exist; expected the binary sidecar written with this file \(copy the two together, or re-run ffr design-controller .* -o $w/missing/ctl.json\)$" \
  simulate "$w/missing/s.json" -q -o "$w/missing/run"
copy short; truncate -s -8 "$w/short/ctl.qp.bin"
check sidecar.truncated "^error: $w/short/ctl.json: /qp/binary/bytes: is [0-9]+ but $w/short/ctl.qp.bin has [0-9]+ bytes; expected the sidecar written with this file \(re-run ffr design-controller .* -o $w/short/ctl.json\)$" \
  simulate "$w/short/s.json" -q -o "$w/short/run"
copy flipped; printf '\x01' | dd of="$w/flipped/ctl.qp.bin" bs=1 seek=100 conv=notrunc status=none
check sidecar.one-byte-changed "^error: $w/flipped/ctl.json: /qp/binary/sha256: got \"[0-9a-f]{64}\" but $w/flipped/ctl.qp.bin hashes to \"[0-9a-f]{64}\"; expected the sidecar written with this file \(re-run ffr design-controller .* -o $w/flipped/ctl.json\)$" \
  simulate "$w/flipped/s.json" -q -o "$w/flipped/run"
edit() {  # edit DIR PYTHON: change ctl.json in DIR with PYTHON (d the document), then rehash
  copy "$1"
  $py -c "import json,sys; d=json.load(open(sys.argv[1])); $2; json.dump(d, open(sys.argv[1], 'w'), indent=1)" "$w/$1/ctl.json"
  $py "$src/tests/cli/payload_hash.py" "$w/$1/ctl.json" > /dev/null
}
edit offset 'd["qp"]["A"]["offset_bytes"] = d["qp"]["binary"]["bytes"] - 8'
check record.offset-beyond-end "^error: $w/offset/ctl.json: /qp/A/offset_bytes: needs bytes [0-9]+ to [0-9]+ \(a multiple of 8 to start\); expected them within $w/offset/ctl.qp.bin, which has [0-9]+$" \
  simulate "$w/offset/s.json" -q -o "$w/offset/run"
edit folder 'd["qp"]["binary"]["file"] = "../ctl.qp.bin"'
check record.file-in-another-folder "^error: $w/folder/ctl.json: /qp/binary/file: got \"../ctl.qp.bin\"; expected the name of a file beside $w/folder/ctl.json \(no folder\)$" \
  simulate "$w/folder/s.json" -q -o "$w/folder/run"
edit noside 'del d["qp"]["binary"]'
check record.reference-without-sidecar "^error: $w/noside/ctl.json: /qp/H/offset_bytes: is a reference into a binary sidecar; expected the matrix itself \(this file names no sidecar: /qp/binary\)$" \
  simulate "$w/noside/s.json" -q -o "$w/noside/run"
for d in missing short flipped offset folder noside; do [ -e "$w/$d/run" ] && bad "$d: wrote a run"; done

# The sidecar is an output too: never an input, never a link.
cp "$mpc" "$w/settings.qp.bin"
check output.sidecar-is-an-input "^error: -o $w/settings.json: its binary sidecar $w/settings.qp.bin: is the input $w/settings.qp.bin \(the same file\); expected an output that is none of the inputs, which ffr never overwrites$" \
  design-controller --reduced "$w/red.json" --primary "$w/prim.json" --mpc "$w/settings.qp.bin" -q --no-reference-solve -o "$w/settings.json"
ln -s "$w/ctl.qp.bin" "$w/link.qp.bin"
check output.sidecar-is-a-link "^error: -o $w/link.json: its binary sidecar $w/link.qp.bin: is a symbolic link; expected a new path or a regular file .*$" \
  design-controller --reduced "$w/red.json" --primary "$w/prim.json" --mpc "$mpc" -q --no-reference-solve -o "$w/link.json"
[ ! -e "$w/settings.json" ] && [ ! -e "$w/link.json" ] && ok output.nothing-written || bad output.nothing-written
exit $fail
