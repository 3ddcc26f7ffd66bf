#include "sim/sim_output.hpp"

#include <cmath>
#include <cstdio>

#include "ffr/version.hpp"
#include "io/atomic_write.hpp"
#include "io/output_guard.hpp"
#include "io/json_writer.hpp"
#include "io/csv.hpp"
#include "io/interrupt.hpp"

namespace ffr::sim {
using io::append_number;
namespace {

io::Json optional_number(const std::optional<double>& v) {
  return v ? io::Json(*v) : io::Json(nullptr);
}


}  // namespace

RunMetrics compute_run_metrics(const model::Model& model, const Scenario& scenario,
                               const Timeseries& s) {
  RunMetrics rm;
  MetricsOptions opt;
  opt.rocof_window_s = scenario.output.rocof_window_s;
  opt.settling_band_fraction = scenario.output.settling_band_fraction;
  opt.ufls_deviation_hz = model.ufls_deviation_hz;
  const std::size_t ns = s.t_s.size();
  for (int i = 0; i < model.num_regions(); ++i) {
    std::vector<double> f(ns), r(ns);
    for (std::size_t k = 0; k < ns; ++k) {
      f[k] = model.f0_hz * s.outputs(static_cast<Eigen::Index>(k), i);
      r[k] = model.f0_hz * s.frequency_rate(static_cast<Eigen::Index>(k), i);
    }
    rm.regions.push_back(
        compute_region_metrics(model.regions[static_cast<std::size_t>(i)].name, s.t_s, f, r, opt));
  }
  for (int l = 0; l < model.num_tie_lines(); ++l) {
    const auto col = s.outputs.col(model.num_regions() + l);
    TieMetrics tm;
    tm.name = model.tie_lines[static_cast<std::size_t>(l)].name;
    tm.max_abs_flow_pu = col.cwiseAbs().maxCoeff();
    tm.final_flow_pu = col(col.size() - 1);
    tm.limit_pu = model.tie_lines[static_cast<std::size_t>(l)].limit_pu;
    tm.limit_exceeded = tm.max_abs_flow_pu > tm.limit_pu;
    rm.tie_lines.push_back(tm);
  }
  return rm;
}

io::Table timeseries_table(const model::Model& model, const Timeseries& s) {
  io::Table t;
  // Names in their column form (io::column_name_part): MATLAB identifiers, numpy field names.
  auto part = [](const std::string& n) { return io::column_name_part(n); };
  t.names.push_back("t_s");
  for (const auto& r : model.regions) t.names.push_back("df_" + part(r.name) + "_hz");
  for (const auto& r : model.regions) t.names.push_back("rocof_" + part(r.name) + "_hz_per_s");
  for (const auto& l : model.tie_lines) t.names.push_back("ptie_" + part(l.name) + "_pu");
  for (const auto& r : model.regions) t.names.push_back("dp_" + part(r.name) + "_pu");
  const int nr = model.num_regions(), nl = model.num_tie_lines();
  t.values.reserve(s.t_s.size() * t.names.size());
  for (std::size_t k = 0; k < s.t_s.size(); ++k) {
    if (!s.in_output.empty() && !s.in_output[k]) continue;
    const Eigen::Index kk = static_cast<Eigen::Index>(k);
    t.values.push_back(s.t_s[k]);
    for (int i = 0; i < nr; ++i) t.values.push_back(model.f0_hz * s.outputs(kk, i));
    for (int i = 0; i < nr; ++i) t.values.push_back(model.f0_hz * s.frequency_rate(kk, i));
    for (int l = 0; l < nl; ++l) t.values.push_back(s.outputs(kk, nr + l));
    for (int i = 0; i < nr; ++i) t.values.push_back(s.disturbance(kk, i));
  }
  return t;
}

std::string timeseries_csv(const model::Model& model, const Timeseries& s) {
  return io::table_csv(timeseries_table(model, s));
}

io::Json metrics_to_json(const model::Model& model, const Scenario& scenario, const RunMetrics& rm,
                         const IntegratorStats& stats) {
  io::Json j;
  j["schema"] = "ffr.metrics/1";
  j["ffr_version"] = kVersion;
  j["scenario"] = {{"name", scenario.name},
                   {"file", scenario.source_file},
                   {"hash_sha256", scenario.source_hash}};
  j["grid"] = {
      {"name", model.grid_name}, {"file", model.grid_file}, {"hash_sha256", model.grid_hash}};
  j["mode"] = "open_loop";
  j["duration_s"] = scenario.duration_s;
  j["ufls_deviation_hz"] = model.ufls_deviation_hz;
  j["rocof_window_s"] = scenario.output.rocof_window_s;
  j["settling_band_fraction"] = scenario.output.settling_band_fraction;
  io::Json regions = io::Json::array();
  for (const auto& m : rm.regions) {
    regions.push_back({{"name", m.name},
                       {"min_deviation_hz", m.min_deviation_hz},
                       {"min_deviation_time_s", m.min_deviation_time_s},
                       {"max_deviation_hz", m.max_deviation_hz},
                       {"max_deviation_time_s", m.max_deviation_time_s},
                       {"max_rocof_hz_per_s", m.max_rocof_hz_per_s},
                       {"max_rocof_time_s", m.max_rocof_time_s},
                       {"max_rocof_window_hz_per_s", m.max_rocof_window_hz_per_s},
                       {"steady_state_deviation_hz", m.final_deviation_hz},
                       {"settling_time_s", optional_number(m.settling_time_s)},
                       {"ufls_crossed", m.ufls_crossed},
                       {"ufls_time_s", optional_number(m.ufls_time_s)}});
  }
  j["regions"] = regions;
  io::Json ties = io::Json::array();
  for (const auto& t : rm.tie_lines) {
    ties.push_back({{"name", t.name},
                    {"max_abs_flow_pu", t.max_abs_flow_pu},
                    {"final_flow_pu", t.final_flow_pu},
                    {"limit_pu", t.limit_pu},
                    {"limit_exceeded", t.limit_exceeded}});
  }
  j["tie_lines"] = ties;
  j["integrator"] = {{"relative_tolerance", scenario.integrator.relative_tolerance},
                     {"absolute_tolerance", scenario.integrator.absolute_tolerance},
                     {"max_num_steps", scenario.integrator.max_num_steps},
                     {"max_step_s", scenario.integrator.max_step_s},
                     {"steps", stats.steps},
                     {"rhs_evaluations", stats.rhs_evaluations},
                     {"jacobian_evaluations", stats.jacobian_evaluations},
                     {"error_test_failures", stats.error_test_failures},
                     {"reinitialisations", stats.reinitialisations}};
  return j;
}

std::string format_metrics_table(const model::Model& model, const RunMetrics& rm) {
  std::string out;
  char line[256];
  std::snprintf(line, sizeof(line), "%-12s %10s %8s %10s %8s %12s %12s %10s %10s %5s\n",
                "region", "min[Hz]", "at[s]", "max[Hz]", "at[s]", "RoCoF[Hz/s]", "RoCoF500ms",
                "final[Hz]", "settle[s]", "UFLS");
  out += line;
  for (const auto& m : rm.regions) {
    char settle[32];
    if (m.settling_time_s)
      std::snprintf(settle, sizeof(settle), "%.2f", *m.settling_time_s);
    else
      std::snprintf(settle, sizeof(settle), "n/a");
    std::snprintf(line, sizeof(line),
                  "%-12s %10.4f %8.2f %+10.4f %8.2f %12.4f %12.4f %10.4f %10s %5s\n",
                  m.name.c_str(), m.min_deviation_hz, m.min_deviation_time_s, m.max_deviation_hz,
                  m.max_deviation_time_s, m.max_rocof_hz_per_s,
                  m.max_rocof_window_hz_per_s, m.final_deviation_hz, settle,
                  m.ufls_crossed ? "BELOW" : "ok");
    out += line;
  }
  std::snprintf(line, sizeof(line), "UFLS limit %.4f Hz (%.2f Hz)\n", model.ufls_deviation_hz,
                model.f0_hz + model.ufls_deviation_hz);
  out += line;
  return out;
}

const std::vector<std::string>& run_file_names() {
  static const std::vector<std::string> names = {"timeseries.csv", "timeseries.npy", "mpc_log.csv",
                                                 "metrics.json"};
  return names;
}

const char* timeseries_file_name(TimeseriesFormat format) {
  return format == TimeseriesFormat::kNpy ? "timeseries.npy" : "timeseries.csv";
}

std::pair<std::string, std::string> timeseries_file(const std::string& out_dir,
                                                    const io::Table& table,
                                                    TimeseriesFormat format) {
  const std::string name = timeseries_file_name(format);
  return {name, io::checked_table_text(out_dir + "/" + name, [&] {
            return format == TimeseriesFormat::kNpy ? io::table_npy(table) : io::table_csv(table);
          })};
}

std::vector<std::pair<std::string, std::string>> run_files(const std::string& out_dir,
                                                           const std::string& csv,
                                                           const io::Json& metrics) {
  return {{"timeseries.csv", csv},
          {"metrics.json", io::checked_json_text(out_dir + "/metrics.json", metrics, 2)}};
}

void write_run_outputs(const std::string& out_dir, const std::string& csv,
                       const io::Json& metrics) {
  const auto files = run_files(out_dir, csv, metrics);  // checked before anything is written
  io::RunFolder folder("-o", out_dir, run_file_names());
  folder.commit(files);
}

}  // namespace ffr::sim
