#include "io/json_reader.hpp"

#include "io/hash.hpp"

#include <fcntl.h>
#include <linux/magic.h>
#include <sys/stat.h>
#include <sys/statfs.h>
#include <sys/types.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <set>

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

// A SAX pass that only records where parsing stopped: the token and its byte offset (nlohmann
// reports the offset of the token's end).
struct OverflowLocator : nlohmann::json_sax<Json> {
  std::string token;
  std::size_t token_start = 0;
  bool null() override { return true; }
  bool boolean(bool) override { return true; }
  bool number_integer(number_integer_t) override { return true; }
  bool number_unsigned(number_unsigned_t) override { return true; }
  bool number_float(number_float_t, const string_t&) override { return true; }
  bool string(string_t&) override { return true; }
  bool binary(binary_t&) override { return true; }
  bool start_object(std::size_t) override { return true; }
  bool key(string_t&) override { return true; }
  bool end_object() override { return true; }
  bool start_array(std::size_t) override { return true; }
  bool end_array() override { return true; }
  bool parse_error(std::size_t position, const std::string& last_token,
                   const nlohmann::detail::exception&) override {
    token = last_token;
    token_start = position >= last_token.size() ? position - last_token.size() : 0;
    return false;
  }
};

// "line L, column C" (1-based, columns in bytes) of byte `offset` of `text`.
std::string line_and_column(const std::string& text, std::size_t offset) {
  offset = std::min(offset, text.size());
  std::size_t line = 1, line_start = 0;
  for (std::size_t i = 0; i < offset; ++i) {
    if (text[i] == '\n') {
      ++line;
      line_start = i + 1;
    }
  }
  return "line " + std::to_string(line) + ", column " + std::to_string(offset - line_start + 1);
}

}  // namespace

namespace {
// p is `prefix` itself or lies below it.
bool pointer_within(const std::string& p, const std::string& prefix) {
  return p == prefix || (p.size() > prefix.size() && p.compare(0, prefix.size(), prefix) == 0 &&
                         p[prefix.size()] == '/');
}
}  // namespace

const Origin* find_origin(const Origins* origins, const std::string& pointer) {
  if (!origins) return nullptr;
  const Origin* best = nullptr;
  for (const auto& o : *origins) {
    if (pointer_within(pointer, o.pointer) && (!best || o.pointer.size() >= best->pointer.size()))
      best = &o;
  }
  return best;
}

std::string origin_note(const Origins* origins, const std::string& pointer) {
  if (!origins || origins->empty()) return "";
  auto within = pointer_within;
  if (const Origin* best = find_origin(origins, pointer)) return " (set by " + best->source + ")";
  std::string below;
  std::size_t count = 0;
  for (const auto& o : *origins) {
    if (!within(o.pointer, pointer)) continue;
    if (++count <= 3) below += (below.empty() ? "" : ", ") + o.pointer + " set by " + o.source;
  }
  if (count > 3) below += ", and " + std::to_string(count - 3) + " more";
  return below.empty() ? "" : " (with " + below + ")";
}

Json* find_pointer(Json& doc, const std::string& pointer, bool* invalid) {
  return const_cast<Json*>(find_pointer(static_cast<const Json&>(doc), pointer, invalid));
}

