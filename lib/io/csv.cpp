#include "io/csv.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>

#include "io/errors.hpp"

namespace ffr::io {

void append_number(std::string& out, double v) {
  if (!std::isfinite(v)) {
    throw NumericalError("got " + format_number(v) +
                         " in a table; refusing to write a non-finite number (a numerical "
                         "failure upstream produced it)");
  }
  char b[32];
  const auto r = std::to_chars(b, b + sizeof(b), v, std::chars_format::general, 10);
  out.append(b, r.ptr);
}

std::string uniform_columns_csv(const std::string& header, double dt_s,
                                const std::vector<std::vector<double>>& columns) {
  std::string out = header + "\n";
  const std::size_t rows = columns.empty() ? 0 : columns[0].size();
  char b[32];
  for (std::size_t k = 0; k < rows; ++k) {
    std::snprintf(b, sizeof(b), "%.6g", static_cast<double>(k) * dt_s);
    out += b;
    for (const auto& c : columns) {
      out += ',';
      append_number(out, c[k]);
    }
    out += "\n";
  }
  return out;
}

}  // namespace ffr::io
