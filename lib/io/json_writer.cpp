#include "io/json_writer.hpp"

#include <cmath>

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

void write_json_atomic(const std::string& path, const Json& doc, int indent) {
  write_file_atomic(path, checked_json_text(path, doc, indent));
}

}  // namespace ffr::io
