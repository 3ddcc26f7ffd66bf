#pragma once
/// @file json_reader.hpp
/// The one place where JSON is mapped to typed values. A JsonView is a value together with the
/// file it came from and its JSON pointer, so that every complaint names file, pointer, the
/// offending value and what was expected, on one line:
///
///   configs/bad.json: /regions/1/units/0/inertia_h_s: got -2; expected a number > 0 (s)
///
/// Unknown keys are rejected (the key "note" is allowed in every object, for documentation).
#include <initializer_list>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "io/errors.hpp"

namespace ffr::io {

using Json = nlohmann::json;

/// Why `path` cannot be read as an input file, as a phrase that follows the path ("does not
/// exist", "is a FIFO (named pipe)", "cannot be read: Permission denied", "cannot be read: Too
/// many levels of symbolic links", "is a /proc or /sys file ..."), or "" when it is a regular
/// file ffr can open. Nothing is read and nothing that could block is opened.
std::string input_file_problem(const std::string& path);

/// The bytes of an input file. Only a regular file is opened (a FIFO, device, socket or folder
/// is refused before it is opened: a FIFO would block, /dev/zero never ends), and exactly the
/// size stat reports is read. Files of /proc, /sys and the like (regular, but of size 0 until
/// read) are refused. Throws InputError "<path>: <why>" with the system's reason (strerror) when
/// the file cannot be opened or read; `what` ("a JSON file") is what was expected.
std::string read_input_file(const std::string& path, const std::string& what);

/// Reads and parses a JSON file (read_input_file). Throws InputError if the file cannot be read,
/// is empty, is not valid JSON (with the line and column), contains a duplicate key in any
/// object, or contains a number that is not finite (1e999: with its line, column and pointer).
Json parse_json_file(const std::string& path);
/// Same, also returning io::sha256_hex of the file's bytes (the file is read once).
Json parse_json_file(const std::string& path, std::string& hash);

/// Same as parse_json_file for text already in memory; `origin` names it in messages.
Json parse_json_text(const std::string& text, const std::string& origin);

/// An allowed interval for a number; the description is what error messages print.
struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;
  bool hi_open = false;

  static Range any() { return {}; }
  static Range positive() { return {0.0, std::numeric_limits<double>::infinity(), true, false}; }
  static Range nonnegative() {
    return {0.0, std::numeric_limits<double>::infinity(), false, false};
  }
  static Range closed(double a, double b) { return {a, b, false, false}; }
  static Range open_closed(double a, double b) { return {a, b, true, false}; }
  static Range open(double a, double b) { return {a, b, true, true}; }

  bool contains(double v) const;
  std::string describe() const;  ///< e.g. "> 0", "in [0, 1]"
};

/// Values put into a document after it was read (a scenario's grid_set, a study's axes): the
/// pointer of each and where it came from ("s.json: /grid_set/0/value"), so that a complaint
/// about one names its source, not only the file it was put into.
struct Origin {
  std::string pointer;
  std::string source;
};
using Origins = std::vector<Origin>;

/// The note a complaint at `pointer` gets from `origins` ("" if none applies): " (set by S)"
/// when the value at `pointer` (or a value that contains it) was put there from S;
/// " (with P set by S, ...)" when values below `pointer` were (a check of a whole object).
std::string origin_note(const Origins* origins, const std::string& pointer);
/// The origin that covers `pointer` (at it or above it; the closest), or null.
const Origin* find_origin(const Origins* origins, const std::string& pointer);

/// A JSON pointer resolved without exceptions: the value at `pointer` in `doc`, or null if any
/// step does not exist (an object key that is absent, an array index that is not a decimal
/// number below the array's size: "/regions/99999999999999999999" is simply absent) or the
/// pointer is not valid RFC 6901 (sets *invalid when given).
const Json* find_pointer(const Json& doc, const std::string& pointer, bool* invalid = nullptr);
Json* find_pointer(Json& doc, const std::string& pointer, bool* invalid = nullptr);

class JsonView {
 public:
  JsonView(const Json& value, std::string file, std::string pointer = "",
           const Origins* origins = nullptr);

  const Json& json() const { return *value_; }
  const std::string& file() const { return file_; }
  /// JSON pointer of this value ("" for the root, shown as "/").
  const std::string& pointer() const { return pointer_; }

  bool has(const std::string& key) const;
  /// The member `key`; throws "missing required key" naming what it should be.
  JsonView at(const std::string& key, const std::string& what) const;
  std::optional<JsonView> find(const std::string& key) const;
  /// Element i of an array view.
  JsonView element(std::size_t i) const;
  std::size_t size() const { return value_->size(); }

  /// Requires this value to be an object whose keys are all in `allowed` (plus "note").
  void expect_object(std::initializer_list<const char*> allowed) const;
  void expect_object(const std::vector<std::string>& allowed) const;
  /// Requires this value to be an array; min_size elements at least.
  void expect_array(std::size_t min_size = 0, const std::string& what = "an array") const;

  double number(const std::string& key, Range range, const std::string& unit) const;
  double number_or(const std::string& key, double fallback, Range range,
                   const std::string& unit) const;
  /// This value as a number in range.
  double as_number(Range range, const std::string& unit) const;
  std::string string(const std::string& key, const std::string& what) const;
  std::string string_or(const std::string& key, const std::string& fallback,
                        const std::string& what) const;
  std::string as_string(const std::string& what) const;
  /// The member `key` as a name (is_valid_name): grid, region, tie, unit, scenario, study,
  /// variant and axis names, in every file that carries one.
  std::string name(const std::string& key) const;
  /// This value as a name (is_valid_name).
  std::string as_name() const;
  /// A string that must be one of `choices`.
  std::string choice_or(const std::string& key, const std::string& fallback,
                        const std::vector<std::string>& choices) const;
  bool boolean_or(const std::string& key, bool fallback) const;
  long long integer_or(const std::string& key, long long fallback, long long lo,
                       long long hi) const;

  /// Throws InputError "<file>: <pointer>: got <value>; expected <expected>".
  [[noreturn]] void fail(const std::string& expected) const;
  /// Throws InputError "<file>: <pointer>: <message>" (no value shown).
  [[noreturn]] void fail_message(const std::string& message) const;
  /// origin_note for this view's pointer (for checks that build their own message).
  std::string origin_note() const { return io::origin_note(origins_, pointer_); }
  const Origins* origins() const { return origins_; }

 private:
  const Json* value_;
  std::string file_;
  std::string pointer_;
  const Origins* origins_ = nullptr;
};

/// The rule for every name in ffr's files: 1-64 ASCII letters, digits, '_', '-' or '.'. Names are
/// quoted in messages and used in file names and CSV headers, so no spaces, quotes or control
/// characters.
bool is_valid_name(const std::string& s);
/// What is_valid_name accepts, in words, for messages.
extern const char* const kNameRule;

/// Compact, length-limited rendering of a JSON value for messages.
std::string show_value(const Json& value);

/// Escapes a key for use in a JSON pointer (RFC 6901).
std::string pointer_escape(const std::string& key);

}  // namespace ffr::io
