// LTI numerics (SLICOT wrappers) against analytic Gramians and HSVs, invariance, residuals,
// frequency sweeps, and known cancellations.
#include <catch2/catch.hpp>
#include <random>
#include <unsupported/Eigen/MatrixFunctions>

#include "io/errors.hpp"
#include "lti/balanced_truncation.hpp"
#include "lti/dense.hpp"
#include "lti/gramians.hpp"
#include "lti/hinf_norm.hpp"
#include "lti/minimal_realization.hpp"
#include "model/model_builder.hpp"
#include "test_support.hpp"

using namespace ffr;
using namespace ffr::lti;

namespace {

StateSpace siso(Eigen::MatrixXd A, Eigen::VectorXd B, Eigen::RowVectorXd C) {
  StateSpace s;
  s.A = std::move(A);
  s.B = B;
  s.C = C;
  return s;
}

StateSpace ksa_region(int i) {
  const model::Grid g = test::load_config("ksa-2030.json");
  const model::Model m = model::build_isolated_region_model(g, static_cast<std::size_t>(i));
  return {m.A, m.B_disturbance, m.C};
}

double max_gain_on_grid(const StateSpace& s, double w_lo, double w_hi, int points) {
  double best = 0.0;
  for (int k = 0; k < points; ++k) {
    const double w = w_lo * std::pow(w_hi / w_lo, k / (points - 1.0));
    best = std::max(best, std::abs(frequency_response(s, {0.0, w})(0, 0)));
  }
  return best;
}

}  // namespace

TEST_CASE("first-order system: sigma = |b c| / (2 |a|)", "[lti][analytic]") {
  const StateSpace s =
      siso(Eigen::MatrixXd::Constant(1, 1, -2.0), Eigen::VectorXd::Constant(1, 3.0),
           Eigen::RowVectorXd::Constant(1, 0.5));
  CHECK(hankel_singular_values(s)(0) == Approx(1.5 / 4.0).epsilon(1e-14));
  CHECK(controllability_gramian(s)(0, 0) == Approx(9.0 / 4.0).epsilon(1e-14));
  CHECK(observability_gramian(s)(0, 0) == Approx(0.25 / 4.0).epsilon(1e-14));
  // ||G||_inf = |b c / a| at ω = 0.
  CHECK(hinf_norm(s).norm == Approx(0.75).epsilon(1e-9));
}

TEST_CASE("diagonal system: Gramians W_ij = b_i b_j / (a_i + a_j)", "[lti][analytic]") {
  const Eigen::Vector3d a(1.0, 2.0, 5.0), b(1.0, 2.0, 3.0), c(0.5, -1.0, 2.0);
  const StateSpace s = siso((-a).asDiagonal().toDenseMatrix(), b, c.transpose());
  const Eigen::MatrixXd wc = controllability_gramian(s), wo = observability_gramian(s);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      CAPTURE(i, j);
      CHECK(wc(i, j) == Approx(b(i) * b(j) / (a(i) + a(j))).epsilon(1e-13));
      CHECK(wo(i, j) == Approx(c(i) * c(j) / (a(i) + a(j))).epsilon(1e-13));
    }
  }
  // HSVs: square roots of the eigenvalues of W_c W_o, by Eigen, against AB13AD.
  Eigen::VectorXd expected = ffr::lti::eigenvalues(wc * wo).real().cwiseSqrt();
  std::sort(expected.data(), expected.data() + 3, std::greater<>());
  const Eigen::VectorXd hsv = hankel_singular_values(s);
  for (int k = 0; k < 3; ++k) CHECK(hsv(k) == Approx(expected(k)).epsilon(1e-10));
}

TEST_CASE("Gramians of a KSA region satisfy their Lyapunov equations", "[lti][residual]") {
  const StateSpace w = minimal_realization(ksa_region(3)).system;
  const Eigen::MatrixXd wc = controllability_gramian(w), wo = observability_gramian(w);
  const Eigen::MatrixXd rc = w.A * wc + wc * w.A.transpose() + w.B * w.B.transpose();
  const Eigen::MatrixXd ro = w.A.transpose() * wo + wo * w.A + w.C.transpose() * w.C;
  // Relative residual 1e-12: Bartels-Stewart is backward stable; ||A|| ||W|| ε ~ 1e-14.
  CHECK(rc.norm() <= 1e-12 * (w.A.norm() * wc.norm()));
  CHECK(ro.norm() <= 1e-12 * (w.A.norm() * wo.norm()));
  CHECK((wc - wc.transpose()).norm() <= 1e-12 * wc.norm());
}

