#include "closedloop/simulate.hpp"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <tuple>

#include "closedloop/closed_loop.hpp"
#include "closedloop/run_output.hpp"
#include "io/errors.hpp"
#include "io/json_reader.hpp"
#include "io/json_writer.hpp"
#include "io/output_guard.hpp"
#include "model/grid.hpp"
#include "model/model_builder.hpp"
#include "sim/open_loop.hpp"
#include "sim/scenario.hpp"
#include "sim/sim_output.hpp"

namespace ffr::closedloop {
namespace {

// Progress on stderr for runs that take a while: silent for the first second, then at most one
// line per second.
class Progress {
 public:
  explicit Progress(bool enabled) : enabled_(enabled), start_(Clock::now()), last_(start_) {}
  void operator()(double t, double t_end) {
    if (!enabled_) return;
    const auto now = Clock::now();
    if (now - start_ < std::chrono::seconds(1) || now - last_ < std::chrono::seconds(1)) return;
    last_ = now;
    std::fprintf(stderr, "simulate: t = %.2f / %.2f s (%.0f %%)\n", t, t_end, 100.0 * t / t_end);
  }

 private:
  using Clock = std::chrono::steady_clock;
  bool enabled_;
  Clock::time_point start_, last_;
};

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) {
  return 1e3 * std::chrono::duration<double>(Clock::now() - t0).count();
}

// Where the wall time of one run went (`--timings`), printed as one line on stderr.
struct StageTimes {
  Clock::time_point start = Clock::now();
  double load_ms = 0, run_ms = 0, metrics_ms = 0, format_ms = 0;
  io::RunFolder::CommitTimes commit;
  void print() const {
    std::fprintf(stderr,
                 "timings: load %.2f ms, run %.2f ms, metrics %.2f ms, format %.2f ms, write "
                 "%.2f ms, sync %.2f ms; in simulate %.2f ms\n",
                 load_ms, run_ms, metrics_ms, format_ms, 1e3 * commit.write_s,
                 1e3 * commit.sync_s, ms_since(start));
  }
};

std::string closed_loop(const SimulateOptions& o, sim::Scenario scenario, StageTimes& tm) {
  const RunInputs in = load_run(std::move(scenario), nullptr, io::ReadOptions{o.accept_edited});
  // The folder is checked and locked before the work: a second run into it fails at once.
  io::RunFolder folder("-o", o.output_dir, sim::run_file_names());
  folder.check_inputs({o.scenario, in.scenario.grid_path, in.scenario.control.primary_path,
                       in.scenario.control.controller_path});
  Progress progress(o.progress);
  tm.load_ms = ms_since(tm.start);
  auto t0 = Clock::now();
  const RunResult r = run(
      in, [&progress](double t, double t_end) { progress(t, t_end); }, nullptr, o.max_memory_gb);
  const double run_s = std::chrono::duration<double>(Clock::now() - t0).count();
  tm.run_ms = 1e3 * run_s;
  t0 = Clock::now();
  const RunSummary summary = summarise(in, r);
  tm.metrics_ms = ms_since(t0);
  t0 = Clock::now();
  const auto format = o.timeseries_npy ? sim::TimeseriesFormat::kNpy : sim::TimeseriesFormat::kCsv;
  auto files = closed_loop_files(o.output_dir, in, r, summary, format);
  tm.format_ms = ms_since(t0);
  folder.commit(files, &tm.commit);
  char line[512];
  std::snprintf(line, sizeof line, "Scenario %s on grid %s, %.1f s closed loop (%s), %zu samples, %.1f ms\n",
                in.scenario.name.c_str(), in.model.grid_name.c_str(), in.scenario.duration_s,
                mode_name(in.scenario.control),
                r.t_s.size(), 1e3 * run_s);
  std::string out = line;
  out += format_run_table(in, summary);
  out += "wrote " + o.output_dir + "/" + sim::timeseries_file_name(format) + ", " + o.output_dir + "/metrics.json" +
         (in.scenario.control.secondary == sim::Secondary::kMpc ? ", mpc_log.csv" : "") + "\n";
  return out;
}

std::string open_loop(const SimulateOptions& o, sim::Scenario scenario, StageTimes& tm) {
  model::Grid grid = model::load_grid(scenario.grid_path);
  std::vector<std::string> names;
  for (const auto& r : grid.regions) names.push_back(r.name);
  sim::resolve_events(scenario, names);
  model::Model m = model::build_model(grid);
  io::RunFolder folder("-o", o.output_dir, sim::run_file_names());
  folder.check_inputs({o.scenario, scenario.grid_path});
  Progress progress(o.progress);
  tm.load_ms = ms_since(tm.start);
  auto t0 = Clock::now();
  sim::OpenLoopResult result = sim::simulate_open_loop(
      m, scenario, [&progress](double t, double t_end) { progress(t, t_end); },
      o.max_memory_gb);
  tm.run_ms = ms_since(t0);
  t0 = Clock::now();
  sim::RunMetrics metrics = sim::compute_run_metrics(m, scenario, result.series);
  tm.metrics_ms = ms_since(t0);
  t0 = Clock::now();
  const auto format = o.timeseries_npy ? sim::TimeseriesFormat::kNpy : sim::TimeseriesFormat::kCsv;
  const std::vector<std::pair<std::string, std::string>> files{
      sim::timeseries_file(o.output_dir, sim::timeseries_table(m, result.series), format),
      {"metrics.json", io::checked_json_text(o.output_dir + "/metrics.json",
                                             sim::metrics_to_json(m, scenario, metrics, result.stats), 2)}};
  tm.format_ms = ms_since(t0);
  folder.commit(files, &tm.commit);
  std::size_t rows = 0;
  for (bool b : result.series.in_output) rows += b;
  char line[512];
  std::snprintf(line, sizeof line,
                "Scenario %s on grid %s, %.1f s open loop (no IBR support), %zu output rows, "
                "metrics on %zu samples\n",
                scenario.name.c_str(), grid.name.c_str(), scenario.duration_s, rows,
                result.series.t_s.size());
  std::string out = line;
  out += sim::format_metrics_table(m, metrics);
  out += "wrote " + o.output_dir + "/" + sim::timeseries_file_name(format) + ", " + o.output_dir + "/metrics.json\n";
  return out;
}

// The scenario with the command line's --grid, --primary and --controller in place of its own.
sim::Scenario load_with_overrides(const SimulateOptions& o) {
  if (o.grid.empty() && o.primary.empty() && o.controller.empty()) return sim::load_scenario(o.scenario);
  io::Json doc = io::parse_json_file(o.scenario);
  if (!doc.is_object()) return sim::load_scenario(o.scenario);  // its own message
  auto path = [](const std::string& option, const std::string& p) {
    const std::string problem = io::input_file_problem(p);
    if (!problem.empty()) throw InputError(option + ": got \"" + p + "\"; expected a file (" + problem + ")");
    return std::filesystem::absolute(p).lexically_normal().string();
  };
  if (!o.grid.empty()) doc["grid"] = path("--grid", o.grid);
  for (const auto& [option, value, key] : {std::tuple<const char*, const std::string&, const char*>{"--primary", o.primary, "primary"},
                                          {"--controller", o.controller, "controller"}}) {
    if (value.empty()) continue;
    if (!doc.contains("control") || !doc["control"].is_object())
      throw InputError(std::string(option) + ": " + o.scenario +
                       " has no control block (an open-loop run uses no " + key + "): nothing to replace");
    doc["control"][key] = path(option, value);
  }
  return sim::load_scenario_document(doc, o.scenario);
}

}  // namespace

std::string simulate(const SimulateOptions& o) {
  StageTimes tm;
  sim::Scenario scenario = load_with_overrides(o);
  const bool closed = scenario.control.present || !scenario.pseudorandom.empty() ||
                      !scenario.noise.empty() || !scenario.profiles.empty() ||
                      !scenario.grid_set.empty();
  std::string report = closed ? closed_loop(o, std::move(scenario), tm)
                              : open_loop(o, std::move(scenario), tm);
  if (o.timings) tm.print();
  return report;
}

}  // namespace ffr::closedloop
