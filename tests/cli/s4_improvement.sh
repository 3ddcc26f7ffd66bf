#!/usr/bin/env bash
# s4_improvement.sh FFR WORK: on the fixture's copy of configs/ (WORK, made by ksa_artifacts.sh),
# scenario 4 with the full architecture (s4-central: primary + MPC) against primary control
# alone (s4-central-primary-only), both a 0.02 pu Central step at t = 0. From each metrics.json,
# region Central, the full architecture must have
#   - a nadir smaller in magnitude by at least NADIR_MARGIN_HZ,
#   - a settling time at most SETTLING_RATIO times primary only's (primary only must settle too:
#     a null settling time fails),
#   - a final deviation at most FINAL_RATIO times primary only's (the MPC restores 50 Hz; the
#     primary alone leaves the droop's offset; its settling time is measured to that offset).
# Measured at 799f515 (Release): nadir -0.12236 vs -0.12296 Hz (0.00061 Hz, 0.5 %: the first
# MPC command is at the first SCADA instant, 1 s, which is already at the nadir), settling 5.31
# vs 21.59 s, final deviation 1.2e-6 vs -0.0257 Hz. The margins are about half of those figures:
# they hold against round-off and fail if the MPC acts later, not at all, or without effect.
set -u
ffr=$1; work=$2
NADIR_MARGIN_HZ=0.0003
SETTLING_RATIO=0.5
FINAL_RATIO=0.01
out=$work/s4-improvement; rm -rf "$out"; mkdir -p "$out"
fail() { echo "FAIL: $*"; exit 1; }
for run in s4-central s4-central-primary-only; do
  "$ffr" simulate "$work/configs/scenarios/$run.json" -q -o "$out/$run" || fail "ffr simulate $run"
done
/usr/bin/python3 - "$out/s4-central/metrics.json" "$out/s4-central-primary-only/metrics.json" \
  "$NADIR_MARGIN_HZ" "$SETTLING_RATIO" "$FINAL_RATIO" <<'PY'
import json, sys
full_path, prim_path = sys.argv[1], sys.argv[2]
nadir_margin, settling_ratio, final_ratio = map(float, sys.argv[3:6])

def central(path, mode):
    m = json.load(open(path))
    if m.get("mode") != mode:
        sys.exit("FAIL: %s: mode %r, expected %r" % (path, m.get("mode"), mode))
    r = [x for x in m["regions"] if x["name"] == "Central"]
    if len(r) != 1:
        sys.exit("FAIL: %s: no region Central" % path)
    return r[0]

f = central(full_path, "primary_and_mpc")
p = central(prim_path, "primary_only")
fmt = lambda s: "not settled" if s is None else "%.2f s" % s
print("Central, full architecture: nadir %.6f Hz at %.2f s, settling %s, final %.3g Hz"
      % (f["min_deviation_hz"], f["min_deviation_time_s"], fmt(f["settling_time_s"]), f["steady_state_deviation_hz"]))
print("Central, primary only:      nadir %.6f Hz at %.2f s, settling %s, final %.3g Hz"
      % (p["min_deviation_hz"], p["min_deviation_time_s"], fmt(p["settling_time_s"]), p["steady_state_deviation_hz"]))
bad = []
gain = abs(p["min_deviation_hz"]) - abs(f["min_deviation_hz"])
print("nadir: %.6f Hz smaller in magnitude (%.2f %%), margin %.6f Hz" % (gain, 100 * gain / abs(p["min_deviation_hz"]), nadir_margin))
if not gain >= nadir_margin:
    bad.append("nadir improves by %.6f Hz < %.6f Hz" % (gain, nadir_margin))
if p["settling_time_s"] is None or f["settling_time_s"] is None:
    bad.append("settling: full %s, primary only %s (both must settle)" % (fmt(f["settling_time_s"]), fmt(p["settling_time_s"])))
else:
    ratio = f["settling_time_s"] / p["settling_time_s"]
    print("settling: %.2f s shorter, ratio %.3f, at most %.3f" % (p["settling_time_s"] - f["settling_time_s"], ratio, settling_ratio))
    if not ratio <= settling_ratio:
        bad.append("settling ratio %.3f > %.3f" % (ratio, settling_ratio))
fr = abs(f["steady_state_deviation_hz"]) / abs(p["steady_state_deviation_hz"])
print("final deviation: ratio %.3g, at most %g" % (fr, final_ratio))
if not fr <= final_ratio:
    bad.append("final deviation ratio %.3g > %g" % (fr, final_ratio))
if bad:
    sys.exit("FAIL: " + "; ".join(bad))
print("s4 improvement test passed")
PY
