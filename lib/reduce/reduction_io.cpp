#include "reduce/reduction_io.hpp"

#include <cmath>
#include <cstdio>

#include "ffr/version.hpp"
#include "io/csv.hpp"
#include "io/json_matrix.hpp"
#include "lti/balanced_truncation.hpp"

namespace ffr::reduce {

void load_reduction_settings(const std::string& path, ReductionOptions& o) {
  using io::JsonView;
  using io::Range;
  const io::Json doc = io::parse_json_file(path);
  JsonView root(doc, path);
  const std::string schema = "\"ffr.reduction/1\"";
  if (root.string("schema", schema) != "ffr.reduction/1") root.at("schema", schema).fail(schema);
  root.expect_object({"schema", "rule", "order", "energy", "hinf_bound", "region_orders",
                      "minimal_realization_tolerance", "equilibrate", "step_magnitude_pu",
                      "step_horizon_s", "step_dt_s"});
  const std::string rule = root.choice_or("rule", "order", {"order", "energy", "hinf_bound"});
  o.rule = rule == "order" ? OrderRule::kFixed
                           : (rule == "energy" ? OrderRule::kEnergy : OrderRule::kHinfBound);
  o.order = static_cast<int>(root.integer_or("order", o.order, 1, 10000));
  o.energy = root.number_or("energy", o.energy, Range::open_closed(0.0, 1.0), "");
  o.hinf_bound = root.number_or("hinf_bound", o.hinf_bound, Range::positive(), "pu/pu");
  if (auto ro = root.find("region_orders")) {
    if (!ro->json().is_object()) ro->fail("an object: region name -> order");
    for (auto it = ro->json().begin(); it != ro->json().end(); ++it) {
      if (it.key() == "note") continue;
      o.region_orders[it.key()] = static_cast<int>(ro->integer_or(it.key(), 1, 1, 10000));
    }
  }
  o.minimal.tolerance = root.number_or("minimal_realization_tolerance", o.minimal.tolerance,
                                       Range::open(0.0, 1.0), "");
  o.minimal.equilibrate = root.boolean_or("equilibrate", o.minimal.equilibrate);
  o.settings_file = path;
  o.step_magnitude_pu =
      root.number_or("step_magnitude_pu", o.step_magnitude_pu, Range::closed(-1.0, 1.0), "pu");
  o.step_horizon_s = root.number_or("step_horizon_s", o.step_horizon_s, Range::positive(), "s");
  o.step_dt_s = root.number_or("step_dt_s", o.step_dt_s, Range::positive(), "s");
  if (o.step_magnitude_pu == 0.0) root.find("step_magnitude_pu")->fail("a non-zero step");
}

namespace {

const char* rule_name(OrderRule r) {
  switch (r) {
    case OrderRule::kFixed:
      return "order";
    case OrderRule::kEnergy:
      return "energy";
    case OrderRule::kHinfBound:
      return "hinf_bound";
  }
  return "order";
}

io::Json system_json(const lti::StateSpace& s) {
  return {{"A", io::matrix_to_json(s.A)},
          {"B", io::vector_to_json(s.B.col(0))},
          {"C", io::vector_to_json(s.C.row(0).transpose())}};
}

}  // namespace

ReducedArtifact to_artifact(const ReducedModel& m) {
  ReducedArtifact a;
  a.grid_file = m.grid_file;
  a.grid_hash = m.grid_hash;
  a.grid_name = m.grid_name;
  a.f0_hz = m.f0_hz;
  a.A = m.A;
  a.B_disturbance = m.B_disturbance;
  a.B_ibr = m.B_ibr;
  a.C = m.C;
  a.state_names = m.state_names;
  a.output_names = m.output_names;
  for (const RegionReduction& r : m.regions) {
    a.region_names.push_back(r.name);
    a.ibr_share.push_back(r.ibr_share);
  }
  // The design record: everything in reduced.json that the model itself does not hold.
  io::Json j;
  j["ffr_version"] = kVersion;
  const ReductionOptions& o = m.options;
  io::Json region_orders = io::Json::object();
  for (const auto& [k, v] : o.region_orders) region_orders[k] = v;
  j["settings"] = {{"rule", rule_name(o.rule)},
                   {"order", o.order},
                   {"energy", o.energy},
                   {"hinf_bound", o.hinf_bound},
                   {"region_orders", region_orders},
                   {"minimal_realization_tolerance", o.minimal.tolerance},
                   {"equilibrate", o.minimal.equilibrate},
                   {"step_magnitude_pu", o.step_magnitude_pu},
                   {"step_horizon_s", o.step_horizon_s},
                   {"step_dt_s", o.step_dt_s},
                   {"hinf_relative_tolerance", o.hinf_relative_tolerance}};
  j["system_base_gw"] = m.system_base_gw;
  j["num_states_full"] = m.num_full_states;
  j["num_states_minimal"] = m.num_minimal_states;
  io::Json regions = io::Json::array();
  for (std::size_t i = 0; i < m.regions.size(); ++i) {
    const RegionReduction& r = m.regions[i];
    regions.push_back({{"first_state", m.region_first_state[i]},
                       {"order_full", r.order_full},
                       {"order_minimal", r.order_minimal},
                       {"order_reduced", r.order_reduced},
                       {"hsv", io::vector_to_json(r.hsv)},
                       {"rho", r.rho},
                       {"rho_squared", r.rho_squared},
                       {"rho_by_order", r.rho_by_order},
                       {"rho_squared_by_order", r.rho_squared_by_order},
                       {"error_bound", r.error_bound},
                       {"error_bound_by_order", r.error_bound_by_order},
                       {"error_hinf", r.error_hinf},
                       {"error_peak_rad_s",  // null: the error peaks at infinite frequency
                        std::isfinite(r.error_peak_rad_s) ? io::Json(r.error_peak_rad_s)
                                                          : io::Json(nullptr)},
                       {"step_rmse", r.step_rmse_hz},
                       {"step_rmse_by_order", r.step_rmse_by_order_hz},
                       {"dc_gain_full", r.dc_gain_full},
                       {"dc_gain_reduced", r.dc_gain_reduced},
                       {"reduced", system_json(r.reduced)}});
  }
  j["regions"] = regions;
  a.record = std::make_shared<const io::Json>(std::move(j));
  return a;
}

std::string format_reduction_table(const ReducedModel& m) {
  std::string out;
  char line[512];
  std::snprintf(line, sizeof(line), "%-10s %4s %4s %4s  %-32s %8s %8s %10s %10s %10s\n", "region",
                "full", "min", "red", "HSV sigma_1..sigma_4", "rho(r)", "rho2(r)", "bound",
                "Hinf err", "RMSE[Hz]");
  out += line;
  int full = 0, minimal = 0, reduced = 0;
  for (const auto& r : m.regions) {
    std::string hsv;
    for (Eigen::Index k = 0; k < std::min<Eigen::Index>(4, r.hsv.size()); ++k) {
      char b[16];
      std::snprintf(b, sizeof(b), "%s%.2e", k ? " " : "", r.hsv(k));
      hsv += b;
    }
    std::snprintf(line, sizeof(line), "%-10s %4d %4d %4d  %-32s %8.5f %8.6f %10.3e %10.3e %10.3e\n",
                  r.name.c_str(), r.order_full, r.order_minimal, r.order_reduced, hsv.c_str(),
                  r.rho, r.rho_squared, r.error_bound, r.error_hinf, r.step_rmse_hz);
    out += line;
    full += r.order_full;
    minimal += r.order_minimal;
    reduced += r.order_reduced;
  }
  const int ties = static_cast<int>(m.A.rows()) - reduced;
  std::snprintf(line, sizeof(line),
                "totals with %d tie-line states: %d -> %d -> %d (full -> minimal -> reduced)\n",
                ties, full + ties, minimal + ties, reduced + ties);
  out += line;
  std::snprintf(
      line, sizeof(line),
      "bound = 2 sum of neglected HSVs >= Hinf err = ||G_i - G_i,r||_inf (pu/pu), checked; "
      "RMSE of the %g pu step over %g s\n",
      m.options.step_magnitude_pu, m.options.step_horizon_s);
  out += line;
  return out;
}

std::string step_responses_csv(const RegionReduction& r, const ReductionOptions& o, double f0_hz) {
  std::vector<std::vector<double>> cols;
  cols.push_back(
      step_response_hz(r.full, o.step_magnitude_pu, f0_hz, o.step_horizon_s, o.step_dt_s));
  for (int k = 1; k <= r.order_minimal; ++k) {
    cols.push_back(step_response_hz(lti::balanced_truncation(r.minimal, k).reduced,
                                    o.step_magnitude_pu, f0_hz, o.step_horizon_s, o.step_dt_s));
  }
  std::string header = "t_s,full_hz";
  for (int k = 1; k <= r.order_minimal; ++k) header += ",r" + std::to_string(k) + "_hz";
  return io::uniform_columns_csv(header, o.step_dt_s, cols);
}

}  // namespace ffr::reduce
