#include "io/json_matrix.hpp"

#include <cmath>
#include <cstdint>
#include <algorithm>
#include <cstring>
#include <utility>

#include "io/errors.hpp"

namespace ffr::io {
namespace {

constexpr const char* kPackedEncoding = "base64-f64le-rowmajor";
constexpr const char* kSidecarEncoding = "f64le-rowmajor";
constexpr const char* kCooEncoding = "coo";
constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

std::string base64_encode(const std::string& bytes) {
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const std::uint32_t v = (static_cast<unsigned char>(bytes[i]) << 16) |
                            (static_cast<unsigned char>(bytes[i + 1]) << 8) |
                            static_cast<unsigned char>(bytes[i + 2]);
    for (int k = 3; k >= 0; --k) out.push_back(kAlphabet[(v >> (6 * k)) & 63]);
  }
  const std::size_t rest = bytes.size() - i;
  if (rest > 0) {
    std::uint32_t v = static_cast<unsigned char>(bytes[i]) << 16;
    if (rest == 2) v |= static_cast<unsigned char>(bytes[i + 1]) << 8;
    out.push_back(kAlphabet[(v >> 18) & 63]);
    out.push_back(kAlphabet[(v >> 12) & 63]);
    out.push_back(rest == 2 ? kAlphabet[(v >> 6) & 63] : '=');
    out.push_back('=');
  }
  return out;
}

// Returns false on a character outside the alphabet or a bad length.
bool base64_decode(const std::string& text, std::string& out) {
  if (text.size() % 4 != 0) return false;
  int table[256];
  for (int& t : table) t = -1;
  for (int k = 0; k < 64; ++k) table[static_cast<unsigned char>(kAlphabet[k])] = k;
  out.clear();
  out.reserve(text.size() / 4 * 3);
  for (std::size_t i = 0; i < text.size(); i += 4) {
    std::uint32_t v = 0;
    int pad = 0;
    for (int k = 0; k < 4; ++k) {
      const char c = text[i + static_cast<std::size_t>(k)];
      if (c == '=' && i + 4 == text.size() && k >= 2) {
        ++pad;
        v <<= 6;
        continue;
      }
      if (pad > 0) return false;
      const int d = table[static_cast<unsigned char>(c)];
      if (d < 0) return false;
      v = (v << 6) | static_cast<std::uint32_t>(d);
    }
    out.push_back(static_cast<char>((v >> 16) & 255));
    if (pad < 2) out.push_back(static_cast<char>((v >> 8) & 255));
    if (pad < 1) out.push_back(static_cast<char>(v & 255));
  }
  return true;
}

static_assert(sizeof(double) == 8, "IEEE-754 doubles expected");

bool little_endian() {
  const std::uint16_t one = 1;
  unsigned char first;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

// r x c doubles, little-endian, row-major, at `p`; `where` names the data in messages.
Eigen::MatrixXd matrix_from_bytes(const JsonView& where, const char* p, long long r, long long c,
                                  bool allow_infinite) {
  Eigen::MatrixXd out(r, c);
  const bool le = little_endian();
  for (long long i = 0; i < r; ++i) {
    for (long long j = 0; j < c; ++j) {
      char b[8];
      std::memcpy(b, p + 8 * (i * c + j), 8);
      if (!le) std::reverse(b, b + 8);
      double v;
      std::memcpy(&v, b, 8);
      if (std::isnan(v) || (!allow_infinite && std::isinf(v))) {
        where.fail_message("entry (" + std::to_string(i) + ", " + std::to_string(j) + ") is " +
                           format_number(v) + "; expected a finite number");
      }
      out(i, j) = v;
    }
  }
  return out;
}

// The shape and encoding of a matrix stored as bytes ({"rows", "cols", "encoding", and `data_key`}),
// checked against the expected shape (-1: any): returns {rows, cols}.
// "rows" and "cols" of a matrix object, checked against the expected shape (-1: any).
std::pair<long long, long long> object_matrix_shape(const JsonView& view, Eigen::Index rows,
                                                    Eigen::Index cols) {
  const long long r = view.integer_or("rows", -1, 0, 100000000);
  const long long c = view.integer_or("cols", -1, 0, 100000000);
  if (r < 0) view.at("rows", "a row count").fail("a row count");
  if (c < 0) view.at("cols", "a column count").fail("a column count");
  if (rows >= 0 && r != rows) view.at("rows", "").fail(std::to_string(rows) + " rows");
  if (cols >= 0 && c != cols) view.at("cols", "").fail(std::to_string(cols) + " columns");
  return {r, c};
}

std::pair<long long, long long> bytes_matrix_shape(const JsonView& view, Eigen::Index rows,
                                                   Eigen::Index cols, const char* encoding,
                                                   const char* data_key) {
  view.expect_object({"rows", "cols", "encoding", data_key});
  const auto [r, c] = object_matrix_shape(view, rows, cols);
  if (view.string("encoding", encoding) != encoding)
    view.at("encoding", "").fail(std::string("\"") + encoding + "\"");
  return {r, c};
}

Eigen::MatrixXd packed_from_json(const JsonView& view, Eigen::Index rows, Eigen::Index cols,
                                 bool allow_infinite) {
  const auto [r, c] = bytes_matrix_shape(view, rows, cols, kPackedEncoding, "data");
  const JsonView data = view.at("data", "a base64 string");
  std::string bytes;
  if (!base64_decode(data.as_string("a base64 string"), bytes))
    data.fail_message("is not valid base64");
  if (bytes.size() != static_cast<std::size_t>(r * c) * 8) {
    data.fail_message("holds " + std::to_string(bytes.size() / 8) + " numbers; expected " +
                      std::to_string(r * c) + " (rows x cols)");
  }
  return matrix_from_bytes(data, bytes.data(), r, c, allow_infinite);
}

// The nonzero entries of a "coo" matrix: the indices in range and in row-major order, each
// (row, col) at most once, the values finite (an explicit zero is allowed).
Eigen::MatrixXd coo_from_json(const JsonView& view, Eigen::Index rows, Eigen::Index cols) {
  view.expect_object({"rows", "cols", "encoding", "row", "col", "value"});
  const auto [r, c] = object_matrix_shape(view, rows, cols);
  // Read into a dense matrix: its size is bounded before it is allocated (a short file could
  // otherwise ask for any amount of memory; the dense forms are bounded by their own text).
  if (static_cast<double>(r) * static_cast<double>(c) > static_cast<double>(kMaxCooEntries))
    view.fail_message("is " + std::to_string(r) + " x " + std::to_string(c) +
                      "; expected at most " + format_number(static_cast<double>(kMaxCooEntries)) +
                      " entries (" + format_number(8.0 * static_cast<double>(kMaxCooEntries) / 1e9) +
                      " GB dense)");
  const JsonView ri = view.at("row", "an array of row indices");
  const JsonView ci = view.at("col", "an array of column indices");
  const JsonView vi = view.at("value", "an array of numbers");
  ri.expect_array(0, "an array of row indices");
  ci.expect_array(0, "an array of column indices");
  vi.expect_array(0, "an array of numbers");
  const std::size_t n = vi.size();
  if (ri.size() != n || ci.size() != n)
    view.fail_message("has " + std::to_string(ri.size()) + " row indices, " +
                      std::to_string(ci.size()) + " column indices and " + std::to_string(n) +
                      " values; expected as many of each");
  if (static_cast<double>(n) > static_cast<double>(r) * static_cast<double>(c))
    vi.fail_message("holds " + std::to_string(n) + " entries; expected at most rows x cols = " +
                    std::to_string(r * c));
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(r, c);
  long long last = -1;
  auto index = [](const JsonView& e, long long hi, const char* what) {
    if (!e.json().is_number_integer() && !e.json().is_number_unsigned())
      e.fail(std::string("a ") + what + " index (an integer)");
    const long long k = e.json().get<long long>();
    if (k < 0 || k >= hi)
      e.fail_message("is " + std::to_string(k) + "; expected a " + what + " index in 0.." +
                     std::to_string(hi - 1));
    return k;
  };
  for (std::size_t k = 0; k < n; ++k) {
    const long long i = index(ri.element(k), r, "row"), j = index(ci.element(k), c, "column");
    if (i * c + j <= last)
      ci.element(k).fail_message("entry (" + std::to_string(i) + ", " + std::to_string(j) +
                                 ") comes after an entry at or beyond it; expected the entries in "
                                 "row-major order, each at most once");
    last = i * c + j;
    out(i, j) = vi.element(k).as_number(Range::any(), "");
  }
  return out;
}

}  // namespace

namespace {

// Appends m's doubles (little-endian, row after row) to `bytes`; NaN is refused.
void append_matrix_bytes(const Eigen::MatrixXd& m, std::string& out) {
  const std::size_t start = out.size();
  out.resize(start + static_cast<std::size_t>(m.size()) * 8);
  char* const bytes = out.data() + start;
  const bool le = little_endian();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    for (Eigen::Index j = 0; j < m.cols(); ++j) {
      char* b = bytes + 8 * (i * m.cols() + j);
      const double v = m(i, j);
      if (std::isnan(v)) {  // ±infinity is a bound (QP rows); NaN is a failure upstream
        throw NumericalError("a packed matrix has NaN at row " + std::to_string(i) + ", column " +
                             std::to_string(j) + "; refusing to write it");
      }
      std::memcpy(b, &v, 8);
      if (!le) std::reverse(b, b + 8);
    }
  }
}

}  // namespace

