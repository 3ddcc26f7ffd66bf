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
  /// Remark 3 hand-over: the controller the MPC continues with once primary regulation is off
  /// (control.handover.controller; primary_in_prediction false, the same observer).
  std::optional<mpc::Controller> handover_controller;
  bool accept_edited = false;  ///< artifacts whose payload hash no longer matches were let through
};

/// Loads the scenario's grid, primary.json and controller.json and checks that they belong
/// together (InputError naming the files and what to re-run otherwise): each artifact's payload
/// hash (an edited file is refused unless options.accept_edited, and then named on stderr and
/// in metrics.json), the inputs the controller records (resolved from controller.json's folder,
/// so the verdict is the same from any working directory), the grid and the regions.
RunInputs load_run(const std::string& scenario_path, const io::ReadOptions& options = {});

/// Loaded artifacts kept by path, so that a study loads each primary.json, controller.json and
/// grid once however many cases name them (not thread-safe: fill it before sharing).
struct ArtifactCache {
  std::map<std::string, primary::PrimaryArtifact> primary;
  std::map<std::string, mpc::Controller> controller;
  std::map<std::string, std::string> file_hash;
};

/// load_run for a scenario already loaded (e.g. edited by a study), using `cache` if given.
RunInputs load_run(sim::Scenario scenario, ArtifactCache* cache,
                   const io::ReadOptions& options = {});

/// metrics.json's "artifacts": per artifact its file, file hash, payload hash and whether it was
/// an edited file let through (`edited`), and `accept_edited`, the run's --accept-edited.
nlohmann::json artifacts_json(const RunInputs& in);

}  // namespace ffr::closedloop
