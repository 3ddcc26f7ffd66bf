#include "io/csv.hpp"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>

#include "io/errors.hpp"

namespace ffr::io {

std::string column_name_part(const std::string& name) {
  std::string out = name;
  for (char& c : out) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9');
    if (!ok) c = '_';
  }
  return out;
}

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

std::string table_csv(const Table& t) {
  std::string out;
  for (std::size_t j = 0; j < t.names.size(); ++j) out += (j ? "," : "") + t.names[j];
  out += "\n";
  const std::size_t n = t.names.size(), rows = t.rows();
  out.reserve(out.size() + t.values.size() * 14);
  for (std::size_t k = 0; k < rows; ++k) {
    for (std::size_t j = 0; j < n; ++j) {
      if (j) out += ",";
      append_number(out, t.values[k * n + j]);
    }
    out += "\n";
  }
  return out;
}

std::string table_npy(const Table& t) {
  // The header (NEP 1, format 1.0): magic, version, the header length (uint16 LE) and a Python
  // dict literal padded with spaces and ended by '\n' so that the data start at a multiple of 64.
  std::string dict = "{'descr': [";
  for (std::size_t j = 0; j < t.names.size(); ++j)
    dict += (j ? ", " : "") + ("('" + t.names[j] + "', '<f8')");
  dict += "], 'fortran_order': False, 'shape': (" + std::to_string(t.rows()) + ",), }";
  const std::size_t preamble = 10;  // magic (6) + version (2) + header length (2)
  std::size_t len = dict.size() + 1;
  len += (64 - (preamble + len) % 64) % 64;
  if (len > 65535) {
    throw InputError("a table of " + std::to_string(t.names.size()) +
                     " columns has too long a .npy header; expected at most 65535 bytes");
  }
  dict.append(len - 1 - dict.size(), ' ');
  dict += '\n';
  std::string out = "\x93NUMPY";
  out += static_cast<char>(1);
  out += static_cast<char>(0);
  out += static_cast<char>(len & 0xff);
  out += static_cast<char>((len >> 8) & 0xff);
  out += dict;
  const std::size_t start = out.size();
  out.resize(start + 8 * t.values.size());
  for (std::size_t i = 0; i < t.values.size(); ++i) {
    const double v = t.values[i];
    if (!std::isfinite(v)) {
      throw NumericalError("got " + format_number(v) +
                           " in a table; refusing to write a non-finite number (a numerical "
                           "failure upstream produced it)");
    }
    std::uint64_t bits;
    std::memcpy(&bits, &v, 8);
    for (int b = 0; b < 8; ++b) out[start + 8 * i + b] = static_cast<char>((bits >> (8 * b)) & 0xff);
  }
  return out;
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
