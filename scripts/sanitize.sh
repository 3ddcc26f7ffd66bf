#!/usr/bin/env bash
# sanitize.sh [BUILD_DIR]: the whole test suite under AddressSanitizer + UndefinedBehaviorSanitizer.
# Configures BUILD_DIR (default build-asan) with -DFFR_SANITIZE=ON, builds it with -j2 and runs
# every ctest test. Any ASan, LSan or UBSan report makes the process that hit it exit non-zero,
# so the test fails (halt_on_error, no UBSan recovery, leaks checked at exit). .ci/run runs it
# after the normal build; docs/hardening.md gives its times and the reasons for each choice:
# - clang++ (Debian's clang 14 and libclang-rt-14-dev), not g++: it compiles the instrumented
#   code in two thirds of g++'s time. SANITIZE_CXX / SANITIZE_CC choose another compiler.
# - a unity build (CMAKE_UNITY_BUILD, 8 files a batch): each Eigen and JSON template is
#   instrumented once per batch instead of once per file, half the build time. Names at file
#   scope must therefore not clash between the files of one target (anonymous namespaces too).
# - Ninja: it compiles the objects of a library while the libraries it links are still being
#   built (make waits for each one), so both cores stay busy with the few large unity files.
# - -O1 -g1: line tables for the reports' stack traces, no full debug info; no bench programs.
# - The Ipopt/active-set agreement test runs 5 of each case's 50 vectors
#   (FFR_TEST_AGREEMENT_VECTORS): the full 200 are checked by the normal build. The Slurm test's
#   cancelled study runs 120 s cases instead of 600 s (FFR_TEST_SLURM_CANCEL_S): instrumented,
#   a shard still lasts longer than the normal build's.
# - The tests labelled sanitizer_skip are left out (docs/hardening.md section 2).
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build-asan}
supp=$PWD/scripts/sanitizer-suppressions
t0=$(date +%s)
cmake -S . -B "$build" -G Ninja -DFFR_SANITIZE=ON -DFFR_BUILD_BENCH=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_COMPILER="${SANITIZE_CXX:-clang++}" -DCMAKE_C_COMPILER="${SANITIZE_CC:-clang}" \
  -DCMAKE_UNITY_BUILD=ON -DCMAKE_UNITY_BUILD_BATCH_SIZE=8 \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g1"
cmake --build "$build" -j2
t1=$(date +%s)
export ASAN_OPTIONS="halt_on_error=1:detect_leaks=1:abort_on_error=0:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:suppressions=$supp/ubsan.supp"
export LSAN_OPTIONS="suppressions=$supp/lsan.supp:print_suppressions=0"
export FFR_TEST_AGREEMENT_VECTORS=${FFR_TEST_AGREEMENT_VECTORS:-5}
export FFR_TEST_SLURM_CANCEL_S=${FFR_TEST_SLURM_CANCEL_S:-120.0}
# Tests labelled sanitizer_skip check text, figures or packaging, and every C++ path they run is
# run under ASan by other tests (tests/CMakeLists.txt gives each one's reason); CI's 30 minutes
# are spent on the rest.
ctest --test-dir "$build" --output-on-failure -j2 -LE sanitizer_skip
t2=$(date +%s)
echo "sanitize: build $((t1 - t0)) s, tests $((t2 - t1)) s, every test passed under ASan + UBSan"
