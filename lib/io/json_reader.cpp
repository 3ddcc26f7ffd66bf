#include "io/json_reader.hpp"

#include "io/hash.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

namespace ffr::io {
namespace {

// Tracks the position inside the document while nlohmann parses it, to name the pointer of a
// duplicate key (nlohmann keeps the last duplicate silently).
struct Frame {
  bool is_object = false;
  std::set<std::string> keys;
  std::string key;
  std::size_t index = 0;
};

std::string frames_pointer(const std::vector<Frame>& frames, std::size_t count) {
  std::string p;
  for (std::size_t i = 0; i < count; ++i) {
    p += "/";
    p += frames[i].is_object ? pointer_escape(frames[i].key) : std::to_string(frames[i].index);
  }
  return p;
}

// A key as messages quote it: a JSON string ("a\nb" with its escapes), never a line break.
std::string show_key(const std::string& key) {
  return Json(key).dump(-1, ' ', false, Json::error_handler_t::replace);
}

std::string strip_exception_prefix(const std::string& what) {
  auto pos = what.find("] ");
  return pos == std::string::npos ? what : what.substr(pos + 2);
}

}  // namespace

std::string pointer_escape(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~') {
      out += "~0";
    } else if (c == '/') {
      out += "~1";
    } else if (static_cast<unsigned char>(c) < 0x20) {
      // A control character, shown as its JSON escape ("\n", "\u001f") so that the pointer
      // and the message naming it stay on one line: dump() of the character, without quotes.
      const std::string quoted = Json(std::string(1, c)).dump();
      out += quoted.substr(1, quoted.size() - 2);
    } else {
      out += c;
    }
  }
  return out;
}

std::string show_value(const Json& value) {
  std::string s = value.dump();
  constexpr std::size_t kMax = 60;
  if (s.size() > kMax) s = s.substr(0, kMax - 3) + "...";
  return s;
}

Json parse_json_text(const std::string& text, const std::string& origin) {
  std::vector<Frame> frames;
  auto callback = [&](int depth, Json::parse_event_t event, Json& parsed) -> bool {
    using E = Json::parse_event_t;
    constexpr int kMaxDepth = 64;  // no ffr file nests deeper than 5; messages recurse on values
    if (depth > kMaxDepth) {
      throw InputError(origin + ": " +
                       frames_pointer(frames, std::min<std::size_t>(frames.size(), 8)) +
                       "...: nesting deeper than " + std::to_string(kMaxDepth) +
                       " levels; expected an ffr document");
    }
    auto element_done = [&] {
      if (!frames.empty() && !frames.back().is_object) ++frames.back().index;
    };
    switch (event) {
      case E::object_start:
        frames.push_back({true, {}, {}, 0});
        break;
      case E::array_start:
        frames.push_back({false, {}, {}, 0});
        break;
      case E::object_end:
      case E::array_end:
        frames.pop_back();
        element_done();
        break;
      case E::key: {
        Frame& f = frames.back();
        std::string key = parsed.get<std::string>();
        if (!f.keys.insert(key).second) {
          throw InputError(origin + ": " + frames_pointer(frames, frames.size() - 1) + "/" +
                           pointer_escape(key) + ": duplicate key " + show_key(key) +
                           "; expected each key once per object");
        }
        f.key = key;
        break;
      }
      case E::value:
        if (parsed.is_number_float() && !std::isfinite(parsed.get<double>())) {
          throw InputError(origin + ": " + frames_pointer(frames, frames.size()) +
                           ": got a non-finite number; expected a finite number");
        }
        element_done();
        break;
    }
    return true;
  };
  try {
    return Json::parse(text, callback, /*allow_exceptions=*/true, /*ignore_comments=*/false);
  } catch (const Json::exception& e) {
    throw InputError(origin + ": not valid JSON: " + strip_exception_prefix(e.what()));
  }
}

namespace {
std::string read_text_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw InputError(path + ": is a folder; expected a JSON file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open file for reading");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  in.seekg(0, std::ios::beg);
  std::string text;
  if (size > 0) {
    text.resize(static_cast<std::size_t>(size));
    in.read(text.data(), size);
  }
  if (in.bad() || size < 0) throw InputError(path + ": read error");
  return text;
}
}  // namespace

Json parse_json_file(const std::string& path) { return parse_json_text(read_text_file(path), path); }

Json parse_json_file(const std::string& path, std::string& hash) {
  const std::string text = read_text_file(path);
  hash = fnv1a64_hex(text);
  return parse_json_text(text, path);
}

bool Range::contains(double v) const {
  if (!std::isfinite(v)) return false;
  if (lo_open ? !(v > lo) : !(v >= lo)) return false;
  if (hi_open ? !(v < hi) : !(v <= hi)) return false;
  return true;
}

std::string Range::describe() const {
  const bool has_lo = std::isfinite(lo), has_hi = std::isfinite(hi);
  if (!has_lo && !has_hi) return "finite";
  if (has_lo && !has_hi) return std::string(lo_open ? "> " : ">= ") + format_number(lo);
  if (!has_lo && has_hi) return std::string(hi_open ? "< " : "<= ") + format_number(hi);
  return std::string("in ") + (lo_open ? "(" : "[") + format_number(lo) + ", " + format_number(hi) +
         (hi_open ? ")" : "]");
}

