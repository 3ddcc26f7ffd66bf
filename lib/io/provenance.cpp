#include "io/provenance.hpp"

#include <filesystem>

#include "io/errors.hpp"
#include "io/hash.hpp"
#include "io/json_reader.hpp"

namespace ffr::io {

void check_schema(const JsonView& root, const char* schema) {
  const std::string expected = std::string("\"") + schema + "\"";
  if (root.string("schema", expected) != schema) root.at("schema", expected).fail(expected);
}

std::vector<std::string> read_names(const JsonView& v, std::size_t size) {
  if (!v.json().is_array() || v.size() != size)
    v.fail("an array of " + std::to_string(size) + " names");
  std::vector<std::string> out;
  for (std::size_t i = 0; i < size; ++i) out.push_back(v.element(i).as_string("a name"));
  return out;
}

Json open_artifact(const std::string& path, const char* schema, Provenance& out) {
  Json doc = parse_json_file(path, out.hash);
  JsonView root(doc, path);
  check_schema(root, schema);
  out.file = path;
  JsonView src = root.at("source", "an object");
  out.grid_name = src.name("grid_name");
  out.grid_hash = src.string("grid_hash_fnv1a64", "a string");
  out.grid_file = src.string_or("grid_file", "", "a file name");
  return doc;
}

std::string current_file_hash(const std::string& path, std::map<std::string, std::string>* cache) {
  if (path.empty()) return "";
  if (cache) {
    const auto it = cache->find(path);
    if (it != cache->end()) return it->second;
  }
  std::error_code ec;
  std::string h;
  if (std::filesystem::is_regular_file(path, ec)) {
    try {
      h = file_hash(path);
    } catch (const InputError&) {
      h.clear();  // unreadable: cannot be checked
    }
  }
  if (cache) (*cache)[path] = h;
  return h;
}

void check_input_not_stale(const std::string& artifact, const std::string& pointer,
                           const std::string& what, const std::string& input_file,
                           const std::string& recorded_hash, const std::string& rerun,
                           std::map<std::string, std::string>* cache) {
  const std::string now = current_file_hash(input_file, cache);
  if (now.empty() || now == recorded_hash) return;
  throw InputError(artifact + ": " + pointer + ": got \"" + recorded_hash + "\"; expected \"" +
                   now + "\", the hash of " + input_file + " now (stale: " + artifact +
                   " was made for another " + what + "; re-run " + rerun + ")");
}

void check_grid_not_stale(const Provenance& a, const std::string& rerun,
                          std::map<std::string, std::string>* cache) {
  check_input_not_stale(a.file, "/source/grid_hash_fnv1a64", "version of the grid", a.grid_file,
                        a.grid_hash, rerun, cache);
}

}  // namespace ffr::io
