#!/usr/bin/env bash
# sanitize.sh [BUILD_DIR]: the whole test suite under AddressSanitizer + UndefinedBehaviorSanitizer.
# Configures BUILD_DIR (default build-asan) with -DFFR_SANITIZE=ON at -O1 with debug info, builds
# with -j2 and runs every ctest test. Any ASan, LSan or UBSan report makes the process that hit
# it exit non-zero, so the test fails (halt_on_error, no UBSan recovery, leaks checked at exit).
# The Ipopt/active-set agreement test runs 5 of each case's 50 vectors (FFR_TEST_AGREEMENT_VECTORS):
# Ipopt under ASan is ~10x slower, and the full 200 are checked by the normal build.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build-asan}
supp=$PWD/scripts/sanitizer-suppressions
cmake -S . -B "$build" -DFFR_SANITIZE=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g"
cmake --build "$build" -j2
export ASAN_OPTIONS="halt_on_error=1:detect_leaks=1:abort_on_error=0:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:suppressions=$supp/ubsan.supp"
export LSAN_OPTIONS="suppressions=$supp/lsan.supp:print_suppressions=0"
export FFR_TEST_AGREEMENT_VECTORS=${FFR_TEST_AGREEMENT_VECTORS:-5}
ctest --test-dir "$build" --output-on-failure -j2
