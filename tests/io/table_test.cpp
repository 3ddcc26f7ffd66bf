// The output tables' column names (io::column_name_part) and the two forms of a table: CSV text
// and the NumPy .npy file of --timeseries npy. Oracles: the mapping rule written out by hand
// on chosen names, the NEP 1 format read back byte by byte (magic, version, header length,
// 64-byte alignment, the dict), and the doubles' bit patterns.
#include <catch2/catch.hpp>
#include <cstdint>
#include <cstring>
#include <limits>

#include "io/csv.hpp"
#include "io/errors.hpp"

using namespace ffr;

TEST_CASE("column_name_part writes every character but letters, digits and '_' as '_'", "[io][table]") {
  CHECK(io::column_name_part("Central-Eastern") == "Central_Eastern");
  CHECK(io::column_name_part("a.b-c_D9") == "a_b_c_D9");
  CHECK(io::column_name_part("North") == "North");
  CHECK(io::column_name_part("") == "");
  // The longest name whose columns stay MATLAB identifiers: rocof_ + 48 + _hz_per_s = 63.
  CHECK(io::kMaxColumnNamePart == 48);
  CHECK(std::string("rocof_").size() + io::kMaxColumnNamePart + std::string("_hz_per_s").size() ==
        io::kMaxColumnNameLength);
}

TEST_CASE("table_csv and table_npy write the same table, the .npy in full precision", "[io][table]") {
  io::Table t;
  t.names = {"t_s", "df_A_hz", "ptie_A_B_pu"};
  t.values = {0.0, 1.0 / 3.0, -2.5e-7, 0.01, -0.1, 1e300};
  REQUIRE(t.rows() == 2);
  CHECK(io::table_csv(t) ==
        "t_s,df_A_hz,ptie_A_B_pu\n0,0.3333333333,-2.5e-07\n0.01,-0.1,1e+300\n");

  const std::string b = io::table_npy(t);
  REQUIRE(b.size() > 10);
  CHECK(b.compare(0, 6, "\x93NUMPY") == 0);
  CHECK(b[6] == 1);
  CHECK(b[7] == 0);
  const std::size_t len = static_cast<unsigned char>(b[8]) | (static_cast<std::size_t>(static_cast<unsigned char>(b[9])) << 8);
  CHECK((10 + len) % 64 == 0);  // the data start 64-byte aligned
  const std::string header = b.substr(10, len);
  CHECK(header.back() == '\n');
  CHECK(header.rfind("{'descr': [('t_s', '<f8'), ('df_A_hz', '<f8'), ('ptie_A_B_pu', '<f8')], "
                     "'fortran_order': False, 'shape': (2,), }", 0) == 0);
  REQUIRE(b.size() == 10 + len + 8 * t.values.size());
  for (std::size_t i = 0; i < t.values.size(); ++i) {
    std::uint64_t bits = 0, want;
    for (int k = 0; k < 8; ++k)
      bits |= static_cast<std::uint64_t>(static_cast<unsigned char>(b[10 + len + 8 * i + k])) << (8 * k);
    std::memcpy(&want, &t.values[i], 8);
    CHECK(bits == want);  // little-endian float64, row after row: the very same double
  }
}

TEST_CASE("table_npy refuses a non-finite number as table_csv does", "[io][table]") {
  io::Table t;
  t.names = {"t_s", "x"};
  t.values = {0.0, std::numeric_limits<double>::quiet_NaN()};
  CHECK_THROWS_AS(io::table_npy(t), NumericalError);
  CHECK_THROWS_AS(io::table_csv(t), NumericalError);
}
