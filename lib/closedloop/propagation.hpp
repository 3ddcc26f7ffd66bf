#pragma once
/// @file propagation.hpp
/// Propagation of the loop X' = A X + B_d ΔP + B_u u between two samples, the forcing (ΔP, u)
/// constant on the interval: exactly, by a zero-order hold (one matrix exponential per distinct
/// interval length, cached, its entries below round-off dropped and the rest kept sparse when
/// that is a third or less of them; the default), or by CVODE (the reference, re-initialised at every
/// change of the forcing or jump of the state). Each is checked against the other in the tests.
#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "closedloop/loop_system.hpp"
#include "sim/cvode_integrator.hpp"
#include "sim/scenario.hpp"

namespace ffr::closedloop {

/// x ← Φ(τ) x + Ψ_d(τ) ΔP + Ψ_u(τ) u, with (Φ, Ψ_d, Ψ_u) computed once per distinct τ.
class ZohPropagator {
 public:
  ZohPropagator(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Bd, const Eigen::MatrixXd& Bu);
  void step(double tau, const Eigen::VectorXd& dp, const Eigen::VectorXd& u, Eigen::VectorXd& x);
  /// The non-zeros the step for τ keeps of (Φ, Ψ_d, Ψ_u), and whether it keeps them sparse.
  Eigen::Index stored_nonzeros(double tau, bool* sparse = nullptr);

 private:
  struct SparseStep;  // (Φ, Ψ_d, Ψ_u) by their non-zeros (propagation.cpp)
  struct Entry {
    double tau;
    Eigen::MatrixXd Phi, Psi_d, Psi_u;  ///< empty when `sparse` holds them
    std::shared_ptr<const SparseStep> sparse;
  };
  const Entry& entry(double tau);
  Eigen::MatrixXd A_, B_;
  Eigen::Index nd_;
  std::vector<Entry> cache_;
  Eigen::VectorXd tmp_, forcing_;
};

class LoopPropagator {
 public:
  /// CVODE when `use_cvode`, else the zero-order hold.
  LoopPropagator(const LoopSystem& loop, bool use_cvode, const sim::Scenario& scenario);
  ~LoopPropagator();
  /// X from `now` to `next`; `restart`: the forcing changed or X jumped since the last call.
  /// Throws NumericalError naming the state CVODE blamed and the scenario, if CVODE fails.
  void advance(double now, double next, const Eigen::VectorXd& dp, const Eigen::VectorXd& u,
               bool restart, Eigen::VectorXd& X);
  /// CVODE's statistics (zero with the zero-order hold).
  sim::IntegratorStats stats() const;

 private:
  const LoopSystem& loop_;
  const sim::Scenario& scenario_;
  std::unique_ptr<ZohPropagator> zoh_;
  std::unique_ptr<sim::LinearCvode> cvode_;
  bool fresh_ = true;
};

}  // namespace ffr::closedloop
