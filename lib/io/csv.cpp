#include "io/csv.hpp"

#include <cstdio>

namespace ffr::io {

std::string uniform_columns_csv(const std::string& header, double dt_s,
                                const std::vector<std::vector<double>>& columns) {
  std::string out = header + "\n";
  const std::size_t rows = columns.empty() ? 0 : columns[0].size();
  char b[32];
  for (std::size_t k = 0; k < rows; ++k) {
    std::snprintf(b, sizeof(b), "%.6g", static_cast<double>(k) * dt_s);
    out += b;
    for (const auto& c : columns) {
      std::snprintf(b, sizeof(b), ",%.10g", c[k]);
      out += b;
    }
    out += "\n";
  }
  return out;
}

}  // namespace ffr::io
