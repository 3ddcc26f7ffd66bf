// The writers refuse non-finite numbers: JSON artifacts (with the JSON pointer), CSV tables
// (with the file, via checked_table_text) and packed matrices (NaN; infinity is a QP bound).
// Oracles: the exact messages, and the file system (nothing written).
#include "io/json_writer.hpp"

#include <catch2/catch.hpp>
#include <unistd.h>
#include <cmath>
#include <cstring>
#include <cstdint>
#include <filesystem>
#include <limits>

#include "io/csv.hpp"
#include "io/json_matrix.hpp"

using namespace ffr;
using namespace ffr::io;

namespace {
const double kNotANumber = std::numeric_limits<double>::quiet_NaN();
const double kInfinity = std::numeric_limits<double>::infinity();
}  // namespace

TEST_CASE("a JSON document with a non-finite number is refused with its pointer",
          "[io][writer]") {
  Json doc = {{"a", {{"b", Json::array({1.0, 2.0, kNotANumber})}}}, {"c/d", -kInfinity}};
  CHECK(first_non_finite(doc) == std::optional<std::string>("/a/b/2"));
  REQUIRE_THROWS_WITH(checked_json_text("out/x.json", doc, 1),
                      "out/x.json: /a/b/2: got NaN; refusing to write a non-finite number (a "
                      "numerical failure upstream produced it; nothing was written)");
  doc["a"]["b"][2] = 3.0;
  // RFC 6901 escaping of "/" in a key.
  REQUIRE_THROWS_WITH(checked_json_text("x.json", doc, 1),
                      Catch::StartsWith("x.json: /c~1d: got -Infinity; refusing"));
  doc["c/d"] = 0.5;
  CHECK_FALSE(first_non_finite(doc).has_value());
  CHECK(checked_json_text("x.json", doc, -1) == doc.dump() + "\n");
}

