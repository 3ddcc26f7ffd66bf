#include "mpc/condense.hpp"

#include <Eigen/Dense>
#include <limits>

#include "io/errors.hpp"

namespace ffr::mpc {
using qp::kInf;

CondensedQp condense(const PredictionModel& pm, const MpcSettings& s,
                     const std::vector<double>& lambda, double f0) {
  s.Validate();
  const Eigen::Index N = pm.Gamma_u.cols(), L = pm.C_t.rows(), nx = pm.Phi.rows();
  const QpSize size = condensed_size(s, static_cast<int>(N), static_cast<int>(L));
  if (static_cast<double>(size.variables) * static_cast<double>(size.constraints) >
      kMaxDenseQpEntries) {
    throw InputError(
        "MPC: the dense condensed QP for " + std::to_string(N) + " regions and " +
        std::to_string(L) + " tie-lines would have " + std::to_string(size.variables) +
        " variables x " + std::to_string(size.constraints) + " rows (" +
        format_number(size.dense_bytes() / 1e9) +
        " GB for its constraint matrix); expected at most " + format_number(kMaxDenseQpEntries) +
        " entries (shorten horizon_steps, or split the grid into areas each with its own MPC)");
  }
  const int Om = s.horizon_steps;
  if (static_cast<Eigen::Index>(s.q_diag.size()) != N ||
      static_cast<Eigen::Index>(s.r_diag.size()) != N ||
      static_cast<Eigen::Index>(lambda.size()) != N) {
    throw InputError("mpc settings: q_diag and r_diag need " + std::to_string(N) +
                     " entries (one per region)");
  }
  CondensedQp qp;
  qp.num_moves = static_cast<int>(N) * Om;
  qp.num_slacks = static_cast<int>(3 * N + L);
  const Eigen::Index nv = qp.num_moves + qp.num_slacks, np = nx + 2 * N;
  const Eigen::Index ef = qp.num_moves, er = ef + N, et = er + N, eu = et + L;  // slack offsets
  // Prediction maps. ξ_0 = [I 0 0] p; u_k = Su_k v + Pu p.
  Eigen::MatrixXd Sx = Eigen::MatrixXd::Zero(nx, nv), Px = Eigen::MatrixXd::Zero(nx, np);
  Px.leftCols(nx) = Eigen::MatrixXd::Identity(nx, nx);
  Eigen::MatrixXd Pu = Eigen::MatrixXd::Zero(N, np);
  Pu.rightCols(N) = Eigen::MatrixXd::Identity(N, N);
  Eigen::MatrixXd Pd = Eigen::MatrixXd::Zero(N, np);
  Pd.middleCols(nx, N) = Eigen::MatrixXd::Identity(N, N);
  std::vector<Eigen::MatrixXd> Su;
  Eigen::MatrixXd su = Eigen::MatrixXd::Zero(N, nv);
  qp.Sx.push_back(Sx);
  qp.Px.push_back(Px);
  for (int k = 0; k < Om; ++k) {
    su.middleCols(k * N, N) += Eigen::MatrixXd::Identity(N, N);  // u_k includes Δu_k
    Su.push_back(su);
    Sx = pm.Phi * Sx + pm.Gamma_u * su;
    Px = pm.Phi * Px + pm.Gamma_u * Pu + pm.Gamma_d * Pd;
    qp.Sx.push_back(Sx);
    qp.Px.push_back(Px);
  }
  // Cost.
  const Eigen::MatrixXd Q = Eigen::Map<const Eigen::VectorXd>(s.q_diag.data(), N).asDiagonal();
  const Eigen::MatrixXd R = Eigen::Map<const Eigen::VectorXd>(s.r_diag.data(), N).asDiagonal();
  qp.H = Eigen::MatrixXd::Zero(nv, nv);
  qp.G = Eigen::MatrixXd::Zero(nv, np);
  qp.c = Eigen::VectorXd::Zero(nv);
  for (int k = 1; k <= Om; ++k) {
    const Eigen::MatrixXd Fs = pm.C_f * qp.Sx[static_cast<std::size_t>(k)];
    const Eigen::MatrixXd Fp = pm.C_f * qp.Px[static_cast<std::size_t>(k)];
    qp.H += 2.0 * Fs.transpose() * Q * Fs;
    qp.G += 2.0 * Fs.transpose() * Q * Fp;
  }
  for (int k = 0; k < Om; ++k) qp.H.block(k * N, k * N, N, N) += 2.0 * R;
  qp.H.bottomRightCorner(qp.num_slacks, qp.num_slacks) +=
      2.0 * s.slack_quadratic_weight * Eigen::MatrixXd::Identity(qp.num_slacks, qp.num_slacks);
  qp.c.segment(ef, N).setConstant(s.eta_frequency);
  qp.c.segment(er, N).setConstant(s.eta_rocof);
  qp.c.segment(et, L).setConstant(s.eta_tie);
  qp.c.segment(eu, N).setConstant(s.eta_scheduled);
  qp.H = 0.5 * (qp.H + qp.H.transpose());

  // Constraint rows, collected then stacked.
  std::vector<Eigen::RowVectorXd> rows_a, rows_e;
  std::vector<double> lo, hi;
  std::vector<std::string> kind;
  auto add = [&](const Eigen::RowVectorXd& a, const Eigen::RowVectorXd& e, double l, double u,
                 const char* k) {
    rows_a.push_back(a);
    rows_e.push_back(e);
    lo.push_back(l);
    hi.push_back(u);
    kind.push_back(k);
  };
  auto slack = [&](Eigen::Index col, double sign) {
    Eigen::RowVectorXd r = Eigen::RowVectorXd::Zero(nv);
    r(col) = sign;
    return r;
  };
  // Soft two-sided |expr| <= bound + ε as expr − ε <= bound and expr + ε >= −bound.
  auto soft = [&](const Eigen::RowVectorXd& a, const Eigen::RowVectorXd& e, double bound,
                  Eigen::Index col, const char* k) {
    add(a - slack(col, 1.0), e, -kInf, bound, k);
    add(a + slack(col, 1.0), e, -bound, kInf, k);
  };
  for (int k = 1; k <= Om; ++k) {
    const Eigen::MatrixXd Fs = f0 * pm.C_f * qp.Sx[static_cast<std::size_t>(k)];
    const Eigen::MatrixXd Fp = f0 * pm.C_f * qp.Px[static_cast<std::size_t>(k)];
    for (Eigen::Index i = 0; i < N; ++i)
      soft(Fs.row(i), Fp.row(i), s.frequency_band_hz, ef + i, "frequency");
  }
  const int nr = s.rocof_window_steps;
  const double scale = f0 / (nr * s.dt_s);
  for (int k = 0; k + nr <= Om; ++k) {
    const Eigen::MatrixXd Rs =
        scale * pm.C_f *
        (qp.Sx[static_cast<std::size_t>(k + nr)] - qp.Sx[static_cast<std::size_t>(k)]);
    const Eigen::MatrixXd Rp =
        scale * pm.C_f *
        (qp.Px[static_cast<std::size_t>(k + nr)] - qp.Px[static_cast<std::size_t>(k)]);
    for (Eigen::Index i = 0; i < N; ++i)
      soft(Rs.row(i), Rp.row(i), s.rocof_limit_hz_per_s, er + i, "rocof");
  }
  for (int k = 1; k <= Om; ++k) {
    const Eigen::MatrixXd Ts = pm.C_t * qp.Sx[static_cast<std::size_t>(k)];
    const Eigen::MatrixXd Tp = pm.C_t * qp.Px[static_cast<std::size_t>(k)];
    for (Eigen::Index l = 0; l < L; ++l) soft(Ts.row(l), Tp.row(l), s.tie_limit_pu, et + l, "tie");
  }
  for (int k = 0; k < Om; ++k) {
    // μ_k = u_k + ν_k, ν_k = C_ν ξ_k.
    const Eigen::MatrixXd Ms =
        Su[static_cast<std::size_t>(k)] + pm.C_nu * qp.Sx[static_cast<std::size_t>(k)];
    const Eigen::MatrixXd Mp = Pu + pm.C_nu * qp.Px[static_cast<std::size_t>(k)];
    for (Eigen::Index i = 0; i < N; ++i) {
      soft(Ms.row(i), Mp.row(i),
           s.scheduled_band_pu / std::max(lambda[static_cast<std::size_t>(i)], 1e-9), eu + i,
           "scheduled");
      add(Ms.row(i), Mp.row(i), -s.p_star, 1.0 - s.p_star, "headroom");
      add(slack(k * N + i, 1.0), Eigen::RowVectorXd::Zero(np), -s.slew_pu_per_step,
          s.slew_pu_per_step, "slew");
    }
  }
  for (Eigen::Index j = 0; j < qp.num_slacks; ++j)
    add(slack(ef + j, 1.0), Eigen::RowVectorXd::Zero(np), 0.0, kInf, "slack");
  const Eigen::Index m = static_cast<Eigen::Index>(rows_a.size());
  qp.A.resize(m, nv);
  qp.E.resize(m, np);
  qp.lower.resize(m);
  qp.upper.resize(m);
  for (Eigen::Index i = 0; i < m; ++i) {
    qp.A.row(i) = rows_a[static_cast<std::size_t>(i)];
    qp.E.row(i) = rows_e[static_cast<std::size_t>(i)];
    qp.lower(i) = lo[static_cast<std::size_t>(i)];
    qp.upper(i) = hi[static_cast<std::size_t>(i)];
  }
  qp.row_kind = std::move(kind);
  qp.compute_structure_id();
  return qp;
}

}  // namespace ffr::mpc
