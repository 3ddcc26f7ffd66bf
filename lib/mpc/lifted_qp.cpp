#include "mpc/lifted_qp.hpp"

#include <limits>

#include "io/errors.hpp"

namespace ffr::mpc {
using qp::kInf;

LiftedQp lift(const PredictionModel& pm, const MpcSettings& s, const std::vector<double>& lambda,
              double f0, const Eigen::VectorXd& p) {
  s.Validate();
  const Eigen::Index N = pm.Gamma_u.cols(), L = pm.C_t.rows(), nx = pm.Phi.rows();
  const Eigen::Index Om = s.horizon_steps;
  if (p.size() != nx + 2 * N) throw InputError("lifted MPC QP: parameter vector has wrong size");
  if (static_cast<Eigen::Index>(lambda.size()) != N ||
      static_cast<Eigen::Index>(s.q_diag.size()) != N ||
      static_cast<Eigen::Index>(s.r_diag.size()) != N) {
    throw InputError("lifted MPC QP: q_diag, r_diag and the IBR shares need one entry per region");
  }
  const Eigen::VectorXd xi0 = p.head(nx), dp = p.segment(nx, N), u_prev = p.tail(N);
  const Eigen::Index nm = N * Om, ns = 3 * N + L, nv = nm + ns;
  const Eigen::Index ef = nm, er = ef + N, et = er + N, eu = et + L;
  const Eigen::Index u0 = nv, x1 = u0 + nm, nw = x1 + Om * nx;
  auto du = [&](Eigen::Index k) { return k * N; };
  auto uc = [&](Eigen::Index k) { return u0 + k * N; };
  auto xc = [&](Eigen::Index k) { return x1 + (k - 1) * nx; };  // k = 1..Ω

  LiftedQp out;
  out.num_condensed_variables = static_cast<int>(nv);
  qp::QpProblem& q = out.problem;
  q.H = Eigen::MatrixXd::Zero(nw, nw);
  q.g = Eigen::VectorXd::Zero(nw);
  const Eigen::MatrixXd Q = Eigen::Map<const Eigen::VectorXd>(s.q_diag.data(), N).asDiagonal();
  const Eigen::MatrixXd CQC = 2.0 * pm.C_f.transpose() * Q * pm.C_f;
  for (Eigen::Index k = 1; k <= Om; ++k) q.H.block(xc(k), xc(k), nx, nx) = CQC;
  for (Eigen::Index k = 0; k < Om; ++k)
    for (Eigen::Index i = 0; i < N; ++i) q.H(du(k) + i, du(k) + i) = 2.0 * s.r_diag[i];
  for (Eigen::Index j = 0; j < ns; ++j) q.H(nm + j, nm + j) = 2.0 * s.slack_quadratic_weight;
  q.g.segment(ef, N).setConstant(s.eta_frequency);
  q.g.segment(er, N).setConstant(s.eta_rocof);
  q.g.segment(et, L).setConstant(s.eta_tie);
  q.g.segment(eu, N).setConstant(s.eta_scheduled);

  // Rows: a dense row buffer per row is wasteful; count first, then fill.
  const Eigen::Index nr = s.rocof_window_steps;
  const Eigen::Index rows = Om * N + Om * nx          // equalities
                            + 2 * Om * N               // frequency
                            + 2 * (Om - nr + 1) * N    // rocof
                            + 2 * Om * L               // tie
                            + 3 * Om * N + Om * N      // scheduled (2), headroom, slew
                            + ns;                      // slacks >= 0
  q.A = Eigen::MatrixXd::Zero(rows, nw);
  q.lower.resize(rows);
  q.upper.resize(rows);
  Eigen::Index r = 0;
  auto row = [&](double lo, double hi) {
    q.lower(r) = lo;
    q.upper(r) = hi;
    return r++;
  };
  // Setpoints: u_k − u_{k−1} − Δu_k = 0 (u_{−1} from p).
  for (Eigen::Index k = 0; k < Om; ++k) {
    for (Eigen::Index i = 0; i < N; ++i) {
      const double b = k == 0 ? u_prev(i) : 0.0;
      const Eigen::Index ri = row(b, b);
      q.A(ri, uc(k) + i) = 1.0;
      q.A(ri, du(k) + i) = -1.0;
      if (k > 0) q.A(ri, uc(k - 1) + i) = -1.0;
    }
  }
  // Dynamics: ξ_{k+1} − Φ ξ_k − Γ_u u_k = Γ_d ΔP̂ (+ Φ ξ_0 at k = 0).
  for (Eigen::Index k = 0; k < Om; ++k) {
    const Eigen::VectorXd b =
        pm.Gamma_d * dp + (k == 0 ? Eigen::VectorXd(pm.Phi * xi0) : Eigen::VectorXd::Zero(nx));
    for (Eigen::Index j = 0; j < nx; ++j) {
      const Eigen::Index ri = row(b(j), b(j));
      q.A(ri, xc(k + 1) + j) = 1.0;
      if (k > 0) q.A.block(ri, xc(k), 1, nx) -= pm.Phi.row(j);
      q.A.block(ri, uc(k), 1, N) -= pm.Gamma_u.row(j);
    }
  }
  // Soft |a w + e| <= bound + ε as two rows (e: the part fixed by p).
  auto soft = [&](const Eigen::RowVectorXd& a, Eigen::Index first_col, double e, double bound,
                  Eigen::Index slack_col) {
    Eigen::Index ri = row(-kInf, bound - e);
    q.A.block(ri, first_col, 1, a.size()) += a;
    q.A(ri, slack_col) = -1.0;
    ri = row(-bound - e, kInf);
    q.A.block(ri, first_col, 1, a.size()) += a;
    q.A(ri, slack_col) = 1.0;
  };
  for (Eigen::Index k = 1; k <= Om; ++k)
    for (Eigen::Index i = 0; i < N; ++i)
      soft(f0 * pm.C_f.row(i), xc(k), 0.0, s.frequency_band_hz, ef + i);
  const double scale = f0 / (static_cast<double>(nr) * s.dt_s);
  for (Eigen::Index k = 0; k + nr <= Om; ++k) {
    for (Eigen::Index i = 0; i < N; ++i) {
      // scale (Δf_{k+n_r} − Δf_k): the ξ_k term is fixed by p at k = 0.
      const double e = k == 0 ? -scale * pm.C_f.row(i).dot(xi0) : 0.0;
      Eigen::Index ri = row(-kInf, s.rocof_limit_hz_per_s - e);
      q.A.block(ri, xc(k + nr), 1, nx) += scale * pm.C_f.row(i);
      if (k > 0) q.A.block(ri, xc(k), 1, nx) -= scale * pm.C_f.row(i);
      q.A(ri, er + i) = -1.0;
      ri = row(-s.rocof_limit_hz_per_s - e, kInf);
      q.A.block(ri, xc(k + nr), 1, nx) += scale * pm.C_f.row(i);
      if (k > 0) q.A.block(ri, xc(k), 1, nx) -= scale * pm.C_f.row(i);
      q.A(ri, er + i) = 1.0;
    }
  }
  for (Eigen::Index k = 1; k <= Om; ++k)
    for (Eigen::Index l = 0; l < L; ++l) soft(pm.C_t.row(l), xc(k), 0.0, s.tie_limit_pu, et + l);
  for (Eigen::Index k = 0; k < Om; ++k) {
    for (Eigen::Index i = 0; i < N; ++i) {
      // μ_k = u_k + C_ν ξ_k (ξ_0 from p).
      const double e = k == 0 ? pm.C_nu.row(i).dot(xi0) : 0.0;
      const double band = s.scheduled_band_pu / std::max(lambda[static_cast<std::size_t>(i)], 1e-9);
      for (int side = 0; side < 3; ++side) {
        Eigen::Index ri;
        if (side == 0)
          ri = row(-kInf, band - e);
        else if (side == 1)
          ri = row(-band - e, kInf);
        else
          ri = row(-s.p_star - e, 1.0 - s.p_star - e);
        q.A(ri, uc(k) + i) = 1.0;
        if (k > 0) q.A.block(ri, xc(k), 1, nx) += pm.C_nu.row(i);
        if (side < 2) q.A(ri, eu + i) = side == 0 ? -1.0 : 1.0;
      }
      const Eigen::Index ri = row(-s.slew_pu_per_step, s.slew_pu_per_step);
      q.A(ri, du(k) + i) = 1.0;
    }
  }
  for (Eigen::Index j = 0; j < ns; ++j) q.A(row(0.0, kInf), nm + j) = 1.0;
  if (r != rows) throw NumericalError("lifted MPC QP: row count mismatch");

  // The free response's cost: moves and slacks zero, u = u_{−1}.
  Eigen::VectorXd xi = xi0;
  for (Eigen::Index k = 1; k <= Om; ++k) {
    xi = pm.Phi * xi + pm.Gamma_u * u_prev + pm.Gamma_d * dp;
    const Eigen::VectorXd f = pm.C_f * xi;
    out.free_response_cost += f.dot(Q * f);
  }
  return out;
}

}  // namespace ffr::mpc
