#pragma once
// The options of `ffr simulate` and `ffr-run` (the same run from two programs), registered once.
#include <CLI/CLI.hpp>

#include "closedloop/simulate.hpp"

namespace ffr::tools {

inline void add_simulate_options(CLI::App& app, closedloop::SimulateOptions& o, bool& quiet) {
  app.add_option("SCENARIO", o.scenario, "scenario (ffr.scenario/1 JSON)")->required();
  app.add_option("-o,--output", o.output_dir, "output folder (created if missing)")->required();
  app.add_option("--grid", o.grid, "grid file (ffr.grid/1) instead of the scenario's");
  app.add_option("--primary", o.primary, "primary design (ffr.primary/1) instead of the scenario's control.primary");
  app.add_option("--controller", o.controller,
                 "controller (ffr.controller/1) instead of the scenario's control.controller");
  app.add_flag("--accept-edited", o.accept_edited,
               "run a primary.json or controller.json whose content no longer matches its recorded "
               "payload hash (edited by hand); metrics.json records that it did");
  app.add_flag("-q,--quiet", quiet, "no progress and no table");
  app.add_flag("--timings", o.timings,
               "print where the run's time went (load, run, metrics, format, write, sync) on "
               "stderr, in one line");
  app.add_option("--max-memory-gb", o.max_memory_gb,
                 "refuse a run whose samples would take more memory than this (GB, default 2)")
      ->check(CLI::Range(1e-3, 1e6));
  app.add_option_function<std::string>(
         "--timeseries", [&o](const std::string& v) { o.timeseries_npy = v == "npy"; },
         "the time series as timeseries.csv (csv, the default) or timeseries.npy (npy: binary, "
         "full precision, numpy.load; for long runs)")
      ->check(CLI::IsMember({"csv", "npy"}));
}

}  // namespace ffr::tools
