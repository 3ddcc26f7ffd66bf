#include "io/csv.hpp"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>

#include "io/errors.hpp"

namespace ffr::io {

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
