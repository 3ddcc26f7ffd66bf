#pragma once
/// @file closed_loop.hpp
/// The closed-loop runner (paper Sec. IV, VI; docs/closed_loop.md): the full-order plant with
/// the continuous primary F_i(s) of every region, the continuous Kalman-Bucy observer driven by
/// the measured outputs and the applied IBR injection, and the MPC solved at the SCADA instants
/// (first h steps applied through a zero-order hold at Δt, u carried over between solves), or a
/// PI-AGC baseline dispatched at the same instants. Everything is frozen in the artifacts: the
/// runner derives nothing.
///
/// Between two breakpoints (a disturbance change, a setpoint move, a sample) the loop is linear
/// time-invariant with constant forcing:
///
///   X = [x_plant; z_observer; ∫ACE],   X' = A_cl X + B_d ΔP + B_u u
///
/// propagated exactly by a zero-order hold (matrix exponential per distinct interval length, the
/// default) or by CVODE (the reference; each checked against the other in the tests).
#include <Eigen/Dense>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "model/model_builder.hpp"
#include "mpc/artifacts.hpp"
#include "mpc/controller.hpp"
#include "sim/cvode_integrator.hpp"
#include "sim/scenario.hpp"

namespace ffr::closedloop {

/// The artifacts of a run, loaded and cross-checked by load_run.
struct RunInputs {
  sim::Scenario scenario;
  model::Model model;  ///< the plant: the scenario's grid with grid_set applied
  std::optional<mpc::PrimaryArtifact> primary;
  std::optional<mpc::Controller> controller;
};

/// Loads the scenario's grid, primary.json and controller.json and checks that they belong
/// together (InputError naming the files and what to re-run otherwise).
RunInputs load_run(const std::string& scenario_path);

/// Loaded artifacts kept by path, so that a study loads each primary.json, controller.json and
/// grid once however many cases name them (not thread-safe: fill it before sharing).
struct ArtifactCache {
  std::map<std::string, mpc::PrimaryArtifact> primary;
  std::map<std::string, mpc::Controller> controller;
  std::map<std::string, std::string> file_hash;
};

/// load_run for a scenario already loaded (e.g. edited by a study), using `cache` if given.
RunInputs load_run(sim::Scenario scenario, ArtifactCache* cache);

struct SolveRecord {
  double t_s = 0.0;
  qp::QpStatus status = qp::QpStatus::kSolved;
  int iterations = 0;
  double objective = 0.0;
  double primal_residual = 0.0, dual_residual = 0.0, solve_time_s = 0.0;
  Eigen::VectorXd slacks;             ///< ε_f (N), ε_r (N), ε_t (L), ε_u (N)
  std::vector<std::pair<std::string, int>> active;  ///< active rows per constraint kind
  bool applied = true;                ///< false: failed, the previous plan kept
  /// The estimate (the QP parameter) was not finite: no solve, logged "non_finite_estimate".
  bool non_finite_estimate = false;
  std::string message;
  Eigen::VectorXd parameter;          ///< p = [ξ_0; ΔP̂; u_{−1}] of this solve
  Eigen::MatrixXd plan;               ///< N x Ω: the setpoints u_0..u_{Ω−1} (applied solves)
};

struct RunResult {
  std::vector<double> t_s;
  std::vector<bool> in_output;
  // Samples x regions (tie: samples x lines). Δf and RoCoF in pu and pu/s; u in pu of the IBR
  // rating; tie flows in pu of the system base; disturbances in pu of the region base.
  Eigen::MatrixXd df, rocof, u_primary, u_secondary, injection, tie, dp_hat, dp;
  std::vector<SolveRecord> solves;
  int failed_solves = 0;
  /// The first MPC solve's predicted Δf (pu) at its instant + kΔt, k = 0..h (for tests).
  std::vector<Eigen::VectorXd> first_prediction_df;
  double first_prediction_t_s = -1.0;
  long propagation_steps = 0;
  sim::IntegratorStats cvode_stats;
};

using ProgressFn = std::function<void(double, double)>;

/// Failure injection for the tests only (no command sets it): called at every MPC solve with
/// the solve's time and its parameter p = [ξ_0; ΔP̂; u_{−1}] (the sampled estimate), which it
/// may corrupt (e.g. a NaN), before the runner checks and solves.
struct TestHooks {
  std::function<void(double t_s, Eigen::VectorXd& parameter)> corrupt_estimate;
};

/// Runs the scenario. Failures:
///  - a failed QP solve (infeasible, iteration limit, non-finite solution) or a non-finite
///    estimate: the last applied plan is held, the solve is logged (applied = false) and
///    counted (RunResult::failed_solves, metrics.json `failed_qp_solves`); never fatal;
///  - a non-finite state of the loop (plant, observer, AGC) or a CVODE failure: NumericalError
///    naming the time and the state, before anything is written.
RunResult run(const RunInputs& inputs, const ProgressFn& progress = {},
              const TestHooks* hooks = nullptr);

}  // namespace ffr::closedloop