TEST_CASE("write_json_atomic writes nothing when it refuses", "[io][writer]") {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("ffr-writer-test-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string path = (dir / "m.json").string();
  REQUIRE_THROWS_AS(write_json_atomic(path, Json{{"min_deviation_hz", kNotANumber}}), NumericalError);
  CHECK_FALSE(fs::exists(path));
  CHECK(fs::is_empty(dir));  // no temporary file left either
  write_json_atomic(path, Json{{"min_deviation_hz", 59.5}});
  CHECK(fs::exists(path));
  fs::remove_all(dir);
}

TEST_CASE("a CSV number that is not finite is refused, the file named by the writer",
          "[io][writer]") {
  std::string out;
  append_number(out, 0.25);
  CHECK(out == "0.25");
  REQUIRE_THROWS_WITH(append_number(out, kNotANumber),
                      "got NaN in a table; refusing to write a non-finite number (a numerical "
                      "failure upstream produced it)");
  REQUIRE_THROWS_AS(append_number(out, kInfinity), NumericalError);
  CHECK(out == "0.25");  // nothing appended
  REQUIRE_THROWS_WITH(
      checked_table_text("run/timeseries.csv",
                         [] { return uniform_columns_csv("t,x", 0.1, {{1.0, kNotANumber}}); }),
      Catch::StartsWith("run/timeseries.csv: got NaN in a table; refusing"));
}

TEST_CASE("packed matrices keep infinite bounds and refuse NaN", "[io][writer]") {
  Eigen::MatrixXd m(2, 2);
  m << 1.0, kInfinity, -kInfinity, 2.0;
  CHECK_NOTHROW(matrix_to_packed_json(m));
  m(1, 0) = kNotANumber;
  REQUIRE_THROWS_WITH(matrix_to_packed_json(m),
                      "a packed matrix has NaN at row 1, column 0; refusing to write it");
  // The array form goes through the document check, which refuses infinity too (row order).
  REQUIRE_THROWS_WITH(checked_json_text("c.json", Json{{"A", matrix_to_json(m)}}, 1),
                      Catch::StartsWith("c.json: /A/0/1: got Infinity"));
  m(0, 1) = 0.0;
  REQUIRE_THROWS_WITH(checked_json_text("c.json", Json{{"A", matrix_to_json(m)}}, 1),
                      Catch::StartsWith("c.json: /A/1/0: got NaN"));
}

// The output tables' column names (io::column_name_part) and the two forms of a table: CSV text
// and the NumPy .npy file of --timeseries npy. Oracles: the mapping rule written out by hand
// on chosen names, the NEP 1 format read back byte by byte (magic, version, header length,
// 64-byte alignment, the dict), and the doubles' bit patterns.
TEST_CASE("column_name_part writes every character but letters, digits and '_' as '_'", "[io][table]") {
  CHECK(io::column_name_part("Central-Eastern") == "Central_Eastern");
  CHECK(io::column_name_part("a.b-c_D9") == "a_b_c_D9");
  CHECK(io::column_name_part("North") == "North");
  CHECK(io::column_name_part("") == "");
  // The longest name whose columns stay MATLAB identifiers: df_ + 45 + _without_ibr_hz = 63.
  CHECK(io::kMaxColumnNamePart == 45);
  CHECK(std::string("df_").size() + io::kMaxColumnNamePart + std::string("_without_ibr_hz").size() ==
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

TEST_CASE("checked_json_text_with_matrices writes what checked_json_text writes, byte for byte",
          "[io][writer]") {
  // Oracle: nlohmann's dump of the same document with the matrices as arrays of rows
  // (matrix_to_compact_json), at every indent; the matrices include the empty shapes, -0, the
  // extremes of the doubles, integral values (which nlohmann writes with ".0") and a large
  // sparse matrix (written by its nonzero entries).
  Eigen::MatrixXd a(2, 3), empty(0, 0), no_cols(2, 0), one(1, 1);
  a << 0.1, -0.0, 1e300, 5e-324, -7.0, 123456789.125;
  one << 2.0;
  Eigen::MatrixXd sparse = Eigen::MatrixXd::Zero(70, 60);
  sparse(0, 0) = 1.5;
  sparse(3, 59) = -2e-300;
  sparse(69, 7) = 0.1;
  REQUIRE(stores_as_coo(sparse));
  Json doc = {{"zeta", {1.5, "x\n"}}, {"Alpha", 3}, {"b", {{"c", true}}}};
  for (int indent : {-1, 0, 1, 2}) {
    Json full = doc;
    full["A"] = matrix_to_json(a);
    full["E"] = matrix_to_json(empty);
    full["N"] = matrix_to_json(no_cols);
    full["one"] = matrix_to_json(one);
    full["S"] = matrix_to_compact_json(sparse);
    INFO("indent " << indent);
    CHECK(checked_json_text_with_matrices(
              "f.json", doc, {{"A", &a}, {"E", &empty}, {"N", &no_cols}, {"one", &one}, {"S", &sparse}},
              indent) ==
          checked_json_text("f.json", full, indent));
  }
}

TEST_CASE("checked_json_text_with_matrices refuses a non-finite entry as checked_json_text does",
          "[io][writer]") {
  // Oracle: checked_json_text's message on the full document; the first non-finite number in
  // key order is named ("B" before "c", and "a" after the upper-case "B").
  Eigen::MatrixXd b = Eigen::MatrixXd::Zero(2, 2);
  b(1, 0) = std::numeric_limits<double>::quiet_NaN();
  for (const Json& doc : {Json{{"c", 1.0}, {"a", std::numeric_limits<double>::infinity()}},
                          Json{{"c", 1.0}, {"a", 2.0}}}) {
    Json full = doc;
    full["B"] = matrix_to_json(b);
    std::string expected, got;
    try {
      (void)checked_json_text("m.json", full, 1);
    } catch (const NumericalError& e) {
      expected = e.what();
    }
    try {
      (void)checked_json_text_with_matrices("m.json", doc, {{"B", &b}}, 1);
    } catch (const NumericalError& e) {
      got = e.what();
    }
    CHECK(!expected.empty());
    CHECK(got == expected);
  }
}

TEST_CASE("a large sparse matrix round-trips by its nonzero entries, exactly", "[io][matrix]") {
  // Oracle: the matrix itself (decimal text round-trips doubles exactly), and the form chosen:
  // nonzero entries only when at least kCompactMinEntries entries and at most a third nonzero.
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(64, 64);
  for (int i = 0; i < 64; ++i) {
    m(i, i) = -1.0 / (i + 3.0);
    if (i + 1 < 64) m(i, i + 1) = std::ldexp(1.0, -1070 + i);  // subnormals too
  }
  const Json j = matrix_to_compact_json(m);
  REQUIRE(j.at("encoding") == "coo");
  CHECK(j.at("value").size() == 127);
  const Json parsed = Json::parse(j.dump());
  const Eigen::MatrixXd back = matrix_from_json(JsonView(parsed, "m.json", "/A"), 64, 64);
  CHECK((back.array() == m.array()).all());
  // Dense or small: as before.
  CHECK(matrix_to_compact_json(Eigen::MatrixXd::Ones(64, 64)).is_array());
  CHECK(matrix_to_compact_json(Eigen::MatrixXd::Identity(60, 60)).is_array());  // 3600 entries
  CHECK(matrix_to_compact_json(Eigen::MatrixXd::Ones(64, 64), true).at("encoding") ==
        "base64-f64le-rowmajor");
}

TEST_CASE("a malformed sparse matrix is refused, naming the element", "[io][matrix]") {
  // Oracle: the messages' pointers and the values they quote.
  auto read = [](const std::string& text) {
    const Json j = Json::parse(text);
    (void)matrix_from_json(JsonView(j, "c.json", "/P"), -1, -1);
  };
  const std::string head = R"({"rows": 2, "cols": 3, "encoding": "coo", )";
  CHECK_NOTHROW(read(head + R"("row": [0, 1], "col": [2, 0], "value": [1.5, -2]})"));
  REQUIRE_THROWS_WITH(read(head + R"("row": [0, 2], "col": [2, 0], "value": [1.5, -2]})"),
                      Catch::Contains("c.json: /P/row/1") && Catch::Contains("is 2; expected a row index in 0..1"));
  REQUIRE_THROWS_WITH(read(head + R"("row": [0, 1], "col": [3, 0], "value": [1.5, -2]})"),
                      Catch::Contains("/P/col/0") && Catch::Contains("expected a column index in 0..2"));
  REQUIRE_THROWS_WITH(read(head + R"("row": [1, 0], "col": [0, 2], "value": [1.5, -2]})"),
                      Catch::Contains("/P/col/1") && Catch::Contains("row-major order, each at most once"));
  REQUIRE_THROWS_WITH(read(head + R"("row": [0, 0], "col": [1, 1], "value": [1.5, -2]})"),
                      Catch::Contains("/P/col/1") && Catch::Contains("row-major order"));
  REQUIRE_THROWS_WITH(read(head + R"("row": [0], "col": [2, 0], "value": [1.5, -2]})"),
                      Catch::Contains("c.json: /P") && Catch::Contains("expected as many of each"));
  REQUIRE_THROWS_WITH(read(head + R"("row": [0.5], "col": [2], "value": [1.5]})"),
                      Catch::Contains("/P/row/0") && Catch::Contains("a row index (an integer)"));
  REQUIRE_THROWS_WITH(read(head + R"("row": [0], "col": [2], "value": ["x"]})"),
                      Catch::Contains("/P/value/0"));
  REQUIRE_THROWS_WITH(read(head + R"("row": [0], "col": [2], "value": [1], "extra": 1})"),
                      Catch::Contains("extra"));
  CHECK_NOTHROW(read(head + R"("row": [], "col": [], "value": []})"));  // all zero: valid
}

TEST_CASE("a sparse matrix larger than the readers' limit is refused before it is allocated",
          "[io][matrix]") {
  // Oracle: the limit kMaxCooEntries (rows x cols) and the message naming the matrix.
  const Json j = Json::parse(R"({"rows": 100000000, "cols": 100000000, "encoding": "coo",
                                 "row": [], "col": [], "value": []})");
  REQUIRE_THROWS_WITH(matrix_from_json(JsonView(j, "big.json", "/A")),
                      Catch::Contains("big.json: /A") && Catch::Contains("is 100000000 x 100000000") &&
                          Catch::Contains("GB dense"));
  const Json ok = Json::parse(R"({"rows": 10000, "cols": 10000, "encoding": "coo",
                                  "row": [9999], "col": [9999], "value": [2.5]})");
  CHECK(matrix_from_json(JsonView(ok, "ok.json", "/A"))(9999, 9999) == 2.5);
}
