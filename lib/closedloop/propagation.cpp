#include "closedloop/propagation.hpp"

#include <cmath>

#include "io/errors.hpp"
#include "lti/dense.hpp"

namespace ffr::closedloop {

ZohPropagator::ZohPropagator(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Bd,
                             const Eigen::MatrixXd& Bu)
    : A_(A), B_(A.rows(), Bd.cols() + Bu.cols()), nd_(Bd.cols()) {
  B_ << Bd, Bu;
}

void ZohPropagator::step(double tau, const Eigen::VectorXd& dp, const Eigen::VectorXd& u,
                         Eigen::VectorXd& x) {
  const Entry& e = entry(tau);
  tmp_.noalias() = e.Phi * x;
  tmp_.noalias() += e.Psi_d * dp;
  tmp_.noalias() += e.Psi_u * u;
  x.swap(tmp_);
}

const ZohPropagator::Entry& ZohPropagator::entry(double tau) {
  for (const auto& e : cache_)
    if (std::abs(e.tau - tau) <= 1e-12 * tau) return e;
  lti::ZeroOrderHold d = lti::zero_order_hold(A_, B_, tau);
  cache_.push_back(
      {tau, std::move(d.Phi), d.Gamma.leftCols(nd_), d.Gamma.rightCols(B_.cols() - nd_)});
  return cache_.back();
}

LoopPropagator::LoopPropagator(const LoopSystem& loop, bool use_cvode,
                               const sim::Scenario& scenario)
    : loop_(loop), scenario_(scenario) {
  if (use_cvode)
    cvode_ = std::make_unique<sim::LinearCvode>(loop.A, scenario.integrator);
  else
    zoh_ = std::make_unique<ZohPropagator>(loop.A, loop.B_disturbance, loop.B_ibr);
}

LoopPropagator::~LoopPropagator() = default;

void LoopPropagator::advance(double now, double next, const Eigen::VectorXd& dp,
                             const Eigen::VectorXd& u, bool restart, Eigen::VectorXd& X) {
  if (zoh_) {
    zoh_->step(next - now, dp, u, X);
    return;
  }
  try {
    if (fresh_ || restart) {
      cvode_->reset(now, X, loop_.B_disturbance * dp + loop_.B_ibr * u, scenario_.duration_s);
      fresh_ = false;
    }
    X = cvode_->advance(next);
  } catch (const NumericalError& e) {
    const long j = cvode_->failed_state();
    throw NumericalError("simulate: " + std::string(e.what()) +
                         (j >= 0 ? " = " + loop_.describe_state(j) : std::string()) + " (" +
                         scenario_.source_file +
                         "); the run is stopped and nothing is written (raise "
                         "integrator.max_num_steps or check the loop's stability)");
  }
}

sim::IntegratorStats LoopPropagator::stats() const {
  return cvode_ ? cvode_->stats() : sim::IntegratorStats{};
}

}  // namespace ffr::closedloop
