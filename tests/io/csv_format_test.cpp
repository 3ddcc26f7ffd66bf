// io::append_number's fast path against its oracle, the C library's printf "%.10g" (the text
// every table has always held): equal character for character on values that cover every branch.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "io/csv.hpp"

namespace {

std::string printf_general10(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}

std::string fast_general10(double v) {
  std::string out;
  ffr::io::append_number(out, v);
  return out;
}

// Counts the values whose text differs from printf's, and keeps the first for the message.
struct Mismatches {
  long count = 0;
  std::string first;
  void check(double v) {
    const std::string want = printf_general10(v), got = fast_general10(v);
    if (want != got && count++ == 0) first = printf_general10(v) + " vs " + got;
  }
};

}  // namespace

TEST_CASE("append_number writes printf's %.10g text for every kind of value", "[io][csv]") {
  Mismatches m;
  // Random bit patterns: every exponent, sign and mantissa (the finite ones).
  std::mt19937_64 rng(20261222);
  for (int i = 0; i < 400000; ++i) {
    const std::uint64_t bits = rng();
    double v;
    std::memcpy(&v, &bits, sizeof v);
    if (std::isfinite(v)) m.check(v);
  }
  // Values of the size tables hold (frequency deviations, powers, times), uniformly in log.
  std::uniform_real_distribution<double> exponent(-12.0, 12.0), sign(-1.0, 1.0);
  for (int i = 0; i < 300000; ++i) m.check(std::copysign(std::pow(10.0, exponent(rng)), sign(rng)));
  // Exact ties at the 11th digit and their neighbours (the exact path), decimals of 10, 11 and
  // 12 digits, and the carries of 9999999999.x.
  std::uniform_int_distribution<std::int64_t> mantissa(1000000000LL, 9999999999LL);
  for (int i = 0; i < 100000; ++i) {
    const double scale = std::pow(10.0, static_cast<int>(exponent(rng)));
    const double tie = (static_cast<double>(mantissa(rng)) + 0.5) * scale;
    m.check(tie);
    m.check(std::nextafter(tie, 0.0));
    m.check(std::nextafter(tie, 1e300));
    m.check(static_cast<double>(mantissa(rng)) * scale);
    m.check((static_cast<double>(mantissa(rng)) * 10 + 7) * scale / 10);
  }
  for (double v : {9999999999.4, 9999999999.5, 9999999999.6, 0.99999999995, 0.999999999951,
                   99999.999995, 1e-4, 9.9999999995e-5, 1e-5, 1e10, 9999999999.0, 1e9, 0.5, 1.0,
                   -1.0, 123456789012.0, 1.5e-300, std::numeric_limits<double>::denorm_min(),
                   std::numeric_limits<double>::max(), std::numeric_limits<double>::min(), -0.0,
                   0.0, 0.1, 0.2, 0.3, 2.5e-5, 1.0 / 3.0, -2.0 / 3.0})
    m.check(v);
  INFO("first mismatch (printf vs fast): " << m.first);
  CHECK(m.count == 0);
}
