#!/usr/bin/env bash
# limits_test.sh FFR CASE [FIXTURE_DIR]: the divergence and resource bounds of
# docs/hardening.md §6, one case per ctest test (cli.limits.CASE):
#   closed-loop-divergence  a grid override with a steam droop near zero, closed-loop engine: exit 1
#   open-loop-divergence    the same droop in a grid file, a step-only scenario (CVODE): exit 1
#   agc-period              a PI-AGC period of 1e-9 s: exit 2 when the scenario is read
#   mpc-dt                  an MPC dt_s of 1e-6 s: exit 2 at design-controller (FIXTURE_DIR holds
#                           the fixture's ok.reduced.json and ok.primary.json)
#   run-memory              a 1e6 s run on the 0.01 s metrics grid: exit 2 before it allocates
#   grid-states             make-grid --regions 3000 refused; made with --max-states, refused by
#                           build-model
#   study-divergence        a sweep over the steam droop (0.05, 1e-3): the study fails with exit 1
#                           naming the diverged case; no summary is written
# Each checks the exit code, the one line on stderr and that no output was left behind.
#
# Outside the sanitizer build the process is limited to 3 GB of virtual memory, so that code
# which allocates without bound fails at once (std::bad_alloc) instead of taking the machine.
set -u
ffr=$1; name=$2; fixture=${3:-}
src=$(cd "$(dirname "$0")/../.." && pwd)
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
if [ -z "${ASAN_OPTIONS:-}" ]; then ulimit -v 3000000; fi
status=0

# expect RC REGEX OUTPUT -- ARGS...: runs ffr ARGS, requires exit code RC, the first line of stderr
# matching the extended regular expression REGEX, and OUTPUT (file or folder) not to exist.
expect() {
  local rc_want=$1 regex=$2 out=$3; shift 4
  "$ffr" "$@" >"$work/stdout" 2>"$work/stderr"; local rc=$?
  local first; first=$(head -n 1 "$work/stderr")
  if [ "$rc" -ne "$rc_want" ]; then echo "ffr $*: exit code $rc, expected $rc_want"; status=1; fi
  if ! printf '%s\n' "$first" | grep -Eq -- "$regex"; then
    printf 'ffr %s\nstderr: %s\nwanted: /%s/\n' "$*" "$first" "$regex"; status=1
  fi
  if [ "$(wc -l <"$work/stderr")" -gt 1 ] && ! grep -q '^simulate: t = ' "$work/stderr"; then
    echo "more than one line on stderr:"; cat "$work/stderr"; status=1
  fi
  if [ -e "$out" ]; then echo "output $out was left behind"; status=1; fi
}

# The KSA 2030 grid with the steam governors' droop set to $1 (into $2).
droop_grid() {
  python3 - "$src/configs/ksa-2030.json" "$1" "$2" <<'EOF'
import json, sys
g = json.load(open(sys.argv[1]))
g["turbine_parameter_sets"]["steam_reheat_kundur"]["r_pu"] = float(sys.argv[2])
json.dump(g, open(sys.argv[3], "w"), indent=1)
EOF
}

step='"events": [{"region": "Central", "time_s": 0.0, "magnitude_pu": -0.02}]'
diverged='^error: simulate: the state X\[[0-9]+\] "[A-Za-z]+\.df" \(the frequency deviation of region "[A-Za-z]+"\) is -?[0-9.e+-]+ pu \(-?[0-9.e+-]+ Hz\) at t = [0-9.e+-]+ s, beyond \|df\| <= 0\.5 pu \(half of f0 = 60 Hz, a frequency no grid reaches\): the run diverged \('

case $name in
  closed-loop-divergence)
    cat >"$work/s.json" <<EOF
{"schema": "ffr.scenario/1", "name": "droop", "grid": "$src/configs/ksa-2030.json",
 "duration_s": 30.0, $step,
 "grid_set": [{"pointer": "/turbine_parameter_sets/steam_reheat_kundur/r_pu", "value": 1e-3}]}
EOF
    expect 1 "$diverged.*s\.json\); the run is stopped and nothing is written \(an unstable loop" \
      "$work/out" -- simulate "$work/s.json" -o "$work/out" -q
    # The paper's droop runs.
    sed 's/"value": 1e-3/"value": 0.05/' "$work/s.json" >"$work/ok.json"
    "$ffr" simulate "$work/ok.json" -o "$work/ok" -q || { echo "the 0.05 droop failed"; status=1; }
    ;;
  open-loop-divergence)
    droop_grid 1e-3 "$work/grid.json"
    cat >"$work/s.json" <<EOF
{"schema": "ffr.scenario/1", "name": "droop", "grid": "grid.json", "duration_s": 30.0, $step}
EOF
    expect 1 "$diverged.*s\.json\); the run is stopped and nothing is written \(an unstable grid" \
      "$work/out" -- simulate "$work/s.json" -o "$work/out" -q
    ;;
  agc-period)
    cat >"$work/s.json" <<EOF
{"schema": "ffr.scenario/1", "name": "agc", "grid": "$src/configs/ksa-2030.json",
 "duration_s": 60.0, $step,
 "control": {"primary": false, "secondary": "pi_agc", "agc": {"period_s": 1e-9}}}
