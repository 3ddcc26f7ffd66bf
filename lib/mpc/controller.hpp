#pragma once
/// @file controller.hpp
/// The frozen secondary controller `ffr.controller/1` (docs/controller.md): everything the
/// closed-loop runner needs, so that it only loads, forms vectors and solves.
///
///  - observer: the continuous Kalman-Bucy filter on the disturbance-augmented reduced model
///    (its matrices, the filter gain M, the error eigenvalues, the detectability certificate);
///  - primary: θ of every region and the converter constants (the primary filter F_i);
///  - prediction: the discretised prediction model (exact or Tustin primary embedding) and the
///    measured prediction error of both embeddings;
///  - qp: the condensed parametric QP (H, G, c, A, E, lower, upper), p = [ξ_0; ΔP̂; u_{−1}].
///
/// Provenance: the files and hashes of reduced.json, primary.json and the ffr.mpc/1 settings,
/// and the grid they were made for (checked to agree when the controller is designed).
#include <string>
#include <vector>

#include "mpc/artifacts.hpp"
#include "mpc/condensed_qp.hpp"
#include "mpc/lifted_qp.hpp"
#include "mpc/mpc_settings.hpp"
#include "mpc/prediction.hpp"
#include "observer/kalman_bucy.hpp"

namespace ffr::mpc {

struct InputRecord {
  std::string file, hash;
};

struct Controller {
  std::string file, hash;  ///< set by the loader
  std::string grid_name, grid_hash;
  InputRecord reduced, primary, settings_file;
  double f0_hz = 60.0;
  std::vector<std::string> region_names, tie_names;
  std::vector<double> ibr_share;
  MpcSettings settings;
  qp::QpSettings qp_settings;
  // Observer: ż = A z + B_ibr μ + M (y − C z), z = [x̂; ΔP̂], y = [Δf (pu); tie flows (pu)].
  Eigen::MatrixXd observer_A, observer_B_ibr, observer_C, observer_gain;
  Eigen::VectorXcd observer_error_eigenvalues;
  std::vector<std::string> observer_state_names;
  bool detectable = false;
  // Primary filters.
  primary::ConverterSettings converter;
  std::vector<primary::PrimaryParameters> theta;
  // Prediction and QP.
  PredictionModel prediction;
  double prediction_error_exact_hz = 0.0, prediction_error_tustin_hz = 0.0;
  CondensedQp qp;
  int num_regions() const { return static_cast<int>(region_names.size()); }
  int num_reduced_states() const { return prediction.num_reduced_states; }
};

/// One test solve of the QP by a backend (recorded in controller.json and printed).
struct TestSolve {
  std::string backend;
  qp::QpResult result;
};

struct ControllerDesign {
  Controller controller;
  observer::KalmanBucyObserver observer;
  std::vector<TestSolve> test_solves;
  Eigen::VectorXd test_parameter;
  std::string test_parameter_description;
  std::string skipped_reference;  ///< why the Ipopt test solve was skipped (large grids), or empty
};

/// Throws InputError, naming both files and what to re-run, if the artifacts were made for
/// different grids (their recorded grid hashes differ).
void check_same_grid(const ReducedArtifact& reduced, const PrimaryArtifact& primary);

/// Everything design_controller requires of its two artifacts, before any numerics: neither is
/// stale (check_grid_not_stale), both were made for the same grid (check_same_grid), and they
/// list the same regions in the same order. Throws InputError naming the files, the field and
/// the command to re-run.
void check_artifacts_agree(const ReducedArtifact& reduced, const PrimaryArtifact& primary);

/// Designs the controller. Throws InputError if the artifacts do not belong together (another
/// grid, other regions), NumericalError if the observer cannot be designed (undetectable pair,
/// no stabilising Riccati solution) or a test solve fails.
ControllerDesign design_controller(const ReducedArtifact& reduced, const PrimaryArtifact& primary,
                                   const MpcConfig& config, bool reference_solve = true);

io::Json controller_to_json(const ControllerDesign& design);
/// Reads controller.json; every complaint names the file, the JSON pointer, the value and what
/// was expected.
Controller load_controller(const std::string& path);

std::string format_controller_report(const ControllerDesign& design);

}  // namespace ffr::mpc