TEST_CASE("HSVs are invariant under similarity transforms", "[lti][property]") {
  const StateSpace w = minimal_realization(ksa_region(3)).system;
  const Eigen::VectorXd hsv = hankel_singular_values(w);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 5; ++trial) {
    Eigen::MatrixXd T = Eigen::MatrixXd::Identity(w.num_states(), w.num_states());
    for (Eigen::Index i = 0; i < T.rows(); ++i)
      for (Eigen::Index j = 0; j < T.cols(); ++j) T(i, j) += 0.5 * u(rng);
    CAPTURE(trial);
    const Eigen::VectorXd h2 = hankel_singular_values(similarity_transform(w, T));
    // 1e-9 of σ_1 absolute: the HSVs span 1e-1..1e-7, and the small ones are determined only to
    // ε cond(T)² σ_1 in any basis.
    CHECK((h2 - hsv).cwiseAbs().maxCoeff() <= 1e-9 * hsv(0));
    CHECK((h2.head(3) - hsv.head(3)).cwiseQuotient(hsv.head(3)).cwiseAbs().maxCoeff() <= 1e-9);
  }
}

TEST_CASE("minimal realisation removes a known pole-zero cancellation", "[lti][minreal]") {
  // G(s) = (s + 3) / ((s + 3)(s + 4)) = 1 / (s + 4), in controllable canonical form.
  Eigen::MatrixXd A(2, 2);
  A << 0, 1, -12, -7;
  const StateSpace s = siso(A, Eigen::Vector2d(0, 1), Eigen::RowVector2d(3, 1));
  const MinimalRealization mr = minimal_realization(s);
  REQUIRE(mr.order_minimal == 1);
  CHECK(mr.system.A(0, 0) == Approx(-4.0).epsilon(1e-12));
  for (double w : {0.0, 1.0, 10.0}) {
    const auto g = frequency_response(mr.system, {0.0, w})(0, 0);
    CHECK(std::abs(g - 1.0 / std::complex<double>(4.0, w)) <= 1e-12);
  }
}

TEST_CASE("KSA regions: minimal orders 5, 7, 5, 7 and the tolerance's effect",
          "[lti][minreal][ksa]") {
  // Gas and CCGT identical (one Rowen block cancels); steam valve pole T_G = 0.2 s equals the
  // compressor pole T_CD = 0.2 s (one more state in E and W).
  const int expected[] = {5, 7, 5, 7};
  for (int i = 0; i < 4; ++i) {
    const StateSpace full = ksa_region(i);
    const MinimalRealization mr = minimal_realization(full);
    CAPTURE(i);
    CHECK(mr.order_minimal == expected[i]);
    // Nothing real was dropped: the minimal system has the full system's frequency response.
    for (double w : {0.0, 0.05, 0.5, 2.0, 20.0}) {
      const auto g = frequency_response(full, {0.0, w})(0, 0);
      const auto gm = frequency_response(mr.system, {0.0, w})(0, 0);
      CHECK(std::abs(g - gm) <= 1e-9 * std::abs(g));
    }
    // Too tight: round-off residues of the cancelled states count as states (E and W).
    MinimalRealizationOptions tight;
    tight.tolerance = 1e-16;
    if (expected[i] == 7) CHECK(minimal_realization(full, tight).order_minimal > 7);
    // Too loose: real states are dropped.
    MinimalRealizationOptions loose;
    loose.tolerance = 1e-2;
    CHECK(minimal_realization(full, loose).order_minimal < expected[i]);
    // The plateau around the default: the same order from 1e-12 to 1e-4.
    for (double tol : {1e-12, 1e-10, 1e-6, 1e-4}) {
      MinimalRealizationOptions o;
      o.tolerance = tol;
      CAPTURE(tol);
      CHECK(minimal_realization(full, o).order_minimal == expected[i]);
    }
  }
}

