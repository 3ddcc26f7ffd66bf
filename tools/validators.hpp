#pragma once
// Command-line validators shared by the subcommands.
#include <CLI/CLI.hpp>
#include <cmath>
#include <string>

namespace ffr::tools {

/// A finite number accepted by `ok` (CLI11's PositiveNumber lets NaN through).
template <class Predicate>
CLI::Validator finite_number(Predicate ok, const std::string& expected, const std::string& name) {
  return CLI::Validator(
      [ok, expected](std::string& s) -> std::string {
        try {
          std::size_t used = 0;
          const double v = std::stod(s, &used);
          if (used == s.size() && std::isfinite(v) && ok(v)) return "";
        } catch (...) {
        }
        return "got " + s + "; expected " + expected;
      },
      name);
}

inline CLI::Validator positive_finite() {
  return finite_number([](double v) { return v > 0.0; }, "a finite number > 0", "POSITIVE");
}

inline CLI::Validator nonnegative_finite() {
  return finite_number([](double v) { return v >= 0.0; }, "a finite number >= 0", "NONNEGATIVE");
}

}  // namespace ffr::tools
