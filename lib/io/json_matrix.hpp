#pragma once
/// @file json_matrix.hpp
/// Matrices in JSON are arrays of rows (docs/conventions.md); vectors are flat arrays. Large
/// frozen matrices (the controller's QP data) may instead be stored packed:
///   {"rows": m, "cols": n, "encoding": "base64-f64le-rowmajor", "data": "..."}
/// the IEEE-754 doubles, little-endian, row after row, in base64 (RFC 4648): an exact round trip,
/// a third of the size of decimal text and parsed in a fraction of its time. Readers accept both.
#include <Eigen/Dense>

#include "io/json_reader.hpp"

namespace ffr::io {

Json matrix_to_json(const Eigen::MatrixXd& m);
/// The packed form (non-finite entries allowed: bounds may be infinite).
Json matrix_to_packed_json(const Eigen::MatrixXd& m);
Json vector_to_json(const Eigen::VectorXd& v);

/// Reads an array of `rows` arrays of `cols` finite numbers (rows/cols < 0: any size, but
/// every row the same length). Throws InputError naming the element that is wrong.
/// A packed matrix is accepted too; `allow_infinite` admits ±inf entries in it (never NaN).
Eigen::MatrixXd matrix_from_json(const JsonView& view, Eigen::Index rows = -1,
                                 Eigen::Index cols = -1, bool allow_infinite = false);
Eigen::VectorXd vector_from_json(const JsonView& view, Eigen::Index size = -1);

}  // namespace ffr::io