TEST_CASE("balanced truncation: balanced Gramians, bound >= H-inf error >= sigma_{r+1}",
          "[lti][truncation]") {
  for (int i = 0; i < 4; ++i) {
    const StateSpace full = ksa_region(i);
    const StateSpace minimal = minimal_realization(full).system;
    const Eigen::VectorXd hsv = hankel_singular_values(minimal);
    for (int r = 1; r < minimal.num_states(); ++r) {
      CAPTURE(i, r);
      const BalancedTruncation bt = balanced_truncation(minimal, r);
      REQUIRE(bt.order == r);
      CHECK((bt.hsv - hsv).cwiseAbs().maxCoeff() <= 1e-10 * hsv(0));
      // The truncation of a balanced realisation is balanced: both Gramians are diag(σ_1..σ_r)
      // (relative 1e-7 of σ_1: the Gramians of a Schur-form realisation are accurate to
      // ε κ; κ ~ σ_1 / σ_r up to 1e6 here).
      const Eigen::MatrixXd wc = controllability_gramian(bt.reduced);
      const Eigen::MatrixXd wo = observability_gramian(bt.reduced);
      const Eigen::MatrixXd sigma = hsv.head(r).asDiagonal();
      CHECK((wc - sigma).cwiseAbs().maxCoeff() <= 1e-7 * hsv(0));
      CHECK((wo - sigma).cwiseAbs().maxCoeff() <= 1e-7 * hsv(0));
      // The same by the Lyapunov residuals of Σ itself, no solver involved: A Σ + Σ Aᵀ + B Bᵀ
      // and Aᵀ Σ + Σ A + Cᵀ C vanish to 1e-7 of ||A|| σ_1.
      const StateSpace& rd = bt.reduced;
      const double scale = rd.A.norm() * hsv(0);
      CHECK((rd.A * sigma + sigma * rd.A.transpose() + rd.B * rd.B.transpose()).norm() <=
            1e-7 * scale);
      CHECK((rd.A.transpose() * sigma + sigma * rd.A + rd.C.transpose() * rd.C).norm() <=
            1e-7 * scale);
      const StateSpace err = difference(full, bt.reduced);
      const double e = hinf_norm(err).norm;
      // With one neglected HSV the bound is attained (Glover 1984: ||G - G_{n-1}|| = 2 σ_n), so
      // the check needs the HSVs' own accuracy as slack: 1e-9 σ_1 each (see the invariance
      // test), and the evaluation of G - G_r cancels to ε ||G|| ~ 1e-15.
      const double slack = 2.0 * (minimal.num_states() - r) * 1e-9 * hsv(0) + 1e-14;
      CHECK(e <= bt.error_bound + slack);
      CHECK(e >= hsv(r) - slack);
      // AB13DD's norm against a frequency sweep: the sweep never exceeds it (relative tolerance
      // 1e-10 of AB13DD plus the same cancellation slack).
      CHECK(max_gain_on_grid(err, 1e-3, 1e3, 400) <= e * (1 + 1e-9) + 1e-14);
    }
  }
}

TEST_CASE("numerical failures are reported, not crashed on", "[lti][errors]") {
  const StateSpace unstable = siso(Eigen::MatrixXd::Constant(1, 1, 0.5), Eigen::VectorXd::Ones(1),
                                   Eigen::RowVectorXd::Ones(1));
  REQUIRE_THROWS_AS(hankel_singular_values(unstable), NumericalError);
  REQUIRE_THROWS_WITH(hinf_norm(unstable),
                      "hinf_norm: the system is not stable (largest real part of an eigenvalue of "
                      "A is 0.5; expected < 0)");
  REQUIRE_THROWS_AS(balanced_truncation(unstable, 1), NumericalError);
  // A Lyapunov equation without a unique solution (eigenvalue 0: λ_i + λ_j = 0).
  REQUIRE_THROWS_AS(
      solve_continuous_lyapunov(Eigen::MatrixXd::Zero(1, 1), Eigen::MatrixXd::Ones(1, 1)),
      NumericalError);
}