Json matrix_to_packed_json(const Eigen::MatrixXd& m) {
  std::string bytes;
  append_matrix_bytes(m, bytes);
  return Json{{"rows", m.rows()},
              {"cols", m.cols()},
              {"encoding", kPackedEncoding},
              {"data", base64_encode(bytes)}};
}

Json matrix_to_coo_json(const Eigen::MatrixXd& m) {
  Json row = Json::array(), col = Json::array(), value = Json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i)
    for (Eigen::Index j = 0; j < m.cols(); ++j) {
      const double v = m(i, j);
      if (!std::isfinite(v))
        throw NumericalError("a sparse matrix has " + format_number(v) + " at row " +
                             std::to_string(i) + ", column " + std::to_string(j) +
                             "; refusing to write it");
      if (v == 0.0) continue;
      row.push_back(i);
      col.push_back(j);
      value.push_back(v);
    }
  return Json{{"rows", m.rows()}, {"cols", m.cols()}, {"encoding", kCooEncoding},
              {"row", std::move(row)}, {"col", std::move(col)}, {"value", std::move(value)}};
}

bool stores_as_coo(const Eigen::MatrixXd& m) {
  const long long entries = static_cast<long long>(m.size());
  return entries >= kCompactMinEntries && m.allFinite() &&
         3 * static_cast<long long>((m.array() != 0.0).count()) <= entries;
}

