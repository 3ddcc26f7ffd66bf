cmake_minimum_required(VERSION 3.20)
project(ffr VERSION 0.1.0 LANGUAGES C CXX)

option(FFR_BUILD_TESTS "Build the test suite" ON)
option(FFR_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" OFF)
option(FFR_SANITIZE "Build every target with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(FFR_BUILD_BENCH "Build the benchmark programs in bench/ (the bench target)" ON)
option(FFR_FUZZ "Build the libFuzzer targets in fuzz/ (clang++; sanitized libraries)" OFF)
option(FFR_PRECOMPILED_HEADERS "Precompile Eigen and nlohmann-json (and Catch2 for the tests)" ON)
option(FFR_UNITY_BUILD "Compile each library's sources as a few unity files (build time)" ON)
if(FFR_UNITY_BUILD AND NOT DEFINED CMAKE_UNITY_BUILD)
  set(CMAKE_UNITY_BUILD ON)
  if(NOT DEFINED CMAKE_UNITY_BUILD_BATCH_SIZE)
    set(CMAKE_UNITY_BUILD_BATCH_SIZE 16)
  endif()
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(SUNDIALS 6.0 REQUIRED)
find_package(CLI11 2.1 REQUIRED)
list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
find_package(SLICOT REQUIRED)
find_package(Threads REQUIRED)

add_library(ffr_warnings INTERFACE)
target_compile_options(ffr_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow)
if(FFR_WARNINGS_AS_ERRORS)
  target_compile_options(ffr_warnings INTERFACE -Werror)
endif()

# Sanitizer build (scripts/sanitize.sh): every target, ours and the tests, compiled and linked with
# ASan + UBSan; any UBSan report aborts (no recovery), so a report fails the test that made it.
if(FFR_SANITIZE)
  set(FFR_SANITIZE_FLAGS -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_compile_options(${FFR_SANITIZE_FLAGS})
  add_link_options(${FFR_SANITIZE_FLAGS})
endif()
if(FFR_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "FFR_FUZZ=ON needs clang++ (libFuzzer); got ${CMAKE_CXX_COMPILER_ID} "
                        "${CMAKE_CXX_COMPILER}. Configure a fresh build folder with "
                        "-DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang, or run scripts/fuzz.sh.")
  endif()
  # Every library is instrumented for coverage and checked by ASan and UBSan (a UBSan report
  # aborts, so libFuzzer keeps the input); the targets link libFuzzer itself (fuzz/).
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# ffr_use_pch(target owner headers...): precompiled headers, built once by `owner` and reused by
# every target of its kind: the libraries (Eigen, nlohmann-json) and the tests (also Catch2);
# docs/architecture.md gives the measured figures.
function(ffr_use_pch target owner)
  if(NOT FFR_PRECOMPILED_HEADERS)
    return()
  endif()
  if(target STREQUAL owner)
    target_precompile_headers(${target} PRIVATE ${ARGN})
  else()
    target_precompile_headers(${target} REUSE_FROM ${owner})
  endif()
endfunction()
set(FFR_PCH_LIB <algorithm> <cmath> <functional> <map> <memory> <string> <vector> <Eigen/Dense>
    <nlohmann/json.hpp>)

# --- Python module (issue 19; python/, docs/python.md) ----------------------------------------
# Built when pybind11 (Debian pybind11-dev) and Python 3's headers (python3-dev) are found; then
# the static libraries (lib/, below) are compiled position-independent, as a shared module needs;
# the programs and the tests are not (their precompiled headers would not match). Not in a
# sanitizer or fuzzing build: an ASan-built module only loads into a python3 run with the ASan
# runtime preloaded (docs/hardening.md §2).
option(FFR_PYTHON "Build the Python module ffr when pybind11 is found" ON)
set(FFR_PYTHON_MODULE OFF)
if(FFR_PYTHON AND (FFR_SANITIZE OR FFR_FUZZ))
  message(STATUS "Python module ffr: not built in a sanitizer or fuzzing build (docs/hardening.md §2)")
elseif(FFR_PYTHON)
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)  # Debian's, with numpy (not a pyenv shim on PATH)
  endif()
  find_package(Python3 COMPONENTS Interpreter Development.Module QUIET)
  if(Python3_FOUND)
    find_package(pybind11 CONFIG QUIET)
  endif()
  if(Python3_FOUND AND pybind11_FOUND)
    set(FFR_PYTHON_MODULE ON)
    message(STATUS "Python module ffr: built into build/python (pybind11 ${pybind11_VERSION}, Python ${Python3_VERSION})")
  else()
    message(STATUS "Python module ffr: not built (needs pybind11-dev, python3-pybind11 and python3-dev: bash scripts/setup.sh)")
  endif()
endif()
# --- end Python module ---------------------------------------------------------------------

configure_file(lib/version.hpp.in ${CMAKE_BINARY_DIR}/generated/ffr/version.hpp @ONLY)

if(FFR_PYTHON_MODULE)
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)  # the libraries only (the Python module links them)
endif()
add_subdirectory(lib)
unset(CMAKE_POSITION_INDEPENDENT_CODE)
add_subdirectory(tools)
if(FFR_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(FFR_FUZZ)
  add_subdirectory(fuzz)
endif()
if(FFR_PYTHON_MODULE)
  add_subdirectory(python)
endif()

include(cmake/install.cmake)

# The tests need Catch2 (Debian catch2; scripts/setup.sh installs it, not --runtime): without it
# the tree builds (ffr, ffr-run, the libraries), and says that it has no tests.
if(FFR_BUILD_TESTS)
  find_package(Catch2 2.13 QUIET)
  if(Catch2_FOUND)
    enable_testing()
    add_subdirectory(tests)
  else()
    message(WARNING "Catch2 2.13 (Debian catch2) not found: the test suite is not built "
                    "(install it with `bash scripts/setup.sh`, or configure with -DFFR_BUILD_TESTS=OFF)")
  endif()
endif()
