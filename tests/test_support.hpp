#pragma once
// Helpers shared by the tests: paths of the committed configs and small grids built in code.
#include <string>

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

}  // namespace ffr::test
