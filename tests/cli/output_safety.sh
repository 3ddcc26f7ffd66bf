#!/usr/bin/env bash
# output_safety.sh FFR SOURCE_DIR WORK: what ffr refuses to write onto, and run folders that always
# hold exactly one complete run (docs/hardening.md, section 5). Each part names the class of the
# issue it guards:
#   1 special files   -o onto a FIFO, a socket, a folder, a symbolic link, "" (and, as root, a
#                     device node of the test's own): refused, exit 2, the target unchanged;
#   2 inputs          -o naming an input (another spelling, a hard link), -o equal to
#                     design-controller's --reduced, a run folder holding its scenario: refused;
#   3 two runs        a second simulate into a folder a long run is writing fails at once (exit 2,
#                     the lock message); the folder then holds the long run, complete; and 10
#                     pairs of runs of two different scenarios started together leave one
#                     scenario's complete run every time;
#   4 failures        as root, on a 3 MiB tmpfs: a rerun that fills the disk fails with exit 1 and
#                     leaves the previous run byte-identical and nothing else; a first run that
#                     fails leaves no folder; leftovers of killed runs are removed by the next run.
# The oracle is the file system itself: file types, contents (cmp) and folder listings.
set -u
ffr=$1; src=$2; work=$3
out=$work/output-safety; rm -rf "$out"; mkdir -p "$out"
# A failure is reported and counted, and the test goes on, so that a run against an older ffr
# shows every class that fails; the exit code is 1 if any failed.
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); return 1; }
cases=0
# refused CLASS MESSAGE_START ARGS...: requires exit code 2 and the first stderr line to start
# with MESSAGE_START.
refused() {
  local what=$1 want=$2; shift 2
  "$ffr" "$@" >"$out/stdout" 2>"$out/stderr"; local rc=$?
  [ "$rc" -eq 2 ] || { fail "$what: exit code $rc, expected 2 ($(head -n 1 "$out/stderr"))"; return; }
  local first; first=$(head -n 1 "$out/stderr")
  case $first in "error: $want"*) ;; *) fail "$what: stderr '$first', expected it to start with 'error: $want'"; return;; esac
  [ -s "$out/stdout" ] && { fail "$what: unexpected stdout"; return; }
  cases=$((cases + 1))
}

grid=$out/grid.json
cp "$src/configs/ksa-2030.json" "$grid"
cp "$grid" "$out/grid.before"
# Open-loop scenarios on the copied grid: quick (0.2 s), the same at 0.03 pu, and a long one.
mk_scenario() {  # mk_scenario FILE DURATION MAGNITUDE
  sed -e "s|\"grid\": \"[^\"]*\"|\"grid\": \"grid.json\"|" -e "s|\"duration_s\": [0-9.]*|\"duration_s\": $2|" \
      -e "s|\"magnitude_pu\": -0.02|\"magnitude_pu\": $3|" \
      "$src/configs/scenarios/fig2-ksa-2030.json" > "$1"
}
mk_scenario "$out/quick.json" 30.0 -0.02
mk_scenario "$out/other.json" 30.0 -0.03
mk_scenario "$out/long.json" 1500.0 -0.02

# --- 1. special files -----------------------------------------------------------------------
mkfifo "$out/fifo"
mkdir "$out/folder"
ln -s "$out/grid.before" "$out/link.json"
python3 -c "import socket,sys; s=socket.socket(socket.AF_UNIX); s.bind(sys.argv[1])" "$out/sock"
refused "1 FIFO" "-o $out/fifo: is a FIFO" build-model "$grid" -q -o "$out/fifo"
[ -p "$out/fifo" ] || fail "1 FIFO: no longer a FIFO"
refused "1 socket" "-o $out/sock: is a socket" build-model "$grid" -q -o "$out/sock"
[ -S "$out/sock" ] || fail "1 socket: no longer a socket"
refused "1 folder" "-o $out/folder: is a folder" build-model "$grid" -q -o "$out/folder"
refused "1 symlink" "-o $out/link.json: is a symbolic link" build-model "$grid" -q -o "$out/link.json"
[ -L "$out/link.json" ] || fail "1 symlink: no longer a link"
refused "1 empty" "-o: got an empty path" build-model "$grid" -q -o ""
refused "1 empty folder" "-o: got an empty path" simulate "$out/quick.json" -q -o ""
refused "1 study folder onto a FIFO" "-o $out/fifo: is a FIFO; expected a new path or a folder" study run "$out/quick.json" -q -o "$out/fifo"
refused "1 run folder onto a FIFO" "-o $out/fifo: is a FIFO" simulate "$out/quick.json" -q -o "$out/fifo"
if [ "$(id -u)" -eq 0 ]; then
  mknod "$out/null" c 1 3  # a null device of the test's own: never the system's /dev/null
  refused "1 device" "-o $out/null: is a character device" build-model "$grid" -q -o "$out/null"
  [ -c "$out/null" ] || fail "1 device: no longer a character device"
  rm -f "$out/null"
