#!/usr/bin/env bash
# figure_inputs.sh FFR WORK OUT: the folder results/Makefile fills for the figures (OUT, laid out
# as results/ksa), made from the fixture's copy of configs/ and design artifacts (WORK, by
# ksa_artifacts.sh): the model, both primary designs and the reduction with their responses,
# every run folder a figure reads and the damping sweep; and a Monte Carlo study of 3 cases (the
# figure of `make -C results monte-carlo`).
set -eu
ffr=$1; work=$2; out=$3
cfg=$work/configs; art=$work/results/ksa
rm -rf "$out"; mkdir -p "$out/runs"
"$ffr" build-model "$cfg/ksa-2030.json" -q -o "$out/model-2030.json"
"$ffr" design-primary "$cfg/ksa-2030.json" --settings "$cfg/primary/ksa-2030.json" -q \
  -o "$out/primary.json" --responses "$out/primary-responses.csv"
"$ffr" design-primary "$cfg/ksa-2030.json" --settings "$cfg/primary/ksa-2030-ufls.json" -q \
  -o "$out/primary-ufls.json" --responses "$out/primary-ufls-responses.csv"
"$ffr" reduce-model "$cfg/ksa-2030.json" -q -o "$out/reduced.json" --responses "$out/responses"
cp "$art/controller-ufls.json" "$art/controller-no-primary.json" "$out/"
"$ffr" simulate "$cfg/scenarios/fig2-ksa-2030.json" -q -o "$out/fig2-2030"
"$ffr" simulate "$cfg/scenarios/fig2-ksa-pre-res.json" -q -o "$out/fig2-pre-res"
for s in s4-central s5-central-no-primary s6-damping-0.6 s6-damping-0.7 s6-damping-0.8 \
         s4-central-deadband s4-central-handover \
         s6-damping-0.9 s6-damping-1.0 s7-multi-area s8-pseudorandom; do
  "$ffr" simulate "$cfg/scenarios/$s.json" -q -o "$out/runs/$s"
done
"$ffr" study run "$cfg/studies/damping-sweep.json" -q -o "$out/damping-sweep"
sed 's|"count": [0-9]*|"count": 3|' "$cfg/studies/monte-carlo.json" > "$cfg/studies/mc-figures.json"
"$ffr" study run "$cfg/studies/mc-figures.json" -q -o "$out/monte-carlo"
