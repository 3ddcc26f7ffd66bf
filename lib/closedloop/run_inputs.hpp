#pragma once
/// @file run_inputs.hpp
/// What a run needs, loaded and cross-checked: the scenario, the full-order plant (its grid with
/// the scenario's grid_set applied), and the frozen primary design and controller it names.
#include <map>
#include <optional>
#include <string>

#include "model/model_builder.hpp"
#include "mpc/controller.hpp"
#include "primary/primary_artifact.hpp"
#include "sim/scenario.hpp"

namespace ffr::closedloop {

/// The artifacts of a run, loaded and cross-checked by load_run.
struct RunInputs {
  sim::Scenario scenario;
  model::Model model;  ///< the plant: the scenario's grid with grid_set applied
  std::optional<primary::PrimaryArtifact> primary;
  std::optional<mpc::Controller> controller;
};

/// Loads the scenario's grid, primary.json and controller.json and checks that they belong
/// together (InputError naming the files and what to re-run otherwise).
RunInputs load_run(const std::string& scenario_path);

/// Loaded artifacts kept by path, so that a study loads each primary.json, controller.json and
/// grid once however many cases name them (not thread-safe: fill it before sharing).
struct ArtifactCache {
  std::map<std::string, primary::PrimaryArtifact> primary;
  std::map<std::string, mpc::Controller> controller;
  std::map<std::string, std::string> file_hash;
};

/// load_run for a scenario already loaded (e.g. edited by a study), using `cache` if given.
RunInputs load_run(sim::Scenario scenario, ArtifactCache* cache);

}  // namespace ffr::closedloop
