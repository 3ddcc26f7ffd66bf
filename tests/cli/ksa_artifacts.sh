#!/usr/bin/env bash
# ksa_artifacts.sh FFR SOURCE_DIR WORK_DIR: a copy of configs/ in WORK_DIR with the design
# artifacts the closed-loop scenarios name (WORK_DIR/results/ksa/...), made by the pipeline as
# results/Makefile makes them, so that every committed scenario can be run by the tests.
set -eu
ffr=$1; src=$2; work=$3
rm -rf "$work"; mkdir -p "$work/results/ksa"
cp -r "$src/configs" "$work/configs"
out=$work/results/ksa; cfg=$work/configs
"$ffr" reduce-model "$cfg/ksa-2030.json" -q -o "$out/reduced.json"
"$ffr" design-primary "$cfg/ksa-2030.json" --settings "$cfg/primary/ksa-2030.json" -q -o "$out/primary.json"
"$ffr" design-primary "$cfg/ksa-2030.json" --settings "$cfg/primary/ksa-2030-ufls.json" -q -o "$out/primary-ufls.json"
dc() { "$ffr" design-controller --reduced "$out/reduced.json" --primary "$out/$1" --mpc "$cfg/mpc/$2" -q -o "$out/$3" ${4:-}; }
dc primary.json ksa-2030.json controller.json
dc primary-ufls.json ksa-2030.json controller-ufls.json --no-reference-solve
dc primary-ufls.json ksa-2030-wide-band.json controller-ufls-wide.json --no-reference-solve
dc primary-ufls.json ksa-2030-no-primary.json controller-no-primary.json --no-reference-solve