else
  echo "note: not root, the device-node case is not run (CI runs as root)"
fi

# --- 2. an output that is an input ------------------------------------------------------------
# On a copy of the grid of its own, so that an ffr that overwrites it spoils no later part.
grid2=$out/grid2.json; cp "$grid" "$grid2"
refused "2 same file" "-o $grid2: is the input $grid2" build-model "$grid2" -q -o "$grid2"
refused "2 another spelling" "-o $out/./folder/../grid2.json: is the input $grid2" \
  build-model "$grid2" -q -o "$out/./folder/../grid2.json"
ln "$grid2" "$out/hard.json"
refused "2 hard link" "-o $out/hard.json: is the input $grid2" build-model "$grid2" -q -o "$out/hard.json"
cmp -s "$grid2" "$out/grid.before" || fail "2: the grid changed"
echo '{"schema": "ffr.reduced/1"}' > "$out/reduced.json"; cp "$out/reduced.json" "$out/reduced.before"
refused "2 design-controller" "-o $out/reduced.json: is the input $out/reduced.json" \
  design-controller --reduced "$out/reduced.json" --primary "$out/grid.before" --mpc "$out/grid.before" -o "$out/reduced.json"
cmp -s "$out/reduced.json" "$out/reduced.before" || fail "2: reduced.json changed"
cp "$out/grid.before" "$grid2"
refused "2 design-primary" "-o $grid2: is the input $grid2" design-primary "$grid2" -q -o "$grid2"
cp "$out/grid.before" "$grid2"
refused "2 reduce-model" "-o $grid2: is the input $grid2" reduce-model "$grid2" -q -o "$grid2"
mkdir -p "$out/holds-input"; cp "$out/quick.json" "$out/holds-input/metrics.json"
sed -i "s|\"grid\": \"grid.json\"|\"grid\": \"../grid.json\"|" "$out/holds-input/metrics.json"
refused "2 run folder holds its scenario" "-o $out/holds-input: holds the input" \
  simulate "$out/holds-input/metrics.json" -q -o "$out/holds-input"
[ -f "$out/holds-input/metrics.json" ] || fail "2: the scenario in the run folder was removed"
mkdir -p "$out/mine"; echo notes > "$out/mine/notes.txt"
refused "2 run folder holds a user's file" "-o $out/mine: holds \"notes.txt\"" simulate "$out/quick.json" -q -o "$out/mine"
[ -f "$out/mine/notes.txt" ] || fail "2: the user's file was removed"

