#include "primary/primary_artifact.hpp"

#include "io/json_reader.hpp"

namespace ffr::primary {

using io::JsonView;
using io::Range;

ConverterSettings read_converter(const JsonView& c) {
  ConverterSettings out;
  out.t_d_s = c.number("t_d_s", Range::open_closed(0.0, 1e4), "s");
  out.t_c_s = c.number("t_c_s", Range::open_closed(0.0, 1e4), "s");
  out.r_d_pu = c.number("r_d_pu", Range::positive(), "pu");
  return out;
}

PrimaryParameters read_theta(const JsonView& r) {
  PrimaryParameters p;
  p.h_c = r.number("h_c", Range::closed(0.0, 1e4), "s");
  p.d_c = r.number("d_c", Range::closed(0.0, 1e4), "pu");
  p.kbar_d = r.number("kbar_d", Range::closed(0.0, 1e4), "pu");
  p.gamma = r.number("gamma", Range::closed(0.0, 1.0), "");
  return p;
}

io::Json converter_to_json(const ConverterSettings& c) {
  return {{"t_d_s", c.t_d_s}, {"t_c_s", c.t_c_s}, {"r_d_pu", c.r_d_pu}};
}

io::Json theta_to_json(const PrimaryParameters& p, double r_d) {
  return {{"h_c", p.h_c},
          {"d_c", p.d_c},
          {"kbar_d", p.kbar_d},
          {"k_d", p.kbar_d * r_d},
          {"gamma", p.gamma}};
}

io::Json primary_payload_content(io::Json doc) {
  if (doc.is_object() && doc.contains("regions") && doc["regions"].is_array()) {
    for (auto& r : doc["regions"]) {
      if (!r.is_object() || !r.contains("starts") || !r["starts"].is_array()) continue;
      for (auto& st : r["starts"])
        if (st.is_object()) st.erase("time_s");
    }
  }
  return doc;
}

PrimaryArtifact read_primary(const std::string& path, const io::ReadOptions& options) {
  PrimaryArtifact a;
  io::Json doc = io::open_artifact(path, kPrimarySchema, a);
  JsonView root(doc, path);
  a.converter = read_converter(root.at("converter", "an object"));
  JsonView regions = root.at("regions", "an array");
  regions.expect_array(1, "a non-empty array of regions");
  for (std::size_t i = 0; i < regions.size(); ++i) {
    JsonView r = regions.element(i);
    a.region_names.push_back(r.name("name"));
    a.theta.push_back(read_theta(r));
  }
  // Last, once everything else is known to be well formed: an in-range edit is caught here.
  io::check_payload_hash(primary_payload_content(doc), path,
                         "ffr design-primary " + (a.grid_file.empty() ? "GRID" : a.grid_file) +
                             " -o " + path,
                         options, a.payload_hash, a.edited);
  doc.erase("schema");
  doc.erase(io::kPayloadHashKey);
  doc.erase("converter");
  for (const char* k : {"grid_file", "grid_hash_sha256", "grid_name"}) doc["source"].erase(k);
  for (auto& region : doc["regions"])
    for (const char* k : {"name", "h_c", "d_c", "kbar_d", "k_d", "gamma"}) region.erase(k);
  a.record = std::make_shared<const io::Json>(std::move(doc));
  return a;
}

io::Json to_json(const PrimaryArtifact& a) {
  io::Json j = a.record ? *a.record : io::Json::object();
  j["schema"] = kPrimarySchema;
  io::Json& source = j["source"];
  source["grid_file"] = io::record_path(a.grid_file, a.file);
  source["grid_hash_sha256"] = a.grid_hash;
  source["grid_name"] = a.grid_name;
  j["converter"] = converter_to_json(a.converter);
  io::Json& regions = j["regions"];
  if (!regions.is_array() || regions.size() != a.region_names.size()) regions = io::Json::array();
  regions.get_ref<io::Json::array_t&>().resize(a.region_names.size(), io::Json::object());
  for (std::size_t i = 0; i < a.region_names.size(); ++i) {
    io::Json t = theta_to_json(a.theta[i], a.converter.r_d_pu);
    t["name"] = a.region_names[i];
    regions[i].update(t);
  }
  j[io::kPayloadHashKey] = io::payload_hash(primary_payload_content(j));
  return j;
}

}  // namespace ffr::primary
