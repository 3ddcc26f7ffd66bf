// ffr simulate SCENARIO -o OUTDIR: runs a scenario against the full-order plant (CVODE).
#include <chrono>
#include <cstdio>
#include <memory>

#include "closedloop/closed_loop.hpp"
#include "closedloop/run_output.hpp"
#include "commands.hpp"
#include "io/json_writer.hpp"
#include "io/interrupt.hpp"
#include "model/grid.hpp"
#include "model/model_builder.hpp"
#include "sim/open_loop.hpp"
#include "sim/scenario.hpp"
#include "sim/sim_output.hpp"

namespace ffr::tools {
namespace {

struct SimulateOptions {
  std::string scenario;
  std::string output_dir;
  bool quiet = false;
};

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

void run_closed_loop(const SimulateOptions& o) {
  const closedloop::RunInputs in = closedloop::load_run(o.scenario);
  Progress progress(!o.quiet);
  const auto t0 = std::chrono::steady_clock::now();
  const closedloop::RunResult r =
      closedloop::run(in, [&progress](double t, double t_end) { progress(t, t_end); });
  const double run_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const closedloop::RunSummary summary = closedloop::summarise(in, r);
  closedloop::write_closed_loop_outputs(o.output_dir, in, r, summary);
  if (!o.quiet) {
    std::printf("Scenario %s on grid %s, %.1f s closed loop (%s), %zu samples, %.1f ms\n",
                in.scenario.name.c_str(), in.model.grid_name.c_str(), in.scenario.duration_s,
                closedloop::closed_loop_metrics_json(in, r, summary)["mode"].get<std::string>().c_str(),
                r.t_s.size(), 1e3 * run_s);
    std::fputs(closedloop::format_run_table(in, summary).c_str(), stdout);
    std::printf("wrote %s/timeseries.csv, %s/metrics.json%s\n", o.output_dir.c_str(),
                o.output_dir.c_str(),
                in.scenario.control.secondary == sim::Secondary::kMpc ? ", mpc_log.csv" : "");
  }
}

void run(const SimulateOptions& o) {
  io::set_interrupt_outputs(o.output_dir.c_str());
  sim::Scenario scenario = sim::load_scenario(o.scenario);
  if (scenario.control.present || !scenario.pseudorandom.empty() || !scenario.noise.empty() ||
      !scenario.profiles.empty() || !scenario.grid_set.empty()) {
    run_closed_loop(o);
    return;
  }
  model::Grid grid = model::load_grid(scenario.grid_path);
  std::vector<std::string> names;
  for (const auto& r : grid.regions) names.push_back(r.name);
  sim::resolve_events(scenario, names);
  model::Model m = model::build_model(grid);
  Progress progress(!o.quiet);
  sim::OpenLoopResult result = sim::simulate_open_loop(
      m, scenario, [&progress](double t, double t_end) { progress(t, t_end); });
  sim::RunMetrics metrics = sim::compute_run_metrics(m, scenario, result.series);
  sim::write_run_outputs(o.output_dir,
                         io::checked_table_text(o.output_dir + "/timeseries.csv",
                                                [&] { return sim::timeseries_csv(m, result.series); }),
                         sim::metrics_to_json(m, scenario, metrics, result.stats));
  if (!o.quiet) {
    std::size_t rows = 0;
    for (bool b : result.series.in_output) rows += b;
    std::printf(
        "Scenario %s on grid %s, %.1f s open loop (no IBR support), %zu output rows, "
        "metrics on %zu samples\n",
        scenario.name.c_str(), grid.name.c_str(), scenario.duration_s, rows,
        result.series.t_s.size());
    std::fputs(sim::format_metrics_table(m, metrics).c_str(), stdout);
    std::printf("wrote %s/timeseries.csv, %s/metrics.json\n", o.output_dir.c_str(),
                o.output_dir.c_str());
  }
}

}  // namespace

void register_simulate(CLI::App& app) {
  auto opts = std::make_shared<SimulateOptions>();
  CLI::App* sub = app.add_subcommand(
      "simulate",
      "Run an ffr.scenario/1 file against the full-order plant: open loop (CVODE), or with a "
      "control block in closed loop (primary, observer, MPC or PI-AGC); write timeseries.csv, "
      "metrics.json and, with an MPC, mpc_log.csv into OUTDIR.");
  sub->add_option("SCENARIO", opts->scenario, "scenario (ffr.scenario/1 JSON)")->required();
  sub->add_option("-o,--output", opts->output_dir, "output folder (created if missing)")
      ->required();
  sub->add_flag("-q,--quiet", opts->quiet, "no progress and no table");
  sub->callback([opts] { run(*opts); });
}

}  // namespace ffr::tools
