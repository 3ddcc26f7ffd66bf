#pragma once
/// @file errors.hpp
/// The two error channels of ffr (see docs/conventions.md, "Exit codes").
///  - InputError: bad usage or bad input (a file, a JSON pointer, a value, what was expected).
///    The command line maps it to exit code 2.
///  - NumericalError: a numerical or runtime failure (an integrator that stops, a singular
///    system). Exit code 1.
/// Both carry a complete one-line message; callers print what() as is.
#include <stdexcept>
#include <string>

namespace ffr {

class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(message) {}
};

class NumericalError : public std::runtime_error {
 public:
  explicit NumericalError(const std::string& message) : std::runtime_error(message) {}
};

/// A failure of the environment (a file that cannot be written or renamed). Exit code 1.
class RuntimeError : public std::runtime_error {
 public:
  explicit RuntimeError(const std::string& message) : std::runtime_error(message) {}
};

/// Formats a number the way error messages and tables show it: shortest round-trip form.
std::string format_number(double value);

}  // namespace ffr