EOF
    expect 2 '^error: .*/s\.json: /control/agc/period_s: got 1e-09; expected at least 0\.01 s \(the metrics grid step; a dispatch every 1e-09 s would make 6e\+10 of them over the 60 s run; AGC dispatches every 2-6 s\)$' \
      "$work/out" -- simulate "$work/s.json" -o "$work/out" -q
    ;;
  mpc-dt)
    sed 's/"dt_s": 0.2/"dt_s": 1e-6/' "$src/configs/mpc/generic.json" >"$work/mpc.json"
    grep -q '"dt_s": 1e-6' "$work/mpc.json" || { echo "no dt_s in generic.json"; exit 1; }
    expect 2 '^error: .*/mpc\.json: /dt_s: got 1e-06; expected at least 0\.01 s \(a setpoint move every dt_s: 1e\+06 moves a second, .* the 30 steps of the horizon would span 3e-05 s of a frequency response that lasts seconds; give dt_s >= 0\.01, e\.g\. 0\.2\)$' \
      "$work/c.json" -- design-controller --reduced "$fixture/ok.reduced.json" \
      --primary "$fixture/ok.primary.json" --mpc "$work/mpc.json" -q -o "$work/c.json"
    ;;
  run-memory)
    cat >"$work/s.json" <<EOF
{"schema": "ffr.scenario/1", "name": "long", "grid": "$src/configs/ksa-2030.json",
 "duration_s": 1e6, $step, "output": {"step_s": 1.0}}
EOF
    expect 2 '^error: .*/s\.json: the run would hold 1e\+08 samples \(1e\+06 s on a 0\.01 s metrics grid\) of [0-9]+ bytes each, [0-9.e+]+ GB in all; the limit is 2 GB \(fewer samples: a shorter duration_s or longer periods; or raise the limit with --max-memory-gb\)$' \
      "$work/out" -- simulate "$work/s.json" -o "$work/out" -q
    expect 2 'the limit is 1 GB' "$work/out" -- simulate "$work/s.json" -o "$work/out" -q --max-memory-gb 1
    ;;
  grid-states)
    expect 2 '^error: make-grid: --regions 3000 gives a model of [0-9]+ states, above build-model.s limit of 5000 \(about [0-9]+ states a region: give at most about [0-9]+ regions, or raise the limit with --max-states here and in build-model\)$' \
      "$work/g.json" -- make-grid --regions 3000 -o "$work/g.json" -q
    "$ffr" make-grid --regions 3000 --max-states 1000000 -o "$work/g.json" -q ||
      { echo "make-grid --max-states 1000000 failed"; status=1; }
    expect 2 '^error: .*/g\.json: the model would have [0-9]+ states \(3000 regions, 3000 tie-lines\): its dense A matrix alone takes [0-9.]+ GB, and model.json writes all [0-9.e+]+ of its entries; the limit is 5000 states \(0\.2 GB\) \(use a grid with fewer regions, or raise the limit with build-model --max-states\)$' \
      "$work/m.json" -- build-model "$work/g.json" -o "$work/m.json" -q
    ;;
  study-divergence)
    mkdir -p "$work/st"
    cat >"$work/st/s.json" <<EOF
{"schema": "ffr.scenario/1", "name": "droop", "grid": "$src/configs/ksa-2030.json",
 "duration_s": 30.0, $step}
EOF
    cat >"$work/st/study.json" <<EOF
{"schema": "ffr.study/1", "name": "droop-sweep", "variants": [{"name": "open", "scenario": "s.json"}],
 "sweep": {"axes": [{"name": "r_pu", "grid": ["/turbine_parameter_sets/steam_reheat_kundur/r_pu"],
                     "values": [0.05, 1e-3]}]}, "shard_size": 2}
EOF
    expect 1 "^error: .*study\.json: case 1, variant open: ${diverged#^error: }" \
      "$work/out/summary.json" -- study run "$work/st/study.json" -q -o "$work/out"
    ;;
  *) echo "unknown case $name"; exit 2 ;;
esac
exit $status