JsonView::JsonView(const Json& value, std::string file, std::string pointer)
    : value_(&value), file_(std::move(file)), pointer_(std::move(pointer)) {}

void JsonView::fail(const std::string& expected) const {
  throw InputError(file_ + ": " + (pointer_.empty() ? "/" : pointer_) + ": got " +
                   show_value(*value_) + "; expected " + expected);
}

void JsonView::fail_message(const std::string& message) const {
  throw InputError(file_ + ": " + (pointer_.empty() ? "/" : pointer_) + ": " + message);
}

bool JsonView::has(const std::string& key) const {
  return value_->is_object() && value_->contains(key);
}

std::optional<JsonView> JsonView::find(const std::string& key) const {
  if (!has(key)) return std::nullopt;
  return JsonView(value_->at(key), file_, pointer_ + "/" + pointer_escape(key));
}

JsonView JsonView::at(const std::string& key, const std::string& what) const {
  if (!value_->is_object()) fail("an object");
  if (!value_->contains(key)) {
    fail_message("missing required key " + show_key(key) + " (" + what + ")");
  }
  return JsonView(value_->at(key), file_, pointer_ + "/" + pointer_escape(key));
}

JsonView JsonView::element(std::size_t i) const {
  return JsonView(value_->at(i), file_, pointer_ + "/" + std::to_string(i));
}

void JsonView::expect_object(std::initializer_list<const char*> allowed) const {
  std::vector<std::string> v(allowed.begin(), allowed.end());
  expect_object(v);
}

void JsonView::expect_object(const std::vector<std::string>& allowed) const {
  if (!value_->is_object()) fail("an object");
  for (auto it = value_->begin(); it != value_->end(); ++it) {
    const std::string& key = it.key();
    if (key == "note") {
      if (!it.value().is_string()) {
        JsonView(it.value(), file_, pointer_ + "/note").fail("a string (a free-text note)");
      }
      continue;
    }
    bool ok = false;
    for (const auto& a : allowed) ok = ok || (a == key);
    if (!ok) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      throw InputError(file_ + ": " + pointer_ + "/" + pointer_escape(key) + ": unknown key " +
                       show_key(key) + "; expected one of: " + list + ", note");
    }
  }
}

void JsonView::expect_array(std::size_t min_size, const std::string& what) const {
  if (!value_->is_array() || value_->size() < min_size) fail(what);
}

double JsonView::as_number(Range range, const std::string& unit) const {
  std::string expected = "a number " + range.describe() + (unit.empty() ? "" : " (" + unit + ")");
  if (!value_->is_number()) fail(expected);
  double v = value_->get<double>();
  if (!range.contains(v)) fail(expected);
  return v;
}

double JsonView::number(const std::string& key, Range range, const std::string& unit) const {
  return at(key, "a number " + range.describe() + (unit.empty() ? "" : ", " + unit))
      .as_number(range, unit);
}

double JsonView::number_or(const std::string& key, double fallback, Range range,
                           const std::string& unit) const {
  auto v = find(key);
  return v ? v->as_number(range, unit) : fallback;
}

std::string JsonView::as_string(const std::string& what) const {
  if (!value_->is_string()) fail(what);
  return value_->get<std::string>();
}

std::string JsonView::string(const std::string& key, const std::string& what) const {
  return at(key, what).as_string(what);
}

const char* const kNameRule = "a name of 1-64 letters, digits, '_', '-' or '.'";

bool is_valid_name(const std::string& s) {
  if (s.empty() || s.size() > 64) return false;
  for (char c : s) {
    bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
              c == '_' || c == '-' || c == '.';
    if (!ok) return false;
  }
  return true;
}

std::string JsonView::as_name() const {
  std::string s = as_string(kNameRule);
  if (!is_valid_name(s)) fail(kNameRule);
  return s;
}

std::string JsonView::name(const std::string& key) const { return at(key, kNameRule).as_name(); }

std::string JsonView::string_or(const std::string& key, const std::string& fallback,
                                const std::string& what) const {
  auto v = find(key);
  return v ? v->as_string(what) : fallback;
}

std::string JsonView::choice_or(const std::string& key, const std::string& fallback,
                                const std::vector<std::string>& choices) const {
  std::string list;
  for (const auto& c : choices) list += (list.empty() ? "" : ", ") + ("\"" + c + "\"");
  auto v = find(key);
  if (!v) return fallback;
  std::string s = v->as_string("one of " + list);
  for (const auto& c : choices) {
    if (c == s) return s;
  }
  v->fail("one of " + list);
}

bool JsonView::boolean_or(const std::string& key, bool fallback) const {
  auto v = find(key);
  if (!v) return fallback;
  if (!v->json().is_boolean()) v->fail("true or false");
  return v->json().get<bool>();
}

long long JsonView::integer_or(const std::string& key, long long fallback, long long lo,
                               long long hi) const {
  auto v = find(key);
  if (!v) return fallback;
  std::string expected = "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  if (!v->json().is_number_integer()) v->fail(expected);
  long long x = v->json().get<long long>();
  if (x < lo || x > hi) v->fail(expected);
  return x;
}

}  // namespace ffr::io
