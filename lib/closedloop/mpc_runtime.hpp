#pragma once
/// @file mpc_runtime.hpp
/// The MPC at run time: at each SCADA instant it forms the QP parameter p = [ξ_0; ΔP̂; u_{−1}]
/// from the loop state (ξ_0 = [x̂; the primary filters' states], the plant's own, as the exact
/// embedding predicts them), re-targets the frozen condensed QP to it, solves it with the
/// previous active set as the warm start, and keeps the plan u_0 .. u_{Ω−1} (absolute
/// setpoints) that the moves then apply through a zero-order hold at Δt.
///
/// A failed solve (infeasible, iteration limit, non-finite solution) or a non-finite estimate
/// keeps the last applied plan; it is recorded (applied = false) and counted, never fatal.
#include <Eigen/Core>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "closedloop/loop_system.hpp"
#include "mpc/controller.hpp"
#include "qp/qp.hpp"

namespace ffr::closedloop {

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
  /// The distributed MPC's coordination (0 with the centralised one): iterations, and the
  /// largest time one region spent in its local solves at this instant.
  int coordination_iterations = 0;
  bool polish_tried = false, polished = false;  ///< distributed: the coordinator's polish ran, was kept
  int local_solves = 0, local_primal_finishes = 0;  ///< distributed: mpc::DistributedResult's
  double area_solve_time_s = 0.0;
};

/// Failure injection for the tests only (no command sets it): called at every MPC solve with
/// the solve's time and its parameter p = [ξ_0; ΔP̂; u_{−1}] (the sampled estimate), which it
/// may corrupt (e.g. a NaN), before the runner checks and solves.
struct TestHooks {
  std::function<void(double t_s, Eigen::VectorXd& parameter)> corrupt_estimate;
};

class MpcRuntime {
 public:
  /// @param backend  a QP backend name (qp::make_solver)
  MpcRuntime(const mpc::Controller& controller, const StateLayout& layout, const std::string& backend);
  /// The plant's outputs y = C_outputs [x; z] (LoopSystem::C_outputs): a controller with per-area
  /// observers takes the tie flows of its prediction state from them (measured, not estimated).
  void use_measurements(const Eigen::MatrixXd& C_outputs) { C_outputs_ = &C_outputs; }
  /// Solves at `now` from the loop state X and the setpoint in force `u`; returns the record.
  SolveRecord solve(double now, const Eigen::VectorXd& X, const Eigen::VectorXd& u,
                    const TestHooks* hooks);
  /// At a move instant `now`: the plan's setpoint for it into `u` (unchanged before any plan).
  void move(double now, Eigen::VectorXd& u) const;
  /// The prediction model stepped with the current plan from parameter p, h + 1 values of Δf
  /// (for the tests' exactness check of the first solve).
  std::vector<Eigen::VectorXd> predicted_df(const Eigen::VectorXd& parameter) const;

 private:
  int num_slacks() const;
  SolveRecord solve_distributed(double now, const Eigen::VectorXd& u, SolveRecord rec);
  const mpc::Controller& k_;
  StateLayout layout_;
  std::unique_ptr<qp::QpSolver> solver_;
  std::unique_ptr<mpc::DistributedSolver> distributed_;  ///< architecture "distributed"
  qp::QpProblem problem_;
  qp::ActiveSet warm_;
  Eigen::VectorXd param_;
  std::vector<Eigen::VectorXd> plan_;  ///< absolute setpoints u_0..u_{Ω−1} of the last good solve
  double plan_start_ = 0.0;
  const Eigen::MatrixXd* C_outputs_ = nullptr;
};

}  // namespace ffr::closedloop
