#pragma once
/// @file json_matrix.hpp
/// Matrices in JSON are arrays of rows (docs/conventions.md); vectors are flat arrays. Large
/// frozen matrices (the controller's QP data) may instead be stored packed:
///   {"rows": m, "cols": n, "encoding": "base64-f64le-rowmajor", "data": "..."}
/// the IEEE-754 doubles, little-endian, row after row, in base64 (RFC 4648): an exact round trip,
/// a third of the size of decimal text and parsed in a fraction of its time. Large matrices that
/// are mostly zero (the grid's and the prediction model's, whose size would otherwise grow as N²)
/// may be stored by their nonzero entries, in row-major order, each (row, col) at most once:
///   {"rows": m, "cols": n, "encoding": "coo", "row": [i, ...], "col": [j, ...], "value": [v, ...]}
/// (0-based indices; the values decimal, which round-trips exactly). Readers accept every form.
#include <Eigen/Dense>

#include "io/json_reader.hpp"

namespace ffr::io {

Json matrix_to_json(const Eigen::MatrixXd& m);
/// The packed form (non-finite entries allowed: bounds may be infinite).
Json matrix_to_packed_json(const Eigen::MatrixXd& m);
Json vector_to_json(const Eigen::VectorXd& v);
/// The nonzero entries (finite; NaN or ±inf refused).
Json matrix_to_coo_json(const Eigen::MatrixXd& m);
/// Matrices of at least this many entries and at most a third of them nonzero are written as
/// "coo" by matrix_to_compact_json (below it the arrays of rows are small anyway).
inline constexpr long long kCompactMinEntries = 4096;
/// The largest "coo" matrix a reader accepts, rows x cols (it is read into a dense matrix:
/// 0.8 GB; a 10000-state model's A is 1e8 entries).
inline constexpr long long kMaxCooEntries = 100000000;
/// Whether matrix_to_compact_json writes m as "coo".
bool stores_as_coo(const Eigen::MatrixXd& m);
/// "coo" when m is large and sparse (above), else `packed` ? the packed form : arrays of rows.
Json matrix_to_compact_json(const Eigen::MatrixXd& m, bool packed = false);

/// Reads an array of `rows` arrays of `cols` finite numbers (rows/cols < 0: any size, but
/// every row the same length). Throws InputError naming the element that is wrong.
/// A packed matrix is accepted too; `allow_infinite` admits ±inf entries in it (never NaN).
Eigen::MatrixXd matrix_from_json(const JsonView& view, Eigen::Index rows = -1,
                                 Eigen::Index cols = -1, bool allow_infinite = false);

/// The matrices of a binary sidecar (controller.json's QP, docs/controller.md "The binary
/// sidecar"): the same doubles, little-endian, row after row, in one file beside the JSON,
/// which holds for each matrix only
///   {"rows": m, "cols": n, "encoding": "f64le-rowmajor", "offset_bytes": k}
/// (k a multiple of 8). `bytes` is the sidecar's content, `file` its name for messages.
struct MatrixSidecar {
  const std::string* bytes = nullptr;
  std::string file;
};
/// Appends m's bytes to `sidecar` and returns its JSON reference (NaN refused, as packed).
Json matrix_to_sidecar_json(const Eigen::MatrixXd& m, std::string& sidecar);
/// Reads a matrix that is either in the JSON (any form matrix_from_json takes) or, when it is a
/// sidecar reference, from `sidecar` (null: a reference is refused).
Eigen::MatrixXd matrix_from_json_or_sidecar(const JsonView& view, const MatrixSidecar* sidecar,
                                            Eigen::Index rows = -1, Eigen::Index cols = -1,
                                            bool allow_infinite = false);
Eigen::VectorXd vector_from_json(const JsonView& view, Eigen::Index size = -1);

}  // namespace ffr::io