# --- 3. two runs into one folder -------------------------------------------------------------
"$ffr" simulate "$out/quick.json" -q -o "$out/ref-quick" || fail "3: reference run"
"$ffr" simulate "$out/other.json" -q -o "$out/ref-other" || fail "3: reference run"
"$ffr" simulate "$out/long.json" -q -o "$out/ref-long" || fail "3: reference run"
same_run() {  # same_run DIR REF: DIR holds exactly REF's files, byte-identical
  [ "$(ls -A "$1")" = "$(ls -A "$2")" ] || return 1
  local f; for f in "$2"/*; do cmp -s "$f" "$1/$(basename "$f")" || return 1; done
}
"$ffr" simulate "$out/long.json" -q -o "$out/shared" 2>"$out/long.err" &
pid=$!
for ((i = 0; i < 600; i++)); do [ -e "$out/.shared.lock" ] && break; sleep 0.05; done
[ -e "$out/.shared.lock" ] || fail "3: the long run never took its lock"
refused "3 second run" "-o $out/shared: another ffr run is writing this folder" simulate "$out/quick.json" -q -o "$out/shared"
wait "$pid" || fail "3: the long run failed: $(tail -n 1 "$out/long.err")"
same_run "$out/shared" "$out/ref-long" || fail "3: the folder does not hold the long run"
[ -e "$out/.shared.lock" ] && fail "3: the lock file was left"
for ((k = 0; k < 10; k++)); do
  "$ffr" simulate "$out/quick.json" -q -o "$out/pair" 2>"$out/a.err" & a=$!
  "$ffr" simulate "$out/other.json" -q -o "$out/pair" 2>"$out/b.err" & b=$!
  wait "$a"; ra=$?; wait "$b"; rb=$?
  for r in "$ra:$out/a.err" "$rb:$out/b.err"; do
    rc=${r%%:*}; err=${r#*:}
    [ "$rc" -eq 0 ] || grep -q "another ffr run is writing this folder" "$err" || fail "3: pair $k: exit $rc: $(head -n 1 "$err")"
  done
  same_run "$out/pair" "$out/ref-quick" || same_run "$out/pair" "$out/ref-other" || fail "3: pair $k: the folder holds a mixed run"
  cases=$((cases + 1))
done

# --- 4. failures: a full disk, a failed first run, leftovers of killed runs ------------------
if [ "$(id -u)" -ne 0 ]; then
  echo "note: not root, the full-disk cases are not run (CI runs as root)"
  echo "output safety: $cases cases passed, $failures failed"; [ "$failures" -eq 0 ]; exit
fi
disk=$out/disk; mkdir -p "$disk"
mount -t tmpfs -o size=3m tmpfs "$disk" || { fail "4: cannot mount a tmpfs (root without CAP_SYS_ADMIN?)"; exit 1; }
trap 'umount "$disk" 2>/dev/null' EXIT
cp "$out/quick.json" "$out/grid.json" "$disk/"
"$ffr" simulate "$disk/quick.json" -q -o "$disk/s4" || fail "4: the first run on the tmpfs"
cp -r "$disk/s4" "$out/ref-disk"  # what must survive (metrics.json names the scenario's path)
# Fill the disk, leaving less than one run's timeseries.csv (620 kB).
dd if=/dev/zero of="$disk/filler" bs=64k 2>/dev/null; rm -f "$disk/filler"
avail=$(df -k --output=avail "$disk" | tail -n 1)
dd if=/dev/zero of="$disk/filler" bs=1k count=$((avail - 100)) 2>/dev/null
"$ffr" simulate "$disk/quick.json" -q -o "$disk/s4" 2>"$out/full.err"; rc=$?
[ "$rc" -eq 1 ] || fail "4: a rerun onto a full disk: exit $rc, expected 1 ($(head -n 1 "$out/full.err"))"
grep -q "No space left on device" "$out/full.err" || fail "4: message does not name the cause: $(head -n 1 "$out/full.err")"
same_run "$disk/s4" "$out/ref-disk" || fail "4: the previous run did not survive the failed rerun"
[ "$(ls -A "$disk" | sort | tr '\n' ' ')" = "filler grid.json quick.json s4 " ] || fail "4: leftovers after the failure: $(ls -A "$disk")"
"$ffr" simulate "$disk/quick.json" -q -o "$disk/new" 2>/dev/null && fail "4: a first run onto a full disk succeeded"
[ -e "$disk/new" ] && fail "4: a failed first run left a folder"
rm -f "$disk/filler"
cases=$((cases + 3))
# Leftovers of killed runs (as SIGKILL in the middle of a commit or of a write leaves them):
mkdir -p "$disk/.s4.run.KiLLeD"; head -c 500000 /dev/zero > "$disk/.s4.run.KiLLeD/timeseries.csv"
: > "$disk/.s4.lock"
head -c 1000 /dev/zero > "$disk/s4/.metrics.json.tmp.AbCdEf"
"$ffr" build-model "$disk/grid.json" -q -o "$disk/model.json" || fail "4: build-model"
head -c 1000 /dev/zero > "$disk/.model.json.tmp.GhIjKl"
"$ffr" simulate "$disk/quick.json" -q -o "$disk/s4" || fail "4: the run after the killed one"
"$ffr" build-model "$disk/grid.json" -q -o "$disk/model.json" || fail "4: build-model again"
[ "$(ls -A "$disk" | sort | tr '\n' ' ')" = "grid.json model.json quick.json s4 " ] || fail "4: leftovers not removed: $(ls -A "$disk")"
same_run "$disk/s4" "$out/ref-disk" || fail "4: the run after the killed one differs"
# A real SIGKILL in the middle of a long run: the next run takes over and nothing is left.
"$ffr" simulate "$out/long.json" -o "$disk/long" >/dev/null 2>"$out/kill.err" & pid=$!
for ((i = 0; i < 600; i++)); do [ -e "$disk/.long.lock" ] && break; sleep 0.02; done
kill -KILL "$pid" 2>/dev/null || fail "4: the long run ended before it could be killed"
wait "$pid" 2>/dev/null
[ -e "$disk/.long.lock" ] || fail "4: the killed run left no lock file (the case tests nothing)"
cp "$out/long.json" "$disk/"
"$ffr" simulate "$disk/quick.json" -q -o "$disk/long" || fail "4: the run after a SIGKILL"
[ "$(ls -A "$disk" | sort | tr '\n' ' ')" = "grid.json long long.json model.json quick.json s4 " ] || fail "4: leftovers after a SIGKILL: $(ls -A "$disk")"
cases=$((cases + 2))
echo "output safety: $cases cases passed, $failures failed"
[ "$failures" -eq 0 ]
