#!/usr/bin/env bash
# timeseries_formats.sh FFR WORK_DIR [DURATION_S]: the cost of a long run's time series in each
# format (docs/outputs.md §3.1). Scenario 8 (pseudorandom load steps and noise, closed loop with
# the MPC) lengthened to DURATION_S (default 3000 s, output every 10 ms) is run by `ffr simulate`
# with --timeseries csv and with --timeseries npy; the table gives each run's wall time, the file
# size and the time numpy takes to read it (numpy.loadtxt for the CSV, numpy.load for the .npy).
# WORK_DIR must hold the fixture's copy of configs/ with the design artifacts
# (tests/cli/ksa_artifacts.sh: `ctest -R fixture.ksa-artifacts` makes build/cli-ksa).
# Example: bench/timeseries_formats.sh build/ffr build/cli-ksa
set -eu
ffr=$(realpath "$1"); work=$(realpath "$2"); duration=${3:-3000}
out=$work/bench-timeseries; rm -rf "$out"; mkdir -p "$out"
sc=$work/configs/scenarios/s8-long.json
/usr/bin/python3 - "$work/configs/scenarios/s8-pseudorandom.json" "$sc" "$duration" <<'EOF'
import json, sys
s = json.load(open(sys.argv[1]))
s["name"] = "s8-long"
s["duration_s"] = float(sys.argv[3])
json.dump(s, open(sys.argv[2], "w"), indent=2)
EOF
echo "| format | ffr simulate wall s | file | MB | numpy read s |"
echo "|---|---:|---|---:|---:|"
for fmt in csv npy; do
  start=$(date +%s.%N)
  "$ffr" simulate "$sc" -q --max-memory-gb 8 --timeseries "$fmt" -o "$out/$fmt"
  end=$(date +%s.%N)
  file=$out/$fmt/timeseries.$fmt
  read_s=$(/usr/bin/python3 - "$file" <<'EOF'
import sys, time
import numpy as np
t0 = time.perf_counter()
if sys.argv[1].endswith(".npy"):
    a = np.load(sys.argv[1])
else:
    a = np.loadtxt(sys.argv[1], delimiter=",", skiprows=1)
print(f"{time.perf_counter() - t0:.2f}")
EOF
)
  size=$(stat -c %s "$file")
  printf '| %s | %.2f | timeseries.%s | %.1f | %s |\n' "$fmt" "$(echo "$end - $start" | bc)" "$fmt" \
    "$(echo "$size / 1000000" | bc -l)" "$read_s"
done
rm -f "$sc"
