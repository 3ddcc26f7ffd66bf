#include "io/json_writer.hpp"

#include "io/json_matrix.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

#include "io/atomic_write.hpp"

namespace ffr::io {
namespace {

// RFC 6901: "~" -> "~0", "/" -> "~1".
std::string escape_token(const std::string& key) {
  std::string out;
  for (char ch : key) {
    if (ch == '~')
      out += "~0";
    else if (ch == '/')
      out += "~1";
    else
      out += ch;
  }
  return out;
}

bool find_non_finite(const Json& v, const std::string& pointer, std::string& found) {
  if (v.is_number_float()) {
    if (std::isfinite(v.get<double>())) return false;
    found = pointer;
    return true;
  }
  if (v.is_array()) {
    for (std::size_t i = 0; i < v.size(); ++i)
      if (find_non_finite(v[i], pointer + "/" + std::to_string(i), found)) return true;
  } else if (v.is_object()) {
    for (auto it = v.begin(); it != v.end(); ++it)
      if (find_non_finite(it.value(), pointer + "/" + escape_token(it.key()), found)) return true;
  }
  return false;
}

}  // namespace

std::optional<std::string> first_non_finite(const Json& doc) {
  std::string found;
  if (find_non_finite(doc, "", found)) return found;
  return std::nullopt;
}

std::string checked_json_text(const std::string& path, const Json& doc, int indent) {
  if (const auto pointer = first_non_finite(doc)) {
    const double v = doc.at(Json::json_pointer(pointer->empty() ? "" : *pointer)).get<double>();
    throw NumericalError(path + ": " + (pointer->empty() ? "/" : *pointer) + ": got " +
                         format_number(v) +
                         "; refusing to write a non-finite number (a numerical failure upstream "
                         "produced it; nothing was written)");
  }
  return doc.dump(indent) + "\n";
}

namespace {

// A non-finite number: the message checked_json_text gives.
[[noreturn]] void refuse_non_finite(const std::string& path, const std::string& pointer, double v) {
  throw NumericalError(path + ": " + (pointer.empty() ? "/" : pointer) + ": got " +
                       format_number(v) +
                       "; refusing to write a non-finite number (a numerical failure upstream "
                       "produced it; nothing was written)");
}

// m as nlohmann's dump(indent) writes an array of rows at nesting `depth` (its opening bracket
// already placed): the numbers by nlohmann's own shortest round-trip formatting.
void append_matrix_text(std::string& out, const Eigen::MatrixXd& m, int depth, int indent) {
  auto pad = [&](int d) { out.append(static_cast<std::size_t>(indent < 0 ? 0 : d * indent), ' '); };
  const bool pretty = indent >= 0;
  if (m.rows() == 0) {
    out += "[]";
    return;
  }
  char buf[64];
  out += pretty ? "[\n" : "[";
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    if (pretty) pad(depth + 1);
    if (m.cols() == 0) {
      out += "[]";
    } else {
      out += pretty ? "[\n" : "[";
      for (Eigen::Index j = 0; j < m.cols(); ++j) {
        if (pretty) pad(depth + 2);
        char* end = nlohmann::detail::to_chars(buf, buf + sizeof buf, m(i, j));
        out.append(buf, static_cast<std::size_t>(end - buf));
        if (j + 1 < m.cols()) out += pretty ? ",\n" : ",";
      }
      if (pretty) {
        out += '\n';
        pad(depth + 1);
      }
      out += ']';
    }
    if (i + 1 < m.rows()) out += pretty ? ",\n" : ",";
  }
  if (pretty) {
    out += '\n';
    pad(depth);
  }
  out += ']';
}

}  // namespace

std::string checked_json_text_with_matrices(const std::string& path, const Json& doc,
                                            const std::vector<MatrixMember>& matrices,
                                            int indent) {
  // The refusal's order: the document's keys sorted (nlohmann's object), so a matrix's entries
  // come where its key does.
  std::vector<std::pair<std::string, const Eigen::MatrixXd*>> order;
  for (const auto& mm : matrices) order.emplace_back(mm.key, mm.matrix);
  for (auto it = doc.begin(); it != doc.end(); ++it) order.emplace_back(it.key(), nullptr);
  std::sort(order.begin(), order.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& [key, m] : order) {
    if (m) {
      for (Eigen::Index i = 0; i < m->rows(); ++i)
        for (Eigen::Index j = 0; j < m->cols(); ++j)
          if (!std::isfinite((*m)(i, j)))
            refuse_non_finite(path, "/" + escape_token(key) + "/" + std::to_string(i) + "/" +
                                        std::to_string(j), (*m)(i, j));
    } else {
      std::string found;
      if (find_non_finite(doc.at(key), "/" + escape_token(key), found))
        refuse_non_finite(path, found, doc.at(Json::json_pointer(found)).get<double>());
    }
  }
  // Placeholders in a copy of the (small) document, dumped, then each replaced by its matrix.
  Json shell = doc;
  std::vector<std::string> marks;
  std::vector<const MatrixMember*> dense;
  for (const auto& mm : matrices) {
    if (stores_as_coo(*mm.matrix)) {  // large and mostly zero: its nonzero entries, small
      shell[mm.key] = matrix_to_coo_json(*mm.matrix);
      continue;
    }
    marks.push_back(std::string("\x01" "ffr-matrix:") + mm.key);
    shell[mm.key] = marks.back();
    dense.push_back(&mm);
  }
  const std::string text = shell.dump(indent);
  std::vector<std::pair<std::size_t, std::size_t>> at;  // (position in text, matrix index)
  for (std::size_t k = 0; k < marks.size(); ++k) {
    const std::string quoted = Json(marks[k]).dump();
    const std::size_t pos = text.find(quoted);
    if (pos == std::string::npos) throw std::logic_error("checked_json_text_with_matrices: no mark");
    at.emplace_back(pos, k);
  }
  std::sort(at.begin(), at.end());
  std::size_t total = text.size() + 1;
  for (const MatrixMember* mm : dense)
    total += static_cast<std::size_t>(mm->matrix->size()) * (26 + 3 * static_cast<std::size_t>(
                                                                     indent < 0 ? 0 : indent));
  std::string out;
  out.reserve(total);
  std::size_t from = 0;
  for (const auto& [pos, k] : at) {
    out.append(text, from, pos - from);
    append_matrix_text(out, *dense[k]->matrix, 1, indent);
    from = pos + Json(marks[k]).dump().size();
  }
  out.append(text, from, std::string::npos);
  out += '\n';
  return out;
}

void write_json_atomic(const std::string& path, const Json& doc, int indent) {
  write_file_atomic(path, checked_json_text(path, doc, indent));
}

}  // namespace ffr::io
