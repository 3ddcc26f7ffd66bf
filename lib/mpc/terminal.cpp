#include "mpc/terminal.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <string>
#include <vector>

#include "io/errors.hpp"
#include "io/hash.hpp"
#include "io/json_matrix.hpp"
#include "io/json_reader.hpp"
#include "lti/dense.hpp"
#include "lti/riccati.hpp"

namespace ffr::mpc {
namespace {

// Singular values at or below this fraction of ||[Ã − I; Q^½ C̃]|| are zero: the unseen
// equilibria are exact up to the rounding of the matrix exponential (1e-15), the slowest
// seen mode of the grid models is a few 1e-3 away (|1 − e^{−Δt/τ}|, τ of tens of seconds).
constexpr double kUnseenTolerance = 1e-8;

std::string mode_text(std::complex<double> l) {
  std::string s = format_number(l.real());
  if (l.imag() != 0.0)
    s += (l.imag() > 0 ? " + " : " - ") + format_number(std::abs(l.imag())) + "i";
  return s + " (|lambda| = " + format_number(std::abs(l)) + ")";
}

}  // namespace

TerminalDesign design_terminal(const PredictionModel& pm, const MpcSettings& s) {
  const Eigen::Index n = pm.Phi.rows(), N = pm.Gamma_u.cols(), na = n + N;
  TerminalDesign t;
  t.num_augmented = static_cast<int>(na);
  Eigen::MatrixXd At = Eigen::MatrixXd::Zero(na, na), Bt(na, N), Gt = Eigen::MatrixXd::Zero(na, N);
  At.topLeftCorner(n, n) = pm.Phi;
  At.topRightCorner(n, N) = pm.Gamma_u;
  At.bottomRightCorner(N, N).setIdentity();
  Bt << pm.Gamma_u, Eigen::MatrixXd::Identity(N, N);
  Gt.topRows(n) = pm.Gamma_d;
  const Eigen::VectorXd q = Eigen::Map<const Eigen::VectorXd>(s.q_diag.data(), N);
  const Eigen::MatrixXd R = Eigen::Map<const Eigen::VectorXd>(s.r_diag.data(), N).asDiagonal();
  Eigen::MatrixXd Cq = Eigen::MatrixXd::Zero(N, na);  // Q^½ C̃
  Cq.leftCols(n) = q.cwiseSqrt().asDiagonal() * pm.C_f;

  // The equilibria the cost does not see: the null space of [Ã − I; Q^½ C̃].
  Eigen::MatrixXd E0(na + N, na);
  E0 << At - Eigen::MatrixXd::Identity(na, na), Cq;
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(E0, Eigen::ComputeFullV);
  const Eigen::VectorXd sv = svd.singularValues();
  const double tol = kUnseenTolerance * std::max(sv(0), 1e-300);
  Eigen::Index kept = 0;
  while (kept < na && sv(kept) > tol) ++kept;
  t.V1 = svd.matrixV().leftCols(kept);
  t.V2 = svd.matrixV().rightCols(na - kept);
  t.seen_sigma_min = kept > 0 ? sv(kept - 1) / sv(0) : 0.0;
  t.unseen_sigma_max = kept < na ? sv(kept) / sv(0) : 0.0;
  t.unseen_invariance_residual = (At * t.V2 - t.V2).norm();
  t.A1 = t.V1.transpose() * At * t.V1;
  t.B1 = t.V1.transpose() * Bt;
  t.A21 = t.V2.transpose() * At * t.V1;
  t.B2 = t.V2.transpose() * Bt;
  const Eigen::MatrixXd C1 = Cq * t.V1;
  t.Q1 = C1.transpose() * C1;
  {
    // Any other mode on the unit circle that the cost does not see (a Jordan chain at 1, an
    // undamped oscillation) leaves the DARE without a stabilising solution: named here.
    const Eigen::VectorXcd lambda = lti::eigenvalues(t.A1);
    const double scale = std::sqrt(t.A1.squaredNorm() + C1.squaredNorm());
    for (Eigen::Index i = 0; i < lambda.size(); ++i) {
      if (std::abs(std::abs(lambda(i)) - 1.0) > 1e-6) continue;
      Eigen::MatrixXcd H(kept + N, kept);
      H.topRows(kept) =
          t.A1.cast<std::complex<double>>() - lambda(i) * Eigen::MatrixXcd::Identity(kept, kept);
      H.bottomRows(N) = C1.cast<std::complex<double>>();
      const double sigma = lti::singular_values(H)(kept - 1) / scale;
      if (sigma <= 1e-10)
        throw InputError(
            "design-controller: terminal \"lqr\": no stabilising DARE solution: the prediction "
            "model's mode at lambda = " +
            mode_text(lambda(i)) +
            " is on the unit circle and the stage cost does not see it (sigma_min([A - lambda "
            "I; Q^1/2 C_f]) = " +
            format_number(sigma) +
            " relative, and it is not an equilibrium the quotient removes); use \"terminal\": "
            "\"none\" or weight the regions whose frequency it moves (q)");
    }
  }
  lti::DareSolution dare;
  try {
    dare = lti::solve_discrete_dare(t.A1, t.B1, t.Q1, R);
  } catch (const NumericalError& e) {
    throw InputError(
        std::string("design-controller: terminal \"lqr\" on the prediction model [xi; u_-1] "
                    "with the moves as input (the unseen equilibria removed): ") +
        e.what() + "; use \"terminal\": \"none\"");
  }
  t.P = dare.X;
  t.K = dare.K;
  t.dare_relative_residual = dare.relative_residual;
  t.dare_rcond = dare.rcond;
  const Eigen::MatrixXd Acl = t.A1 - t.B1 * t.K;
  t.spectral_radius = lti::eigenvalues(Acl).cwiseAbs().maxCoeff();

  // Steady state under a constant ΔP with Δf = 0: (A1 − I) z₁ + V1ᵀ G̃ ΔP = 0, C1 z₁ = 0, and
  // the unseen part at rest, A21 z₁ + V2ᵀ G̃ ΔP = 0 (an equilibrium of the whole of z exists).
  Eigen::MatrixXd Mt(kept + N, kept), rhs = Eigen::MatrixXd::Zero(kept + N, N);
  Mt << t.A1 - Eigen::MatrixXd::Identity(kept, kept), C1;
  rhs.topRows(kept) = -t.V1.transpose() * Gt;
  const Eigen::JacobiSVD<Eigen::MatrixXd> tsvd(Mt, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd tsv = tsvd.singularValues();
  if (!(tsv(tsv.size() - 1) > 1e-10 * tsv(0)))
    throw InputError(
        "design-controller: terminal \"lqr\": the steady state with zero frequency deviation "
        "is not unique (sigma_min of [A1 - I; Q^1/2 C_f] is " +
        format_number(tsv(tsv.size() - 1) / tsv(0)) + " relative; expected > 1e-10)");
  t.M = tsvd.solve(rhs);
  const double rhs_scale = std::max(Gt.norm(), 1e-300);
  t.target_relative_residual =
      std::max((Mt * t.M - rhs).norm(), (t.A21 * t.M + t.V2.transpose() * Gt).norm()) / rhs_scale;
  if (!(t.target_relative_residual <= 1e-8))
    throw InputError(
        "design-controller: terminal \"lqr\": a constant disturbance has no steady state with "
        "zero frequency deviation in the prediction model (residual " +
        format_number(t.target_relative_residual) + " relative; expected <= 1e-8)");

  // Headroom: μ_k = H_mu z_k + Δu_k; the unseen part integrates (A21 − B2 K) e_k.
  t.H_mu = Eigen::MatrixXd::Zero(N, na);
  t.H_mu.leftCols(n) = pm.C_nu;
  t.H_mu.rightCols(N).setIdentity();
  t.W = (t.A21 - t.B2 * t.K) * (Eigen::MatrixXd::Identity(kept, kept) - Acl).inverse();
  t.R_mu = t.H_mu * t.V1 - t.H_mu * t.V2 * t.W - t.K;

  // The level: per constraint row c, max over eᵀPe <= alpha of cᵀe is √(alpha cᵀP⁻¹c).
  const Eigen::MatrixXd Pinv = t.P.ldlt().solve(Eigen::MatrixXd::Identity(kept, kept));
  // The margin beta may take a quarter of the headroom on the nearer side of the operating
  // point μ = 0 of the interval [−P*, 1 − P*] (the rest is left for μ_∞, which a disturbance
  // moves).
  const double side = std::min(s.p_star, 1.0 - s.p_star);
  t.alpha_slew = t.alpha_headroom = std::numeric_limits<double>::infinity();
  for (Eigen::Index j = 0; j < N; ++j) {
    const double kk = t.K.row(j) * Pinv * t.K.row(j).transpose();
    const double rr = t.R_mu.row(j) * Pinv * t.R_mu.row(j).transpose();
    if (kk > 0) t.alpha_slew = std::min(t.alpha_slew, s.slew_pu_per_step * s.slew_pu_per_step / kk);
    if (rr > 0) t.alpha_headroom = std::min(t.alpha_headroom, (side / 4) * (side / 4) / rr);
  }
  t.alpha = std::min(t.alpha_slew, t.alpha_headroom);
  if (!std::isfinite(t.alpha) || !(t.alpha > 0.0))
    throw InputError("design-controller: terminal \"lqr\": the terminal set's level is " +
                         format_number(t.alpha) + "; expected a finite positive number (p_star " +
                         format_number(s.p_star) +
                         " leaves no headroom on one side of the operating point)");
  t.beta.resize(N);
  for (Eigen::Index j = 0; j < N; ++j)
    t.beta(j) = std::sqrt(t.alpha * (t.R_mu.row(j) * Pinv * t.R_mu.row(j).transpose())(0));
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(t.P);
  t.T = eig.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal() * eig.eigenvectors().transpose();
  t.box_bound = std::sqrt(t.alpha / static_cast<double>(kept));
  t.num_terminal_rows = static_cast<int>(2 * kept + N + 1);
  std::string bytes(reinterpret_cast<const char*>(t.P.data()), sizeof(double) * t.P.size());
  t.p_hash = io::sha256_hex(bytes);
  return t;
}

void add_terminal(const TerminalDesign& t, const PredictionModel& pm, const MpcSettings& s,
                  CondensedQp& qp) {
  const Eigen::Index n = pm.Phi.rows(), N = pm.Gamma_u.cols(), Om = s.horizon_steps;
  const Eigen::Index np = qp.num_parameters();
  // One more variable, the terminal slack ε_T (last): every matrix gets its column.
  const Eigen::Index nv = qp.num_variables() + 1, eT = nv - 1;
  qp.H.conservativeResize(nv, nv);
  qp.H.row(eT).setZero();
  qp.H.col(eT).setZero();
  qp.H(eT, eT) = 2.0 * s.slack_quadratic_weight;
  qp.G.conservativeResize(nv, Eigen::NoChange);
  qp.G.row(eT).setZero();
  qp.c.conservativeResize(nv);
  qp.c(eT) = s.eta_frequency;
  qp.A.conservativeResize(Eigen::NoChange, nv);
  qp.A.col(eT).setZero();
  for (auto& S : qp.Sx) {
    S.conservativeResize(Eigen::NoChange, nv);
    S.col(eT).setZero();
  }
  ++qp.num_slacks;
  // z_Ω = [ξ_Ω; u_{Ω−1}] = Zv v + Zp p, ΔP = Pd p.
  Eigen::MatrixXd Zv = Eigen::MatrixXd::Zero(n + N, nv), Zp = Eigen::MatrixXd::Zero(n + N, np);
  Zv.topRows(n) = qp.Sx[static_cast<std::size_t>(Om)];
  Zp.topRows(n) = qp.Px[static_cast<std::size_t>(Om)];
  for (Eigen::Index k = 0; k < Om; ++k) Zv.block(n, k * N, N, N) = Eigen::MatrixXd::Identity(N, N);
  Zp.bottomRightCorner(N, N).setIdentity();
  Eigen::MatrixXd Pd = Eigen::MatrixXd::Zero(N, np);
  Pd.middleCols(n, N).setIdentity();
  // e = z₁,Ω − M ΔP = Ev v + Ep p.
  const Eigen::MatrixXd Ev = t.V1.transpose() * Zv;
  const Eigen::MatrixXd Ep = t.V1.transpose() * Zp - t.M * Pd;
  // The stage cost at Ω, ||Q^½ C_f ξ_Ω||² = eᵀ Q1 e, becomes the cost-to-go eᵀ P e.
  const Eigen::MatrixXd D = t.P - t.Q1;
  qp.H += 2.0 * Ev.transpose() * D * Ev;
  qp.G += 2.0 * Ev.transpose() * D * Ep;
  qp.H = 0.5 * (qp.H + qp.H.transpose());
  // Rows: the box |T e| <= box_bound + ε_T (soft, two one-sided rows each, as condense's soft
  // rows), lo + beta <= μ_∞ <= hi − beta (hard), ε_T >= 0.
  const Eigen::MatrixXd Tv = t.T * Ev, Tp = t.T * Ep;
  const Eigen::MatrixXd Mv = t.H_mu * t.V2 * (t.V2.transpose() * Zv + t.W * Ev);
  const Eigen::MatrixXd Mp =
      t.H_mu * t.V1 * t.M * Pd + t.H_mu * t.V2 * (t.V2.transpose() * Zp + t.W * Ep);
  const Eigen::Index m0 = qp.num_constraints(), k1 = Tv.rows(), m = m0 + 2 * k1 + N + 1;
  qp.A.conservativeResize(m, Eigen::NoChange);
  qp.E.conservativeResize(m, Eigen::NoChange);
  qp.lower.conservativeResize(m);
  qp.upper.conservativeResize(m);
  qp.A.middleRows(m0, k1) = Tv;
  qp.A.block(m0, eT, k1, 1).setConstant(-1.0);
  qp.E.middleRows(m0, k1) = Tp;
  qp.lower.segment(m0, k1).setConstant(-qp::kInf);
  qp.upper.segment(m0, k1).setConstant(t.box_bound);
  qp.A.middleRows(m0 + k1, k1) = Tv;
  qp.A.block(m0 + k1, eT, k1, 1).setConstant(1.0);
  qp.E.middleRows(m0 + k1, k1) = Tp;
  qp.lower.segment(m0 + k1, k1).setConstant(-t.box_bound);
  qp.upper.segment(m0 + k1, k1).setConstant(qp::kInf);
  qp.A.middleRows(m0 + 2 * k1, N) = Mv;
  qp.E.middleRows(m0 + 2 * k1, N) = Mp;
  qp.lower.segment(m0 + 2 * k1, N) = Eigen::VectorXd::Constant(N, -s.p_star) + t.beta;
  qp.upper.segment(m0 + 2 * k1, N) = Eigen::VectorXd::Constant(N, 1.0 - s.p_star) - t.beta;
  qp.A.row(m - 1).setZero();
  qp.A(m - 1, eT) = 1.0;
  qp.E.row(m - 1).setZero();
  qp.lower(m - 1) = 0.0;
  qp.upper(m - 1) = qp::kInf;
  qp.row_kind.insert(qp.row_kind.end(), static_cast<std::size_t>(2 * k1), "terminal");
  qp.row_kind.insert(qp.row_kind.end(), static_cast<std::size_t>(N), "terminal_headroom");
  qp.row_kind.push_back("slack");
  qp.compute_structure_id();
}

io::Json terminal_to_json(const TerminalDesign& t) {
  return io::Json{
      {"kind", "lqr"},
      {"formulation",
       "LQR on z = [xi; u_-1] with the moves as input; equilibria unseen by the stage cost "
       "removed (quotient z1 = V1^T z); cost-to-go (z1 - M dP)^T P (z1 - M dP)"},
      {"augmented_states", t.num_augmented},
      {"unseen_equilibria",
       {{"count", t.V2.cols()},
        {"sigma_max_relative", t.unseen_sigma_max},
        {"seen_sigma_min_relative", t.seen_sigma_min},
        {"invariance_residual", t.unseen_invariance_residual}}},
      {"dare",
       {{"states", t.P.rows()},
        {"relative_residual", t.dare_relative_residual},
        {"rcond", t.dare_rcond},
        {"closed_loop_spectral_radius", t.spectral_radius},
        {"P_hash_sha256", t.p_hash},
        {"P", io::matrix_to_json(t.P)},
        {"K", io::matrix_to_json(t.K)}}},
      {"steady_state_relative_residual", t.target_relative_residual},
      {"set",
       {{"kind",
         "ellipsoid {e: e^T P e <= alpha} with mu_inf in [-P* + beta, 1 - P* - beta]; "
         "entered as the inscribed box |T e|_inf <= sqrt(alpha / n) + eps_T, T = Lambda^1/2 U^T, "
         "eps_T >= 0 a slack weighted as the frequency band's (an exact penalty)"},
        {"alpha", t.alpha},
        {"alpha_slew", t.alpha_slew},
        {"alpha_headroom", t.alpha_headroom},
        {"beta_pu", io::vector_to_json(t.beta)},
        {"box_bound", t.box_bound},
        {"constraints", t.num_terminal_rows}}}};
}

}  // namespace ffr::mpc