const Json* find_pointer(const Json& doc, const std::string& pointer, bool* invalid) {
  if (invalid) *invalid = false;
  const Json* at = &doc;
  if (pointer.empty()) return at;
  if (pointer[0] != '/') {
    if (invalid) *invalid = true;
    return nullptr;
  }
  std::size_t pos = 1;
  while (true) {
    const std::size_t end = std::min(pointer.find('/', pos), pointer.size());
    std::string token;
    for (std::size_t i = pos; i < end; ++i) {
      if (pointer[i] != '~') {
        token += pointer[i];
      } else if (i + 1 < end && (pointer[i + 1] == '0' || pointer[i + 1] == '1')) {
        token += pointer[i + 1] == '0' ? '~' : '/';
        ++i;
      } else {
        if (invalid) *invalid = true;
        return nullptr;
      }
    }
    if (at->is_object()) {
      const auto it = at->find(token);
      if (it == at->end()) return nullptr;
      at = &*it;
    } else if (at->is_array()) {
      // A decimal index without leading zeros, below the size (compared as text first, so that
      // no index, however long, overflows).
      if (token.empty() || (token.size() > 1 && token[0] == '0') ||
          token.find_first_not_of("0123456789") != std::string::npos || token.size() > 18)
        return nullptr;
      const std::size_t index = static_cast<std::size_t>(std::stoull(token));
      if (index >= at->size()) return nullptr;
      at = &(*at)[index];
    } else {
      return nullptr;
    }
    if (end == pointer.size()) return at;
    pos = end + 1;
  }
}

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
  } catch (const Json::out_of_range& e) {
    // 406: a number that overflows a double (1e999). nlohmann's message has no position; the
    // frames still hold the pointer of the value, a second pass the byte offset.
    if (e.id != 406) throw InputError(origin + ": not valid JSON: " + strip_exception_prefix(e.what()));
    OverflowLocator locator;
    (void)Json::sax_parse(text, &locator);
    const std::string pointer = frames_pointer(frames, frames.size());
    throw InputError(origin + ": " + (pointer.empty() ? "/" : pointer) + ": got " +
                     locator.token + " (" + line_and_column(text, locator.token_start) +
                     "); expected a finite number (a double: magnitude at most " +
                     format_number(std::numeric_limits<double>::max()) + ")");
  } catch (const Json::exception& e) {
    throw InputError(origin + ": not valid JSON: " + strip_exception_prefix(e.what()));
  }
}

namespace {

// The pseudo file systems whose files stat reports as regular and of size 0, their content made
// when read (and some reads block: /proc/kmsg).
bool is_pseudo_file_system(long type) {
  switch (type) {
    case PROC_SUPER_MAGIC:
    case SYSFS_MAGIC:
    case DEBUGFS_MAGIC:
    case TRACEFS_MAGIC:
    case SECURITYFS_MAGIC:
    case CGROUP_SUPER_MAGIC:
    case CGROUP2_SUPER_MAGIC:
      return true;
    default:
      return false;
  }
}

// "" for a regular file, else why it is not one.
std::string kind_problem(const struct stat& st) {
  if (S_ISREG(st.st_mode)) return "";
  if (S_ISDIR(st.st_mode)) return "is a folder";
  if (S_ISFIFO(st.st_mode)) return "is a FIFO (named pipe)";
  if (S_ISCHR(st.st_mode)) return "is a character device";
  if (S_ISBLK(st.st_mode)) return "is a block device";
  if (S_ISSOCK(st.st_mode)) return "is a socket";
  return "is not a regular file";
}

constexpr const char* kPseudoFile =
    "is a /proc or /sys file (stat gives it size 0; its content is made when read)";

std::string errno_problem(int error) {
  if (error == ENOENT) return "does not exist";
  return std::string("cannot be read: ") + std::strerror(error);
}

// An open file descriptor, closed on every path.
struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

}  // namespace

std::string input_file_problem(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return errno_problem(errno);
  if (std::string kind = kind_problem(st); !kind.empty()) return kind;
  struct statfs fs {};
  if (::statfs(path.c_str(), &fs) == 0 && is_pseudo_file_system(static_cast<long>(fs.f_type)))
    return kPseudoFile;
  Fd f;
  f.fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (f.fd < 0) return errno_problem(errno);
  return "";
}

