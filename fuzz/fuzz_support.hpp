#pragma once
/// @file fuzz_support.hpp
/// What every fuzz target shares (docs/fuzzing.md): the loaders take file paths, so the input
/// bytes are written to a per-process file and the loader is called on it. The loader may
/// return or throw one of ffr's three error types; anything else escaping it, and any NaN
/// found in the loaded object, aborts (libFuzzer then saves the input as a crash).
#include <Eigen/Dense>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>

#include "io/errors.hpp"

namespace ffr::fuzz {

/// The folder of valid files that documents with references (scenarios, studies) resolve
/// against: $FFR_FUZZ_FIXTURES, else the one scripts/fuzz.sh fills in the build folder.
inline std::string fixtures_dir() {
  if (const char* env = std::getenv("FFR_FUZZ_FIXTURES"); env && *env) return env;
  return FFR_FUZZ_DEFAULT_FIXTURES;
}

/// Writes the input to `<folder>/fuzz-input-<pid>.json` (folder created if missing) and
/// returns the path; the file is removed at exit.
inline const std::string& write_input(const std::uint8_t* data, std::size_t size,
                                      const std::string& folder) {
  static std::string path;
  if (path.empty()) {
    std::filesystem::create_directories(folder);
    path = folder + "/fuzz-input-" + std::to_string(::getpid()) + ".json";
    std::atexit([] { std::remove(path.c_str()); });
  }
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  out.close();
  if (!out) {
    std::fprintf(stderr, "fuzz: cannot write %s\n", path.c_str());
    std::abort();
  }
  return path;
}

/// A loaded object holds a NaN: a loader bug (every number must be validated).
[[noreturn]] inline void nan_found(const char* what) {
  std::fprintf(stderr, "fuzz: NaN accepted into the loaded object: %s\n", what);
  std::abort();
}

inline void check_number(double v, const char* what) {
  if (std::isnan(v)) nan_found(what);
}
template <class Derived>
void check_matrix(const Eigen::DenseBase<Derived>& m, const char* what) {
  if (m.hasNaN()) nan_found(what);
}
template <class Container>
void check_numbers(const Container& values, const char* what) {
  for (double v : values) check_number(v, what);
}

/// ffr's messages are one line (tools print what() as is): a line break in one is a bug.
inline void check_one_line(const std::exception& e) {
  const std::string what = e.what();
  if (what.find_first_of("\n\r") != std::string::npos) {
    std::fprintf(stderr, "fuzz: error message is not one line: %s\n", what.c_str());
    std::abort();
  }
}

/// Calls `load` and accepts only a return or ffr's error types (with a one-line message).
template <class F>
int run(F&& load) {
  try {
    load();
  } catch (const InputError& e) {
    check_one_line(e);
  } catch (const NumericalError& e) {
    check_one_line(e);
  } catch (const RuntimeError& e) {
    check_one_line(e);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz: unexpected exception escaped the loader: %s\n", e.what());
    std::abort();
  } catch (...) {
    std::fprintf(stderr, "fuzz: unexpected non-std exception escaped the loader\n");
    std::abort();
  }
  return 0;
}

}  // namespace ffr::fuzz
