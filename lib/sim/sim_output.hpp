#pragma once
/// @file sim_output.hpp
/// The output folder of `ffr simulate` (docs/outputs.md): timeseries.csv and metrics.json, each
/// written atomically, and the metrics table printed to the terminal.
#include <string>
#include <utility>
#include <vector>

#include "io/csv.hpp"
#include "io/json_reader.hpp"
#include "model/model_builder.hpp"
#include "sim/metrics.hpp"
#include "sim/open_loop.hpp"

namespace ffr::sim {

struct TieMetrics {
  std::string name;
  double max_abs_flow_pu = 0.0;
  double final_flow_pu = 0.0;
  double limit_pu = 0.0;
  bool limit_exceeded = false;
};

struct RunMetrics {
  std::vector<RegionMetrics> regions;
  std::vector<TieMetrics> tie_lines;
};

/// Metrics of every region (Hz, using f0 of the model) and tie-line of a run.
RunMetrics compute_run_metrics(const model::Model& model, const Scenario& scenario,
                               const Timeseries& series);

/// The output table: t_s, df_<region>_hz..., rocof_<region>_hz_per_s..., ptie_<line>_pu...,
/// dp_<region>_pu... (names in their column form, io::column_name_part); one row per output
/// sample.
io::Table timeseries_table(const model::Model& model, const Timeseries& series);
/// Its CSV text (io::table_csv).
std::string timeseries_csv(const model::Model& model, const Timeseries& series);

/// How a run writes its time series (`--timeseries`): timeseries.csv (text, the default) or
/// timeseries.npy (NumPy, binary: io::table_npy).
enum class TimeseriesFormat { kCsv, kNpy };
const char* timeseries_file_name(TimeseriesFormat format);
/// (name, content) of the run's time series, checked (no non-finite number; the message names
/// out_dir/name).
std::pair<std::string, std::string> timeseries_file(const std::string& out_dir,
                                                    const io::Table& table,
                                                    TimeseriesFormat format);

io::Json metrics_to_json(const model::Model& model, const Scenario& scenario,
                         const RunMetrics& metrics, const IntegratorStats& stats);

/// Fixed-width table of the region metrics.
std::string format_metrics_table(const model::Model& model, const RunMetrics& metrics);

/// The files a run folder may hold (open or closed loop): a run replaces its whole folder
/// (io::RunFolder), so a folder with anything else in it is refused.
const std::vector<std::string>& run_file_names();

/// The files of an open-loop run, each checked (no non-finite number) before anything is
/// written: (name, content) for io::RunFolder::commit.
std::vector<std::pair<std::string, std::string>> run_files(const std::string& out_dir,
                                                           const std::string& csv,
                                                           const io::Json& metrics);

/// Writes timeseries.csv and metrics.json as the run folder `out_dir` (io::RunFolder: replaced
/// in one step, locked while it is written).
void write_run_outputs(const std::string& out_dir, const std::string& csv, const io::Json& metrics);

}  // namespace ffr::sim
