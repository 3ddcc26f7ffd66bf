#pragma once
// Helpers shared by the tests: paths of the committed configs and small grids built in code.
#include <Eigen/Core>
#include <fstream>
#include <sstream>
#include <string>

#include "io/atomic_write.hpp"
#include "io/hash.hpp"
#include "io/json_reader.hpp"
#include "model/grid.hpp"

namespace ffr::test {

inline std::string source_path(const std::string& relative) {
  return std::string(FFR_SOURCE_DIR) + "/" + relative;
}

inline model::Grid load_config(const std::string& name) {
  return model::load_grid(source_path("configs/" + name));
}

/// Parses grid JSON text (origin "test-grid").
inline model::Grid grid_from_text(const std::string& text) {
  return model::parse_grid(io::parse_json_text(text, "test-grid"), "test-grid");
}

/// The bytes of a file ("" if it cannot be read).
inline std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Writes an artifact made in memory to `path` as the commands write it, and records the file
/// and its hash in the artifact, as its reader would: for the tests whose scenario files name
/// artifacts (the runner checks the hashes recorded between them).
template <class Artifact>
void write_artifact(const std::string& path, const io::Json& json, Artifact& artifact) {
  const std::string text = json.dump(1);
  io::write_file_atomic(path, text);
  artifact.file = path;
  artifact.hash = io::sha256_hex(text);
}

/// A chain of `blocks` damped oscillators, each coupled to its neighbours (the shape of a ring
/// grid's loop, sparse): the 2 blocks x 2 blocks state matrix, states (position, velocity) per
/// block. For the sparse exponential and the sparse zero-order hold.
inline Eigen::MatrixXd oscillator_chain(int blocks) {
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2 * blocks, 2 * blocks);
  for (int b = 0; b < blocks; ++b) {
    const int i = 2 * b;
    A(i, i + 1) = 1.0;
    A(i + 1, i) = -(20.0 + b % 7);
    A(i + 1, i + 1) = -(2.0 + 0.1 * (b % 5));
    if (b > 0) A(i + 1, i - 2) = 3.0;
    if (b + 1 < blocks) A(i + 1, i + 2) = 3.0;
  }
  return A;
}

}  // namespace ffr::test
