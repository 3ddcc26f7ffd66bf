#!/usr/bin/env bash
# runner_links.sh FFR_RUN: fails if the separate runner links a design-time library (NLopt,
# Ipopt and its solvers, SLICOT, LAPACK; libmatio and its HDF5 for ffr export) dynamically or contains one of their symbols or a
# design-time ffr function statically. Prints what it found.
set -u
exe=$1
status=0
deps=$(ldd "$exe") || { echo "ldd $exe failed"; exit 1; }
bad=$(printf '%s\n' "$deps" | grep -Ei 'nlopt|ipopt|slicot|lapack|coinmumps|coinhsl|matio|hdf5' || true)
if [ -n "$bad" ]; then echo "ffr-run links design-time libraries:"; echo "$bad"; status=1; fi
syms=$(nm -C "$exe" | grep -E 'nlopt_|Ipopt::|Mat_VarCreate|ffr::matexport::|\b(sb0[0-9][a-z]{2}|ab0[0-9][a-z]{2}|ab13[a-z]{2}|tb01[a-z]{2})_\b|ffr::(reduce::reduce_model|primary::design_primary|observer::design_kalman_bucy|mpc::design_controller|mpc::condense\(|qp::make_ipopt)' | head -n 5 || true)
if [ -n "$syms" ]; then echo "ffr-run contains design-time code:"; echo "$syms"; status=1; fi
echo "ffr-run links: $(printf '%s\n' "$deps" | awk '{print $1}' | tr '\n' ' ')"
exit $status
