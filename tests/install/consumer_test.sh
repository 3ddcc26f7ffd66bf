#!/usr/bin/env bash
# consumer_test.sh CMAKE BUILD_DIR SOURCE_DIR WORK LIBDIR CXX GENERATOR MAKE_PROGRAM "FLAGS"
# The installed tree (docs/install.md): `cmake --install BUILD_DIR --prefix WORK/prefix`, then
# tests/install/consumer built against it twice, with find_package(ffr CONFIG) and with
# `pkg-config --cflags --libs ffr-design`, by the tree's compiler with FLAGS (the sanitizer
# flags of a -DFFR_SANITIZE=ON tree, whose libraries need them at link time). Both programs run
# tests/install/step.scenario.json and their numbers are checked by tests/install/oracle.py
# against numpy (Debian's /usr/bin/python3, as the other tests) on the model.json that the
# installed ffr writes.
set -euo pipefail
cmake=$1 build=$2 src=$3 work=$4 libdir=$5 cxx=$6 generator=$7 make_program=$8 flags=$9
here=$src/tests/install
prefix=$work/prefix
rm -rf "$work"
mkdir -p "$work"

step() { echo "consumer_test: $*"; }
fail() { echo "consumer_test: FAILED: $*" >&2; exit 1; }

step "install into $prefix"
"$cmake" --install "$build" --prefix "$prefix" > "$work/install.log" || { cat "$work/install.log"; fail "cmake --install"; }
for f in bin/ffr bin/ffr-run include/ffr/closedloop/closed_loop.hpp include/ffr/version.hpp \
         "$libdir"/cmake/ffr/ffrConfig.cmake "$libdir"/cmake/ffr/ffrConfigVersion.cmake \
         "$libdir"/cmake/ffr/ffrTargets.cmake "$libdir"/cmake/ffr/FindSLICOT.cmake \
         "$libdir"/pkgconfig/ffr-runtime.pc "$libdir"/pkgconfig/ffr-design.pc "$libdir"/pkgconfig/ffr.pc \
         "$libdir"/libffr_closedloop.a "$libdir"/libffr_lti.a; do
  [ -e "$prefix/$f" ] || fail "the install has no $f"
done
[ ! -e "$prefix/include/ffr/lti/slicot_internal.hpp" ] || fail "the private SLICOT header was installed"

step "the installed ffr writes the oracle's model.json"
"$prefix/bin/ffr" build-model "$src/configs/chain3-hydro.json" -o "$work/model.json" > /dev/null

step "configure and build the consumer with find_package(ffr CONFIG)"
cmake_args=(-S "$here/consumer" -B "$work/cmake-build" -G "$generator" -DCMAKE_CXX_COMPILER="$cxx"
            -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF
            -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_EXE_LINKER_FLAGS="$flags")
if [ -n "$make_program" ]; then cmake_args+=(-DCMAKE_MAKE_PROGRAM="$make_program"); fi
"$cmake" "${cmake_args[@]}" > "$work/configure.log" 2>&1 || { cat "$work/configure.log"; fail "configure"; }
found=$(sed -n 's/^ffr_DIR:PATH=//p' "$work/cmake-build/CMakeCache.txt")
[ "$found" = "$prefix/$libdir/cmake/ffr" ] || fail "find_package found ffr in '$found', not in $prefix/$libdir/cmake/ffr"
"$cmake" --build "$work/cmake-build" > "$work/build.log" 2>&1 || { cat "$work/build.log"; fail "build"; }

step "build the consumer with pkg-config"
export PKG_CONFIG_PATH=$prefix/$libdir/pkgconfig
# The run-time set links no design dependency (docs/architecture.md); every file has the version.
runtime_libs=$(pkg-config --libs ffr-runtime)
case "$runtime_libs" in *slicot* | *nlopt* | *ipopt* | *lapack* | *ffr_lti* | *ffr_mpc*)
  fail "pkg-config --libs ffr-runtime names a design library: $runtime_libs" ;;
esac
version=$("$prefix/bin/ffr" --version | awk '{print $2}')
for pc in ffr-runtime ffr-design ffr; do
  [ "$(pkg-config --modversion $pc)" = "$version" ] || fail "$pc.pc has version $(pkg-config --modversion $pc), ffr --version $version"
done
# shellcheck disable=SC2046,SC2086  # the flags are words
$cxx $flags "$here/consumer/main.cpp" $(pkg-config --cflags --libs ffr-design) -o "$work/pkgconfig-consumer" \
  > "$work/pkgconfig.log" 2>&1 || { cat "$work/pkgconfig.log"; pkg-config --cflags --libs ffr-design; fail "pkg-config build"; }

step "run both and check them"
"$work/cmake-build/ffr_consumer" "$here/step.scenario.json" > "$work/cmake.out"
"$work/pkgconfig-consumer" "$here/step.scenario.json" > "$work/pkgconfig.out"
/usr/bin/python3 "$here/oracle.py" "$work/model.json" "$here/step.scenario.json" "$work/cmake.out" "$work/pkgconfig.out"
