#include "model/model_io.hpp"

#include <cmath>
#include <cstdio>

#include "ffr/version.hpp"
#include "io/json_matrix.hpp"
#include "io/json_writer.hpp"

namespace ffr::model {

io::Json grid_code_to_json(const GridCode& c) {
  return {{"ufls_threshold_hz", c.ufls_threshold_hz},
          {"over_frequency_threshold_hz", c.over_frequency_threshold_hz},
          {"rocof_limit_hz_per_s", c.rocof_limit_hz_per_s},
          {"rocof_window_s", c.rocof_window_s},
          {"recovery_band_hz", c.recovery_band_hz},
          {"recovery_time_s", c.recovery_time_s},
          {"source", c.source},
          {"defaulted", c.defaulted}};
}

namespace {

// model.json without its four matrices.
io::Json model_to_json_without_matrices(const Model& m) {
  io::Json j;
  j["schema"] = kModelSchema;
  j["ffr_version"] = kVersion;
  j["source"] = {
      {"grid_file", m.grid_file}, {"grid_hash_sha256", m.grid_hash}, {"grid_name", m.grid_name}};
  j["f0_hz"] = m.f0_hz;
  j["system_base_gw"] = m.system_base_gw;
  j["ufls_deviation_hz"] = m.ufls_deviation_hz;
  j["grid_code"] = grid_code_to_json(m.grid_code);
  j["num_states"] = m.num_states();
  j["num_regions"] = m.num_regions();
  j["num_tie_lines"] = m.num_tie_lines();
  j["state_names"] = m.state_names;
  j["state_units"] = m.state_units;
  j["output_names"] = m.output_names;
  j["output_units"] = m.output_units;
  io::Json regions = io::Json::array();
  for (const auto& r : m.regions) {
    io::Json machines = io::Json::array();
    for (const auto& mach : r.machines) {
      machines.push_back({{"type", mach.type},
                          {"model", mach.model},
                          {"capacity_gw", mach.capacity_gw},
                          {"kappa", mach.kappa},
                          {"static_gain_pu", mach.static_gain},
                          {"parameters", mach.parameters},
                          {"first_state", mach.first_state},
                          {"num_states", mach.num_states}});
    }
    io::Json rj = {{"name", r.name},
                   {"base_gw", r.base_gw},
                   {"inertia_h_s", r.inertia_h_s},
                   {"damping_pu", r.damping_pu},
                   {"ibr_share", r.ibr_share},
                   {"kappa",
                    [&] {
                      io::Json k = io::Json::object();
                      for (const auto& mach : r.machines) k[mach.type] = mach.kappa;
                      return k;
                    }()},
                   {"beta_pu", r.beta_pu},
                   {"dimensioning_incident_pu", r.dimensioning_incident_pu},
                   {"dimensioning_incident_rule",
                    r.dimensioning_incident_given ? "given" : "largest_unit"},
                   {"frequency_state", r.frequency_state},
                   {"first_state", r.first_state},
                   {"num_states", r.num_states},
                   {"machines", machines}};
    if (r.reference_inertia_h_s) rj["reference_inertia_h_s"] = *r.reference_inertia_h_s;
    regions.push_back(std::move(rj));
  }
  j["regions"] = regions;
  io::Json ties = io::Json::array();
  for (const auto& t : m.tie_lines) {
    ties.push_back(
        {{"name", t.name},
         {"from", t.from},
         {"to", t.to},
         {"state", t.state},
         {"synchronizing_gw", t.synchronizing_gw},
         {"synchronizing_rule", t.synchronizing_derived ? "capacity_cos_angle" : "given"},
         {"coefficient_per_s", t.coefficient_per_s},
         {"limit_pu", t.limit_pu}});
  }
  j["tie_lines"] = ties;
  return j;
}

}  // namespace

io::Json model_to_json(const Model& m) {
  io::Json j = model_to_json_without_matrices(m);
  j["A"] = io::matrix_to_compact_json(m.A);
  j["B_disturbance"] = io::matrix_to_compact_json(m.B_disturbance);
  j["B_ibr"] = io::matrix_to_compact_json(m.B_ibr);
  j["C"] = io::matrix_to_compact_json(m.C);
  return j;
}

std::string model_json_text(const std::string& path, const Model& m) {
  return io::checked_json_text_with_matrices(
      path, model_to_json_without_matrices(m),
      {{"A", &m.A}, {"B_disturbance", &m.B_disturbance}, {"B_ibr", &m.B_ibr}, {"C", &m.C}});
}

std::string format_region_summary(const Model& m) {
  bool any_reference = false;
  for (const auto& r : m.regions) any_reference = any_reference || r.reference_inertia_h_s;
  std::string out;
  char line[256];
  std::snprintf(line, sizeof(line), "%-12s %8s %7s %7s %7s %7s %6s %12s", "region", "S_T[GW]",
                "H_i[s]", "D_i[pu]", "lambda", "beta", "states", "incident[pu]");
  out += line;
  if (any_reference) out += "  paper H_i  diff";
  out += "\n";
  for (const auto& r : m.regions) {
    std::snprintf(line, sizeof(line), "%-12s %8.2f %7.2f %7.2f %7.3f %7.2f %6d %11.4f%s",
                  r.name.c_str(), r.base_gw, r.inertia_h_s, r.damping_pu, r.ibr_share, r.beta_pu,
                  r.num_states, r.dimensioning_incident_pu,
                  r.dimensioning_incident_given ? " " : "*");
    out += line;
    if (r.reference_inertia_h_s) {
      const double d = r.inertia_h_s - *r.reference_inertia_h_s;
      std::snprintf(line, sizeof(line), "  %9.2f  %+.3f%s", *r.reference_inertia_h_s, d,
                    std::abs(d) > 0.005 ? "  (differs)" : "");
      out += line;
    }
    out += "\n";
  }
  std::snprintf(line, sizeof(line), "states %d (%d regions, %d tie-lines), outputs %d, f0 %g Hz\n",
                m.num_states(), m.num_regions(), m.num_tie_lines(), static_cast<int>(m.C.rows()),
                m.f0_hz);
  out += line;
  const GridCode& c = m.grid_code;
  std::snprintf(line, sizeof(line),
                "grid code: UFLS %g Hz, over-frequency %g Hz, RoCoF %g Hz/s over %g s, back "
                "within +-%g Hz by %g s%s\n",
                c.ufls_threshold_hz, c.over_frequency_threshold_hz, c.rocof_limit_hz_per_s,
                c.rocof_window_s, c.recovery_band_hz, c.recovery_time_s,
                c.defaulted.empty() ? "" : " (some defaulted: docs/grid.md)");
  out += line;
  bool any_default = false;
  for (const auto& r : m.regions) any_default = any_default || !r.dimensioning_incident_given;
  if (any_default) out += "* incident not given: the largest unit's capacity / S_T (N-1)\n";
  return out;
}

}  // namespace ffr::model
