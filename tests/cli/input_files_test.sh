#!/usr/bin/env bash
# input_files_test.sh FFR DATA WORK: input files that are not regular files, or cannot be read,
# are refused before they are opened, with exit code 2 and one line naming the file and the
# system's reason (docs/hardening.md §9): a FIFO (which would block the reader forever), a
# character device (/dev/zero), a /proc file, a folder, an empty file, a symlink loop and a file
# without read permission, as a grid, a scenario's grid, a profile CSV, a settings file and a
# study. DATA is tests/data/malformed (grid-ok.json); WORK a scratch folder.
#
# Permission denied: root reads any file whatever its mode, so as root the command runs without
# CAP_DAC_OVERRIDE and CAP_DAC_READ_SEARCH (setpriv, util-linux), which makes the mode bits
# apply to root too; as another user, chmod 000 is enough. If neither works the case is skipped
# with a line saying so (exit 77 at the end: ctest reports the test as skipped, not passed).
#
# `timeout 20` only guards against the old behaviour (a reader blocked on a FIFO): a correct run
# ends at once; nothing here is timed.
set -u
ffr=$1; data=$2; work=$3
here=$(cd "$(dirname "$0")" && pwd)
rm -rf "$work"; mkdir -p "$work"; cd "$work" || exit 1
cp "$data/grid-ok.json" grid.json
fail=0; skipped=0

# check NAME WANT CMD...: CMD exits 2 with WANT (compare_message.py) as its first stderr line.
check() {
  local name=$1 want=$2; shift 2
  local out rc first
  out=$(timeout 20 "$@" 2>stderr.txt); rc=$?
  first=$(head -n 1 stderr.txt)
  if [ "$rc" -ne 2 ]; then
    printf 'FAIL %s: exit code %s, expected 2 (stderr: %s)\n' "$name" "$rc" "$first"; fail=1; return
  fi
  if ! why=$(python3 "$here/compare_message.py" "$first" "$want"); then
    printf 'FAIL %s\n  got:    %s\n  wanted: %s\n  %s\n' "$name" "$first" "$want" "$why"; fail=1; return
  fi
  if [ -n "$out" ]; then printf 'FAIL %s: unexpected stdout: %s\n' "$name" "$out"; fail=1; return; fi
  printf 'ok   %s\n' "$name"
}

regular="(ffr reads regular files only: no FIFOs, devices, sockets or folders)"

mkfifo fifo.json
check "grid is a FIFO" \
  "error: fifo.json: is a FIFO (named pipe); expected a JSON file $regular" \
  "$ffr" build-model fifo.json -o out.json
check "grid is /dev/zero" \
  "error: /dev/zero: is a character device; expected a JSON file $regular" \
  "$ffr" build-model /dev/zero -o out.json
check "grid is a /proc file" \
  "error: /proc/self/status: is a /proc or /sys file (stat gives it size 0; its content is made when read); expected a JSON file (copy its content to a regular file first)" \
  "$ffr" build-model /proc/self/status -o out.json
mkdir folder.json
check "grid is a folder" \
  "error: folder.json: is a folder; expected a JSON file $regular" \
  "$ffr" build-model folder.json -o out.json
: > empty.json
check "grid is empty" \
  "error: empty.json: is empty (0 bytes); expected a JSON document" \
  "$ffr" build-model empty.json -o out.json
ln -s loop.json loop.json
check "grid is a symlink loop" \
  "error: loop.json: cannot be read: Too many levels of symbolic links" \
  "$ffr" build-model loop.json -o out.json
check "reduction settings are a FIFO" \
  "error: fifo.json: is a FIFO (named pipe); expected a JSON file $regular" \
  "$ffr" reduce-model grid.json --settings fifo.json -q -o out.json
check "study is a FIFO" \
  "error: fifo.json: is a FIFO (named pipe); expected a JSON file $regular" \
  "$ffr" study plan fifo.json

# A scenario whose grid, or whose profile CSV, is a FIFO or a loop: refused by the scenario
# reader with the scenario's pointer and the reason.
cat > s-fifo.json <<'EOF'
{"schema": "ffr.scenario/1", "name": "s", "grid": "fifo.json", "duration_s": 5.0}
EOF
check "scenario grid is a FIFO" \
  "error: s-fifo.json: /grid: got \"fifo.json\"; expected an existing grid file (resolved to fifo.json, which is a FIFO (named pipe))" \
  "$ffr" simulate s-fifo.json -q -o run
cat > s-loop.json <<'EOF'
{"schema": "ffr.scenario/1", "name": "s", "grid": "loop.json", "duration_s": 5.0}
EOF
check "scenario grid is a symlink loop" \
  "error: s-loop.json: /grid: got \"loop.json\"; expected an existing grid file (resolved to loop.json, which cannot be read: Too many levels of symbolic links)" \
  "$ffr" simulate s-loop.json -q -o run
mkfifo profile.csv
cat > s-profile.json <<'EOF'
{"schema": "ffr.scenario/1", "name": "s", "grid": "grid.json", "duration_s": 5.0,
 "profiles": [{"region": "North", "file": "profile.csv"}]}
EOF
check "profile is a FIFO" \
  "error: s-profile.json: /profiles/0/file: got \"profile.csv\"; expected a CSV file with columns t_s,dp_pu (resolved to profile.csv, which is a FIFO (named pipe))" \
  "$ffr" simulate s-profile.json -q -o run

# Permission denied.
cp grid.json secret.json; chmod 000 secret.json
want="error: secret.json: cannot be read: Permission denied"
if [ "$(id -u)" -ne 0 ]; then
  check "grid without read permission" "$want" "$ffr" build-model secret.json -o out.json
elif setpriv --inh-caps=-dac_override,-dac_read_search \
             --bounding-set=-dac_override,-dac_read_search true 2>/dev/null; then
  check "grid without read permission (root without CAP_DAC_OVERRIDE)" "$want" \
    setpriv --inh-caps=-dac_override,-dac_read_search \
            --bounding-set=-dac_override,-dac_read_search "$ffr" build-model secret.json -o out.json
  cat > s-secret.json <<'EOF'
{"schema": "ffr.scenario/1", "name": "s", "grid": "secret.json", "duration_s": 5.0}
EOF
  check "scenario grid without read permission (root without CAP_DAC_OVERRIDE)" \
    "error: s-secret.json: /grid: got \"secret.json\"; expected an existing grid file (resolved to secret.json, which cannot be read: Permission denied)" \
    setpriv --inh-caps=-dac_override,-dac_read_search \
            --bounding-set=-dac_override,-dac_read_search "$ffr" simulate s-secret.json -q -o run
else
  echo "skip grid without read permission: running as root and setpriv cannot drop CAP_DAC_OVERRIDE"
  skipped=1
fi
chmod 644 secret.json

[ -e out.json ] && { echo "FAIL: out.json was written"; fail=1; }
[ -e run ] && { echo "FAIL: run/ was written"; fail=1; }
[ "$fail" -ne 0 ] && exit 1
[ "$skipped" -ne 0 ] && exit 77
exit 0
