#include "closedloop/propagation.hpp"

#include <Eigen/Sparse>
#include <cmath>
#include <limits>

#include "io/errors.hpp"
#include "lti/dense.hpp"

namespace ffr::closedloop {

ZohPropagator::ZohPropagator(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Bd,
                             const Eigen::MatrixXd& Bu)
    : A_(A), B_(A.rows(), Bd.cols() + Bu.cols()), nd_(Bd.cols()) {
  B_ << Bd, Bu;
}

// A large grid's loop is sparse (its regions meet through few tie-lines), and over one sample
// (0.01 s) the exponential's entries decay fast with the distance between regions: at N = 100
// (1361 states) 2.6 % of Φ's entries are above its round-off. A product with the dense Φ at every
// sample reads all of it (15 MB at N = 100, 6000 samples in a 60 s run); by its non-zeros it
// reads those only.
struct ZohPropagator::SparseStep {
  Eigen::SparseMatrix<double, Eigen::RowMajor> Phi, Psi;  // Psi = [Ψ_d Ψ_u]
};


void ZohPropagator::step(double tau, const Eigen::VectorXd& dp, const Eigen::VectorXd& u,
                         Eigen::VectorXd& x) {
  const Entry& e = entry(tau);
  if (e.sparse) {
    forcing_.resize(dp.size() + u.size());
    forcing_ << dp, u;
    tmp_.noalias() = e.sparse->Phi * x;
    tmp_.noalias() += e.sparse->Psi * forcing_;
  } else {
    tmp_.noalias() = e.Phi * x;
    tmp_.noalias() += e.Psi_d * dp;
    tmp_.noalias() += e.Psi_u * u;
  }
  x.swap(tmp_);
}

Eigen::Index ZohPropagator::stored_nonzeros(double tau, bool* sparse) {
  const Entry& e = entry(tau);
  if (sparse) *sparse = e.sparse != nullptr;
  if (e.sparse) return e.sparse->Phi.nonZeros() + e.sparse->Psi.nonZeros();
  return (e.Phi.array() != 0.0).count() + (e.Psi_d.array() != 0.0).count() +
         (e.Psi_u.array() != 0.0).count();
}

const ZohPropagator::Entry& ZohPropagator::entry(double tau) {
  for (const auto& e : cache_)
    if (std::abs(e.tau - tau) <= 1e-12 * tau) return e;
  lti::ZeroOrderHold d = lti::zero_order_hold(A_, B_, tau);
  // Ψ_d and Ψ_u each against their own largest entry (their inputs' scales differ).
  const Eigen::Index nz_phi = lti::drop_roundoff(d.Phi),
                     nz_gamma = lti::drop_roundoff(d.Gamma.leftCols(nd_)) +
                                lti::drop_roundoff(d.Gamma.rightCols(B_.cols() - nd_));
  if (lti::mostly_zero(nz_phi + nz_gamma, d.Phi.size() + d.Gamma.size())) {
    auto sp = std::make_shared<SparseStep>();
    sp->Phi = d.Phi.sparseView(0.0, 0.0);
    sp->Psi = d.Gamma.sparseView(0.0, 0.0);
    cache_.push_back({tau, {}, {}, {}, std::move(sp)});
  } else {
    cache_.push_back({tau, std::move(d.Phi), d.Gamma.leftCols(nd_),
                      d.Gamma.rightCols(B_.cols() - nd_), nullptr});
  }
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
