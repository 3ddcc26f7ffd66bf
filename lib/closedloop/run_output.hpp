#pragma once
/// @file run_output.hpp
/// The closed-loop run's files (docs/outputs.md §closed loop): timeseries.csv, mpc_log.csv and
/// metrics.json (the open-loop metrics plus control effort, constraint violations and the QP
/// solve count), and the terminal table.
#include <optional>
#include <string>

#include "closedloop/closed_loop.hpp"
#include "io/json_reader.hpp"
#include "sim/sim_output.hpp"

namespace ffr::closedloop {

/// The worst excess of one constraint over the run (absent: never violated).
struct Violation {
  double excess = 0.0;  ///< in the constraint's unit (see docs/outputs.md)
  double time_s = 0.0;
  std::string where;    ///< region or tie-line
};

struct RunSummary {
  sim::RunMetrics metrics;
  double effort_window_s = 30.0;
  double control_effort = 0.0;          ///< ∫ Σ_i |λ_i μ_i| dt over the window, pu·s
  double control_effort_squared = 0.0;  ///< ∫ Σ_i (λ_i μ_i)² dt, pu²·s
  std::optional<Violation> scheduled, headroom, slew, tie, ufls;
  int mpc_solves = 0, failed_qp_solves = 0;
  double max_solve_time_s = 0.0, median_solve_time_s = 0.0;
};

/// The open-loop Timeseries view of a closed-loop result (for the shared metrics and tests).
/// The run's mode as metrics.json names it ("primary_and_mpc", "pi_agc_only", ...).
const char* mode_name(const sim::ControlSpec& control);

sim::Timeseries as_timeseries(const RunInputs& inputs, const RunResult& result);

RunSummary summarise(const RunInputs& inputs, const RunResult& result);

/// The output table (docs/closed_loop.md §4) and its CSV text.
io::Table closed_loop_table(const RunInputs& inputs, const RunResult& result);
std::string closed_loop_csv(const RunInputs& inputs, const RunResult& result);
/// One row per solve: time, status, iterations, objective, slacks, active constraints per
/// kind, residuals, solve time.
std::string mpc_log_csv(const RunInputs& inputs, const RunResult& result);
io::Json closed_loop_metrics_json(const RunInputs& inputs, const RunResult& result,
                                  const RunSummary& summary);
std::string format_run_table(const RunInputs& inputs, const RunSummary& summary);

/// The run's files (mpc_log.csv only with an MPC), each formed and checked (no non-finite
/// number) before anything is written: (name, content) for io::RunFolder::commit. `out_dir`
/// names the files in messages.
std::vector<std::pair<std::string, std::string>> closed_loop_files(const std::string& out_dir,
                                                                   const RunInputs& inputs,
                                                                   const RunResult& result,
                                                                   const RunSummary& summary,
                                                                   sim::TimeseriesFormat format =
                                                                       sim::TimeseriesFormat::kCsv);

/// Writes the run's files as the run folder out_dir (io::RunFolder: replaced in one step).
void write_closed_loop_outputs(const std::string& out_dir, const RunInputs& inputs,
                               const RunResult& result, const RunSummary& summary);

}  // namespace ffr::closedloop
