#pragma once
/// @file json_matrix.hpp
/// Matrices in JSON are arrays of rows (DESIGN.md, Conventions); vectors are flat arrays.
#include <Eigen/Dense>

#include "io/json_reader.hpp"

namespace ffr::io {

Json matrix_to_json(const Eigen::MatrixXd& m);
Json vector_to_json(const Eigen::VectorXd& v);

/// Reads an array of `rows` arrays of `cols` finite numbers (rows/cols < 0: any size, but
/// every row the same length). Throws InputError naming the element that is wrong.
Eigen::MatrixXd matrix_from_json(const JsonView& view, Eigen::Index rows = -1,
                                 Eigen::Index cols = -1);
Eigen::VectorXd vector_from_json(const JsonView& view, Eigen::Index size = -1);

}  // namespace ffr::io
