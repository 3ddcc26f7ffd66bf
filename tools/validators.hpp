#pragma once
// Command-line validators shared by the subcommands.
#include <CLI/CLI.hpp>
#include <cmath>
#include <string>

namespace ffr::tools {

/// A finite number > 0 (CLI11's PositiveNumber lets NaN through).
inline CLI::Validator positive_finite() {
  return CLI::Validator(
      [](std::string& s) -> std::string {
        try {
          std::size_t used = 0;
          const double v = std::stod(s, &used);
          if (used == s.size() && std::isfinite(v) && v > 0.0) return "";
        } catch (...) {
        }
        return "got " + s + "; expected a finite number > 0";
      },
      "POSITIVE");
}

/// A finite number >= 0.
inline CLI::Validator nonnegative_finite() {
  return CLI::Validator(
      [](std::string& s) -> std::string {
        try {
          std::size_t used = 0;
          const double v = std::stod(s, &used);
          if (used == s.size() && std::isfinite(v) && v >= 0.0) return "";
        } catch (...) {
        }
        return "got " + s + "; expected a finite number >= 0";
      },
      "NONNEGATIVE");
}

}  // namespace ffr::tools
