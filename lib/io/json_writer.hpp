#pragma once
/// @file json_writer.hpp
/// The one way ffr writes a JSON artifact: every number is checked to be finite first. JSON has
/// no NaN or infinity (nlohmann would write `null`), and a non-finite number in an artifact is a
/// numerical failure upstream, so it is refused with the file and the JSON pointer:
///
///   out/metrics.json: /regions/0/min_deviation_hz: got NaN; refusing to write a non-finite number ...
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "io/json_reader.hpp"

namespace ffr::io {

/// The JSON pointer of the first non-finite number in `doc` (depth first, in document order),
/// or an empty optional if every number is finite.
std::optional<std::string> first_non_finite(const Json& doc);

/// `doc` dumped with `indent` and a final newline. Throws NumericalError naming `path` and the
/// JSON pointer of the first non-finite number.
std::string checked_json_text(const std::string& path, const Json& doc, int indent);

/// checked_json_text, then write_file_atomic: a refused document writes nothing.
void write_json_atomic(const std::string& path, const Json& doc, int indent = 1);

/// A top-level member of a document that is a matrix, written as io::matrix_to_compact_json
/// writes it (an array of rows, or its nonzero entries when it is large and mostly zero).
struct MatrixMember {
  const char* key;
  const Eigen::MatrixXd* matrix;
};
/// The text write_json_atomic writes for `doc` with each of `matrices` added as its key's
/// io::matrix_to_compact_json, byte for byte, without building those arrays as JSON
/// values: a model of 3000 states has 9e6 entries in A alone, whose DOM took 0.6 GB and most
/// of build-model's time. The same refusal of a non-finite number, naming its pointer (the
/// first in the document's key order). `doc` must be an object without the matrices' keys.
std::string checked_json_text_with_matrices(const std::string& path, const Json& doc,
                                            const std::vector<MatrixMember>& matrices,
                                            int indent = 1);

/// Runs `make` (which builds the text of a table for `path`) and, if it throws NumericalError
/// (a non-finite number refused by append_number), rethrows it prefixed with `path`.
template <class Make>
std::string checked_table_text(const std::string& path, Make&& make) {
  try {
    return make();
  } catch (const NumericalError& e) {
    throw NumericalError(path + ": " + e.what());
  }
}

}  // namespace ffr::io