Json matrix_to_compact_json(const Eigen::MatrixXd& m, bool packed) {
  if (stores_as_coo(m)) return matrix_to_coo_json(m);
  return packed ? matrix_to_packed_json(m) : matrix_to_json(m);
}

Json matrix_to_json(const Eigen::MatrixXd& m) {
  Json rows = Json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    Json row = Json::array();
    for (Eigen::Index j = 0; j < m.cols(); ++j) row.push_back(m(i, j));
    rows.push_back(std::move(row));
  }
  return rows;
}

Json vector_to_json(const Eigen::VectorXd& v) {
  Json out = Json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) out.push_back(v(i));
  return out;
}

Eigen::MatrixXd matrix_from_json(const JsonView& view, Eigen::Index rows, Eigen::Index cols,
                                 bool allow_infinite) {
  if (view.json().is_object()) {
    const auto enc = view.json().find("encoding");
    if (enc != view.json().end() && enc->is_string() && enc->get<std::string>() == kCooEncoding)
      return coo_from_json(view, rows, cols);
    return packed_from_json(view, rows, cols, allow_infinite);
  }
  const std::string shape = "an array of " + (rows >= 0 ? std::to_string(rows) : std::string("N")) +
                            " rows of " + (cols >= 0 ? std::to_string(cols) : std::string("M")) +
                            " numbers";
  if (!view.json().is_array()) view.fail(shape);
  if (rows >= 0 && static_cast<Eigen::Index>(view.size()) != rows) view.fail(shape);
  const Eigen::Index n = static_cast<Eigen::Index>(view.size());
  Eigen::Index m = cols;
  Eigen::MatrixXd out;
  for (Eigen::Index i = 0; i < n; ++i) {
    JsonView row = view.element(static_cast<std::size_t>(i));
    if (!row.json().is_array()) row.fail("a row of numbers");
    if (m < 0) m = static_cast<Eigen::Index>(row.size());
    if (static_cast<Eigen::Index>(row.size()) != m) {
      row.fail_message("row has " + std::to_string(row.size()) + " entries; expected " +
                       std::to_string(m));
    }
    if (i == 0) out.resize(n, m);
    for (Eigen::Index j = 0; j < m; ++j) {
      out(i, j) = row.element(static_cast<std::size_t>(j)).as_number(Range::any(), "");
    }
  }
  if (n == 0) out.resize(0, m < 0 ? 0 : m);
  return out;
}