std::string read_input_file(const std::string& path, const std::string& what) {
  const std::string expected =
      "; expected " + what + " (ffr reads regular files only: no FIFOs, devices, sockets or folders)";
  // Refused before anything is opened: opening a FIFO for reading blocks until a writer comes.
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) throw InputError(path + ": " + errno_problem(errno));
  if (std::string kind = kind_problem(st); !kind.empty()) throw InputError(path + ": " + kind + expected);
  struct statfs fs {};
  if (::statfs(path.c_str(), &fs) == 0 && is_pseudo_file_system(static_cast<long>(fs.f_type)))
    throw InputError(path + ": " + kPseudoFile + "; expected " + what +
                     " (copy its content to a regular file first)");
  // O_NONBLOCK: should the path have been replaced by a FIFO since, open does not wait; the
  // descriptor is checked again.
  Fd f;
  f.fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (f.fd < 0) throw InputError(path + ": " + errno_problem(errno));
  if (::fstat(f.fd, &st) != 0) throw InputError(path + ": " + errno_problem(errno));
  if (std::string kind = kind_problem(st); !kind.empty()) throw InputError(path + ": " + kind + expected);
  std::string text(static_cast<std::size_t>(st.st_size), '\0');
  std::size_t got = 0;
  while (got < text.size()) {
    const ssize_t n = ::read(f.fd, text.data() + got, text.size() - got);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw InputError(path + ": " + errno_problem(errno));
    if (n == 0) break;  // shorter than stat said (truncated meanwhile): what is there
    got += static_cast<std::size_t>(n);
  }
  text.resize(got);
  return text;
}

namespace {
std::string read_json_text(const std::string& path) {
  std::string text = read_input_file(path, "a JSON file");
  if (text.empty()) throw InputError(path + ": is empty (0 bytes); expected a JSON document");
  return text;
}
}  // namespace

Json parse_json_file(const std::string& path) { return parse_json_text(read_json_text(path), path); }

Json parse_json_file(const std::string& path, std::string& hash) {
  const std::string text = read_json_text(path);
  hash = sha256_hex(text);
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

JsonView::JsonView(const Json& value, std::string file, std::string pointer,
                   const Origins* origins)
    : value_(&value), file_(std::move(file)), pointer_(std::move(pointer)), origins_(origins) {}

void JsonView::fail(const std::string& expected) const {
  throw InputError(file_ + ": " + (pointer_.empty() ? "/" : pointer_) + ": got " +
                   show_value(*value_) + "; expected " + expected + origin_note());
}

void JsonView::fail_message(const std::string& message) const {
  throw InputError(file_ + ": " + (pointer_.empty() ? "/" : pointer_) + ": " + message +
                   origin_note());
}

bool JsonView::has(const std::string& key) const {
  return value_->is_object() && value_->contains(key);
}

std::optional<JsonView> JsonView::find(const std::string& key) const {
  if (!has(key)) return std::nullopt;
  return JsonView(value_->at(key), file_, pointer_ + "/" + pointer_escape(key), origins_);
}

JsonView JsonView::at(const std::string& key, const std::string& what) const {
  if (!value_->is_object()) fail("an object");
  if (!value_->contains(key)) {
    fail_message("missing required key " + show_key(key) + " (" + what + ")");
  }
  return JsonView(value_->at(key), file_, pointer_ + "/" + pointer_escape(key), origins_);
}

JsonView JsonView::element(std::size_t i) const {
  return JsonView(value_->at(i), file_, pointer_ + "/" + std::to_string(i), origins_);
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
        JsonView(it.value(), file_, pointer_ + "/note", origins_).fail("a string (a free-text note)");
      }
      continue;
    }
    // "$schema" at the top of a file: the JSON Schema an editor checks it against (docs/schema/).
    if (key == "$schema" && pointer_.empty()) {
      if (!it.value().is_string()) {
        JsonView(it.value(), file_, "/$schema", origins_).fail("a string (the URI of a JSON Schema, for editors)");
      }
      continue;
    }
    bool ok = false;
    for (const auto& a : allowed) ok = ok || (a == key);
    if (!ok) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      const std::string at = pointer_ + "/" + pointer_escape(key);
      throw InputError(file_ + ": " + at + ": unknown key " + show_key(key) +
                       "; expected one of: " + list + ", note" + io::origin_note(origins_, at));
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
