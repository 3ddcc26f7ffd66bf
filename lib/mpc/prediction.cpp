#include "mpc/prediction.hpp"

#include <Eigen/Sparse>
#include <algorithm>
#include <limits>
#include <stdexcept>

#include "io/errors.hpp"
#include "lti/dense.hpp"
#include "mpc/parallel.hpp"

namespace ffr::mpc {
namespace {

void check_regions(const reduce::ReducedArtifact& r, const primary::PrimaryArtifact& p) {
  if (r.region_names != p.region_names) {
    throw InputError(p.file + ": /regions: the regions (" + std::to_string(p.region_names.size()) +
                     ") do not match those of " + r.file +
                     "; expected the same regions in the "
                     "same order (re-run design-primary or reduce-model on the same grid)");
  }
}

// Zero-order hold of x' = A x + B w over dt: [Φ, Γ].
void zoh(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, double dt, Eigen::MatrixXd& Phi,
         Eigen::MatrixXd& Gamma) {
  lti::ZeroOrderHold d = lti::zero_order_hold(A, B, dt);
  Phi = std::move(d.Phi);
  Gamma = std::move(d.Gamma);
}

}  // namespace

ContinuousLoop continuous_loop(const reduce::ReducedArtifact& red, const primary::PrimaryArtifact& prim) {
  check_regions(red, prim);
  const Eigen::Index N = red.num_regions(), L = red.num_tie_lines();
  const primary::ClosedLoop cl = primary::close_primary_loop(
      red.A, red.B_disturbance, red.B_ibr, red.C.topRows(N), red.C, prim.theta, prim.converter);
  ContinuousLoop c;
  c.A = cl.A;
  c.B_u = cl.B_ibr;
  c.B_d = cl.B_disturbance;
  c.C_f = cl.C.topRows(N);
  c.C_t = cl.C.middleRows(N, L);
  c.C_nu = cl.C.bottomRows(N);
  return c;
}

PredictionModel make_prediction_model(const reduce::ReducedArtifact& red, const primary::PrimaryArtifact& prim,
                                      double dt, PrimaryEmbedding embedding) {
  check_regions(red, prim);
  PredictionModel pm;
  pm.embedding = embedding;
  pm.dt_s = dt;
  const Eigen::Index r = red.A.rows(), N = red.num_regions(), L = red.num_tie_lines();
  pm.num_reduced_states = static_cast<int>(r);
  if (embedding == PrimaryEmbedding::kExact) {
    const ContinuousLoop c = continuous_loop(red, prim);
    Eigen::MatrixXd B(c.A.rows(), 2 * N);
    B << c.B_u, c.B_d;
    Eigen::MatrixXd Phi, Gamma;
    zoh(c.A, B, dt, Phi, Gamma);
    pm.Phi = Phi;
    pm.Gamma_u = Gamma.leftCols(N);
    pm.Gamma_d = Gamma.rightCols(N);
    pm.C_f = c.C_f;
    pm.C_t = c.C_t;
    pm.C_nu = c.C_nu;
    lti::drop_roundoff(pm.Phi);
    lti::drop_roundoff(pm.Gamma_u);
    lti::drop_roundoff(pm.Gamma_d);
    return pm;
  }
  // Tustin: reduced model by ZOH with input μ = u + ν and ΔP; each F_i bilinear.
  Eigen::MatrixXd B(r, 2 * N);
  B << red.B_ibr, red.B_disturbance;
  Eigen::MatrixXd Ad, Gd;
  zoh(red.A, B, dt, Ad, Gd);
  lti::drop_roundoff(Ad);
  lti::drop_roundoff(Gd.leftCols(N));  // each input's block against its own largest entry
  lti::drop_roundoff(Gd.rightCols(N));
  const Eigen::MatrixXd Bu = Gd.leftCols(N), Bdp = Gd.rightCols(N);
  const Eigen::Index n = r + 2 * N;
  pm.Phi = Eigen::MatrixXd::Zero(n, n);
  pm.Phi.topLeftCorner(r, r) = Ad;
  pm.Gamma_u = Eigen::MatrixXd::Zero(n, N);
  pm.Gamma_u.topRows(r) = Bu;
  pm.Gamma_d = Eigen::MatrixXd::Zero(n, N);
  pm.Gamma_d.topRows(r) = Bdp;
  pm.C_f = Eigen::MatrixXd::Zero(N, n);
  pm.C_f.leftCols(r) = red.C.topRows(N);
  pm.C_t = Eigen::MatrixXd::Zero(L, n);
  pm.C_t.leftCols(r) = red.C.bottomRows(L);
  pm.C_nu = Eigen::MatrixXd::Zero(N, n);
  for (Eigen::Index i = 0; i < N; ++i) {
    const auto& th = prim.theta[static_cast<std::size_t>(i)];
    const primary::PrimaryBlock<double> b =
        primary::primary_block(th.h_c, th.d_c, th.kbar_d, th.gamma, prim.converter);
    // Bilinear transform: M = (I − A Δt/2)^-1; A_f = M (I + A Δt/2), B_f = M B Δt,
    // C_f = C M, D_f = D + C M B Δt/2 (same DC gain as F_i, tested).
    const Eigen::Matrix2d I = Eigen::Matrix2d::Identity();
    const Eigen::Matrix2d M = (I - b.A * (dt / 2)).inverse();
    const Eigen::Matrix2d Af = M * (I + b.A * (dt / 2));
    const Eigen::Vector2d Bf = M * b.B * dt;
    const Eigen::RowVector2d Cf = b.C * M;
    const double Df = b.D + (b.C * M * b.B)(0) * dt / 2;
    const Eigen::Index w = r + 2 * i;
    const Eigen::RowVectorXd cf = red.C.row(i);
    // ν_k = C_f w_k + D_f e_k, e_k = −Δf_k.
    pm.C_nu.block(i, 0, 1, r) = -Df * cf;
    pm.C_nu.block(i, w, 1, 2) = Cf;
    pm.Phi.block(w, w, 2, 2) = Af;
    pm.Phi.block(w, 0, 2, r) = -Bf * cf;
  }
  pm.Phi.topRows(r) += Bu * pm.C_nu;
  return pm;
}

double prediction_error_hz(const reduce::ReducedArtifact& red, const primary::PrimaryArtifact& prim,
                           const PredictionModel& pm, double magnitude_pu, int steps) {
  return prediction_errors_hz(red, prim, {&pm}, magnitude_pu, steps, 1).front();
}

std::vector<double> prediction_errors_hz(const reduce::ReducedArtifact& red,
                                         const primary::PrimaryArtifact& prim,
                                         const std::vector<const PredictionModel*>& models,
                                         double magnitude_pu, int steps, int threads) {
  if (models.empty()) return {};
  const double dt = models.front()->dt_s;
  for (const PredictionModel* pm : models)
    if (pm->dt_s != dt) throw std::invalid_argument("prediction_errors_hz: the models' dt_s differ");
  const ContinuousLoop c = continuous_loop(red, prim);
  const Eigen::Index N = red.num_regions(), n = c.A.rows();
  const std::size_t M = models.size();
  // Continuous reference at t = k Δt for a step in each region at once: the columns of
  // [X(t); P] = expm([[A, B_d], [0, 0]] t) [0; magnitude I], taken as powers of expm(. Δt) (the
  // semigroup property: one exponential, not one per k or per region).
  Eigen::MatrixXd aug = Eigen::MatrixXd::Zero(n + N, n + N);
  aug.topLeftCorner(n, n) = c.A;
  aug.topRightCorner(n, N) = c.B_d;
  const Eigen::MatrixXd step = lti::expm(aug * dt);
  // A large grid's exponentials are mostly zero: the products by their non-zeros (the same
  // sums, in another order).
  using Sparse = Eigen::SparseMatrix<double, Eigen::RowMajor>;
  const bool sparse_step = lti::mostly_zero(step);
  const Sparse step_s = sparse_step ? Sparse(step.sparseView(0.0, 0.0)) : Sparse();
  // The outputs pick a few states each.
  const Sparse cf_true = c.C_f.sparseView(0.0, 0.0);
  std::vector<Sparse> phi_s(M), cf_pred(M);
  std::vector<char> sparse_phi(M);
  for (std::size_t m = 0; m < M; ++m) {
    sparse_phi[m] = lti::mostly_zero(models[m]->Phi);
    if (sparse_phi[m]) phi_s[m] = models[m]->Phi.sparseView(0.0, 0.0);
    cf_pred[m] = models[m]->C_f.sparseView(0.0, 0.0);
  }
  // The regions' columns in T contiguous chunks, one per worker.
  const int T = static_cast<int>(std::min<Eigen::Index>(detail::worker_threads(threads), N));
  std::vector<std::vector<double>> worst(static_cast<std::size_t>(T), std::vector<double>(M, 0.0));
  detail::parallel_for(T, T, [&](int t) {
    const Eigen::Index lo = N * t / T, nc = N * (t + 1) / T - lo;
    Eigen::MatrixXd Z = Eigen::MatrixXd::Zero(n + N, nc), next, f_true, f_pred;
    for (Eigen::Index j = 0; j < nc; ++j) Z(n + lo + j, j) = magnitude_pu;
    // Per model its state and its forcing (column j: the step in region lo + j).
    std::vector<Eigen::MatrixXd> Xi(M), forcing(M);
    for (std::size_t m = 0; m < M; ++m) {
      Xi[m] = Eigen::MatrixXd::Zero(models[m]->Phi.rows(), nc);
      forcing[m] = magnitude_pu * models[m]->Gamma_d.middleCols(lo, nc);
    }
    std::vector<double>& w = worst[static_cast<std::size_t>(t)];
    for (int k = 0; k <= steps; ++k) {
      f_true = cf_true * Z.topRows(n);
      for (std::size_t m = 0; m < M; ++m) {
        f_pred = cf_pred[m] * Xi[m];
        w[m] = std::max(w[m], red.f0_hz * (f_true - f_pred).cwiseAbs().maxCoeff());
        if (sparse_phi[m])
          next = phi_s[m] * Xi[m];
        else
          next.noalias() = models[m]->Phi * Xi[m];
        Xi[m] = next + forcing[m];
      }
      if (sparse_step)
        next = step_s * Z;
      else
        next.noalias() = step * Z;
      Z.swap(next);
    }
  });
  std::vector<double> out(M, 0.0);
  for (const std::vector<double>& w : worst)
    for (std::size_t m = 0; m < M; ++m) out[m] = std::max(out[m], w[m]);
  return out;
}

}  // namespace ffr::mpc
