#include "closedloop/deadband.hpp"

#include <cmath>
#include <limits>

#include "lti/dense.hpp"

namespace ffr::closedloop {

double deadband_value(double x, double band, bool step) {
  if (std::abs(x) < band) return 0.0;
  if (step) return x;
  return x - (x > 0.0 ? band : -band);
}

SwitchedLoop::SwitchedLoop(Eigen::MatrixXd A_open, Eigen::MatrixXd B_forcing, Eigen::MatrixXd E,
                           std::vector<int> frequency_states, DeadbandParameters parameters)
    : A_open_(std::move(A_open)),
      B_(std::move(B_forcing)),
      E_(std::move(E)),
      fs_(std::move(frequency_states)),
      p_(parameters) {
  const std::size_t N = fs_.size();
  const bool identity = p_.band == 0.0 && p_.hysteresis == 0.0;
  frozen_ = identity;
  engaged_.assign(N, identity);
  sign_.assign(N, 1.0);
  off_since_.assign(N, -std::numeric_limits<double>::infinity());
}

SwitchedLoop::Mode& SwitchedLoop::mode() {
  auto it = modes_.find(engaged_);
  if (it != modes_.end()) return it->second;
  Mode m;
  m.A = A_open_;
  for (std::size_t i = 0; i < fs_.size(); ++i)
    if (engaged_[i]) m.A.col(fs_[i]) -= E_.col(static_cast<Eigen::Index>(i));
  return modes_.emplace(engaged_, std::move(m)).first->second;
}

Eigen::VectorXd SwitchedLoop::inputs(const Eigen::VectorXd& f) const {
  const Eigen::Index N = static_cast<Eigen::Index>(fs_.size());
  Eigen::VectorXd in(f.size() + N);
  in.head(f.size()) = f;
  for (Eigen::Index i = 0; i < N; ++i) {
    const std::size_t k = static_cast<std::size_t>(i);
    in(f.size() + i) = engaged_[k] && !p_.step ? sign_[k] * p_.band : 0.0;
  }
  return in;
}

Eigen::VectorXd SwitchedLoop::primary_input(const Eigen::VectorXd& X) const {
  const Eigen::Index N = static_cast<Eigen::Index>(fs_.size());
  Eigen::VectorXd e = Eigen::VectorXd::Zero(N);
  for (Eigen::Index i = 0; i < N; ++i) {
    const std::size_t k = static_cast<std::size_t>(i);
    if (engaged_[k]) e(i) = -X(fs_[k]) + (p_.step ? 0.0 : sign_[k] * p_.band);
  }
  return e;
}

void SwitchedLoop::propagate(Mode& m, double tau, const Eigen::VectorXd& in,
                             const Eigen::VectorXd& X0, Eigen::VectorXd& X1, bool cache) {
  const std::pair<Eigen::MatrixXd, Eigen::MatrixXd>* d = nullptr;
  lti::ZeroOrderHold fresh;
  if (cache)
    for (const auto& e : m.zoh)
      if (std::abs(e.first - tau) <= 1e-12 * tau) d = &e.second;
  if (!d) {
    Eigen::MatrixXd Bin(B_.rows(), B_.cols() + E_.cols());
    Bin << B_, E_;
    fresh = lti::zero_order_hold(m.A, Bin, tau);
    if (cache) {
      m.zoh.push_back({tau, {std::move(fresh.Phi), std::move(fresh.Gamma)}});
      d = &m.zoh.back().second;
    }
  }
  const Eigen::MatrixXd& Phi = d ? d->first : fresh.Phi;
  const Eigen::MatrixXd& Gam = d ? d->second : fresh.Gamma;
  X1.noalias() = Phi * X0;
  X1.noalias() += Gam * in;
}

double SwitchedLoop::guard(int i, const Eigen::VectorXd& X, double t) const {
  const std::size_t k = static_cast<std::size_t>(i);
  if (frozen_) return -std::numeric_limits<double>::infinity();
  const double x = X(fs_[k]);
  if (engaged_[k]) return p_.band - sign_[k] * x;
  if (t < off_since_[k] + p_.min_dwell_s) return -std::numeric_limits<double>::infinity();
  return std::abs(x) - (p_.band + p_.hysteresis);
}

void SwitchedLoop::flip(int i, double t, const Eigen::VectorXd& X) {
  const std::size_t k = static_cast<std::size_t>(i);
  if (engaged_[k]) {
    engaged_[k] = false;
    off_since_[k] = t;
  } else {
    engaged_[k] = true;
    sign_[k] = X(fs_[k]) >= 0.0 ? 1.0 : -1.0;
  }
  switches_.push_back({t, i, engaged_[k]});
}

void SwitchedLoop::settle(double now, const Eigen::VectorXd& X) {
  // At most two flips per region (off, then on again when X is beyond the other edge).
  for (int pass = 0; pass < 2; ++pass)
    for (int i = 0; i < static_cast<int>(fs_.size()); ++i)
      if (guard(i, X, now) >= 0.0) flip(i, now, X);
}

void SwitchedLoop::switch_off(double now) {
  for (int i = 0; i < static_cast<int>(fs_.size()); ++i)
    if (engaged_[static_cast<std::size_t>(i)]) {
      engaged_[static_cast<std::size_t>(i)] = false;
      off_since_[static_cast<std::size_t>(i)] = now;
      switches_.push_back({now, i, false});
    }
  frozen_ = true;
}

void SwitchedLoop::advance(double now, double next, const Eigen::VectorXd& f, Eigen::VectorXd& X) {
  const int N = static_cast<int>(fs_.size());
  double t = now;
  settle(t, X);
  Eigen::VectorXd X1(X.size()), Xm(X.size());
  while (next - t > kCrossingToleranceS) {
    // A dwell that ends inside the interval is a breakpoint.
    double t_end = next;
    if (!frozen_)
      for (int i = 0; i < N; ++i) {
        const std::size_t k = static_cast<std::size_t>(i);
        const double te = off_since_[k] + p_.min_dwell_s;
        if (!engaged_[k] && te > t && te < t_end) t_end = te;
      }
    const double tau = t_end - t;
    Mode& m = mode();
    const Eigen::VectorXd in = inputs(f);
    propagate(m, tau, in, X, X1, t == now && t_end == next);
    // The earliest crossing among the regions whose guard is on the switching side at the end.
    double best = tau;
    int who = -1;
    for (int i = 0; i < N; ++i) {
      if (guard(i, X1, t) < 0.0) continue;
      // Illinois: g(lo) < 0 ≤ g(hi).
      double lo = 0.0, hi = tau, glo = guard(i, X, t), ghi = guard(i, X1, t);
      int side = 0;
      for (int it = 0; it < 200 && hi - lo > kCrossingToleranceS; ++it) {
        double mid = hi - ghi * (hi - lo) / (ghi - glo);
        if (!(mid > lo && mid < hi)) mid = 0.5 * (lo + hi);
        propagate(m, mid, in, X, Xm, false);
        const double gm = guard(i, Xm, t);
        if (gm >= 0.0) {
          hi = mid;
          ghi = gm;
          if (side == 1) glo *= 0.5;
          side = 1;
        } else {
          lo = mid;
          glo = gm;
          if (side == -1) ghi *= 0.5;
          side = -1;
        }
      }
      if (hi < best || who < 0) {
        best = hi;
        who = i;
      }
    }
    if (who < 0) {
      X = X1;
      t = t_end;
      settle(t, X);
      continue;
    }
    if (best < tau) {
      propagate(m, best, in, X, Xm, false);
      X = Xm;
    } else {
      X = X1;
    }
    t = best < tau ? t + best : t_end;
    flip(who, t, X);
    settle(t, X);
  }
}

}  // namespace ffr::closedloop
