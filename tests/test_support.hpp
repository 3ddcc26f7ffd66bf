#pragma once
// Helpers shared by the tests: paths of the committed configs and small grids built in code.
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

}  // namespace ffr::test
