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
///   X = [x_plant; z_primary; z_observer; ∫ACE],   X' = A_cl X + B_d ΔP + B_u u
///
/// (closedloop/loop_system.hpp), propagated exactly by a zero-order hold (a matrix exponential
/// per distinct interval length, the default) or by CVODE (the reference; each checked against
/// the other in the tests). The other parts: the disturbance and the event detectors
/// (disturbance.hpp), the time grid (time_grid.hpp), the MPC runtime (mpc_runtime.hpp), the
/// PI-AGC (pi_agc.hpp) and the propagation (propagation.hpp); run() composes them.
#include <Eigen/Core>
#include <functional>
#include <optional>
#include <vector>

#include "closedloop/deadband.hpp"
#include "closedloop/mpc_runtime.hpp"
#include "closedloop/pi_agc.hpp"
#include "closedloop/run_inputs.hpp"
#include "sim/cvode_integrator.hpp"
#include "sim/open_loop.hpp"

namespace ffr::closedloop {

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
  /// The PI-AGC's gains and sampled-data stability (runs with secondary "pi_agc").
  std::optional<AgcSetup> agc;
  sim::IntegratorStats cvode_stats;
  // Remark 3 hand-over: the deadband's switches, and the supervisor's hand-over (t < 0: none) with
  // the primary output moved into the MPC setpoint then (pu of the IBR rating).
  std::vector<DeadbandSwitch> deadband_switches;
  double handover_t_s = -1.0;
  Eigen::VectorXd handover_transfer_pu;
};

using ProgressFn = std::function<void(double, double)>;

/// Runs the scenario. Failures:
///  - a failed QP solve (infeasible, iteration limit, non-finite solution) or a non-finite
///    estimate: the last applied plan is held, the solve is logged (applied = false) and
///    counted (RunResult::failed_solves, metrics.json `failed_qp_solves`); never fatal;
///  - a diverged loop (a state beyond the bounds of sim::find_divergence: |Δf| > f0/2, another
///    state of the plant, primary or observer beyond 1e6, or any non-finite state) or a CVODE
///    failure: NumericalError naming the time, the state (and its region) and the cause, before
///    anything is written;
///  - a run whose samples (and MPC solves) would take more than `max_memory_gb`: InputError
///    naming the count, the memory, the limit and the fix, before the time grid is formed.
RunResult run(const RunInputs& inputs, const ProgressFn& progress = {},
              const TestHooks* hooks = nullptr,
              double max_memory_gb = sim::kDefaultMaxRunMemoryGb);

}  // namespace ffr::closedloop
