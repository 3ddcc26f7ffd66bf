#pragma once
/// @file simulate.hpp
/// The one entry point that runs any scenario and writes its outputs: `ffr simulate` and the
/// separate runner `ffr-run` both call simulate(), so they give the same files byte for byte.
///
///  - A scenario with a control block, pseudorandom levels, noise, profiles or grid edits runs
///    in closed loop (closedloop::run: the full plant, primary, observer and MPC or PI-AGC);
///    it writes timeseries.csv, metrics.json and, with an MPC, mpc_log.csv.
///  - A scenario of steps alone is the open-loop case (no IBR support) of paper Fig. 2, run by
///    CVODE (sim::simulate_open_loop); it writes timeseries.csv and metrics.json.
#include <string>

namespace ffr::closedloop {

struct SimulateOptions {
  std::string scenario;    ///< ffr.scenario/1 file
  std::string output_dir;  ///< the run folder (created; written whole or not at all)
  bool progress = true;    ///< a line per second on stderr for runs longer than a second
  bool accept_edited = false;  ///< run artifacts edited since ffr wrote them (metrics.json says so)
  /// The most memory the run's samples may take (GB; sim::kDefaultMaxRunMemoryGb): a larger run
  /// is refused before it starts (`--max-memory-gb`).
  double max_memory_gb = 2.0;
  /// `--grid`, `--primary`, `--controller`: files (relative to the working directory) that
  /// replace the scenario's grid and control.primary / control.controller (empty: the
  /// scenario's). A pipeline's own artifacts run with the shipped scenarios this way.
  std::string grid, primary, controller;
  /// `--timings`: one line on stderr with where the run's wall time went (load, run, metrics,
  /// format, write, sync; docs/outputs.md "Where the time goes").
  bool timings = false;
  /// `--timeseries npy`: the time series as timeseries.npy (binary, full precision) instead of
  /// timeseries.csv (docs/outputs.md §3.1).
  bool timeseries_npy = false;
};

/// Runs the scenario and writes its outputs into options.output_dir. Returns the report (the
/// run's headline table and the files written) for the caller to print. Throws InputError for
/// bad inputs, NumericalError for a failed run (nothing written either way).
std::string simulate(const SimulateOptions& options);

}  // namespace ffr::closedloop