TEST_CASE("expm_frechet: the real Frechet derivative equals the complex step and the block exponential",
          "[lti][dense][oracle]") {
  // Two independent oracles: Im e^{A + i eps E} / eps (Eigen's complex Padé; exact to rounding,
  // the exponential is analytic) and the top-right block of e^{[[A, E], [0, A]]} (Mathias 1996).
  // Norms from 1e-3 to 40 reach every Padé degree (3, 5, 7, 9) and degree 13 with 0 to 4
  // squarings. Tolerance: 1e-12 of max |L|: the three are each backward stable to the unit
  // roundoff; the squarings and the condition of L grow the forward error (measured on these
  // cases: at most 3.4e-15 of max |L| against either oracle); 1e-12 leaves over two decades.
  constexpr double kTol = 1e-12;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int n : {3, 12, 24}) {
    for (double target : {1e-3, 0.1, 0.5, 1.5, 3.0, 10.0, 40.0}) {
      Eigen::MatrixXd A(n, n), E(n, n);
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
          A(i, j) = normal(rng);
          E(i, j) = normal(rng);
        }
      A.diagonal().array() -= 0.5 * A.cwiseAbs().colwise().sum().maxCoeff();  // stable-ish
      A *= target / A.cwiseAbs().colwise().sum().maxCoeff();
      const Eigen::MatrixXd L = expm_frechet(A, E);
      Eigen::MatrixXcd Z = A.cast<std::complex<double>>();
      const double eps = 1e-30;
      Z.imag() = E * eps;
      const Eigen::MatrixXd L_cs = expm(Z).imag() / eps;
      Eigen::MatrixXd B = Eigen::MatrixXd::Zero(2 * n, 2 * n);
      B.topLeftCorner(n, n) = A;
      B.bottomRightCorner(n, n) = A;
      B.topRightCorner(n, n) = E;
      const Eigen::MatrixXd L_block = expm(B).topRightCorner(n, n);
      const double scale = L_cs.cwiseAbs().maxCoeff();
      INFO("n = " << n << ", |A|_1 = " << target);
      CHECK((L - L_cs).cwiseAbs().maxCoeff() <= kTol * scale);
      CHECK((L - L_block).cwiseAbs().maxCoeff() <= kTol * scale);
    }
  }
}

TEST_CASE("the sparse exponential of a large sparse matrix is the dense Padé exponential",
          "[lti][expm]") {
  // Oracle: Eigen's dense scaling-and-squaring Padé exponential (MatrixFunctions), on a chain of
  // 150 damped oscillators coupled to their neighbours (the shape of a ring grid's loop) with
  // inputs (a Van Loan augmented matrix), scaled as one 0.01 s interval (‖M‖₁ below 1/2: no
  // squaring) and as 2 s (‖M‖₁ about 60: seven squarings). Agreement to 1e-13 of the largest
  // entry: both are accurate to a few ulps of it, times the squarings' amplification of the
  // scaled exponential's error (at most about 2^s ‖e^M‖ / max|e^M|, below 500 here).
  const int blocks = 150, n = 2 * blocks + 3;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
  A.topLeftCorner(2 * blocks, 2 * blocks) = ffr::test::oscillator_chain(blocks);
  for (int c = 0; c < 3; ++c) A(2 * (50 * c) + 1, 2 * blocks + c) = 1.0;  // inputs held
  for (double tau : {0.01, 2.0}) {
    CAPTURE(tau);
    const Eigen::MatrixXd M = A * tau;
    REQUIRE(ffr::lti::expm_takes_sparse(M));
    const Eigen::MatrixXd dense = M.exp(), sparse = ffr::lti::sparse_expm(M);
    CHECK((sparse - dense).cwiseAbs().maxCoeff() <= 1e-13 * dense.cwiseAbs().maxCoeff());
    CHECK((ffr::lti::expm(M) - sparse).cwiseAbs().maxCoeff() == 0.0);  // expm takes it
  }
  // Small or dense matrices keep the Padé approximant.
  CHECK_FALSE(ffr::lti::expm_takes_sparse(Eigen::MatrixXd::Identity(200, 200)));
  CHECK_FALSE(ffr::lti::expm_takes_sparse(Eigen::MatrixXd::Ones(300, 300)));
  CHECK(ffr::lti::expm_takes_sparse(Eigen::MatrixXd::Identity(256, 256)));
}
