#pragma once
/// @file scenario.hpp
/// The scenario description `ffr.scenario/1` (docs/scenario.md): which grid, which events, how
/// long, the integrator tolerances and the output options.
#include <string>
#include <vector>

#include "sim/cvode_integrator.hpp"

namespace ffr::sim {

/// A step in the power imbalance of one region: ΔP_region += magnitude_pu at time_s.
/// magnitude_pu is generation minus load, pu of the region base: a load increase is negative.
struct StepEvent {
  std::string region;
  int region_index = -1;  ///< resolved against the grid by the caller
  double time_s = 0.0;
  double magnitude_pu = 0.0;
  std::string pointer;  ///< JSON pointer of the event in the scenario file, for messages
};

struct OutputOptions {
  double step_s = 0.01;                  ///< sample period of timeseries.csv
  double rocof_window_s = 0.5;           ///< averaging window of the grid-code RoCoF
  double settling_band_fraction = 0.02;  ///< settling band, fraction of |nadir|
};

struct Scenario {
  std::string name;
  std::string source_file;
  std::string source_hash;
  std::string grid_path;  ///< resolved relative to the scenario file's folder
  double duration_s = 30.0;
  std::vector<StepEvent> events;  ///< sorted by time
  IntegratorOptions integrator;
  OutputOptions output;
};

/// Loads and validates a scenario file (event regions are checked against the grid by
/// resolve_events). Throws InputError naming file, pointer, value and expectation.
Scenario load_scenario(const std::string& path);

/// Sets each event's region_index from `region_names`; throws InputError naming the scenario
/// file, the event's pointer and the known regions if a region is unknown.
void resolve_events(Scenario& scenario, const std::vector<std::string>& region_names);

}  // namespace ffr::sim
