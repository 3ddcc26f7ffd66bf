#include "closedloop/pi_agc.hpp"

#include <Eigen/LU>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "closedloop/loop_system.hpp"
#include "io/errors.hpp"
#include "lti/dense.hpp"
#include "sim/scenario.hpp"

namespace ffr::closedloop {

namespace {

// The tie-line cycles: for y in ker(E) (E the N x L incidence matrix), the quantity
// Σ_l y_l ΔP_l / c_l (c_l = the line's coefficient) has derivative Σ_l y_l (Δf_from − Δf_to)
// = (E y)ᵀ Δf = 0 and no input enters it: a left eigenvector at exactly 1 of every sampled loop.
// Rows: the states `kept` (indices into the loop's X); one column per independent cycle.
Eigen::MatrixXd cycle_vectors(const model::Model& m, const std::vector<Eigen::Index>& kept) {
  const int N = m.num_regions(), L = m.num_tie_lines();
  const Eigen::Index s = static_cast<Eigen::Index>(kept.size());
  if (L == 0) return Eigen::MatrixXd(s, 0);
  Eigen::MatrixXd E = Eigen::MatrixXd::Zero(N, L);
  for (int l = 0; l < L; ++l) {
    E(m.tie_lines[static_cast<std::size_t>(l)].from_region, l) = 1.0;
    E(m.tie_lines[static_cast<std::size_t>(l)].to_region, l) = -1.0;
  }
  Eigen::FullPivLU<Eigen::MatrixXd> lu(E);
  if (L - lu.rank() == 0) return Eigen::MatrixXd(s, 0);
  const Eigen::MatrixXd Y = lu.kernel();
  Eigen::MatrixXd W = Eigen::MatrixXd::Zero(s, Y.cols());
  for (int l = 0; l < L; ++l) {
    const auto& t = m.tie_lines[static_cast<std::size_t>(l)];
    const auto at = std::find(kept.begin(), kept.end(), static_cast<Eigen::Index>(t.state));
    W.row(at - kept.begin()) = Y.row(l) / t.coefficient_per_s;
  }
  return W;
}

// The spectral radius of M on ker(Wᵀ), which Wᵀ M = Wᵀ makes invariant: Q₂ᵀ M Q₂ with Q₂ an
// orthonormal basis of the complement of span(W) (from its QR). `residual`: ‖Wqᵀ M − Wqᵀ‖ of
// the orthonormalised W (how exactly the set-aside modes sit at 1).
double deflated_radius(const Eigen::MatrixXd& M, const Eigen::MatrixXd& W, double* residual) {
  const Eigen::Index s = M.rows(), c = W.cols();
  Eigen::MatrixXd R;
  if (c > 0) {
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(W);
    const Eigen::MatrixXd Q = qr.householderQ() * Eigen::MatrixXd::Identity(s, s);
    const Eigen::MatrixXd Wq = Q.leftCols(c);
    if (residual) *residual = (Wq.transpose() * M - Wq.transpose()).norm();
    const Eigen::MatrixXd Q2 = Q.rightCols(s - c);
    R = Q2.transpose() * M * Q2;
  } else {
    R = M;
  }
  return R.rows() > 0 ? lti::eigenvalues(R).cwiseAbs().maxCoeff() : 0.0;
}

}  // namespace

void add_ace_integrators(const model::Model& m, Eigen::Index first_row, Eigen::MatrixXd& A) {
  const int N = m.num_regions(), L = m.num_tie_lines();
  for (int i = 0; i < N; ++i) {
    const auto& r = m.regions[static_cast<std::size_t>(i)];
    A(first_row + i, r.frequency_state) = r.beta_pu;
  }
  for (int l = 0; l < L; ++l) {
    const auto& t = m.tie_lines[static_cast<std::size_t>(l)];
    const double sb = m.system_base_gw;
    A(first_row + t.from_region, t.state) +=
        sb / m.regions[static_cast<std::size_t>(t.from_region)].base_gw;
    A(first_row + t.to_region, t.state) -=
        sb / m.regions[static_cast<std::size_t>(t.to_region)].base_gw;
  }
}

std::vector<AgcRuleFactor> agc_rule_factors(const model::Model& m, const LoopSystem& loop,
                                            double period_s) {
  const int N = m.num_regions(), n = m.num_states();
  const bool with_primary = loop.layout.primary.size > 0;
  const double horizon = std::max(120.0, 30.0 * period_s);
  const double h = std::max(0.01, horizon / 20000.0);
  const long steps = static_cast<long>(std::ceil(horizon / h));
  std::vector<AgcRuleFactor> g(static_cast<std::size_t>(N));
  for (int i = 0; i < N; ++i) {
    const auto& r = m.regions[static_cast<std::size_t>(i)];
    // Region i alone: its own states and its primary filters (z_d, z_c), no tie-line states.
    std::vector<Eigen::Index> idx;
    for (int j = 0; j < r.num_states; ++j) idx.push_back(r.first_state + j);
    if (with_primary) {
      idx.push_back(n + 2 * i);
      idx.push_back(n + 2 * i + 1);
    }
    const Eigen::Index k = static_cast<Eigen::Index>(idx.size());
    Eigen::MatrixXd A(k, k);
    Eigen::MatrixXd b(k, 1);
    for (Eigen::Index p = 0; p < k; ++p) {
      b(p, 0) = loop.plant_B_disturbance(idx[static_cast<std::size_t>(p)], i);
      for (Eigen::Index q = 0; q < k; ++q)
        A(p, q) = loop.plant_A(idx[static_cast<std::size_t>(p)], idx[static_cast<std::size_t>(q)]);
    }
    const lti::ZeroOrderHold d = lti::zero_order_hold(A, b, h);
    const Eigen::Index f = r.frequency_state - r.first_state;
    Eigen::VectorXd x = Eigen::VectorXd::Zero(k), next(k);
    double peak = 0.0, at = 0.0;
    for (long s = 0; s < steps; ++s) {
      next.noalias() = d.Phi * x;
      next += d.Gamma.col(0);  // a unit power step held from t = 0
      x.swap(next);
      if (std::abs(x(f)) > peak) {
        peak = std::abs(x(f));
        at = static_cast<double>(s + 1) * h;
      }
    }
    g[static_cast<std::size_t>(i)] = {r.beta_pu * peak, at};
  }
  return g;
}

std::vector<double> agc_rule_gains(const std::vector<AgcRuleFactor>& factors, double period_s) {
  std::vector<double> k;
  for (const AgcRuleFactor& f : factors)
    k.push_back(kAgcRuleLoopGain / (f.g * std::max(period_s, f.peak_time_s)));
  return k;
}

AgcStability agc_stability(const model::Model& m, const LoopSystem& loop,
                           const std::vector<double>& gains, double period_s) {
  const int N = m.num_regions();
  const Eigen::Index S = loop.layout.size, z0 = loop.layout.agc.first;
  AgcStability out;
  const lti::ZeroOrderHold d = lti::zero_order_hold(loop.A, loop.B_ibr, period_s);
  // u_k = −K z_k: K = diag(K_I,i / λ_i) on the integrators (the dispatch's law, unclipped).
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(N, S);
  for (int i = 0; i < N; ++i)
    K(i, z0 + i) = gains[static_cast<std::size_t>(i)] /
                   std::max(m.regions[static_cast<std::size_t>(i)].ibr_share, 1e-9);
  Eigen::MatrixXd M = d.Phi;
  M.noalias() -= d.Gamma * K;

  // Integrators of regions without IBR drive nothing: their column of M is a unit vector, an
  // eigenvalue 1 of a state that only records ∫ACE. They are set aside.
  std::vector<Eigen::Index> kept;
  for (Eigen::Index j = 0; j < S; ++j) {
    const bool idle = j >= z0 && j < z0 + N && loop.B_ibr.col(j - z0).isZero(0.0);
    if (idle)
      ++out.idle_integrators;
    else
      kept.push_back(j);
  }
  const Eigen::Index s = static_cast<Eigen::Index>(kept.size());
  Eigen::MatrixXd Mk(s, s);
  for (Eigen::Index p = 0; p < s; ++p)
    for (Eigen::Index q = 0; q < s; ++q)
      Mk(p, q) = M(kept[static_cast<std::size_t>(p)], kept[static_cast<std::size_t>(q)]);

  const Eigen::MatrixXd W = cycle_vectors(m, kept);
  out.structural_modes = static_cast<int>(W.cols());
  out.spectral_radius = deflated_radius(Mk, W, &out.structural_residual);
  // The plant with its primary alone (no AGC): if it is unstable, no gain can help.
  std::vector<Eigen::Index> plant(static_cast<std::size_t>(loop.plant_A.rows()));
  for (std::size_t j = 0; j < plant.size(); ++j) plant[j] = static_cast<Eigen::Index>(j);
  out.plant_spectral_radius =
      deflated_radius(lti::expm(loop.plant_A * period_s), cycle_vectors(m, plant), nullptr);
  out.stable = std::isfinite(out.spectral_radius) &&
               out.spectral_radius <= 1.0 + kAgcStabilityTolerance;
  return out;
}

namespace {

std::string gains_text(const std::vector<double>& k) {
  const auto [lo, hi] = std::minmax_element(k.begin(), k.end());
  char buf[96];
  if (*hi - *lo <= 1e-12 * *hi)
    std::snprintf(buf, sizeof buf, "%.4g 1/s", *lo);
  else
    std::snprintf(buf, sizeof buf, "%.4g-%.4g 1/s (per region)", *lo, *hi);
  return buf;
}

}  // namespace

AgcSetup set_up_agc(const model::Model& m, const LoopSystem& loop, const sim::ControlSpec& c,
                    const std::string& scenario_file) {
  AgcSetup a;
  a.period_s = c.agc_period_s;
  a.from_rule = c.agc_gain_rule;
  a.allow_unstable = c.agc_allow_unstable;
  a.factors = agc_rule_factors(m, loop, a.period_s);
  if (a.from_rule)
    a.gains = agc_rule_gains(a.factors, a.period_s);
  else
    a.gains.assign(a.factors.size(), c.agc_integral_gain);
  a.stability = agc_stability(m, loop, a.gains, a.period_s);
  if (a.stability.stable) return a;
  const std::vector<double> rule = agc_rule_gains(a.factors, a.period_s);
  if (a.stability.plant_spectral_radius > 1.0 + kAgcStabilityTolerance) {
    // No gain helps: the plant with its primary control diverges without the AGC.
    char why[512];
    std::snprintf(why, sizeof why,
                  "the plant and its primary control (if any) are unstable without the AGC: spectral "
                  "radius %.6g of e^{A T_s} at the %s s period (the loop with K_I = %s: %.6g); "
                  "no AGC gain can stabilise it",
                  a.stability.plant_spectral_radius, format_number(a.period_s).c_str(),
                  gains_text(a.gains).c_str(), a.stability.spectral_radius);
    const std::string msg = scenario_file + ": /control/primary: " + why;
    if (a.allow_unstable) {
      std::fprintf(stderr, "warning: %s; run anyway (agc.allow_unstable)\n", msg.c_str());
      return a;
    }
    throw InputError(msg + " (check the primary design on the interconnected grid), or set "
                           "\"allow_unstable\": true in control.agc to run it anyway");
  }
  char line[768];
  std::snprintf(line, sizeof line,
                "the PI-AGC loop is unstable: spectral radius %.6g of the sampled-data loop "
                "(plant, primary, ACE integrators, zero-order hold at the %s s period; expected "
                "at most 1 + %g) with K_I = %s (%s)",
                a.stability.spectral_radius, format_number(a.period_s).c_str(),
                kAgcStabilityTolerance, gains_text(a.gains).c_str(),
                a.from_rule ? "the gain rule" : "the scenario's");
  std::string msg = scenario_file + ": " +
                    (a.from_rule ? "/control/agc" : "/control/agc/integral_gain_per_s") + ": " +
                    line;
  if (a.allow_unstable) {
    std::fprintf(stderr, "warning: %s; run anyway (agc.allow_unstable; recorded in metrics.json)\n",
                 msg.c_str());
    return a;
  }
  throw InputError(msg + (a.from_rule ? std::string()
                                      : "; the gain rule gives " + gains_text(rule) +
                                            " (\"integral_gain_per_s\": \"rule\")") +
                   ", or set \"allow_unstable\": true in control.agc to run it anyway");
}

PiAgc::PiAgc(std::vector<double> gains, double p_star, std::vector<double> ibr_share)
    : gains_(std::move(gains)), p_star_(p_star), ibr_share_(std::move(ibr_share)) {}

PiAgc::PiAgc(double integral_gain, double p_star, std::vector<double> ibr_share)
    : gains_(ibr_share.size(), integral_gain), p_star_(p_star), ibr_share_(std::move(ibr_share)) {}

void PiAgc::dispatch(const Eigen::VectorXd& integral_ace, const Eigen::VectorXd& u_primary,
                     Eigen::VectorXd& u) const {
  for (Eigen::Index j = 0; j < u.size(); ++j) {
    const std::size_t i = static_cast<std::size_t>(j);
    const double cmd = -gains_[i] * integral_ace(j) / std::max(ibr_share_[i], 1e-9);
    u(j) = std::clamp(cmd, -p_star_ - u_primary(j), 1.0 - p_star_ - u_primary(j));
  }
}

}  // namespace ffr::closedloop
