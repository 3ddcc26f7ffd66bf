#include "reduce/reduced_artifact.hpp"

#include "io/json_matrix.hpp"
#include "io/json_reader.hpp"

namespace ffr::reduce {
namespace {

// The keys the model itself owns; everything else in the file is the design record.
const char* const kModelKeys[] = {"schema", "source", "f0_hz", "num_states", "state_names",
                                  "output_names", "A", "B_disturbance", "B_ibr", "C",
                                  io::kPayloadHashKey};

}  // namespace

ReducedArtifact read_reduced(const std::string& path, const io::ReadOptions& options) {
  using io::JsonView;
  using io::Range;
  ReducedArtifact a;
  io::Json doc = io::open_artifact(path, kReducedSchema, a);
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
  a.state_names = io::read_names(root.at("state_names", "names"), static_cast<std::size_t>(r));
  a.output_names =
      io::read_names(root.at("output_names", "names"), static_cast<std::size_t>(a.C.rows()));
  // Last, once everything else is known to be well formed: an in-range edit is caught here.
  io::check_payload_hash(doc, path,
                         "ffr reduce-model " + (a.grid_file.empty() ? "GRID" : a.grid_file) +
                             " -o " + path + " with the settings it was made with",
                         options, a.payload_hash, a.edited);
  for (const char* k : kModelKeys) doc.erase(k);
  for (auto& region : doc["regions"]) {
    region.erase("name");
    region.erase("ibr_share");
  }
  a.record = std::make_shared<const io::Json>(std::move(doc));
  return a;
}

io::Json to_json(const ReducedArtifact& a) {
  io::Json j = a.record ? *a.record : io::Json::object();
  j["schema"] = kReducedSchema;
  j["source"] = {{"grid_file", io::record_path(a.grid_file, a.file)},
                 {"grid_hash_sha256", a.grid_hash},
                 {"grid_name", a.grid_name}};
  j["f0_hz"] = a.f0_hz;
  j["num_states"] = a.A.rows();
  j["state_names"] = a.state_names;
  j["output_names"] = a.output_names;
  j["A"] = io::matrix_to_compact_json(a.A);
  j["B_disturbance"] = io::matrix_to_compact_json(a.B_disturbance);
  j["B_ibr"] = io::matrix_to_compact_json(a.B_ibr);
  j["C"] = io::matrix_to_compact_json(a.C);
  io::Json& regions = j["regions"];
  if (!regions.is_array() || regions.size() != a.region_names.size())
    regions = io::Json::array();
  regions.get_ref<io::Json::array_t&>().resize(a.region_names.size(), io::Json::object());
  for (std::size_t i = 0; i < a.region_names.size(); ++i) {
    regions[i]["name"] = a.region_names[i];
    regions[i]["ibr_share"] = a.ibr_share[i];
  }
  j[io::kPayloadHashKey] = io::payload_hash(j);
  return j;
}

}  // namespace ffr::reduce