Eigen::VectorXd vector_from_json(const JsonView& view, Eigen::Index size) {
  if (!view.json().is_array()) view.fail("an array of numbers");
  if (size >= 0 && static_cast<Eigen::Index>(view.size()) != size) {
    view.fail("an array of " + std::to_string(size) + " numbers");
  }
  Eigen::VectorXd out(static_cast<Eigen::Index>(view.size()));
  for (std::size_t i = 0; i < view.size(); ++i) {
    out(static_cast<Eigen::Index>(i)) = view.element(i).as_number(Range::any(), "");
  }
  return out;
}

}  // namespace ffr::io

namespace ffr::io {

Json matrix_to_sidecar_json(const Eigen::MatrixXd& m, std::string& sidecar) {
  const std::size_t offset = sidecar.size();
  append_matrix_bytes(m, sidecar);
  return Json{{"rows", m.rows()},
              {"cols", m.cols()},
              {"encoding", kSidecarEncoding},
              {"offset_bytes", offset}};
}

Eigen::MatrixXd matrix_from_json_or_sidecar(const JsonView& view, const MatrixSidecar* sidecar,
                                            Eigen::Index rows, Eigen::Index cols,
                                            bool allow_infinite) {
  if (!view.json().is_object() || !view.json().contains("offset_bytes"))
    return matrix_from_json(view, rows, cols, allow_infinite);
  if (sidecar == nullptr || sidecar->bytes == nullptr)
    view.at("offset_bytes", "").fail_message(
        "is a reference into a binary sidecar; expected the matrix itself (this file names no "
        "sidecar: /qp/binary)");
  const auto [r, c] = bytes_matrix_shape(view, rows, cols, kSidecarEncoding, "offset_bytes");
  const std::size_t size = sidecar->bytes->size();
  const JsonView off = view.at("offset_bytes", "a byte offset");
  const long long offset = view.integer_or("offset_bytes", -1, 0, 1LL << 50);
  const unsigned long long need = static_cast<unsigned long long>(r) *
                                  static_cast<unsigned long long>(c) * 8ULL;
  if (offset < 0 || offset % 8 != 0 || static_cast<unsigned long long>(offset) > size ||
      need > size - static_cast<unsigned long long>(offset))
    off.fail_message("needs bytes " + std::to_string(offset) + " to " +
                     std::to_string(static_cast<unsigned long long>(offset) + need) +
                     " (a multiple of 8 to start); expected them within " + sidecar->file +
                     ", which has " + std::to_string(size));
  return matrix_from_bytes(view, sidecar->bytes->data() + offset, r, c, allow_infinite);
}

}  // namespace ffr::io
