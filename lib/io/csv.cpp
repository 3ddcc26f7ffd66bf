#include "io/csv.hpp"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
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

namespace {

// printf's "%.10g" of v through libstdc++'s precision path (exact, but several hundred
// instructions a number).
void append_general10_exact(std::string& out, double v) {
  char b[32];
  const auto r = std::to_chars(b, b + sizeof(b), v, std::chars_format::general, 10);
  out.append(b, r.ptr);
}

}  // namespace

// The fast path. With E the decimal exponent of |v| and k = 9 - E, q = |v| 10^k lies in
// [1e9, 1e10) and its rounding to an integer N gives the 10 significant digits. For |k| <= 22,
// 10^|k| is exact in a double, so q is |v| times or divided by an exact number, correctly
// rounded: |q - |v| 10^k| <= 1e10 2^-53 < 1.2e-6. Where q's fraction is more than 4e-6 from 1/2
// the rounding of q is therefore the rounding of the exact value; otherwise (a tie or close to
// one), and for |k| > 22 (|v| below 1e-13 or above 1e31, where no table holds values), the
// exact path. tests/io/csv_format_test.cpp checks the text against snprintf's "%.10g" on a
// million values.
void append_number(std::string& out, double v) {
  if (!std::isfinite(v)) {
    throw NumericalError("got " + format_number(v) +
                         " in a table; refusing to write a non-finite number (a numerical "
                         "failure upstream produced it)");
  }
  if (v == 0.0) {
    out += std::signbit(v) ? "-0" : "0";
    return;
  }
  static constexpr double kPow10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                      1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                      1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
  const double a = std::fabs(v);
  int e = static_cast<int>(std::floor(std::log10(a)));
  double q = 0.0;
  for (int attempt = 0;; ++attempt) {  // log10 may be off by one next to a power of ten
    const int k = 9 - e;
    if (k > 22 || k < -22 || attempt == 3) {
      append_general10_exact(out, v);
      return;
    }
    q = k >= 0 ? a * kPow10[k] : a / kPow10[-k];
    if (q >= 1e10) {
      ++e;
    } else if (q < 1e9) {
      --e;
    } else {
      break;
    }
  }
  const double whole = std::floor(q);
  const double fraction = q - whole;
  if (std::fabs(fraction - 0.5) < 4e-6) {
    append_general10_exact(out, v);
    return;
  }
  auto n = static_cast<std::uint64_t>(whole) + (fraction > 0.5 ? 1 : 0);
  if (n == 10000000000ULL) {  // 9999999999.5 and above: one decade higher
    n = 1000000000ULL;
    ++e;
  }
  char d[10];
  for (int i = 9; i >= 0; --i) {
    d[i] = static_cast<char>('0' + n % 10);
    n /= 10;
  }
  int nd = 10;
  while (nd > 1 && d[nd - 1] == '0') --nd;
  char b[40];
  char* p = b;
  if (v < 0) *p++ = '-';
  if (e >= -4 && e < 10) {  // %g's fixed notation
    if (e >= 0) {
      for (int i = 0; i <= e; ++i) *p++ = i < nd ? d[i] : '0';
      if (nd > e + 1) {
        *p++ = '.';
        for (int i = e + 1; i < nd; ++i) *p++ = d[i];
      }
    } else {
      *p++ = '0';
      *p++ = '.';
      for (int i = 0; i < -e - 1; ++i) *p++ = '0';
      for (int i = 0; i < nd; ++i) *p++ = d[i];
    }
  } else {  // scientific, the exponent with at least two digits
    *p++ = d[0];
    if (nd > 1) {
      *p++ = '.';
      for (int i = 1; i < nd; ++i) *p++ = d[i];
    }
    *p++ = 'e';
    *p++ = e < 0 ? '-' : '+';
    const int x = e < 0 ? -e : e;
    if (x < 10) *p++ = '0';
    p = std::to_chars(p, b + sizeof(b), x).ptr;
  }
  out.append(b, p);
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
