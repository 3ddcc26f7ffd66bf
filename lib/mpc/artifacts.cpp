#include "mpc/artifacts.hpp"

#include <filesystem>

#include "io/errors.hpp"
#include "io/hash.hpp"
#include "io/json_matrix.hpp"
#include "io/json_reader.hpp"

namespace ffr::mpc {
namespace {

using io::JsonView;
using io::Range;

void check_schema(const JsonView& root, const char* schema) {
  const std::string expected = std::string("\"") + schema + "\"";
  if (root.string("schema", expected) != schema) root.at("schema", expected).fail(expected);
}

std::vector<std::string> string_list(const JsonView& v, std::size_t size) {
  if (!v.json().is_array() || v.size() != size)
    v.fail("an array of " + std::to_string(size) + " names");
  std::vector<std::string> out;
  for (std::size_t i = 0; i < size; ++i) out.push_back(v.element(i).as_string("a name"));
  return out;
}

// Opens `path`, checks its schema and reads its provenance into `out`.
io::Json open_artifact(const std::string& path, const char* schema, Provenance& out) {
  io::Json doc = io::parse_json_file(path, out.hash);
  JsonView root(doc, path);
  check_schema(root, schema);
  out.file = path;
  JsonView src = root.at("source", "an object");
  out.grid_name = src.name("grid_name");
  out.grid_hash = src.string("grid_hash_fnv1a64", "a string");
  out.grid_file = src.string_or("grid_file", "", "a file name");
  return doc;
}

}  // namespace

ReducedArtifact load_reduced(const std::string& path) {
  ReducedArtifact a;
  const io::Json doc = open_artifact(path, "ffr.reduced/1", a);
  JsonView root(doc, path);
  a.f0_hz = root.number("f0_hz", Range::open_closed(0.0, 1000.0), "Hz");
  JsonView regions = root.at("regions", "an array");
  regions.expect_array(1, "a non-empty array of regions");
  for (std::size_t i = 0; i < regions.size(); ++i) {
    a.region_names.push_back(regions.element(i).name("name"));
    a.ibr_share.push_back(regions.element(i).number("ibr_share", Range::closed(0.0, 1.0), ""));
  }
  const Eigen::Index N = static_cast<Eigen::Index>(a.region_names.size());
  a.A = io::matrix_from_json(root.at("A", "a square matrix"));
  const Eigen::Index r = a.A.rows();
  if (a.A.cols() != r) root.at("A", "").fail("a square matrix");
  a.B_disturbance = io::matrix_from_json(root.at("B_disturbance", "a matrix"), r, N);
  a.B_ibr = io::matrix_from_json(root.at("B_ibr", "a matrix"), r, N);
  a.C = io::matrix_from_json(root.at("C", "a matrix"), -1, r);
  if (a.C.rows() < N) root.at("C", "").fail("at least " + std::to_string(N) + " output rows");
  a.state_names = string_list(root.at("state_names", "names"), static_cast<std::size_t>(r));
  a.output_names =
      string_list(root.at("output_names", "names"), static_cast<std::size_t>(a.C.rows()));
  return a;
}

PrimaryArtifact load_primary(const std::string& path) {
  PrimaryArtifact a;
  const io::Json doc = open_artifact(path, "ffr.primary/1", a);
  JsonView root(doc, path);
  a.converter = read_converter(root.at("converter", "an object"));
  JsonView regions = root.at("regions", "an array");
  regions.expect_array(1, "a non-empty array of regions");
  for (std::size_t i = 0; i < regions.size(); ++i) {
    JsonView r = regions.element(i);
    a.region_names.push_back(r.name("name"));
    a.theta.push_back(read_theta(r));
  }
  return a;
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
      h = io::file_hash(path);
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

primary::ConverterSettings read_converter(const JsonView& c) {
  primary::ConverterSettings out;
  out.t_d_s = c.number("t_d_s", Range::open_closed(0.0, 1e4), "s");
  out.t_c_s = c.number("t_c_s", Range::open_closed(0.0, 1e4), "s");
  out.r_d_pu = c.number("r_d_pu", Range::positive(), "pu");
  return out;
}

primary::PrimaryParameters read_theta(const JsonView& r) {
  primary::PrimaryParameters p;
  p.h_c = r.number("h_c", Range::closed(0.0, 1e4), "s");
  p.d_c = r.number("d_c", Range::closed(0.0, 1e4), "pu");
  p.kbar_d = r.number("kbar_d", Range::closed(0.0, 1e4), "pu");
  p.gamma = r.number("gamma", Range::closed(0.0, 1.0), "");
  return p;
}

}  // namespace ffr::mpc
